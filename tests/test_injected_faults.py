"""Faults injected from the scenario's `faults:` section, flown the same by the runner and the node graph.

- The section is validated: an unknown target or kind, a kind the target does not have, an end before its
  start are refused by `scenario_from_dict` and by the launcher (exit 2) before anything starts, naming the
  entry; the section round-trips through `to_dict` (the recording's scenario carries it).
- The schedule is exact and deterministic: a window covers exactly its steps, noise is the same for the same
  seed and step, frozen repeats the last value before the window, delay sends the value of n steps before.
- Every kind (one fault in the final phase of the paper landing, lqti+mpc) ends the graph's run with the
  runner's result, reason and touchdown (==), and two graph runs end identically; the reasons say what
  happened ("mpc silent (injected)", "mpc not solved (injected solver_fail)", "mpc rejected (...)").
"""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import yaml

from acls_sim.faults import FaultSchedule, check_faults
from acls_sim.scenario import ScenarioError, scenario_from_dict, scenarios_dir

WINDOW = {"start": 22.0, "end": 22.4}       # s: inside the final phase of the paper landing (it starts at 21.74 s)
# one fault a kind, with what the reason must say once it has been flown
KINDS = {
    "guidance_silent": ({"target": "guidance", "kind": "silent"}, None),
    "lqti_nan": ({"target": "lqti", "kind": "nan"}, None),
    "mpc_silent": ({"target": "mpc", "kind": "silent"}, "wave-off: mpc silent (injected) for 10 steps in a row"),
    "mpc_nan": ({"target": "mpc", "kind": "nan"}, "wave-off: mpc rejected (throttle is nan) for 10 steps in a row"),
    "guidance_frozen": ({"target": "guidance", "kind": "frozen"}, None),
    "mpc_bias": ({"target": "mpc", "kind": "bias", "value": -0.005}, None),
    "mpc_noise": ({"target": "mpc", "kind": "noise", "sigma": 0.01, "seed": 3}, None),
    "mpc_delay": ({"target": "mpc", "kind": "delay", "steps": 5}, None),
    "mpc_solver_fail": ({"target": "mpc", "kind": "solver_fail"},
                        "wave-off: mpc not solved (injected solver_fail) for 10 steps in a row"),
}


def paper_data() -> dict:
    return yaml.safe_load((scenarios_dir() / "paper.yaml").read_text())


def with_faults(*faults: dict) -> dict:
    return dict(paper_data(), faults=[dict(f) for f in faults])


# ------------------------------------------------------------------------------------------------ the section

@pytest.mark.parametrize("entry, named", [
    ({"target": "rudder", "kind": "nan"}, "faults[1].target: got 'rudder'"),
    ({"target": "mpc", "kind": "foo"}, "faults[1].kind: got 'foo'"),
    ({"target": "lqti", "kind": "solver_fail"}, "faults[1].kind: got 'solver_fail'; allowed for target 'lqti'"),
    ({"target": "guidance", "kind": "dropout"}, "faults[1].kind: got 'dropout'"),
    ({"target": "mpc", "kind": "nan", "start": 23.0, "end": 22.0}, "faults[1].end: got 22.0; allowed: >= start"),
    ({"target": "mpc", "kind": "nan", "sigma": -1.0}, "faults[1].sigma"),
    ({"target": "mpc", "kind": "nan", "colour": 1}, "faults[1].colour: unknown key"),
    ({"target": "deck_measurement", "kind": "dropout"}, "faults[1].target: got 'deck_measurement'"),
])
def test_a_bad_fault_entry_is_refused_naming_the_entry(entry, named):
    good = {"target": "lqti", "kind": "bias", "value": 0.1, **WINDOW}
    with pytest.raises(ScenarioError) as error:
        scenario_from_dict(with_faults(good, {**WINDOW, **entry}), source="test.yaml")
    assert named in str(error.value) and "test.yaml" in str(error.value), str(error.value)


