"""Supervisor core: phase switch, fallback, hold, wave-off, and touchdown found inside the step."""
from __future__ import annotations

import math

import numpy as np
import pytest

from acls_control.supervisor import Mode, StepInputs, Supervisor, SupervisorConfig, detect_touchdown
from acls_sim.uav import UavModel

LQTI, MPC = np.array([0.3, 0.1]), np.array([0.8, 0.2])
TRIM = UavModel().trim.inputs


def inputs(step, t_go=20.0, d=0.0, lqti=LQTI, mpc=None):
    return StepInputs(step, step * 0.02, t_go, d, lqti, mpc, np.zeros(4))


def test_lqti_flies_the_approach_and_mpc_the_final_phase():
    sup = Supervisor(SupervisorConfig())
    first = sup.decide(inputs(0, t_go=6.5, mpc=MPC))
    assert first.mode is Mode.APPROACH and first.controller == "lqti"
    final = sup.decide(inputs(1, t_go=5.99, mpc=MPC))
    assert final.mode is Mode.FINAL and final.controller == "mpc" and final.transition_step == 1
    np.testing.assert_array_equal(final.command, MPC)
    assert "time to go 5.990 s <= 6 s" in final.reason


def test_lqti_only_keeps_the_lqti_in_the_final_phase():
    sup = Supervisor(SupervisorConfig(controller="lqti"))
    d = sup.decide(inputs(0, t_go=3.0, mpc=MPC))
    assert d.mode is Mode.FINAL and d.controller == "lqti"


def test_unsolved_mpc_steps_are_flown_by_lqti_then_wave_off():
    sup = Supervisor(SupervisorConfig(max_mpc_failures=3))
    for k in range(2):
        d = sup.decide(inputs(k, t_go=5.0, mpc=None))
        assert d.controller == "lqti" and d.fallback_count == k + 1
    sup.decide(inputs(2, t_go=5.0, mpc=MPC))          # a solved step resets the run of failures
    for k in range(3, 5):
        assert sup.decide(inputs(k, t_go=5.0)).controller == "lqti"
    d = sup.decide(inputs(5, t_go=5.0))
    assert d.mode is Mode.WAVE_OFF and d.controller == "wave_off" and d.command[0] == 1.0
    assert "MPC not solved for 3 steps in a row" in d.reason


def test_a_missing_command_holds_trim_then_waves_off_on_sim_time():
    sup = Supervisor(SupervisorConfig(stale_wave_off_time=0.1))
    sup.decide(inputs(0))
    hold = sup.decide(inputs(1, lqti=None))
    assert hold.controller == "hold" and hold.mode is Mode.APPROACH
    np.testing.assert_array_equal(hold.command, TRIM)
    assert sup.decide(inputs(4, t_go=None)).controller == "hold"        # 0.08 s stale
    d = sup.decide(inputs(5, lqti=None))                                # 0.10 s stale
    assert d.mode is Mode.WAVE_OFF and "no valid command for 0.10 s" in d.reason


def test_the_vertical_window_waves_off_only_inside_its_time_to_go_band():
    cfg = SupervisorConfig(window_enabled=True, vertical_window=5.0)
    assert Supervisor(cfg).decide(inputs(0, t_go=13.0, d=9.0)).mode is Mode.APPROACH    # before the window
    assert Supervisor(cfg).decide(inputs(0, t_go=1.0, d=9.0)).mode is not Mode.WAVE_OFF  # committed
    assert Supervisor(cfg).decide(inputs(0, t_go=8.0, d=4.9)).mode is Mode.APPROACH
    d = Supervisor(cfg).decide(inputs(0, t_go=8.0, d=-5.1))
    assert d.mode is Mode.WAVE_OFF and "|d| 5.10 m > 5 m at time to go 8.00 s" in d.reason
    assert Supervisor(SupervisorConfig()).decide(inputs(0, t_go=8.0, d=50.0)).mode is Mode.APPROACH   # off


def test_a_wave_off_climbs_at_full_throttle_and_ends_after_its_duration():
    sup = Supervisor(SupervisorConfig(stale_wave_off_time=0.02, wave_off_duration=0.1))
    sup.decide(inputs(0))
    sup.decide(inputs(1, lqti=None))
    assert sup.mode is Mode.WAVE_OFF and sup.ended is None
    for k in range(2, 6):
        d = sup.decide(inputs(k))
        assert d.controller == "wave_off" and d.command[0] == 1.0
        assert d.command[1] > UavModel().trim.elevator           # nose up from level trim
    assert sup.ended is None
    sup.decide(inputs(6))
    assert sup.ended == "wave_off"


def test_touchdown_is_interpolated_inside_the_step():
    # UAV from 10 m ahead of the deck to 8 m past it in one 0.02 s step: crossing at 10/18 of the step.
    td = detect_touchdown(100, 0.02, (10.0, 3.0), (0.0, 1.0), (-8.0, 2.1), (0.0, 1.9))
    f = 10.0 / 18.0
    assert td.time == pytest.approx((100 + f) * 0.02)
    assert td.vertical_error == pytest.approx((3.0 - 0.9 * f) - (1.0 + 0.9 * f))
    assert td.sink_rate_relative == pytest.approx((0.9 + 0.9) / 0.02)
    assert td.horizontal_error == pytest.approx(0.0, abs=1e-12)
    assert detect_touchdown(100, 0.02, (10.0, 3.0), (0.0, 1.0), (9.0, 2.1), (0.0, 1.9)) is None
