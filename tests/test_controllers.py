"""The registry of controller kinds: every kind (the built-in ones and the example package's 'pd', registered from
outside through the acls.controllers entry point group) flies in the runner, has its node in the launcher's
graph, its fault target, its campaign rows and its report label; a scenario's controller is validated against
it by field; whose answer needs whose is written once and words the runner's and the supervisor node's causes
alike. Each kind's node in the launcher's graph, and the graph flying 'pd' exactly as the runner, are in
test_graph.py (ROS)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from acls_control.configuration import supervisor_config
from acls_control.controllers import make_core
from acls_control.runner import SERIES, fly
from acls_control.step_answers import StepAnswers, UavAnswer
from acls_control.supervisor import RunSupervisor, StepInputs, Supervisor, SupervisorConfig
from acls_graph import controllers
from acls_graph.causes import INJECTED_SOLVER_FAIL, injected, not_solved, without
from acls_graph.spec import SpecError
from acls_report import RunData
from acls_report.load import label_runs
from acls_sim.faults import FaultSchedule, check_faults
from acls_sim.scenario import ScenarioError, scenario_from_dict
from acls_sim.uav import UavModel
from acls_tools.campaign.run import run_campaign
from acls_tools.campaign.spec import spec_from_dict
from acls_tools.campaign.store import ResultStore


def name_flying(kind: str) -> str:
    """A controller name in which the kind flies: alone, or as the final phase after the LQTI."""
    return kind if set(controllers.PHASES) <= set(controllers.kind(kind).phases) else f"lqti+{kind}"


@pytest.fixture(scope="module")
def flights(paper):
    return {kind: fly(paper.with_controller(name_flying(kind))) for kind in controllers.kinds()}


def test_the_example_package_registers_its_kind_from_outside():
    pd = controllers.kinds()["pd"]      # installed by scripts/setup.sh --test (requirements-test.txt)
    assert pd.label == "PD" and pd.core.startswith("acls_pd_controller.")
    names = controllers.names()
    assert {"lqti", "pd", "lqti+mpc", "pd+mpc"} <= set(names) and "mpc" not in names    # the MPC flies no approach


def test_every_registered_kind_flies_in_the_runner(flights, paper_flights):
    for kind, flight in flights.items():
        assert flight.result.controller == name_flying(kind)
        assert flight.outcome == "touchdown", (kind, flight.reason)
        assert list(flight.series) == list(SERIES) and len(flight.series["time"]) == flight.result.step + 1
    # each kind's own landing, not the LQTI's: the paper's figures stay the built-in kinds'
    assert flights["lqti"].result == paper_flights["lqti"].result
    assert flights["mpc"].result == paper_flights["lqti+mpc"].result
    assert abs(flights["pd"].touchdown.vertical_error - flights["lqti"].touchdown.vertical_error) > 0.1


def test_every_registered_kind_is_a_fault_target_with_its_kinds():
    for kind, declared in controllers.kinds().items():
        for fault_kind in declared.fault_kinds:
            (fault,) = check_faults([{"target": kind, "kind": fault_kind, "start": 1.0, "end": 2.0}])
            assert fault.target == kind
    with pytest.raises(Exception, match=r"faults\[0\]\.kind: got 'solver_fail'; allowed for target 'pd'"):
        check_faults([{"target": "pd", "kind": "solver_fail", "start": 1.0, "end": 2.0}])
    with pytest.raises(Exception, match=r"faults\[0\]\.target: got 'pid'; allowed: one of 'guidance', 'lqti'"):
        check_faults([{"target": "pid", "kind": "silent", "start": 1.0, "end": 2.0}])


def test_every_registered_kind_flies_in_a_campaign(tmp_path):
    names = {kind: name_flying(kind) for kind in controllers.kinds()}
    spec = spec_from_dict({"name": "kinds", "base": "paper", "seed": 5, "cases": 1,
                           "controllers": {name: {"controller.kind": name} for name in names.values()}})
    run_campaign(spec, tmp_path / "c", workers=1)
    rows = ResultStore(tmp_path / "c").read().to_pylist()
    assert sorted(r["controller"] for r in rows) == sorted(names.values())
    assert all(r["outcome"] == "touchdown" for r in rows), rows


def test_every_registered_kind_has_its_label_in_the_report():
    runs = [RunData(path=Path(f"/r/{i}/run.mcap"), controller=name_flying(kind))
            for i, kind in enumerate(controllers.kinds())]
    label_runs(runs)
    legacy = {"lqti": "LQTI only", "mpc": "LQTI+MPC"}        # as the reports have always called them
    # a kind flying both phases by its own label; a final-phase kind after the LQTI ("LQTI+PD gated")
    assert [r.label for r in runs] == [legacy.get(k, controllers.label(name_flying(k))) for k in controllers.kinds()]
    assert "PD" in [r.label for r in runs] and "ACLS" in [r.label for r in runs]
    assert controllers.label("pd+mpc") == "PD+MPC"


# ------------------------------------------------------------------------------------------------ a scenario's phases

@pytest.mark.parametrize("kind, message", [
    ("mpc", r"controller\.kind: got 'mpc'; allowed: one of 'lqti', .*'pd\+mpc'.*'mpc' cannot fly the approach phase"),
    ("lqti+pid", r"controller\.kind: got 'lqti\+pid'; .*no controller kind 'pid'"),
    ("lqti+mpc+pd", r"controller\.kind: got 'lqti\+mpc\+pd'; .*two phases at most"),
    (["mpc", "lqti"], r"controller\.kind: got 'mpc\+lqti'; .*'mpc' cannot fly the approach phase"),
    (3, r"controller\.kind: got 3; allowed: a str"),
])
def test_a_scenario_controller_is_validated_against_the_registry_by_field(paper, kind, message):
    data = paper.to_dict()
    data["controller"]["kind"] = kind
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict(data, source="bad.yaml")


def test_a_controller_given_as_its_phases_list_is_the_same_scenario(paper):
    data = paper.to_dict()
    data["controller"]["kind"] = ["lqti", "mpc"]
    assert scenario_from_dict(data) == paper
    data["controller"]["kind"] = ["pd", "pd"]
    scenario = scenario_from_dict(data)
    assert scenario.controller.kind == "pd" and scenario.controller.phases == controllers.Phases("pd", "pd")


def test_the_approach_kind_is_the_final_phase_fallback():
    """A final step of 'pd+mpc' without an MPC command is flown by the PD, as the LQTI flies those of 'lqti+mpc'."""
    sup = Supervisor(SupervisorConfig(controller="pd+mpc"))
    pd, mpc = np.array([0.5, 0.1]), np.array([0.6, 0.2])

    def step(k, final):
        return sup.decide(StepInputs(k, k * 0.02, 5.0, 0.0, pd, final, np.zeros(4),
                                     causes={} if final is not None else {"mpc": not_solved("maximum iterations")}))

    assert step(0, mpc).controller == "mpc"
    fallback = step(1, None)
    assert fallback.controller == "pd" and np.array_equal(fallback.command, pd)
    assert fallback.reason == f"pd flies this step: mpc {not_solved('maximum iterations')}"
    # the MPC words its status (OSQP's); a kind without status words gives its text as it is
    assert controllers.kind("mpc").worded_status("maximum iterations") == "OSQP status maximum iterations"
    assert controllers.kind("mpc").worded_status(INJECTED_SOLVER_FAIL) == INJECTED_SOLVER_FAIL
    assert controllers.kind("pd").worded_status("no solution") == "no solution"


# ------------------------------------------------------------------------------------------------ whose needs whose

def test_whose_answer_needs_whose_is_written_once_for_every_kind():
    p = controllers.phases("lqti+mpc")
    assert controllers.step_inputs(p, predicted=False) == {"guidance": (), "lqti": ("guidance",), "mpc": ("guidance",)}
    assert controllers.step_inputs(p, predicted=True) == {"guidance": ("prediction",), "lqti": ("guidance",),
                                                          "mpc": ("guidance", "prediction")}
    assert controllers.step_inputs(controllers.phases("pd"), predicted=False) == {"guidance": (), "pd": ("guidance",)}
    assert controllers.fault_inputs()["pd"] == ("guidance",)


def test_runner_and_step_answers_word_a_silent_guidance_alike(paper):
    """The guidance silent by injection: the runner's result and the supervisor node's StepAnswers name the same
    cause, and the PD's answer is missing 'without its input', worded by the one function."""
    silent = {"target": "guidance", "kind": "silent", "start": 0.0, "end": 5.0}
    data = paper.to_dict()
    data["faults"], data["controller"]["kind"] = [silent], "pd"
    scenario = scenario_from_dict(data)
    flight = fly(scenario)
    assert flight.outcome == "wave_off" and flight.reason.endswith(": guidance silent (injected)"), flight.reason

    run = RunSupervisor(supervisor_config(scenario), scenario.simulation.time_step, scenario.simulation.max_time)
    answers = StepAnswers(True, 0.1, lambda: 0.0)
    answers.configure(run, False, FaultSchedule(scenario.faults, run.time_step))
    assert answers.cause("pd", 0, {}) == without("guidance", injected("silent"))
    assert answers.add("deck", 0, (scenario.carrier.x, scenario.carrier.heave)) == []
    (decided,) = answers.add("uav", 0, UavAnswer(scenario.initial_uav()))
    assert decided.decision.controller == "hold"
    assert decided.decision.reason == "holding trim for 0.00 s: guidance silent (injected)"


