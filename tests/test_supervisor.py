"""Supervisor core: phase switch, fallback, hold, wave-off, the touchdown found inside the step, how the
runner's flights end (wave-off flown for its duration, time limit), and the supervisor node's waiting for each
step's answers (acls_control.step_answers, without ROS); the graph's side is tests/test_faults.py."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from acls_control.configuration import supervisor_config
from acls_control.guidance import Guidance
from acls_control.runner import fly
from acls_control.step_answers import (
    Back,
    Decided,
    DiagnosticsAnswer,
    Ended,
    Lost,
    Rejected,
    Stall,
    StepAnswers,
    UavAnswer,
)
from acls_control.supervisor import Mode, RunSupervisor, StepInputs, Supervisor, SupervisorConfig
from acls_graph.causes import LAPSED, LEFT, lost, not_solved, without
from acls_sim.faults import FaultSchedule, FaultSpec
from acls_sim.outcome import detect_touchdown
from acls_sim.uav import UavModel, UavState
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


def test_a_final_plan_low_at_the_ramp_waves_off_inside_the_window_only():
    cfg = SupervisorConfig(window_enabled=True)          # the paper deck's 3.05 m minimum clearance

    def step(t_go, clearance, mpc=MPC, config=cfg):
        return Supervisor(config).decide(replace(inputs(0, t_go=t_go, mpc=mpc), final_ramp_clearance=clearance))

    low = step(4.0, 2.9)
    assert low.mode is Mode.WAVE_OFF
    assert "low at the ramp: planned hook clearance 2.90 m < 3.05 m at time to go 4.00 s" in low.reason
    assert step(4.0, 3.1).mode is Mode.FINAL                     # the plan clears the minimum
    assert step(4.0, float("nan")).mode is Mode.FINAL            # no ramp in the horizon (or no guard)
    assert step(1.0, 2.9).mode is Mode.FINAL                     # committed: past the window's end
    assert step(4.0, 2.9, mpc=None).mode is not Mode.WAVE_OFF    # not the plan flown: the fallback's step
    assert step(4.0, 2.9, config=SupervisorConfig()).mode is Mode.FINAL       # the window is off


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
    # the OSQP status of the last unsolved step, in the MPC's words as the supervisor node gives it (graph == runner)
    assert f.reason == ("wave-off: mpc not solved (OSQP status maximum iterations reached) for 10 steps in a row"), \
        f.reason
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


# ------------------------------------------------------------------------------------------------ the node's waiting
# acls_control.step_answers without ROS: what a step waits for, what counts as missing, when it is decided (the
# node around it: tests/test_nodes.py and tests/test_faults.py)

class Wall:
    """A steady clock the test moves by hand."""

    def __init__(self):
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def step_answers(scenario, lock_step=True, faults=()):
    wall = Wall()
    answers = StepAnswers(lock_step, 0.1, wall)
    dt = scenario.simulation.time_step
    events = answers.configure(RunSupervisor(supervisor_config(scenario), dt, scenario.simulation.max_time),
                               scenario.controller.deck == "predicted", FaultSchedule(faults, dt))
    assert events == []
    return answers, wall


def states(answers, k, uav_x=300.0):
    """Step k's states, the UAV well short of the deck (no touchdown); the UAV state's tag is `k`."""
    uav = UavAnswer(UavState(np.zeros(4), uav_x - k, 20.0), tag=k)
    return answers.add("uav", k, uav) + answers.add("deck", k, (0.0, 5.0))


def guidance(t_go=20.0):
    return Guidance(deviation=0.0, range=300.0, line_of_sight_angle=0.05, horizontal_range=300.0,
                    height_above_deck=15.0, time_to_go=t_go, glide_slope_angle=0.05)


def decided(events):
    """The decisions among the events, by step."""
    return {e.step: e.decision for e in events if isinstance(e, Decided)}


def fly_step(answers, k, t_go=20.0, lqti=LQTI):
    return states(answers, k) + answers.add("guidance", k, guidance(t_go)) + answers.add("lqti", k, lqti)


def test_lock_step_waits_for_every_expected_live_answer_however_long(paper):
    answers, wall = step_answers(paper)
    assert states(answers, 0) == [] and answers.add("guidance", 0, guidance(t_go=5.0)) == []
    wall.now += 3600.0                                  # lock-step: the wall clock decides nothing
    assert answers.give_up_late() == [] and answers.add("lqti", 0, LQTI) == []      # the final phase: the MPC too
    assert answers.add("mpc/diagnostics", 0, DiagnosticsAnswer(True, "solved")) == []   # solved: its command follows
    (event,) = answers.add("mpc", 0, MPC)
    assert isinstance(event, Decided) and event.step == 0 and event.tag == 0 and event.time_to_go == 5.0
    assert event.decision.controller == "mpc" and answers.next_step == 1
    # an unsolved MPC step does not wait for a command: the LQTI flies it, naming the solver's status
    states(answers, 1)
    answers.add("guidance", 1, guidance(t_go=4.98))
    answers.add("lqti", 1, LQTI)
    decision = decided(answers.add("mpc/diagnostics", 1, DiagnosticsAnswer(False, "maximum iterations reached")))[1]
    assert decision.controller == "lqti"
    assert decision.reason == "lqti flies this step: mpc not solved (OSQP status maximum iterations reached)"


def test_answers_that_come_before_the_scenario_are_kept():
    from acls_sim.scenario import shipped_scenario

    scenario = shipped_scenario("paper").with_controller("lqti")
    answers = StepAnswers(True, 0.1, Wall())
    assert fly_step(answers, 0) == []
    events = answers.configure(RunSupervisor(supervisor_config(scenario), 0.02, 120.0), False, FaultSchedule((), 0.02))
    assert decided(events)[0].controller == "lqti"


def test_a_lost_senders_answers_count_as_missing_from_the_step_the_loss_was_seen(paper):
    answers, _ = step_answers(paper.with_controller("lqti"))
    assert decided(fly_step(answers, 0))[0].controller == "lqti"
    states(answers, 1)
    assert answers.add("guidance", 1, guidance()) == []            # waits for the live LQTI
    events = answers.lose("lqti", LEFT)
    assert events[0] == Lost("lqti", 1, lost(1, LEFT))
    hold = decided(events)[1]                                      # step 1 decided without it, at once
    assert hold.controller == "hold" and hold.reason == f"holding trim for 0.02 s: lqti {lost(1, LEFT)}"
    assert answers.add("lqti", 1, LQTI) == [] and answers.add("lqti", 2, LQTI) == []      # dropped: it is lost
    states(answers, 2)
    assert decided(answers.add("guidance", 2, guidance()))[2].controller == "hold"        # not waited for


def test_a_sender_back_is_waited_for_again_from_the_next_step(paper):
    answers, _ = step_answers(paper.with_controller("lqti"))
    fly_step(answers, 0)
    states(answers, 1)
    answers.add("guidance", 1, guidance())
    assert decided(answers.lose("lqti", LEFT))[1].controller == "hold"
    states(answers, 2)                                             # step 2 waits for its guidance ...
    assert answers.back("lqti") == [Back("lqti", 2, 3)]            # ... when the LQTI is back
    assert answers.add("lqti", 2, LQTI) == []                      # the step waited for still counts it missing
    assert decided(answers.add("guidance", 2, guidance()))[2].controller == "hold"
    states(answers, 3)
    assert answers.add("guidance", 3, guidance()) == []            # step 3 waits for it again
    assert decided(answers.add("lqti", 3, LQTI))[3].controller == "lqti"
    assert answers.losses["lqti"].until == 3


def test_a_lost_guidance_takes_the_answers_that_need_it_with_it(paper):
    answers, _ = step_answers(paper.with_controller("lqti"))
    fly_step(answers, 0)
    states(answers, 1)
    assert answers.add("lqti", 1, LQTI) == []                      # an LQTI answer without the guidance's ...
    decision = decided(answers.lose("guidance", LAPSED))[1]
    assert decision.controller == "hold"                           # ... is not flown
    assert decision.reason == f"holding trim for 0.02 s: guidance {lost(1)}"
    assert answers.cause("lqti", 1, {}) == without("guidance", lost(1))


def test_a_rejected_answer_is_not_waited_for_and_becomes_the_cause(paper):
    answers, _ = step_answers(paper.with_controller("lqti"))
    states(answers, 0)
    answers.add("guidance", 0, guidance())
    decision = decided(answers.add("lqti", 0, Rejected("throttle not finite")))[0]
    assert decision.controller == "hold"
    assert decision.reason == "holding trim for 0.00 s: lqti rejected (throttle not finite)"


def test_a_sender_silent_by_injection_is_not_waited_for_nor_are_those_that_need_it(paper):
    silent = FaultSpec("guidance", "silent", start=0.02, end=0.02)          # step 1
    answers, _ = step_answers(paper.with_controller("lqti"), faults=(silent,))
    fly_step(answers, 0)
    decision = decided(states(answers, 1))[1]
    assert decision.reason == "holding trim for 0.02 s: guidance silent (injected)"
    assert answers.cause("lqti", 1, {}) == without("guidance", "silent (injected)")


def test_real_time_gives_up_on_answers_not_in_by_the_timeout_or_the_next_states(paper):
    answers, wall = step_answers(paper.with_controller("lqti"), lock_step=False)
    states(answers, 0)
    answers.add("guidance", 0, guidance())
    wall.now += 0.099
    assert answers.give_up_late() == []
    wall.now += 0.001
    hold = decided(answers.give_up_late())[0]
    assert hold.reason == "holding trim for 0.00 s: lqti late (not in within 0.1 s wall or before the next state, " \
                          "real-time mode)"
    states(answers, 1)
    answers.add("guidance", 1, guidance())
    assert decided(states(answers, 2))[1].controller == "hold"     # step 2's states: step 1's LQTI is late
    assert answers.add("lqti", 1, LQTI) == [] and answers.next_step == 2                  # too late: dropped


def test_lock_step_reports_a_stall_every_five_seconds_naming_what_it_waits_for(paper):
    answers, wall = step_answers(paper.with_controller("lqti"))
    states(answers, 0)
    wall.now += 4.9
    assert answers.stall() is None
    wall.now += 0.2
    assert answers.stall() == Stall(0, pytest.approx(5.1), ["guidance", "lqti"])
    assert answers.stall() is None                                 # once per five seconds
    answers.add("guidance", 0, guidance())
    wall.now += 5.0
    assert answers.stall().awaited == ["lqti"]


def test_the_run_ends_at_the_states_past_the_deck_and_nothing_is_taken_after(paper):
    answers, _ = step_answers(paper.with_controller("lqti"))
    answers.add("uav", 0, UavAnswer(UavState(np.zeros(4), 1.0, 5.5), tag="s0"))
    answers.add("deck", 0, (0.0, 5.0))
    answers.add("guidance", 0, guidance(0.05))
    assert decided(answers.add("lqti", 0, LQTI))[0].controller == "lqti"
    (ended,) = answers.add("uav", 1, UavAnswer(UavState(np.zeros(4), -1.0, 5.4), tag="s1")) + answers.add(
        "deck", 1, (0.0, 5.0))
    assert isinstance(ended, Ended) and ended.step == 1 and ended.tag == "s1" and ended.mode is Mode.TOUCHDOWN
    assert ended.result.outcome == "touchdown" and 0.0 < ended.touchdown_time < 0.02
    assert answers.add("guidance", 1, guidance()) == [] and answers.lose("lqti", LAPSED) == []
    assert answers.pending[1].keys() == {"uav", "deck"}
