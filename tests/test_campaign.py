"""Campaign spec, seeds, scoring and statistics (no worker pool: the engine is in test_campaign_engine.py)."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import binom, truncnorm

from acls_tools.campaign.sampling import case_parameters, case_scenario, draw, field_generator
from acls_tools.campaign.scoring import DeckGeometry, replay, score_flight
from acls_tools.campaign.spec import CampaignError, load_spec, spec_from_dict
from acls_tools.campaign.statistics import percentiles, probability_above, probability_below, wilson

ROOT = Path(__file__).resolve().parent.parent
CAMPAIGNS = ROOT / "campaigns"


OUTAGE = {"target": "mpc", "kind": "silent", "start": 23.0, "duration": 0.5}


def spec_dict(**changes) -> dict:
    data = {"name": "unit", "base": "paper", "seed": 11, "cases": 4,
            "cells": {"controller.glide_slope_deg": [3.0, 3.5]},
            "dispersions": {"uav.altitude": {"dist": "normal", "mean": 80.0, "std": 4.0, "low": 72.0, "high": 88.0},
                            "carrier.ship_speed": {"dist": "uniform", "low": 10.0, "high": 20.0},
                            "carrier.heave_input": {"dist": "choice", "values": [0.0, 0.5], "weights": [3, 1]},
                            "simulation.seed": {"dist": "seed"}},
            "controllers": {"lqti": {"controller.kind": "lqti"}, "lqti+mpc": {"controller.kind": "lqti+mpc"}}}
    data.update(changes)
    return data


# ------------------------------------------------------------------------------------------------ the spec

@pytest.mark.parametrize("change, field", [
    ({"dispersions": {"uav.altitud": {"dist": "uniform", "low": 70.0, "high": 90.0}}}, "dispersions.uav.altitud"),
    ({"dispersions": {"uav.altitude": {"dist": "uniform", "low": 0.5, "high": 90.0}}}, "dispersions.uav.altitude (low"),
    ({"dispersions": {"uav.altitude": {"dist": "normal", "mean": 80.0, "std": -1.0}}}, "dispersions.uav.altitude.std"),
    ({"dispersions": {"uav.altitude": {"dist": "gauss", "mean": 80.0}}}, "dispersions.uav.altitude.dist"),
    ({"dispersions": {"uav.altitude": {"dist": "uniform", "low": 90.0, "high": 70.0}}},
     "dispersions.uav.altitude.high"),
    ({"cells": {"sea.sea_state": ["SS3", "SS5"]}}, "cells.sea.sea_state"),
    ({"controllers": {"mpc": {"controller.kind": "mpc"}}}, "controllers.mpc"),
    ({"controllers": {}}, "controllers"),
    ({"set": {"uav.altitude": 80.0}}, "dispersions.uav.altitude"),      # one field, two sources
    ({"seed": -1}, "seed"),
    ({"cases": 0}, "cases"),
    ({"scoring": {"target_wire": 5}}, "scoring.target_wire"),
    ({"base": "no_such_scenario"}, "base"),
    ({"sea_state": "SS4"}, "sea_state"),
    # a list entry's field: the entry must exist, its draws must be what the field allows
    ({"set": {"faults": [OUTAGE]}, "dispersions": {"faults[1].start": {"dist": "uniform", "low": 20.0, "high": 21.0}}},
     "dispersions.faults[1].start"),
    ({"set": {"faults": [OUTAGE]}, "dispersions": {"faults[0].kind": {"dist": "choice", "values": ["silent", "fire"]}}},
     "dispersions.faults[0].kind (value 'fire')"),
    ({"set": {"faults": [OUTAGE]}, "dispersions": {"faults[0].kind": {"dist": "uniform", "low": 0.0, "high": 1.0}}},
     "dispersions.faults[0].kind.dist"),
    ({"set": {"faults": [{**OUTAGE, "end": 21.0}]}}, "faults[0].duration"),
    ({"set": {"faults": [OUTAGE]}, "cells": {"faults[0].duration": [0.5, -0.1]}}, "cells.faults[0].duration = -0.1"),
    # a controller arm's kind settings: a kind it flies, a setting it declares, a value in range
    ({"controllers": {"lqti": {"controller.kind": "lqti", "params.mpc.max_iter": 10}}},
     "controllers.lqti.params.mpc.max_iter: allowed: params.<kind>.<setting> for a kind the arm flies (lqti: lqti)"),
    ({"controllers": {"acls": {"controller.kind": "acls", "params.acls.dmc_enable": False}}},
     "controllers.acls.params.acls.dmc_enable: unknown setting of acls"),
    ({"controllers": {"acls": {"controller.kind": "acls", "params.acls.path_gain": 99.0}}},
     "controllers.acls.params.acls.path_gain: got 99.0; allowed: a number in [0, 20]"),
    ({"controllers": {"acls": {"controller.kind": "acls", "params.acls.dmc_enabled": "no"}}},
     "controllers.acls.params.acls.dmc_enabled: got 'no'"),
    ({"set": {"params.acls.dmc_enabled": False}}, "set: the scenario refuses it"),
])
def test_a_bad_spec_is_refused_naming_the_field(change, field):
    with pytest.raises(CampaignError) as error:
        spec_from_dict(spec_dict(**change), source="bad.yaml")
    assert str(error.value).startswith("bad.yaml: "), error.value
    assert field in str(error.value), error.value


def test_the_cli_refuses_a_bad_spec_before_anything_starts(tmp_path, capsys):
    from acls_tools.campaign.__main__ import main
    spec = tmp_path / "bad.yaml"
    spec.write_text("name: bad\nbase: paper\nseed: 1\ncases: 2\ncontrollers: {lqti: {controller.kind: lqti}}\n"
                    "dispersions:\n  carrier.ship_speed: {dist: uniform, low: 10.0, high: 45.0}\n")
    out = tmp_path / "out"
    assert main(["run", str(spec), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "dispersions.carrier.ship_speed (high 45.0)" in err and "carrier.ship_speed" in err, err
    assert not out.exists()


def test_a_spec_survives_campaign_json():
    import json
    spec = spec_from_dict(spec_dict(set={"wave_off.window_enabled": True}, scoring={"hook_offset": 0.5}))
    stored = json.loads(json.dumps(spec.to_dict()))
    again = spec_from_dict(stored, base_scenario=stored["base_scenario"])
    assert again == spec
    assert [case_parameters(again, k) for k in range(8)] == [case_parameters(spec, k) for k in range(8)]


def test_shipped_specs_load():
    spec = load_spec(CAMPAIGNS / "paper_dispersion.yaml")
    assert spec.n_cells == 2 and spec.controller_names == ["lqti", "lqti+mpc"]
    assert case_scenario(spec, 3, "lqti+mpc").controller.kind == "lqti+mpc"


def test_a_controller_arm_flies_its_kind_with_its_own_settings_as_the_runner_does_given_them():
    """`params.<kind>.<setting>` in an arm: its rows are the runner's with those params, the arm without them
    the shipped settings', and the scenario each flies is the same."""
    from acls_control.runner import fly
    from acls_tools.campaign.cases import fly_case
    from acls_tools.campaign.scoring import score_flight

    arms = {"acls": {"controller.kind": "acls"},
            "acls-soft": {"controller.kind": "acls", "params.acls.glide_path_gain": 0.2,
                          "params.acls.dmc_enabled": False}}
    spec = spec_from_dict(spec_dict(cases=1, cells={}, controllers=arms))
    shipped, soft = fly_case(spec, 0)
    same = case_scenario(spec, 0, "acls")
    assert dataclasses.replace(case_scenario(spec, 0, "acls-soft"), name=same.name) == same
    by_hand = score_flight(fly(case_scenario(spec, 0, "acls-soft"),
                               params={"acls": {"glide_path_gain": 0.2, "dmc_enabled": False}}))
    assert {k: soft[k] for k in by_hand} == by_hand
    assert soft["vertical_error"] != shipped["vertical_error"]
    assert score_flight(fly(case_scenario(spec, 0, "acls")))["vertical_error"] == shipped["vertical_error"]