def test_a_core_is_made_with_its_settings_defaults_and_refuses_unknown_ones(paper):
    core = make_core("pd", paper, UavModel())
    assert core.gains == {s.name: s.default for s in controllers.kind("pd").load_settings()}
    with pytest.raises(ValueError, match="pd.kq: unknown key; allowed keys: k_q, k_speed, k_theta, kd, kp"):
        make_core("pd", paper, UavModel(), {"kq": 1.0})


@pytest.mark.parametrize("params, expected", [
    ({"lqti": {"r_elevator": -1.0}}, "lqti.r_elevator: got -1.0; allowed: a number in [1e-06, 1e+06]"),
    ({"lqti": {"q_speed": "ten"}}, "lqti.q_speed: got 'ten'; allowed: a number in [0, 1e+06]"),
    ({"mpc": {"max_iter": 0}}, "mpc.max_iter: got 0; allowed: an integer in [1, 1000000]"),
], ids=["out-of-range", "wrong-type", "integer-out-of-range"])
def test_the_runner_refuses_a_kinds_setting_its_node_would_refuse(paper, params, expected):
    with pytest.raises(SpecError) as refused:
        fly(paper, params=params)
    assert str(refused.value) == expected


def test_a_kind_without_a_status_topic_that_gives_no_command_is_rejected_not_waited_for(paper, monkeypatch):
    """Its node cannot say why, so it sends a command that is not finite; the runner flies the same."""
    from acls_pd_controller import core

    monkeypatch.setattr(core.PdCore, "answer", lambda self, view: core.Answer(None, "no idea"))
    scenario = replace(paper.with_controller("pd"), simulation=replace(paper.simulation, max_time=20.0))
    flight = fly(scenario)
    assert flight.outcome == "wave_off" and "pd rejected (" in flight.reason, flight.reason
    assert np.all(flight.series["throttle"][:5] == UavModel().trim.throttle)
