"""MPC: the OSQP solution against an independent solve of the same QP, constraints, prediction, status handling."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize

from acls_control.mpc import MpcConfig, MpcController, MpcInput
from acls_sim.deck import HeaveModel
from acls_sim.uav import UavModel

MODEL, HEAVE = UavModel(), HeaveModel()


def state(range_m: float, height_above_deck: float, heave: float = 3.0, heave_rate: float = -1.5) -> MpcInput:
    return MpcInput(
        perturbation=np.array([0.5, 0.01, -0.01, 0.0]), uav_x=range_m, altitude=heave + height_above_deck,
        deck_x=0.0, heave_state=np.array([heave, heave_rate]), ship_speed=15.43, heave_input=0.0,
        last_command=np.array([0.7, MODEL.trim.elevator]),
    )


CASES = [state(200.0, 12.0), state(60.0, 1.0), state(20.0, -2.0, heave=-4.0, heave_rate=3.0), state(150.0, 40.0)]


@pytest.mark.parametrize("x", CASES)
def test_osqp_solution_matches_an_independent_solve_of_the_same_qp(x):
    mpc = MpcController(MODEL, HEAVE)
    result = mpc.solve(x)
    assert result.status == 1 and result.command is not None
    qp = mpc.predictor.build(x)
    independent = minimize(lambda U: qp.cost(U), x0=(qp.lower + qp.upper) / 2,
                           jac=lambda U: qp.P @ U + qp.q, bounds=list(zip(qp.lower, qp.upper)),
                           method="L-BFGS-B", options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 10000})
    assert result.cost == pytest.approx(independent.fun, rel=1e-4, abs=1e-6)
    np.testing.assert_allclose(result.command, independent.x[:2], atol=2e-3)


@pytest.mark.parametrize("x", CASES)
def test_plan_holds_the_final_phase_limits(x):
    result = MpcController(MODEL, HEAVE).solve(x)
    p = result.prediction
    tol = 1e-6
    assert np.all(p.throttle >= 0.7 - tol) and np.all(p.throttle <= 1.0 + tol)
    assert np.all(np.abs(p.elevator) <= math.radians(20) + tol)
    assert 0.7 <= result.command[0] <= 1.0 and abs(result.command[1]) <= math.radians(20)


def test_cost_matches_the_quadratic_form():
    mpc = MpcController(MODEL, HEAVE)
    qp = mpc.predictor.build(CASES[0])
    U = np.random.default_rng(1).uniform(qp.lower, qp.upper)
    assert qp.cost(U) == pytest.approx(0.5 * U @ qp.P @ U + qp.q @ U + qp.constant, rel=1e-9)


def test_horizon_shrinks_to_the_predicted_touchdown():
    mpc = MpcController(MODEL, HEAVE)
    far, near = mpc.solve(state(200.0, 12.0)), mpc.solve(state(30.0, 1.0))
    assert not far.touchdown_in_horizon and far.horizon == pytest.approx(2.0)
    assert near.touchdown_in_horizon and near.horizon < 1.0
    assert len(near.prediction.time) == 11        # N = Te / Ts_p + 1 nodes either way
    assert near.prediction.horizontal_range[-1] == pytest.approx(0.0, abs=0.05)
    fixed = MpcController(MODEL, HEAVE, MpcConfig(shrinking_horizon=False)).solve(state(30.0, 1.0))
    assert not fixed.touchdown_in_horizon and fixed.horizon == pytest.approx(2.0)


def test_prediction_is_the_exact_response_of_the_linearised_plant():
    """With the plan held, the predicted altitude and range follow the nonlinear kinematics closely."""
    x = state(200.0, 12.0)
    result = MpcController(MODEL, HEAVE).solve(x)
    p = result.prediction
    step = p.time[1]

    def rhs(t, y):
        j = min(int(t / step), len(p.throttle) - 1)
        u = np.array([p.throttle[j], p.elevator[j]])
        pert = y[:4]
        speed = MODEL.trim.speed + pert[0]
        gamma = MODEL.trim.flight_path_angle + pert[2] - pert[1]
        heave = HEAVE.A @ y[6:8]
        return [*MODEL.derivative(pert, u), -speed * math.cos(gamma) + x.ship_speed, speed * math.sin(gamma),
                *heave]

    y0 = [*x.perturbation, x.uav_x - x.deck_x, x.altitude, *x.heave_state]
    sol = solve_ivp(rhs, (0, p.time[-1]), y0, t_eval=p.time, max_step=step / 20, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(p.deck_heave, sol.y[6], atol=1e-8)
    np.testing.assert_allclose(p.horizontal_range, sol.y[4], atol=0.05)
    np.testing.assert_allclose(p.altitude, sol.y[5], atol=0.05)


def test_an_unsolved_problem_hands_on_no_command():
    mpc = MpcController(MODEL, HEAVE, dataclasses.replace(MpcConfig(), max_iter=1))
    result = mpc.solve(CASES[0])
    assert result.status != 1
    assert result.command is None and result.prediction is None
    assert math.isnan(result.cost)
