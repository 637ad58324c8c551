"""Scenario files: the shipped ones load; a bad, unknown or missing field is named with its allowed range."""
from __future__ import annotations

import math

import pytest
import yaml

from acls_sim.scenario import ScenarioError, SimulationSpec, load_scenario, scenario_from_dict, scenarios_dir


def paper_dict():
    return yaml.safe_load((scenarios_dir() / "paper.yaml").read_text())


def test_every_shipped_scenario_loads():
    names = [load_scenario(p).name for p in sorted(scenarios_dir().glob("*.yaml"))]
    assert "paper" in names


def test_round_trip_through_the_file_form(paper, tmp_path):
    assert scenario_from_dict(paper.to_dict()) == paper
    path = tmp_path / "copy.yaml"
    path.write_text(yaml.safe_dump(paper.to_dict(), sort_keys=False))
    assert load_scenario(path) == paper


def test_angles_are_degrees_in_the_file_and_radians_inside():
    data = paper_dict()
    data["controller"]["glide_slope_deg"] = 4.5
    data["uav"]["delta_theta_deg"] = -2.0
    scenario = scenario_from_dict(data)
    assert scenario.controller.glide_slope == pytest.approx(math.radians(4.5))
    assert scenario.initial_uav().perturbation[2] == pytest.approx(math.radians(-2.0))
    assert scenario_from_dict(scenario.to_dict()).controller.glide_slope == scenario.controller.glide_slope


def test_a_field_left_out_takes_its_declared_default():
    data = paper_dict()
    del data["simulation"]
    assert scenario_from_dict(data).simulation == SimulationSpec()


@pytest.mark.parametrize("section, key, value, expected", [
    ("carrier", "ship_speed", -3.0, r"carrier\.ship_speed: got -3\.0; allowed: a number in \[0, 40\] m/s"),
    ("uav", "altitude", "high", r"uav\.altitude: got 'high'; allowed: a number in \[1, 3000\] m"),
    ("simulation", "time_step", 0.5, r"simulation\.time_step: got 0\.5; allowed: a number in \[0\.001, 0\.1\] s"),
    ("controller", "kind", "pid",
     r"controller\.kind: got 'pid'; allowed: one of 'lqti', .*'lqti\+mpc'.*\(no controller kind 'pid'\)"),
    ("controller", "mpc_shrinking_horizon", "yes",
     r"controller\.mpc_shrinking_horizon: got 'yes'; allowed: true or false"),
    ("simulation", "seed", 1.5, r"simulation\.seed: got 1\.5; allowed: an integer in"),
    ("carrier", "heave", float("nan"), r"carrier\.heave: got nan"),
])
def test_bad_values_name_the_field_and_the_allowed_range(section, key, value, expected):
    data = paper_dict()
    data[section][key] = value
    with pytest.raises(ScenarioError, match=expected):
        scenario_from_dict(data, source="bad.yaml")


def test_a_missing_required_field_is_named():
    data = paper_dict()
    del data["carrier"]["heave_rate"]
    with pytest.raises(ScenarioError,
                       match=r"bad\.yaml: carrier\.heave_rate: missing; allowed: a number in \[-20, 20\] m/s"):
        scenario_from_dict(data, source="bad.yaml")


