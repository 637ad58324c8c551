"""The launcher without a flight: --json of an aborted run is strict JSON (null, never NaN), the printed summary keeps
the format the README quotes, options are checked before anything starts, the graph is planned from the scenario,
and every run gets a directory of its own."""
from __future__ import annotations

import datetime as dt
import json
import math
from pathlib import Path

import pytest
import yaml

from acls_bringup.launcher import LandingRun, LaunchError, LaunchOptions, main
from acls_bringup.launcher.cli import json_line, summary
from acls_bringup.launcher.graph import MPC, RECORDER, SIM
from acls_bringup.launcher.run import new_run_dir, plan_graph
from acls_graph import controllers
from acls_graph.spec import SpecError
from acls_sim.outcome import Touchdown, result_from_message, run_result

pytestmark = pytest.mark.ros          # node modules (their SETTINGS) and message classes; no graph, no DDS


def strict_json(text: str):
    """json.loads as jq and JSON.parse read it: NaN and Infinity are not JSON."""
    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def as_received(result):
    """The result as the launcher receives it: through the TouchdownResult message the supervisor publishes."""
    from std_msgs.msg import Header

    from acls_sim.nodes.convert import result_msg

    return result_from_message(result_msg(Header(), result))


def landing(paper, result, tmp_path: Path) -> LandingRun:
    return LandingRun(paper, result, tmp_path / "run", None, wall_time=2.0, mode="one process", startup_time=0.1)


def test_json_of_an_aborted_run_is_strict_json_with_nulls(paper, tmp_path):
    aborted = run_result("aborted", "no command from the supervisor for 5 s", paper.controller.kind, None, None,
                         paper.simulation.time_step, 99)
    received = as_received(aborted)
    printed = strict_json(json_line(landing(paper, received, tmp_path)))
    assert printed["result"] == aborted.to_dict()
    for key in ("x", "vertical_error", "horizontal_error", "sink_rate_relative", "mode_switch_time",
                "mode_switch_step"):
        assert printed["result"][key] is None, key
    assert printed["mcap"] is None and printed["mode"] == "one process"
    assert printed["real_time_factor"] == pytest.approx(99 * paper.simulation.time_step / 2.0)
    assert summary(landing(paper, received, tmp_path)).splitlines()[0] == (
        "aborted (lqti+mpc) at t 1.980 s: no command from the supervisor for 5 s")


def test_summary_of_a_touchdown_keeps_the_printed_format(paper, tmp_path):
    touchdown = Touchdown(time=27.5331, step=1376, x=-424.8358, vertical_error=0.000953, horizontal_error=0.0,
                          sink_rate_relative=2.01198)
    result = as_received(run_result("touchdown", "UAV reached the touchdown point", "lqti+mpc", touchdown, 1087,
                                    paper.simulation.time_step, 1376, "trap", 3, 3.7719, 0.0185))
    run = LandingRun(paper, result, tmp_path / "run", Path("runs/x/run.mcap"), wall_time=3.35, startup_time=4.5,
                     mode="one process per node", report=Path("runs/x/report/index.html"))
    assert summary(run).splitlines() == [
        "touchdown (lqti+mpc): vertical error +0.0010 m, horizontal error 0.0000 m, sink rate 2.012 m/s relative to "
        "the deck, t 27.533 s, x -424.84 m, final phase from t 21.74 s",
        "graph: one process per node, flight 3.35 s wall, real-time factor 8.2x (start-up 4.5 s)",
        "recording: runs/x/run.mcap",
        "report: runs/x/report/index.html",
        "verdict: trap, wire 3; ramp clearance 3.77 m (minimum 3.05 m); vertical error +0.0010 m"]
    printed = strict_json(json_line(run))["result"]
    assert printed["vertical_error"] == 0.000953 and (printed["verdict"], printed["wire"]) == ("trap", 3)
    assert printed["ramp_clearance"] == 3.7719


@pytest.mark.parametrize("field, value, allowed", [
    ("real_time_factor", 0.0, "number in [0.01, 100]"),
    ("controller", "pid", "one of 'scenario', " + ", ".join(repr(n) for n in controllers.names())
     + " (the kind of both phases, or 'approach+final')"),      # every registered kind's
    ("timeout", -1.0, "number in [0.1, 86400] s"),
    ("domain_id", 300, "integer in [0, 232]"),
    ("record", "yes", "true or false"),
])
def test_a_bad_option_is_refused_naming_it_and_its_range(field, value, allowed):
    with pytest.raises(SpecError) as error:
        LaunchOptions(**{field: value})
    message = str(error.value)
    assert message.startswith(f"{field}: got {value!r}; allowed: ") and message.endswith(allowed)


def test_options_convert_numbers_and_paths():
    options = LaunchOptions(timeout=20, runs_dir="somewhere")
    assert options.timeout == 20.0 and type(options.timeout) is float and options.runs_dir == Path("somewhere")
    with pytest.raises(SpecError, match="config_dir: .* is not a directory"):
        LaunchOptions(config_dir="/nonexistent/params")


def test_the_command_refuses_a_bad_option_before_anything_exists(tmp_path, capsys):
    runs = tmp_path / "runs"
    assert main(["--real-time", "--real-time-factor", "1000", "--runs-dir", str(runs)]) == 2
    assert "error: real_time_factor: got 1000.0; allowed: a number in [0.01, 100]" in capsys.readouterr().err
    assert not runs.exists()