def test_the_faults_section_round_trips_and_is_absent_by_default():
    assert scenario_from_dict(paper_data()).faults == ()
    assert "faults" not in scenario_from_dict(paper_data()).to_dict()
    scenario = scenario_from_dict(with_faults({"target": "mpc", "kind": "noise", "sigma": 0.2, "seed": 4, **WINDOW}))
    assert scenario_from_dict(yaml.safe_load(yaml.safe_dump(scenario.to_dict()))) == scenario


@pytest.mark.ros
def test_the_launcher_refuses_a_bad_fault_entry_before_anything_starts(tmp_path):
    path, runs = tmp_path / "bad.yaml", tmp_path / "runs"
    path.write_text(yaml.safe_dump(with_faults({"target": "mpc", "kind": "nan", "start": 22.4, "end": 22.0})))
    proc = subprocess.run([sys.executable, "-m", "acls_bringup.launcher", "--scenario", str(path), "--runs-dir",
                           str(runs)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert "faults[0].end" in proc.stderr and str(path) in proc.stderr
    assert "Traceback" not in proc.stderr and not runs.exists()


# ------------------------------------------------------------------------------------------------ the schedule

def schedule(**fault) -> FaultSchedule:
    return FaultSchedule(check_faults([{"target": "lqti", "start": 0.1, "end": 0.16, **fault}]), 0.02)


def flown(faults: FaultSchedule, steps: int = 12) -> list:
    """The outputs sent for the true outputs [k, -k] of steps 0..steps-1."""
    return [faults.apply("lqti", k, np.array([k, -k], dtype=float)) for k in range(steps)]


def test_a_window_covers_exactly_its_steps():
    sent = flown(schedule(kind="silent"))
    assert [k for k, v in enumerate(sent) if v is None] == [5, 6, 7, 8]


def test_bias_frozen_and_delay_change_only_their_window():
    bias, frozen, delay = (flown(schedule(kind=kind, value=0.5, steps=2)) for kind in ("bias", "frozen", "delay"))
    for k in range(12):
        inside = 5 <= k <= 8
        assert np.array_equal(bias[k], np.array([k, -k]) + (0.5 if inside else 0.0))
        assert np.array_equal(frozen[k], [4, -4] if inside else [k, -k])       # the last value before the window
        assert np.array_equal(delay[k], [k - 2, 2 - k] if inside else [k, -k])


def test_noise_is_the_same_for_the_same_seed_and_differs_between_steps_and_seeds():
    a, b, c = (flown(schedule(kind="noise", sigma=1.0, seed=seed)) for seed in (7, 7, 8))
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[5], c[5]) and not np.allclose(a[5] - [5, -5], a[6] - [6, -6])
    assert np.array_equal(a[4], [4, -4]) and np.array_equal(a[9], [9, -9])


def test_a_silent_guidance_silences_its_consumers():
    faults = FaultSchedule(check_faults([{"target": "guidance", "kind": "silent", "start": 0.0, "end": 0.0}]), 0.02)
    assert faults.silent("lqti", 0) and faults.silent("mpc", 0) and not faults.silent("lqti", 1)


# ------------------------------------------------------------------------------------------------ runner and graph

@pytest.fixture(scope="module")
def runner_flights():
    from acls_control.runner import fly

    return {name: fly(scenario_from_dict(with_faults({**fault, **WINDOW}))) for name, (fault, _) in KINDS.items()}


def test_the_runner_flies_each_fault_with_a_reason_that_says_what_happened(runner_flights):
    from acls_control.runner import fly

    clean = fly(scenario_from_dict(paper_data()))
    for name, (_, reason) in KINDS.items():
        flight = runner_flights[name]
        if reason is not None:
            assert flight.reason == reason, (name, flight.reason)
        else:
            assert flight.outcome == "touchdown", (name, flight.reason)
    changed = [name for name, f in runner_flights.items() if f.result != clean.result]
    assert len(changed) >= len(KINDS) - 2, changed       # a fault flown is a different landing


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("name", list(KINDS))
def test_the_graph_flies_each_fault_as_the_runner(tmp_path, domain_id, runner_flights, name):
    from acls_bringup import launcher

    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(dict(with_faults({**KINDS[name][0], **WINDOW}), name=name), sort_keys=False))
    runs = [launcher.run_landing(str(path), single_process=True, runs_dir=tmp_path / f"runs{i}", record=False,
                                 timeout=60.0, domain_id=domain_id) for i in range(2)]
    assert runs[0].result == runner_flights[name].result.to_dict()
    assert all(r.result == runs[0].result for r in runs)