def test_a_still_air_arm_flies_the_airwake_cells_cases_without_the_air_section():
    """`air: null` in an arm drops what the cells (the wind over deck) and dispersions (the air's seed) set in
    the air section for that arm alone: the same case, the same sea and ship, in still air."""
    spec = load_spec(CAMPAIGNS / "airwake.yaml")
    k = spec.total_cases - 1
    airwake, still = case_scenario(spec, k, "lqti+mpc"), case_scenario(spec, k, "lqti+mpc-still-air")
    assert airwake.air is not None and airwake.air.wind_over_deck == spec.cells[spec.cell_of(k)].values[0][1]
    assert still.air is None
    assert dataclasses.replace(still, name=airwake.name, air=airwake.air) == airwake


def test_a_fault_dispersion_flies_each_case_with_its_drawn_fault_and_its_rows_carry_it():
    """campaigns/mpc_outage.yaml: the drawn start and duration are the case's fault (end = start + duration) and
    its row's columns; the shipped supervisor waves off an MPC silent for 10 steps, the no-fault arm lands."""
    from acls_tools.campaign.cases import fly_case, row_columns
    spec = load_spec(CAMPAIGNS / "mpc_outage.yaml")
    columns = {c.name: c for c in row_columns(spec)}
    assert columns["faults[0].start"].unit == "s" and columns["faults[0].kind"].kind == "string"
    case = next(k for k in range(spec.total_cases)
                if dict(spec.cells[spec.cell_of(k)].values) == {"faults[0].kind": "silent",
                                                                 "wave_off.max_mpc_failures": 10})
    params = case_parameters(spec, case)
    (fault,) = case_scenario(spec, case, "lqti+mpc").faults
    assert (fault.target, fault.kind, fault.start) == ("mpc", "silent", params["faults[0].start"])
    assert fault.end == pytest.approx(params["faults[0].start"] + params["faults[0].duration"], abs=1e-12)
    assert 21.6 <= fault.start <= 26.3 and 0.2 <= fault.end - fault.start <= 1.0
    assert case_scenario(spec, case, "lqti+mpc-no-fault").faults == ()
    faulted, clean = fly_case(spec, case)
    assert faulted["faults[0].start"] == clean["faults[0].start"] == fault.start
    assert faulted["outcome"] == "wave_off" and "for 10 steps in a row" in faulted["reason"], faulted["reason"]
    assert clean["outcome"] == "touchdown", clean["reason"]


