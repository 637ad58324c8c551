"""The ramp guard flown: the MPC keeps the hook above the ship's ramp at the predicted crossing, in the runner and
in the node graph alike; the kinds that do not read the ramp, and the paper's heaving deck, fly as before."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
import yaml

from acls_control.runner import fly
from acls_sim.scenario import scenario_from_dict, shipped_scenario
from acls_tools.campaign.sampling import case_scenario
from acls_tools.campaign.spec import load_spec

CAMPAIGNS = Path(__file__).resolve().parent.parent / "campaigns"
# a carrier case of the shipped campaign (SS6, bow seas, predicted deck, 3.5 deg) whose unguarded MPC passed the
# ramp 2.40 m up, below the carrier's 3.05 m
LOW_CASE = 7


def guarded(scenario, on: bool):
    return dataclasses.replace(scenario, controller=dataclasses.replace(scenario.controller, ramp_guard=on))


@pytest.fixture(scope="module")
def low_case():
    scenario = case_scenario(load_spec(CAMPAIGNS / "sea_states.yaml"), LOW_CASE, "lqti+mpc")
    assert (scenario.sea.ship, scenario.sea.sea_state, scenario.controller.deck) == ("carrier", "SS6", "predicted")
    assert scenario.controller.ramp_guard           # on by default
    return scenario


def active_plans(flight):
    return [r.ramp for r in flight.mpc_results if r.ramp is not None and r.ramp.active]


def test_a_carrier_case_that_passed_low_over_the_ramp_clears_it_with_the_guard(low_case):
    minimum = low_case.deck_geometry().ramp_clearance_min
    off = fly(guarded(low_case, False), keep_mpc_results=True)
    assert off.result.verdict == "low_clearance" and off.result.ramp_clearance < minimum
    assert all(r.ramp is None for r in off.mpc_results)
    on = fly(low_case, keep_mpc_results=True)
    assert on.result.verdict == "trap" and on.result.ramp_clearance >= minimum
    assert abs(on.result.vertical_error) < 0.15
    plans = active_plans(on)
    assert len(plans) > 50                            # the crossing is inside the 2 s horizon for about 2 s
    for plan in plans:
        assert 0.0 < plan.crossing_time <= low_case.controller.mpc_horizon + 1e-9
        # the demand is the minimum plus k standard deviations of a forecast that is not certain
        assert plan.demanded > minimum
        assert plan.slack == pytest.approx(max(0.0, plan.demanded - plan.predicted_clearance), abs=1e-12)
        assert plan.predicted_clearance >= plan.demanded - 1e-3 or plan.slack > 0.0


def test_the_guard_is_the_mpcs_alone_and_needs_a_ship(low_case):
    """LQTI does not read the ramp: the guard changes nothing of its flight. The paper's heaving deck has no ramp
    to forecast: its MPC flies unguarded, bit for bit as with the guard off."""
    lqti = dataclasses.replace(low_case, controller=dataclasses.replace(low_case.controller, kind="lqti"))
    assert fly(lqti).result == fly(guarded(lqti, False)).result
    paper = shipped_scenario("paper")
    flight = fly(paper, keep_mpc_results=True)
    assert flight.result == fly(guarded(paper, False)).result
    assert flight.mpc_results and all(r.ramp is None for r in flight.mpc_results)


@pytest.mark.ros
@pytest.mark.slow
def test_the_graph_flies_the_guard_exactly_as_the_runner(low_case, tmp_path):
    """The MPC node's ramp channel is fed every step's deck measurement: the landing, and every step's ramp
    plan in the recorded diagnostics, are the runner's."""
    from acls_bringup.launcher import run_landing
    from acls_graph.recording import read_run
    from acls_graph.topics import MPC_DIAGNOSTICS
    from harness import DomainLease

    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(low_case.to_dict(), sort_keys=False))
    with DomainLease() as domain_id:
        run = run_landing(str(path), single_process=True, runs_dir=tmp_path, timeout=180, domain_id=domain_id)
    flight = fly(low_case, keep_mpc_results=True)
    assert run.result == flight.result.to_dict()
    recorded = [m for _, m in read_run(run.mcap).messages[MPC_DIAGNOSTICS.name]]
    assert len(recorded) == len(flight.mpc_results)
    for msg, result in zip(recorded, flight.mpc_results, strict=True):
        plan = result.ramp
        assert msg.ramp_guard_active == plan.active
        if plan.active:
            assert (msg.ramp_clearance_planned, msg.ramp_clearance_demanded, msg.ramp_slack) == \
                (plan.predicted_clearance, plan.demanded, plan.slack)
        else:
            assert math.isnan(msg.ramp_clearance_planned)


def hard_deck(limit: float):
    """The shipped ss5_carrier on a deck whose sink-rate limit is below what its MPC touches down with."""
    data = shipped_scenario("ss5_carrier").to_dict()
    data["deck"] = {**(data.get("deck") or {}), "sink_rate_limit": limit}
    return scenario_from_dict(data)


def test_the_mpc_touches_down_within_the_ships_sink_rate_limit():
    """The guard bounds the plan's relative sink over its last interval by the ship's limit: a landing that
    touched down at 2.86 m/s lands within a 2.4 m/s limit, still a trap; off, it lands hard."""
    scenario = hard_deck(2.4)
    unguarded = fly(guarded(scenario, False)).result
    assert unguarded.sink_rate_relative > 2.4 and unguarded.verdict == "hard_landing"
    flight = fly(scenario, keep_mpc_results=True)
    assert flight.result.verdict == "trap" and flight.result.sink_rate_relative <= 2.4
    assert abs(flight.result.vertical_error) < 0.15
    bounded = [r.ramp for r in flight.mpc_results if r.ramp is not None and not math.isnan(r.ramp.sink_rate_planned)]
    assert len(bounded) > 50 and all(plan.sink_rate_planned <= 2.4 + 1e-3 or plan.sink_slack > 0 for plan in bounded)


@pytest.mark.ros
@pytest.mark.slow
def test_the_graph_flies_the_sink_bound_exactly_as_the_runner(tmp_path):
    from acls_bringup.launcher import run_landing
    from harness import DomainLease

    scenario = hard_deck(2.4)
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(scenario.to_dict(), sort_keys=False))
    with DomainLease() as domain_id:
        run = run_landing(str(path), single_process=True, runs_dir=tmp_path, timeout=180, domain_id=domain_id)
    assert run.result == fly(scenario).result.to_dict()
    assert run.result["verdict"] == "trap"