def test_the_plan_flies_only_the_nodes_the_scenario_needs(tmp_path):
    lqti = plan_graph(LaunchOptions(controller="lqti", record=False, runs_dir=tmp_path))
    assert MPC not in lqti.specs and RECORDER not in lqti.specs and lqti.mcap is None
    full = plan_graph(LaunchOptions(runs_dir=tmp_path, real_time_factor=2.5, lock_step=False))
    assert MPC in full.specs and full.specs[-1] is RECORDER and full.mcap == full.run_dir / "run.mcap"
    assert full.overrides[RECORDER.name]["output"] == str(full.mcap)
    sim = full.node_parameters(SIM)
    assert (sim["lock_step"], sim["real_time_factor"], sim["use_sim_time"]) == (False, 2.5, True)
    assert sim["liveliness_lease"] == 5.0                         # the shipped params file underneath
    assert lqti.run_dir != full.run_dir and lqti.run_dir.is_dir() and full.run_dir.is_dir()


def test_a_bad_params_file_stops_the_plan_before_a_run_directory_exists(tmp_path):
    from acls_bringup.launcher.graph import NODES, config_path

    config = tmp_path / "config"
    config.mkdir()
    for spec in NODES:
        (config / spec.config).write_text(config_path(spec).read_text())
    lqti = yaml.safe_load((config / "lqti.yaml").read_text())
    lqti["lqti_node"]["ros__parameters"]["r_elevator"] = -1.0
    (config / "lqti.yaml").write_text(yaml.safe_dump(lqti))
    with pytest.raises(LaunchError, match=r"lqti\.yaml: lqti_node\.r_elevator: got -1\.0"):
        plan_graph(LaunchOptions(config_dir=config, runs_dir=tmp_path / "runs"))
    assert not (tmp_path / "runs").exists()


def test_every_run_gets_a_new_directory(paper, tmp_path):
    now = dt.datetime(2026, 1, 2, 3, 4, 5)
    made = [new_run_dir(tmp_path, paper, now) for _ in range(3)]
    assert [p.name for p in made] == ["20260102-030405-paper-lqti-mpc", "20260102-030405-paper-lqti-mpc-2",
                                      "20260102-030405-paper-lqti-mpc-3"]
    assert all(p.is_dir() for p in made)
    assert new_run_dir(tmp_path, paper.with_controller("lqti"), now).name == "20260102-030405-paper-lqti"


def test_a_run_without_wall_time_has_no_real_time_factor(paper, tmp_path):
    result = run_result("wave_off", "outside the vertical window", "lqti", None, None, 0.02, 10)
    run = LandingRun(paper, result, tmp_path, None, wall_time=0.0, mode="one process")
    assert run.real_time_factor is None and strict_json(json_line(run))["real_time_factor"] is None
    assert not math.isnan(run.to_dict()["wall_time"])


def test_every_verdict_has_its_own_documented_exit_status_and_only_a_success_exits_0():
    from acls_bringup.launcher.cli import EXIT_STATUS, VERDICT_STATUS
    from acls_sim.verdict import SUCCESSES, VERDICTS

    assert set(VERDICT_STATUS) == set(VERDICTS)
    assert {v for v, status in VERDICT_STATUS.items() if status == 0} == set(SUCCESSES)
    for status in set(VERDICT_STATUS.values()):
        assert f"\n  {status}    " in EXIT_STATUS, status       # each status is explained in --help
    assert not {1, 2} & set(VERDICT_STATUS.values())         # kept for "could not fly" and "bad input"


def test_the_compose_file_starts_each_node_of_the_table_with_its_shipped_params_file():
    from acls_bringup.launcher.graph import NODES, PARAMS_DIR, PARAMS_PACKAGE, config_path

    root = Path(__file__).resolve().parent.parent
    compose = yaml.safe_load((root / "src" / PARAMS_PACKAGE / "compose.yaml").read_text())
    table = {(spec.package, spec.executable): spec for spec in NODES}
    started = set()
    for name, service in compose["services"].items():
        words = service["command"].split()
        assert words[:2] == ["ros2", "run"], name
        spec = table[(words[2], words[3])]
        params = Path(words[words.index("--params-file") + 1])
        assert params.parts[-3:] == (PARAMS_PACKAGE, PARAMS_DIR, spec.config), name
        assert config_path(spec).name == spec.config and config_path(spec).is_file(), name
        started.add(spec.name)
    assert started >= {"sim_node", "guidance_node", "lqti_node", "mpc_node", "supervisor_node", "recorder"}


def test_an_outside_kind_ships_its_params_file_in_its_own_package_and_a_config_dir_may_replace_it(tmp_path):
    import acls_pd_controller

    from acls_bringup.launcher.graph import config_parameters, config_path, controller_spec

    pd = controller_spec("pd")
    shipped = config_path(pd)
    assert shipped == Path(acls_pd_controller.__file__).parent / "pd.yaml" and shipped.is_file()
    # the file flies what the runner flies: the settings' defaults
    assert config_parameters(pd) == {"use_sim_time": True, **{s.name: s.default for s in
                                                              controllers.kind("pd").load_settings()}}
    assert config_path(pd, tmp_path) == shipped          # a --config-dir without pd.yaml: the package's
    (tmp_path / "pd.yaml").write_text("pd_node:\n  ros__parameters: {kd: 0.05}\n")
    assert config_path(pd, tmp_path) == tmp_path / "pd.yaml" and config_parameters(pd, tmp_path) == {"kd": 0.05}
    (tmp_path / "pd.yaml").write_text("pd_node:\n  ros__parameters: {kd: 99.0}\n")
    with pytest.raises(LaunchError, match=r"pd\.yaml: pd_node\.kd: got 99\.0; allowed: a number in \[0, 10\]"):
        config_parameters(pd, tmp_path)