def test_unknown_keys_and_sections_are_rejected():
    data = paper_dict()
    data["carrier"]["heave_amplitude"] = 3.0
    with pytest.raises(ScenarioError, match=r"carrier\.heave_amplitude: unknown key; allowed keys: heave, "):
        scenario_from_dict(data)
    data = paper_dict()
    data["wind"] = {}
    with pytest.raises(ScenarioError, match=r"wind: unknown section"):
        scenario_from_dict(data)


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read scenario file"):
        load_scenario(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("uav: [1, 2\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(bad)
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="expected a mapping"):
        load_scenario(bad)


def test_a_section_class_that_differs_from_its_settings_is_refused_when_it_is_made():
    """`section` classes type their fields for readers and IDEs; their Setting table keeps the defaults. A class
    whose fields drift from the table (a renamed field, another type, a default the table lacks) is an error."""
    import dataclasses

    from acls_graph.spec import DEFAULT, Setting, section
    from acls_sim.scenario import SECTIONS, ControllerOptions, UavInitial, WaveOffOptions

    table = (Setting("rate", float, 10.0, 1.0, 100.0, unit="Hz"), Setting("name", str))

    @section(table)
    class Good:
        name: str
        rate: float = DEFAULT

    assert Good(name="a") == Good(name="a", rate=10.0) and Good(name="a").rate == 10.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        Good(name="a").rate = 2.0
    for body in ({"name": str, "rates": float}, {"name": str, "rate": int}, {"rate": float, "name": str}):
        with pytest.raises(TypeError, match="differ from its settings"):
            section(table)(type("Bad", (), {"__annotations__": body, "rate": DEFAULT}))
    with pytest.raises(TypeError, match="differ from its settings"):            # required, yet given a default
        section(table)(type("Bad", (), {"__annotations__": {"name": str, "rate": float},
                                        "name": DEFAULT, "rate": DEFAULT}))
    # the shipped sections: their fields are the tables' names, defaults the tables' defaults
    for cls, key in ((UavInitial, "uav"), (ControllerOptions, "controller"), (WaveOffOptions, "wave_off")):
        fields = {f.name: f.default for f in dataclasses.fields(cls)}
        assert fields == {s.name: (dataclasses.MISSING if s.required else s.default) for s in SECTIONS[key]}


# ------------------------------------------------------------------------------------------------ base:

def test_a_shipped_airwake_scenario_is_its_base_with_its_air_section_on_top():
    from dataclasses import replace

    from acls_sim.scenario import shipped_scenario
    for name, base in (("ss5_carrier_airwake", "ss5_carrier"), ("paper_airwake", "paper")):
        derived = shipped_scenario(name)
        assert derived.air is not None and shipped_scenario(base).air is None
        assert derived == replace(shipped_scenario(base), name=name, air=derived.air)


def test_a_file_on_a_base_merges_mappings_replaces_lists_and_is_named_after_itself(tmp_path):
    (tmp_path / "faulted.yaml").write_text(
        "base: paper\nuav: {altitude: 70.0}\nfaults: [{target: mpc, kind: silent, start: 22.0, duration: 0.5}]\n")
    (tmp_path / "derived.yaml").write_text("base: faulted.yaml\nfaults: [{target: lqti, kind: nan, start: 1.0, "
                                           "end: 2.0}]\nwave_off: {window_enabled: true}\n")
    paper = load_scenario(scenarios_dir() / "paper.yaml")
    derived = load_scenario(tmp_path / "derived.yaml")
    assert derived.name == "derived"
    assert derived.uav.altitude == 70.0 and derived.uav.x == paper.uav.x           # merged field by field
    assert [(f.target, f.kind) for f in derived.faults] == [("lqti", "nan")]      # a list replaced whole
    assert derived.wave_off.window_enabled and derived.carrier == paper.carrier
    assert load_scenario(tmp_path / "faulted.yaml").faults[0].end == pytest.approx(22.5)


@pytest.mark.parametrize("files, expected", [
    ({"a.yaml": "base: no_such\n"}, "a.yaml: base: no shipped scenario 'no_such'; shipped: "),
    ({"a.yaml": "base: b.yaml\n", "b.yaml": "base: a.yaml\n"}, "a.yaml: base: a cycle: a.yaml -> b.yaml -> a.yaml"),
    ({"a.yaml": "base: [paper]\n"}, "a.yaml: base: got ['paper']; allowed: a shipped scenario's name"),
    ({"a.yaml": "base: b.yaml\n"}, "b.yaml"),
    ({"a.yaml": "base: b.yaml\n", "b.yaml": "base: paper\nuav: {altitude: -5.0}\n"}, "uav.altitude: got -5.0"),
], ids=["unknown-shipped", "cycle", "not-a-name", "missing-file", "bad-field-in-base"])
def test_a_bad_base_is_refused_naming_it(tmp_path, files, expected):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    with pytest.raises(ScenarioError) as error:
        load_scenario(tmp_path / "a.yaml")
    assert expected in str(error.value), error.value


def test_validate_resolves_a_scenarios_base_and_names_a_bad_field(tmp_path, capsys):
    from acls_tools.validate import main
    good, bad = tmp_path / "good.yaml", tmp_path / "bad.yaml"
    good.write_text("base: ss5_carrier\nair: {wind_over_deck: 12.86}\n")
    bad.write_text("base: good.yaml\nair: {wind_over_deck: 99.0}\n")
    assert main([str(good)]) == 0
    assert f"{good}: ok (scenario 'good')" in capsys.readouterr().out
    assert main([str(bad)]) == 1
    assert "air.wind_over_deck: got 99.0" in capsys.readouterr().out
