"""LQTI: Riccati gains stabilise the augmented plant, the law stays inside the limits and does not wind up."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from acls_control.lqti import LqtiConfig, LqtiController, design_plant, lqti_gains
from acls_sim.uav import UavModel


def test_gains_solve_the_riccati_equation_and_stabilise_the_augmented_plant():
    model, config = UavModel(), LqtiConfig()
    gains = lqti_gains(model, config)
    Q, R = np.diag(config.q), np.diag(config.r)
    P = solve_continuous_are(gains.A_aug, gains.B_aug, Q, R)
    np.testing.assert_allclose(gains.K, np.linalg.solve(R, gains.B_aug.T @ P), rtol=1e-10)
    closed = gains.A_aug - gains.B_aug @ gains.K
    assert np.max(np.linalg.eigvals(closed).real) < -1e-3


def test_design_plant_deviation_rate_is_minus_v_times_path_angle_change():
    A_p, _, C_p = design_plant(UavModel())
    # Pitching up by 1 mrad at constant alpha climbs relative to the slope: d falls at V mrad/s.
    x = np.array([0.0, 0.0, 1e-3, 0.0, 0.0])
    assert (A_p @ x)[4] == pytest.approx(-51.44e-3)
    np.testing.assert_array_equal(C_p @ np.arange(5.0), [0.0, 4.0])


def test_other_weights_give_other_gains():
    a = lqti_gains(UavModel(), LqtiConfig())
    b = lqti_gains(UavModel(), LqtiConfig(q=(1, 0, 0, 0, 1, 0.1, 0.1)))
    assert not np.allclose(a.K, b.K)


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
