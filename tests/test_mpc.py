"""MPC: the OSQP solution against an independent solve of the same QP, constraints, prediction, status handling,
and landing on a deck forecast instead of the heave model."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import osqp
import pytest
from scipy import sparse
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import minimize

from acls_control.deck_forecast import DeckForecast
from acls_control.mpc import MpcConfig, MpcController, MpcInput
from acls_control.prediction_grid import NodeGrid, prediction_system
from acls_control.qp_solver import BoxQp
from acls_control.runner import fly, true_deck_forecaster
from acls_sim.deck import HeaveModel
from acls_sim.scenario import shipped_scenario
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
                           jac=lambda U: qp.P @ U + qp.q, bounds=list(zip(qp.lower, qp.upper, strict=True)),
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


@pytest.mark.parametrize("intervals", [1, 2, 3, 7, 10, 16])
def test_a_grids_node_response_is_the_one_interval_map_applied_node_after_node(intervals):
    """The powers of the one-interval map and the held inputs' responses are those of
    stepping s+ = Phi s + held [u, u_s, 1] interval by interval, for any number of intervals."""
    system = prediction_system(MODEL, HEAVE)
    tau = 0.137
    response = NodeGrid(system, intervals).response(tau)
    step = expm(system * tau)
    Phi, held = step[:10, :10], step[:10, 10:]
    rng = np.random.default_rng(intervals)
    s, inputs, exogenous = rng.normal(size=10), rng.normal(size=(intervals, 2)), np.array([0.3, 1.0])
    stepped = [s]
    for u in inputs:
        stepped.append(Phi @ stepped[-1] + held @ np.concatenate([u, exogenous]))
    predicted = response.free @ s + response.exogenous @ exogenous
    integral = predicted[:, 4:8] + response.forced_integral @ inputs.ravel()
    np.testing.assert_allclose(integral, np.array(stepped)[:, 4:8], rtol=0, atol=1e-12)
    np.testing.assert_allclose(predicted[:, 8:], np.array(stepped)[:, 8:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(response.times, tau * np.arange(intervals + 1))


def test_an_unsolved_problem_hands_on_no_command():
    mpc = MpcController(MODEL, HEAVE, dataclasses.replace(MpcConfig(), max_iter=1))
    result = mpc.solve(CASES[0])
    assert result.status != 1
    assert result.command is None and result.prediction is None
    assert math.isnan(result.cost)


def heave_model_forecast(heave_state: np.ndarray, origin: float, span: float = 2.5, step: float = 1e-3):
    """The heave model's own future (u_s = 0) on a fine grid, as a forecast with std 0."""
    t = np.arange(0.0, span + step / 2, step)
    sol = solve_ivp(lambda _, z: HEAVE.A @ z, (0.0, span), heave_state, t_eval=t, rtol=1e-11, atol=1e-11)
    return DeckForecast(origin + t, sol.y[0], sol.y[1], np.zeros_like(t), True)


def raised(forecast: DeckForecast, by: float, from_time: float, ramp: float = 0.0) -> DeckForecast:
    """The forecast raised by `by` m from `from_time` on, ramping in over `ramp` s."""
    rise = np.clip((forecast.time - from_time) / ramp, 0.0, 1.0) if ramp > 0 else forecast.time >= from_time
    return dataclasses.replace(forecast, height=forecast.height + by * rise)


# On the glide slope 1.8 s before touchdown (a state of the paper landing), the deck sinking through -1.9 m.
ON_FINAL = dataclasses.replace(
    state(68.7, 3.7, heave=-1.95, heave_rate=-1.4), perturbation=np.array([1.5, 0.035, 0.0235, 0.02]),
    last_command=np.array([1.0, 0.298]), time=100.0)


@pytest.mark.parametrize("x", CASES)
def test_a_forecast_of_the_heave_models_deck_poses_the_heave_models_qp(x):
    """The deck is the only thing a forecast changes, and it is read at the nodes' absolute sim times."""
    predictor = MpcController(MODEL, HEAVE).predictor
    at_50s = dataclasses.replace(x, time=50.0, deck_forecast=heave_model_forecast(x.heave_state, origin=50.0))
    oracle, forecast = predictor.build(x), predictor.build(at_50s)
    np.testing.assert_array_equal(forecast.lsq_matrix, oracle.lsq_matrix)
    np.testing.assert_allclose(forecast.lsq_vector, oracle.lsq_vector, atol=1e-6)
    np.testing.assert_allclose(forecast.deck_height, oracle.deck_height, atol=1e-6)


