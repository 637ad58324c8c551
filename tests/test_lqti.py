"""LQTI: the gains stabilise the augmented plant and are optimal for their weights; the law stays inside the
limits and does not wind up."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm, solve_continuous_lyapunov

from acls_control.lqti import LqtiConfig, LqtiController, design_plant, lqti_gains
from acls_sim.uav import UavModel


def closed_loop(config: LqtiConfig) -> np.ndarray:
    gains = lqti_gains(UavModel(), config)
    return gains.A_aug - gains.B_aug @ gains.K


def test_the_gains_stabilise_the_augmented_plant():
    """Every eigenvalue of A - B K (plant, glide-slope deviation and both integrators) has a negative real part."""
    assert np.max(np.linalg.eigvals(closed_loop(LqtiConfig())).real) < -1e-3


def test_the_gains_are_optimal_for_the_weights():
    """The LQ cost of the closed loop (from the Lyapunov equation, over unit initial states) rises whichever way
    the gains are changed: they minimise the weighted cost they were designed for."""
    config = LqtiConfig()
    gains = lqti_gains(UavModel(), config)
    Q, R = np.diag(config.q), np.diag(config.r)

    def cost(K):
        A = gains.A_aug - gains.B_aug @ K
        assert np.max(np.linalg.eigvals(A).real) < 0
        return np.trace(solve_continuous_lyapunov(A.T, -(Q + K.T @ R @ K)))

    optimal = cost(gains.K)
    rng = np.random.default_rng(7)
    for _ in range(10):
        change = 0.01 * gains.K * rng.standard_normal(gains.K.shape)
        assert cost(gains.K + change) > optimal and cost(gains.K - change) > optimal


def test_a_heavier_deviation_weight_returns_the_uav_to_the_glide_slope_sooner():
    """From 10 m below the slope, the closed loop (design model) is back within 1 m sooner when d weighs more."""
    def time_to_within_a_metre(q_d: float) -> float:
        A = closed_loop(LqtiConfig(q=(1.0, 0.0, 0.0, 0.0, q_d, 0.01, 0.002)))
        x0 = np.zeros(7)
        x0[4] = 10.0
        times = np.arange(0.0, 60.0, 0.1)
        outside = [t for t in times if abs((expm(A * t) @ x0)[4]) > 1.0]
        return outside[-1]

    assert time_to_within_a_metre(1.0) < 0.5 * time_to_within_a_metre(LqtiConfig().q[4])


def test_design_plant_deviation_falls_when_the_uav_climbs_relative_to_the_slope():
    A_p, _, _ = design_plant(UavModel())
    # Pitching up by 1 mrad at constant alpha climbs relative to the slope: d (positive below) falls at V mrad/s.
    x = np.array([0.0, 0.0, 1e-3, 0.0, 0.0])
    assert (A_p @ x)[4] == pytest.approx(-UavModel().trim.speed * 1e-3)
    # The same pitch with the same angle of attack flies parallel to the slope: d stays.
    assert (A_p @ np.array([0.0, 1e-3, 1e-3, 0.0, 0.0]))[4] == pytest.approx(0.0, abs=1e-15)


def test_commands_stay_inside_the_limits_and_integrators_do_not_wind_up():
    """Held far below the slope the command saturates; back-calculation keeps the integral bounded."""
    model = UavModel()
    lqti = LqtiController(model)
    free = LqtiController(model, LqtiConfig(anti_windup_time=1e12))
    history, free_history = [], []
    for _ in range(2500):      # 50 s
        for controller, log in ((lqti, history), (free, free_history)):
            command = controller.command(np.zeros(4), 200.0)
            assert model.limits.throttle_min <= command[0] <= model.limits.throttle_max
            assert model.limits.elevator_min <= command[1] <= model.limits.elevator_max
            log.append(np.linalg.norm(controller.integral))
    assert history[-1] == pytest.approx(history[1250], rel=1e-3)          # settled
    assert free_history[-1] == pytest.approx(2 * free_history[1250], rel=1e-2)   # grows without bound


def test_at_trim_on_the_slope_the_command_is_trim():
    model = UavModel()
    command = LqtiController(model).command(np.zeros(4), 0.0)
    np.testing.assert_allclose(command, model.trim.inputs)


def test_gains_are_solved_per_model_and_weights():
    """The gains are kept per process (a campaign's landings share them): other weights or another model get
    their own, and nobody can change the shared ones."""
    model = UavModel()
    shared = lqti_gains(model, LqtiConfig())
    assert lqti_gains(UavModel(), LqtiConfig()) is shared
    heavier = lqti_gains(model, LqtiConfig(r=(100.0, 1000.0)))
    assert not np.allclose(heavier.K, shared.K)
    stiffer = UavModel(A=model.A * 1.1)
    assert not np.allclose(lqti_gains(stiffer, LqtiConfig()).K, shared.K)
    with pytest.raises(ValueError):
        shared.G_p[0, 0] = 0.0