@pytest.mark.ros
@pytest.mark.slow
def test_the_recording_shows_what_was_injected_and_when(tmp_path, domain_id):
    """The recorded scenario carries the faults section; the supervisor's status names the injected cause on
    exactly the steps of the window it flew (the MPC silent from 22.0 s: the LQTI flies, then the wave-off)."""
    from acls_bringup import launcher
    from acls_graph import topics
    from acls_graph.recording import read_run

    path = tmp_path / "mpc_silent.yaml"
    path.write_text(yaml.safe_dump(with_faults({**KINDS["mpc_silent"][0], **WINDOW}), sort_keys=False))
    run = launcher.run_landing(str(path), single_process=True, runs_dir=tmp_path / "runs", record=True,
                               timeout=60.0, domain_id=domain_id)
    recording = read_run(run.mcap)
    (scenario,) = [yaml.safe_load(m.data) for _, m in recording.messages[topics.SCENARIO.name]]
    assert scenario["faults"] == [{**KINDS["mpc_silent"][0], **WINDOW, "value": 0.0, "sigma": 0.0, "steps": 1,
                                   "seed": 0}]
    flown = [m.step for _, m in recording.messages[topics.SUPERVISOR_STATUS.name]
             if m.reason == "lqti flies this step: mpc silent (injected)"]
    assert flown == list(range(1100, 1109))          # the 10th step in a row waves off
    assert not [m for _, m in recording.messages[topics.MPC_DIAGNOSTICS.name] if 1100 <= m.step <= 1109]


def test_a_deck_measurement_dropout_is_flown_deterministically_and_changes_the_prediction():
    from acls_control.runner import fly
    from acls_sim.scenario import shipped_scenario

    data = shipped_scenario("ss4_frigate").to_dict()
    faulted = scenario_from_dict(dict(data, faults=[{"target": "deck_measurement", "kind": "dropout",
                                                     "start": 0.0, "end": 0.0}]))
    # step 0 carries the measured history before the approach: without it the prediction has not converged
    first, again = fly(faulted), fly(faulted)
    assert first.result == again.result
    assert first.result != fly(scenario_from_dict(data)).result


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("fault", [{"kind": "noise", "sigma": 0.5, "seed": 2, "start": 10.0, "end": 12.0},
                                   {"kind": "dropout", "start": 0.0, "end": 0.0}])
def test_the_graph_flies_a_deck_measurement_fault_as_the_runner(tmp_path, domain_id, fault):
    from acls_bringup import launcher
    from acls_control.runner import fly
    from acls_sim.scenario import shipped_scenario

    data = dict(shipped_scenario("ss4_frigate").to_dict(), faults=[{"target": "deck_measurement", **fault}])
    path = tmp_path / "deck_fault.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    run = launcher.run_landing(str(path), single_process=True, runs_dir=tmp_path / "runs", record=False,
                               timeout=60.0, domain_id=domain_id)
    assert run.result == fly(scenario_from_dict(data)).result.to_dict()


@pytest.mark.ros
@pytest.mark.slow
def test_a_graph_of_one_process_a_node_flies_injected_faults_as_the_runner(tmp_path):
    """Across processes too: the guidance silent for 0.4 s (the LQTI and the MPC with it), then the MPC's
    solver failing, land as the runner lands them."""
    from acls_control.runner import fly
    from harness import launched

    faults = [{"target": "guidance", "kind": "silent", **WINDOW},
              {"target": "mpc", "kind": "solver_fail", "start": 23.0, "end": 23.1}]
    path = tmp_path / "two_faults.yaml"
    path.write_text(yaml.safe_dump(dict(with_faults(*faults), name="two_faults"), sort_keys=False))
    with launched(tmp_path / "runs", "--scenario", str(path), "--no-record", "--no-report") as run:
        assert run.communicate() == 0, run.report()
        assert run.printed["result"] == fly(scenario_from_dict(with_faults(*faults))).result.to_dict()