def test_the_shrunk_horizon_lands_on_the_forecast_at_the_predicted_touchdown():
    x = ON_FINAL
    t_td = MpcController(MODEL, HEAVE).predictor.touchdown_time(x)
    forecast = heave_model_forecast(x.heave_state, origin=x.time)

    def plan(deck_forecast):
        result = MpcController(MODEL, HEAVE).solve(dataclasses.replace(x, deck_forecast=deck_forecast))
        assert result.status == 1 and result.touchdown_in_horizon
        return result.prediction

    base = plan(forecast)
    assert base.time[-1] == pytest.approx(t_td)
    np.testing.assert_allclose(base.deck_heave, forecast.height_at(x.time + base.time), atol=1e-12)
    assert base.altitude[-1] - base.deck_heave[-1] == pytest.approx(0.0, abs=0.01)
    # What the forecast says after the predicted touchdown does not matter ...
    later = plan(raised(forecast, 5.0, x.time + t_td + 0.01))
    np.testing.assert_allclose(later.altitude, base.altitude, atol=1e-9)
    # ... but a deck 0.3 m higher at the touchdown instant alone (not at the nodes before it) is met there.
    tau = t_td / MpcConfig().intervals
    bumped = plan(raised(forecast, 0.3, x.time + t_td - tau / 2, ramp=tau / 2))
    np.testing.assert_allclose(bumped.deck_heave[:-1], base.deck_heave[:-1], atol=1e-12)
    assert bumped.deck_heave[-1] == pytest.approx(base.deck_heave[-1] + 0.3, abs=0.005)   # on the 1 ms grid
    assert bumped.altitude[-1] - bumped.deck_heave[-1] == pytest.approx(0.0, abs=0.03)


PAPER = shipped_scenario("paper")


@pytest.fixture(scope="module")
def oracle_landing():
    return fly(PAPER)


def test_forecasts_of_the_deck_land_the_paper_scenario_like_the_heave_model(oracle_landing):
    grid = np.arange(0.0, 2.5, 1e-3)
    heave_maps = expm(HEAVE.A[None] * grid[:, None, None])       # the heave model's future, u_s = 0

    def heave_model(time, plant):
        z = heave_maps @ plant.deck.heave_state
        return DeckForecast(time + grid, z[:, 0], z[:, 1], np.zeros_like(grid), True)

    oracle = oracle_landing.touchdown.vertical_error
    from_model = fly(PAPER, deck_forecaster=heave_model)
    from_truth = fly(PAPER, deck_forecaster=true_deck_forecaster(PAPER))
    assert from_model.outcome == from_truth.outcome == "touchdown"
    assert from_model.touchdown.vertical_error == pytest.approx(oracle, abs=5e-5)
    # The plant's deck is forward Euler, the heave model exact: the truth differs from the model by centimetres
    # over the horizon, and the landing by millimetres.
    assert from_truth.touchdown.vertical_error == pytest.approx(oracle, abs=5e-3)
    assert abs(from_truth.touchdown.vertical_error) < 5e-3


def test_the_mpc_lands_on_the_deck_it_is_told_of():
    truth = fly(PAPER, deck_forecaster=true_deck_forecaster(PAPER)).touchdown.vertical_error
    high = fly(PAPER, deck_forecaster=true_deck_forecaster(PAPER, offset=0.5))
    assert high.outcome == "touchdown"
    assert high.touchdown.vertical_error - truth == pytest.approx(0.5, abs=2e-3)


@pytest.mark.parametrize("max_iter", [4000, 25], ids=["solved", "stopped"])
def test_the_repeated_qp_answers_as_osqps_public_update_and_solve(max_iter):
    """BoxQp asks OSQP's compiled solver directly: over a run of warm-started landing QPs (solved, or stopped
    at the iteration limit) it gives what osqp.OSQP's public update and solve give, to the bit."""
    mpc = MpcController(MODEL, HEAVE, dataclasses.replace(MpcConfig(), max_iter=max_iter))
    ours = BoxQp(mpc.predictor.lower, mpc.predictor.upper, **mpc.qp_settings)
    public = osqp.OSQP()
    public.setup(ours.pattern, np.zeros(len(mpc.predictor.lower)), sparse.identity(len(mpc.predictor.lower),
                 format="csc"), mpc.predictor.lower, mpc.predictor.upper, **mpc.qp_settings)
    statuses = set()
    for x in [*CASES, ON_FINAL, *CASES[::-1]]:
        qp = mpc.predictor.build(x)
        answer = ours.solve(qp.P, qp.q)
        public.update(q=qp.q, Px=ours.upper_values(qp.P))
        expected = public.solve(raise_error=False)
        assert (answer.status, answer.status_text, answer.iterations) == (
            expected.info.status_val, expected.info.status, expected.info.iter)
        if answer.solved:
            np.testing.assert_array_equal(answer.x, expected.x)
        else:
            assert answer.x is None
        statuses.add(answer.status_text)
    # both kinds of answer were compared: all solved, or some stopped at the limit (no solution handed on)
    assert statuses == {"solved"} if max_iter == 4000 else "maximum iterations reached" in statuses, statuses