def test_the_sea_states_spec_loads_once_the_scenario_has_a_sea():
    from acls_sim.scenario import SECTIONS
    if "sea" not in SECTIONS or "deck_measurement" not in SECTIONS:
        pytest.skip("needs the scenario's sea and deck_measurement sections")
    ships = {}
    for name in ("sea_states.yaml", "frigate_sea_states.yaml"):
        spec = load_spec(CAMPAIGNS / name)
        assert spec.n_cells == 8 and spec.total_cases == 8 * spec.cases
        assert spec.controller_names == ["lqti", "lqti+mpc", "lqti+mpc-unguarded", "acls"]
        ships[name] = case_scenario(spec, 0, "acls").sea.ship
    # Each ship's landings are flown (and so scored) on that ship's own deck.
    assert ships == {"sea_states.yaml": "carrier", "frigate_sea_states.yaml": "frigate"}


# ------------------------------------------------------------------------------------------------ seeds

def test_case_k_draws_from_the_kth_spawned_seed_whatever_else_is_drawn():
    spec = spec_from_dict(spec_dict())
    root = np.random.SeedSequence(spec.seed)
    children = root.spawn(spec.total_cases)
    for k in (0, 5, 7):
        assert np.random.SeedSequence(spec.seed, spawn_key=(k,)).generate_state(4).tolist() == \
            children[k].generate_state(4).tolist()
    # A field's draws depend neither on the other fields nor on their order.
    speed = spec_dict()["dispersions"]["carrier.ship_speed"]
    alone = spec_from_dict(spec_dict(dispersions={"carrier.ship_speed": speed}))
    reordered = spec_from_dict(spec_dict(dispersions=dict(reversed(list(spec_dict()["dispersions"].items())))))
    for k in range(spec.total_cases):
        full = case_parameters(spec, k)
        assert case_parameters(alone, k)["carrier.ship_speed"] == full["carrier.ship_speed"]
        assert case_parameters(reordered, k) == full
    # Different cases draw differently; a case draws the same every time.
    speeds = [case_parameters(spec, k)["carrier.ship_speed"] for k in range(spec.total_cases)]
    assert len(set(speeds)) == len(speeds)
    assert speeds == [case_parameters(spec, k)["carrier.ship_speed"] for k in range(spec.total_cases)]


