"""The ramp constraint in the landing QP: met when it can be, the slack used and reported when it cannot."""
from __future__ import annotations

import numpy as np
import pytest

from acls_control.configuration import mpc_config
from acls_control.deck_forecast import DeckForecast
from acls_control.mpc import MpcController, MpcInput
from acls_control.qp_solver import OSQP_SOLVED
from acls_control.ramp_constraint import RampConstraintConfig, RampGuardedMpc
from acls_sim.uav import UavModel

RAMP = 65.0         # m aft of the touchdown point: the carrier's


def mpc_input_at(flight, k: int) -> MpcInput:
    """What the flight's MPC saw at step k, from its recorded series."""
    s = flight.series
    return MpcInput(perturbation=np.array([s[n][k] for n in ("delta_speed", "delta_alpha", "delta_theta",
                                                              "pitch_rate")]),
                    uav_x=float(s["x"][k]), altitude=float(s["altitude"][k]), deck_x=float(s["deck_x"][k]),
                    heave_state=np.array([s["deck_heave"][k], s["deck_heave_rate"][k]]),
                    ship_speed=flight.scenario.carrier.ship_speed, heave_input=0.0,
                    last_command=np.array([s["throttle"][k - 1], s["elevator"][k - 1]]), time=float(s["time"][k]))


@pytest.fixture(scope="module")
def step(paper_flights):
    """The paper's LQTI+MPC landing at the step where the ramp, 65 m aft, is 1.6 s ahead: its MPC input."""
    flight = paper_flights["lqti+mpc"]
    s = flight.series
    k = int(np.flatnonzero(s["x"] - s["deck_x"] <= RAMP + 58.0)[0])
    return flight.scenario, mpc_input_at(flight, k)


def ramp_forecast(t0: float, height: float, std: float) -> DeckForecast:
    grid = t0 + 0.2 * np.arange(31)
    n = grid.size
    return DeckForecast(grid, np.full(n, height), np.zeros(n), np.full(n, std), True)


def hook_at(prediction, t: float) -> float:
    return float(np.interp(t, prediction.time, prediction.altitude))


def test_the_constraint_lifts_a_plan_that_passes_the_ramp_low_and_reports_the_slack_it_cannot_avoid(step):
    scenario, x = step
    model = UavModel()
    carrier = scenario.carrier_model()
    config = mpc_config(scenario)
    plain = MpcController(model, carrier.heave, config).solve(x)
    assert plain.status == OSQP_SOLVED
    constraint = RampConstraintConfig(ramp_distance=RAMP, clearance_min=3.05, k_sigma=2.0)
    guarded = RampGuardedMpc(model, carrier.heave, config, constraint)
    # without a ramp forecast it is the plain MPC
    same, idle = guarded.solve_with_ramp(x, None)
    assert not idle.active and np.allclose(same.command, plain.command, atol=1e-4)
    # a ramp placed so that the unconstrained plan passes it 2.9 m high: below 3.05 m + 2 x 0.1 m
    probe, plan = guarded.solve_with_ramp(x, ramp_forecast(x.time, -100.0, 0.1))     # far below: inactive
    assert plan.active and 1.2 < plan.crossing_time < 1.9 and plan.slack == 0.0
    assert np.allclose(probe.command, plain.command, atol=1e-4)           # an inactive constraint changes nothing
    t_c = plan.crossing_time
    ramp = hook_at(plain.prediction, t_c) - 2.9
    result, plan = guarded.solve_with_ramp(x, ramp_forecast(x.time, ramp, 0.1))
    assert result.status == OSQP_SOLVED and plan.active
    assert plan.demanded == pytest.approx(3.25)
    assert plan.predicted_clearance >= 3.25 - 1e-3 and plan.slack <= 1e-3, plan
    # the plan flown is the one whose hook clears it: the prediction's altitude at the crossing says so
    assert hook_at(result.prediction, plan.crossing_time) - ramp == pytest.approx(plan.predicted_clearance, abs=0.02)
    assert result.command[1] != pytest.approx(plain.command[1], abs=1e-3)   # it pitches up to do it
    # a demand beyond the inputs' reach: the step still solves, does its best and says by how much it fell short
    beyond = RampGuardedMpc(model, carrier.heave, config, RampConstraintConfig(ramp_distance=RAMP,
                                                                                 clearance_min=40.0))
    result, short = beyond.solve_with_ramp(x, ramp_forecast(x.time, ramp, 0.1))
    assert result.status == OSQP_SOLVED and result.command is not None
    assert short.slack > 30.0 and short.slack == pytest.approx(short.demanded - short.predicted_clearance)
    assert short.predicted_clearance > plan.predicted_clearance


@pytest.fixture(scope="module")
def final_step(paper_flights):
    """The paper's LQTI+MPC landing 25 m before the touchdown point: the horizon ends at the predicted touchdown."""
    flight = paper_flights["lqti+mpc"]
    s = flight.series
    k = int(np.flatnonzero(s["x"] - s["deck_x"] <= 25.0)[0])
    return flight.scenario, mpc_input_at(flight, k)


def test_the_touchdown_sink_bound_lowers_a_plan_that_would_land_harder_than_the_limit(final_step):
    scenario, x = final_step
    model, carrier, config = UavModel(), scenario.carrier_model(), mpc_config(scenario)

    def mpc(limit):
        return RampGuardedMpc(model, carrier.heave, config, RampConstraintConfig(ramp_distance=RAMP,
                                                                                 sink_rate_limit=limit))

    plain = MpcController(model, carrier.heave, config).solve(x)
    assert plain.touchdown_in_horizon
    # a limit the plan is well within: the plain plan, its planned sink reported
    free, loose = mpc(50.0).solve_with_ramp(x, None)
    assert not loose.active and loose.sink_slack == 0.0 and np.allclose(free.command, plain.command, atol=1e-4)
    p = free.prediction
    over_last = ((p.deck_heave[-1] - p.deck_heave[-2]) - (p.altitude[-1] - p.altitude[-2])) / (p.time[-1] - p.time[-2])
    assert loose.sink_rate_planned == pytest.approx(over_last, abs=1e-6) and loose.sink_rate_planned > 0.5
    # a limit below it: the plan lands softer, within the limit or saying by how much it is not
    limit = loose.sink_rate_planned - 0.3
    bounded, plan = mpc(limit).solve_with_ramp(x, None)
    assert bounded.status == OSQP_SOLVED and bounded.command is not None
    assert plan.sink_rate_planned < loose.sink_rate_planned - 0.1
    assert plan.sink_slack == pytest.approx(max(0.0, plan.sink_rate_planned - limit), abs=1e-12)
    assert plan.sink_rate_planned <= limit + 1e-3 or plan.sink_slack > 0.0
    # a limit beyond reach: the step still solves and reports the excess
    stiff, beyond = mpc(0.0).solve_with_ramp(x, None)
    assert stiff.status == OSQP_SOLVED and beyond.sink_slack > 0.0
    assert beyond.sink_rate_planned <= plan.sink_rate_planned + 1e-6
