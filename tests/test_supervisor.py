"""Supervisor core: phase switch, fallback, hold, wave-off, the touchdown found inside the step, and how the
runner's flights end (wave-off flown for its duration, time limit); the graph's side is tests/test_faults.py."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from acls_control.runner import fly
from acls_control.supervisor import Mode, StepInputs, Supervisor, SupervisorConfig
from acls_graph.causes import lost, not_solved
from acls_sim.outcome import detect_touchdown
from acls_sim.uav import UavModel
from harness import first_index

LQTI, MPC = np.array([0.3, 0.1]), np.array([0.8, 0.2])
TRIM = UavModel().trim.inputs


def inputs(step, t_go=20.0, d=0.0, lqti=LQTI, mpc=None, causes=None):
    return StepInputs(step, step * 0.02, t_go, d, lqti, mpc, np.zeros(4), causes=causes or {})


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
    assert d.reason == "wave-off: mpc missing for 3 steps in a row"


def test_hold_fallback_and_wave_off_reasons_name_the_sender_and_its_cause():
    sup = Supervisor(SupervisorConfig(max_mpc_failures=2))
    unsolved = not_solved("maximum iterations reached")
    d = sup.decide(inputs(0, t_go=5.0, causes={"mpc": unsolved}))
    assert d.controller == "lqti" and d.reason == f"lqti flies this step: mpc {unsolved}"
    # the last failure's cause names the wave-off (here a loss after an unsolved step)
    d = sup.decide(inputs(1, t_go=5.0, causes={"mpc": lost(1)}))
    assert d.reason == "wave-off: mpc lost (liveliness lapsed at step 1) for 2 steps in a row"

    sup = Supervisor(SupervisorConfig(stale_wave_off_time=0.04))
    sup.decide(inputs(0))
    hold = sup.decide(inputs(1, lqti=None, causes={"lqti": lost(1)}))
    assert hold.controller == "hold"
    assert hold.reason == "holding trim for 0.02 s: lqti lost (liveliness lapsed at step 1)"
    # without guidance the guidance's cause is the one named
    d = sup.decide(inputs(2, t_go=None, lqti=None, causes={"guidance": lost(2, "left the graph"), "lqti": "x"}))
    assert d.mode is Mode.WAVE_OFF
    assert d.reason == "wave-off: no valid command for 0.04 s (limit 0.04 s): guidance lost (left the graph at step 2)"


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


def crossing(t0, dt, uav0, uav_velocity, deck0, deck_velocity):
    """(x, height) of the UAV and the deck at the two ends of a step, each moving at a constant velocity."""
    def at(t, start, velocity):
        return (start[0] + velocity[0] * (t - t0), start[1] + velocity[1] * (t - t0))
    return at(t0, uav0, uav_velocity), at(t0, deck0, deck_velocity), at(t0 + dt, uav0, uav_velocity), \
        at(t0 + dt, deck0, deck_velocity)


def test_touchdown_is_the_instant_the_uav_meets_the_deck_inside_the_step():
    # The UAV flies at 51 m/s toward -x sinking at 2.5 m/s, the deck sails at 15 m/s heaving up at 1 m/s. 0.35 m
    # short of the deck at t0 = 2 s, the UAV closes at 36 m/s and meets it 0.35/36 s into the step; 3 m above
    # the deck at t0, it closes that height at 3.5 m/s.
    dt, t0 = 0.02, 2.0
    uav_before, deck_before, uav_after, deck_after = crossing(t0, dt, (0.35, 8.0), (-51.0, -2.5), (0.0, 5.0),
                                                              (-15.0, 1.0))
    td = detect_touchdown(100, dt, uav_before, deck_before, uav_after, deck_after)
    meet = 0.35 / 36.0
    assert td.step == 100
    assert td.time == pytest.approx(t0 + meet, abs=1e-12)
    assert td.x == pytest.approx(-15.0 * meet, abs=1e-12)             # where the deck is at that instant
    assert td.vertical_error == pytest.approx(3.0 - 3.5 * meet, abs=1e-12)
    assert td.sink_rate_relative == pytest.approx(3.5)
    assert td.horizontal_error == pytest.approx(0.0, abs=1e-12)


def test_touchdown_depends_only_on_where_the_uav_is_relative_to_the_deck():
    args = crossing(2.0, 0.02, (0.35, 8.0), (-51.0, -2.5), (0.0, 5.0), (-15.0, 1.0))
    td = detect_touchdown(100, 0.02, *args)
    shifted = detect_touchdown(100, 0.02, *((x - 300.0, h + 7.0) for x, h in args))
    assert shifted.vertical_error == pytest.approx(td.vertical_error, abs=1e-9)
    assert shifted.x == pytest.approx(td.x - 300.0) and shifted.time == td.time


def test_no_touchdown_before_the_crossing_or_once_past_the_deck():
    before = crossing(2.0, 0.02, (5.0, 8.0), (-51.0, -2.5), (0.0, 5.0), (-15.0, 1.0))      # 5 m short after the step
    assert detect_touchdown(100, 0.02, *before) is None
    past = crossing(2.0, 0.02, (-1.0, 8.0), (-51.0, -2.5), (0.0, 5.0), (-15.0, 1.0))       # already past
    assert detect_touchdown(100, 0.02, *past) is None


# ------------------------------------------------------------------------------------------------ runner flights

def test_mpc_never_solved_lqti_flies_then_waves_off_and_climbs(paper, unsolved):
    f, w, dt = unsolved, paper.wave_off, paper.simulation.time_step
    assert paper.controller.kind == "lqti+mpc"
    assert f.outcome == "wave_off", f.reason
    # the OSQP status of the last unsolved step, worded as the supervisor node words it (graph == runner)
    assert f.reason == f"wave-off: mpc {not_solved('maximum iterations reached')} for 10 steps in a row", f.reason
    mode = f.series["mode"]
    switch = f.mode_switch_step
    assert switch is not None and mode[switch] == Mode.FINAL and (mode[:switch] == Mode.APPROACH).all()
    start = first_index(mode == Mode.WAVE_OFF)
    # The switch step is the first unsolved MPC step: the max_mpc_failures-th in a row is flown by the wave-off,
    # so the first wave-off state (start + 1) comes max_mpc_failures steps after the final phase starts.
    assert start == switch + w.max_mpc_failures - 1
    assert (mode[switch:start] == Mode.FINAL).all() and (mode[start:] == Mode.WAVE_OFF).all()
    # The MPC ran at each of those steps and did not solve (one OSQP iteration, status not "solved").
    assert (f.series["mpc_iterations"][switch:start + 1] == 1).all()
    assert (f.series["mpc_status"][switch:start + 1] != 1).all()
    # ... and the LQTI flew them: up to the wave-off the flight is the LQTI-only flight, bit for bit.
    lqti = fly(paper.with_controller("lqti"))
    for name in ("throttle", "elevator", "altitude", "x"):
        np.testing.assert_array_equal(f.series[name][:start], lqti.series[name][:start], err_msg=name)
    # Full throttle from the wave-off on, and the UAV climbs away.
    throttle = f.series["throttle"]
    assert throttle[start - 1] < 1.0 and (throttle[start:] == 1.0).all()
    one_second = int(round(1.0 / dt))
    altitude = f.series["altitude"]
    assert f.series["flight_path_angle"][-1] > 0.0 or altitude[-1] > altitude[-1 - one_second]
    assert f.touchdown is None       # no pass over the deck
    assert f.result.x is None and f.result.vertical_error is None and not f.result.landed


def test_the_wave_off_is_flown_for_wave_off_duration(paper, unsolved):
    """The climb-out lasts wave_off_duration of sim time: that many steps carry the wave-off command, then the
    run ends (the graph's supervisor flies exactly this: tests/test_faults.py)."""
    f, dt = unsolved, paper.simulation.time_step
    start = first_index(f.series["mode"] == Mode.WAVE_OFF)
    flown = len(f.series["time"]) - start
    assert flown == int(round(paper.wave_off.wave_off_duration / dt)), (
        f"runner flew {flown} wave-off steps ({flown * dt:.2f} s) for wave_off_duration "
        f"{paper.wave_off.wave_off_duration:g} s")
    assert f.result.step == len(f.series["time"]) - 1          # the last step given a command


def test_wave_off_outside_the_vertical_window(window, paper):
    scenario, f = window
    w = scenario.wave_off
    assert scenario.controller.kind == "lqti" and w.window_enabled
    assert f.outcome == "wave_off"
    assert "outside the vertical window" in f.reason, f.reason
    start = first_index(f.series["mode"] == Mode.WAVE_OFF)
    t_go, deviation = f.series["time_to_go"], f.series["deviation"]
    assert w.window_end_time_to_go <= t_go[start] <= w.window_start_time_to_go
    assert abs(deviation[start]) > w.vertical_window
    inside = (t_go[:start] >= w.window_end_time_to_go) & (t_go[:start] <= w.window_start_time_to_go)
    assert (np.abs(deviation[:start][inside]) <= w.vertical_window).all()
    assert (f.series["throttle"][start:] == 1.0).all()
    # The same flight without the window lands; so does the paper scenario (window off) with either controller.
    assert fly(replace(scenario, wave_off=replace(w, window_enabled=False))).outcome == "touchdown"
    assert not paper.wave_off.window_enabled


def test_a_run_without_touchdown_ends_at_max_time_with_no_touchdown_values(paper):
    scenario = replace(paper, simulation=replace(paper.simulation, max_time=5.0)).with_controller("lqti")
    f = fly(scenario)
    assert f.outcome == "aborted" and "max_time 5 s" in f.reason
    steps = len(f.series["time"])
    assert steps == int(round(5.0 / scenario.simulation.time_step))
    result = f.result.to_dict()
    assert result["step"] == steps - 1 and result["time"] == pytest.approx((steps - 1) * scenario.simulation.time_step)
    assert result["x"] is result["vertical_error"] is result["mode_switch_step"] is None