def test_a_case_keeps_its_cell_and_draws_whatever_the_number_of_cases():
    small, large = spec_from_dict(spec_dict(cases=3)), spec_from_dict(spec_dict(cases=50))
    for k in range(small.total_cases):
        assert case_parameters(small, k) == case_parameters(large, k)
        assert small.cells[small.cell_of(k)] == large.cells[large.cell_of(k)]


def test_draws_follow_their_distributions():
    spec = spec_from_dict(spec_dict())
    by_path = {d.path: d for d in spec.dispersions}
    n = 3000
    normal = np.array([draw(by_path["uav.altitude"], field_generator(1, k, "uav.altitude")) for k in range(n)])
    assert normal.min() >= 72.0 and normal.max() <= 88.0
    law = truncnorm(-2.0, 2.0, loc=80.0, scale=4.0)
    assert abs(normal.mean() - law.mean()) < 4 * law.std() / math.sqrt(n)
    assert abs(normal.std() / law.std() - 1.0) < 4 / math.sqrt(2 * n)
    uniform = np.array([draw(by_path["carrier.ship_speed"], field_generator(1, k, "s")) for k in range(n)])
    assert uniform.min() >= 10.0 and uniform.max() <= 20.0 and abs(uniform.mean() - 15.0) < 0.2
    choice = [draw(by_path["carrier.heave_input"], field_generator(1, k, "c")) for k in range(n)]
    ones = choice.count(0.5)
    assert binom(n, 0.25).ppf(0.0005) <= ones <= binom(n, 0.25).ppf(0.9995)
    seeds = [draw(by_path["simulation.seed"], field_generator(1, k, "z")) for k in range(200)]
    assert all(isinstance(s, int) and 0 <= s <= 2**31 - 1 for s in seeds) and len(set(seeds)) == 200


# ------------------------------------------------------------------------------------------------ scoring

def test_the_mpc_landing_catches_the_target_wire_on_the_glide_slopes_clearance(paper_flights):
    g = DeckGeometry()
    row = score_flight(paper_flights["lqti+mpc"], g)
    assert abs(row["touchdown_x_on_deck"]) < 0.05 and row["wire"] == g.target_wire
    assert not (row["bolter"] or row["ramp_strike"] or row["hard_landing"])
    assert row["mpc_steps"] > 200 and row["mpc_fallbacks"] == 0 and row["max_throttle"] <= 1.0
    # LQTI meets the heaving deck 2.6 m high: its hook comes down further along the deck.
    lqti = score_flight(paper_flights["lqti"], g)
    assert lqti["vertical_error"] > 2.0 and lqti["touchdown_x_on_deck"] > 10.0


def test_hook_to_ramp_clearance_on_a_flat_deck_is_the_glide_slope_height_at_the_ramp(paper):
    from dataclasses import replace

    from acls_control.runner import fly
    on_slope = replace(paper.uav, x=1500.0, altitude=1500.0 * math.tan(math.radians(3.0)))
    flat = replace(paper, uav=on_slope, carrier=replace(paper.carrier, heave=0.0, heave_rate=0.0))
    flight = fly(flat.with_controller("lqti"))
    for distance in (40.0, 70.0, 100.0):
        row = score_flight(flight, DeckGeometry(ramp_distance=distance))
        assert abs(row["hook_to_ramp"] - distance * math.tan(math.radians(3.0))) < 0.05, (distance, row)
    # Slightly low at the aim point, the hook met the deck just before it: the crossing found in the series
    # agrees with the straight line back along the relative descent.
    assert -0.05 < row["vertical_error"] < 0.0
    straight = row["vertical_error"] * row["closing_speed"] / row["sink_rate_relative"]
    assert row["touchdown_x_on_deck"] < 0.0 and abs(row["touchdown_x_on_deck"] / straight - 1.0) < 0.1
    # A hook hung 5 m below the reference point meets the deck before the ramp: a ramp strike, short of it.
    low = score_flight(flight, DeckGeometry(hook_offset=5.0))
    assert low["ramp_strike"] and low["hook_to_ramp"] < 0.0 and low["touchdown_x_on_deck"] < -70.0
    assert low["wire"] == 0 and not low["bolter"]


# ------------------------------------------------------------------------------------------------ statistics

def test_wilson_intervals_cover_the_rate_and_bound_a_clean_record():
    n = 1000
    clean = wilson(0, n)
    assert clean.low == 0.0 and 3.0 / n < clean.high < 4.0 / n        # the "rule of three"
    rng = np.random.default_rng(3)
    p, trials = 0.1, 60
    covered = [(r := wilson(int(k), trials)).low <= p <= r.high for k in rng.binomial(trials, p, size=800)]
    assert 0.92 < np.mean(covered) < 0.985


def test_durand_teper_probabilities_reach_below_what_counts_show():
    rng = np.random.default_rng(5)
    clearance = rng.normal(2.0, 1.0, size=20000)
    fitted = probability_below(clearance, 0.0)
    assert abs(fitted.probability - np.mean(clearance < 0.0)) < 0.003
    rare = rng.normal(4.5, 1.0, size=500)          # P(below 0) ~ 3e-6: no strike among 500
    assert np.count_nonzero(rare < 0.0) == 0 and 1e-7 < probability_below(rare, 0.0).probability < 1e-4
    assert probability_above(np.array([1.0, 1.0, 1.0]), 2.0).probability == 0.0
    assert math.isnan(probability_above(np.array([1.0]), 2.0).probability)


def test_percentiles_pick_the_dangerous_tail():
    values = np.arange(1.0, 101.0)
    high, low = percentiles(values, "high"), percentiles(values, "low")
    assert high["max"] == 100.0 and low["min"] == 1.0 and high["p50"] == low["p50"]
    assert high["p99"] > high["p95"] > high["p50"] > low["p5"] > low["p1"]


def test_a_pitching_ship_moves_the_ramp_and_the_hook_to_ramp_clearance(paper):
    """The ramp lies 70 m aft of the aim point: a stern pitched up (bow down) brings it up toward the hook, a
    stern pitched down takes it away; the touchdown itself (at the aim point) does not change."""
    import dataclasses

    from acls_control.runner import fly
    flight = fly(paper.with_controller("lqti+mpc"))
    level = replay(flight, DeckGeometry())
    # the replay of the series gives what the run itself found
    assert (level.ramp_clearance, level.x_on_deck) == pytest.approx(
        (flight.result.ramp_clearance, flight.result.x_on_deck), abs=1e-9)
    for pitch_deg in (-1.0, 1.0):
        series = {**flight.series, "deck_pitch": np.full_like(flight.series["deck_pitch"], math.radians(pitch_deg))}
        pitched = replay(dataclasses.replace(flight, series=series), DeckGeometry())
        assert (pitched.ramp_clearance < level.ramp_clearance) == (pitch_deg < 0.0), pitch_deg
        assert abs(abs(pitched.ramp_clearance - level.ramp_clearance) - 1.2) < 0.05      # 70 m x 1 deg
        assert pitched.x_on_deck == pytest.approx(level.x_on_deck, abs=1e-9)
