"""The ROS 2 nodes, one at a time, in real rclpy graphs (private contexts and leased domains, real DDS, no mocks).

Each test starts the node under test in-process next to a probe node
(`harness.Probe`) that plays the rest of the graph: it publishes the latched
scenario and the lock-step inputs with the topic table's QoS, and collects
what the node publishes. Every answer is compared, bit for bit, with the
ROS-free core the node wraps, fed the same numbers. "Nothing published" is
checked with a sentinel where the topic's ordering allows it (a later step's
answer proves the earlier one was never sent), otherwise with the node's own
state plus a short spin window.
"""
from __future__ import annotations

import importlib
import math
import re
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from acls_msgs.msg import ControlCommand, MpcDiagnostics, TouchdownResult
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Header

from acls_bringup import launcher
from acls_control.configuration import lqti_config, mpc_config
from acls_control.guidance import glide_slope_guidance
from acls_control.lqti import LqtiController
from acls_control.mpc import MpcController, mpc_input
from acls_control.nodes import mpc_node
from acls_control.nodes.convert import guidance_msg
from acls_control.nodes.guidance_node import GuidanceNode
from acls_control.nodes.lqti_node import LqtiNode, lqti_config_from
from acls_control.nodes.mpc_node import MpcNode
from acls_control.nodes.supervisor_node import SupervisorNode
from acls_control.runner import fly
from acls_control.supervisor import Mode
from acls_graph import controllers, topics
from acls_graph.node.parameters import ParameterError
from acls_graph.node.runtime import stamp, stamp_ns, step_duration_ns
from acls_sim.deck import DeckState
from acls_sim.nodes.convert import (
    deck_from_msg,
    deck_state_msg,
    result_msg,
    scenario_from_msg,
    scenario_msg,
    uav_from_msg,
    uav_state_msg,
)
from acls_sim.nodes.sim_node import SimNode
from acls_sim.outcome import detect_touchdown, result_from_message, run_result
from acls_sim.plant import Plant
from acls_sim.uav import UavModel, UavState
from harness import QUIET, WAIT, Approach, Probe

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parent.parent
SIM_TIME = Parameter("use_sim_time", value=True)


def fields(msg) -> dict:
    """A message's fields as plain values, for readable comparisons."""
    return {name: getattr(msg, name) for name in msg.get_fields_and_field_types()}


# ------------------------------------------------------------------------------------------------ guidance

def test_guidance_node_answers_each_complete_step_with_the_core_guidance(ros, paper):
    node = ros.add(GuidanceNode(context=ros.ctx, parameter_overrides=[SIM_TIME]))
    probe = Probe(ros, publish=(topics.SCENARIO, topics.UAV_STATE, topics.DECK_STATE), subscribe=(topics.GUIDANCE,))
    # the deck input is subscribed once the scenario says which one (the truth, or the prediction)
    probe.wait_matched(publishers=(topics.SCENARIO, topics.UAV_STATE))

    plant = Plant(paper)
    for _ in range(7):                                  # off trim, so every field is non-trivial
        plant.advance(np.array([0.62, math.radians(7.0)]))
    step_ns = step_duration_ns(paper.simulation.time_step)

    def states(k):
        t = stamp(k, step_ns)
        return (uav_state_msg(k, t, plant.model, plant.uav, plant.applied),
                deck_state_msg(k, t, plant.carrier, plant.deck))

    def expected(uav, deck):
        return glide_slope_guidance(uav.x, uav.altitude, uav.speed, deck.x, deck.heave, deck.ship_speed,
                                    paper.controller.glide_slope)

    uav7, deck7 = states(7)
    probe.publish(topics.UAV_STATE, uav7)
    probe.publish(topics.DECK_STATE, deck7)
    # Without the scenario (no glide slope, no deck input chosen yet) the UAV state is held, not answered; the
    # deck state already published reaches the deck subscription made with the scenario (transient local).
    ros.spin_until(lambda: len(node.join.pending.get(7, {})) == 1, what="step 7 at the guidance node")
    assert probe.of(topics.GUIDANCE) == []
    probe.publish(topics.SCENARIO, scenario_msg(paper))

    msg = probe.wait_for(topics.GUIDANCE, 7)
    assert msg.header == uav7.header and msg.header.stamp == stamp(7, step_ns)
    g = expected(uav7, deck7)
    assert (msg.deviation, msg.range, msg.line_of_sight_angle, msg.horizontal_range, msg.height_above_deck,
            msg.time_to_go, msg.glide_slope_angle) == (g.deviation, g.range, g.line_of_sight_angle,
                                                       g.horizontal_range, g.height_above_deck, g.time_to_go,
                                                       g.glide_slope_angle)
    assert g.glide_slope_angle == math.radians(3.0) and g.deviation != 0.0

    # Step 8: the UAV state alone gives nothing; step 9 complete is answered, and proves (ordered reliable
    # topic) that no answer for step 8 was sent; step 8's deck state arriving afterwards is stale.
    plant.advance(plant.applied)
    uav8, deck8 = states(8)
    probe.publish(topics.UAV_STATE, uav8)
    plant.advance(plant.applied)
    uav9, deck9 = states(9)
    probe.publish(topics.UAV_STATE, uav9)
    probe.publish(topics.DECK_STATE, deck9)
    msg9 = probe.wait_for(topics.GUIDANCE, 9)
    assert msg9.deviation == expected(uav9, deck9).deviation and msg9.header == uav9.header
    probe.publish(topics.DECK_STATE, deck8)
    plant.advance(plant.applied)
    uav10, deck10 = states(10)
    probe.publish(topics.DECK_STATE, deck10)
    probe.publish(topics.UAV_STATE, uav10)
    probe.wait_for(topics.GUIDANCE, 10)
    assert probe.steps(topics.GUIDANCE) == [7, 9, 10]


# ------------------------------------------------------------------------------------------------ LQTI

@pytest.fixture(scope="module")
def high_start(paper):
    """The paper's scenario started 70 m higher: the LQTI saturates at first (the anti-windup path), then not."""
    return replace(paper, uav=replace(paper.uav, altitude=150.0)).with_controller("lqti")


def fly_lqti_node(ros, scenario, steps):
    """Close the loop around an lqti_node for `steps` steps; each command checked against the core controller."""
    node = ros.add(LqtiNode(context=ros.ctx, parameter_overrides=[SIM_TIME]))
    probe = Probe(ros, publish=(topics.SCENARIO, topics.UAV_STATE, topics.GUIDANCE), subscribe=(topics.LQTI_COMMAND,))
    probe.wait_matched()
    probe.publish(topics.SCENARIO, scenario_msg(scenario))

    approach = Approach(scenario)
    reference = LqtiController(UavModel(), lqti_config(scenario), scenario.simulation.time_step)
    limits = UavModel().limits
    previous = None
    for k in range(steps):
        uav, _, guidance = approach.messages()
        if previous is not None and k % 10 == 5:         # a repeated old step must not advance the integrators
            probe.publish(topics.UAV_STATE, previous[0])
            probe.publish(topics.GUIDANCE, previous[1])
        first, second = ((topics.UAV_STATE, uav), (topics.GUIDANCE, guidance))[:: 1 if k % 2 else -1]
        probe.publish(*first)
        probe.publish(*second)
        expected = reference.command(uav_from_msg(uav).perturbation, guidance.deviation)
        msg = probe.wait_for(topics.LQTI_COMMAND, k)
        assert (msg.throttle, msg.elevator) == (expected[0], expected[1]), f"step {k}"
        assert msg.controller == "lqti" and msg.header.stamp == uav.header.stamp == msg.state_stamp
        assert limits.throttle_min <= msg.throttle <= limits.throttle_max
        assert limits.elevator_min <= msg.elevator <= limits.elevator_max
        approach.plant.advance(np.array([msg.throttle, msg.elevator]))
        previous = (uav, guidance)
    assert probe.steps(topics.LQTI_COMMAND) == list(range(steps))
    np.testing.assert_array_equal(node.core.controller.integral, reference.integral)
    return np.array([[m.throttle, m.elevator] for m in probe.of(topics.LQTI_COMMAND)])


def test_lqti_node_commands_are_the_core_controllers_step_by_step(ros, high_start):
    commands = fly_lqti_node(ros, high_start, 50)
    limits = UavModel().limits
    saturated = (commands == limits.upper) | (commands == limits.lower)
    assert saturated.any() and not saturated.all()      # held at the limits, and off them


def test_lqti_node_closed_loop_flies_like_the_runner(ros, high_start):
    steps = 30
    commands = fly_lqti_node(ros, high_start, steps)
    flight = fly(high_start)
    np.testing.assert_array_equal(commands[:, 0], flight.series["throttle"][:steps])
    np.testing.assert_array_equal(commands[:, 1], flight.series["elevator"][:steps])


@pytest.mark.parametrize("name, value, allowed", [
    ("r_elevator", -1.0, "allowed: a number in [1e-06, 1e+06]"),
    ("q_speed", "x", "allowed: a number in [0, 1e+06]"),
    ("anti_windup_time", 1000.0, "allowed: a number in [0.01, 100] s"),
])
def test_lqti_node_refuses_a_bad_parameter_by_name_and_range(ros, name, value, allowed):
    with pytest.raises(ParameterError) as error:
        LqtiNode(context=ros.ctx, parameter_overrides=[SIM_TIME, Parameter(name, value=value)])
    message = str(error.value)
    assert message.startswith(f"lqti_node: parameter {name}") and allowed in message, message


def test_lqti_node_refuses_runtime_parameter_changes(ros):
    ros.add(LqtiNode(context=ros.ctx, parameter_overrides=[SIM_TIME, Parameter("r_throttle", value=20.0)]))
    probe = Probe(ros, name="param_probe")
    client = AsyncParameterClient(probe.node, "lqti_node")
    assert client.wait_for_services(timeout_sec=WAIT), "lqti_node parameter services"

    def call(future):
        ros.spin_until(future.done, what="parameter service response")
        return future.result()

    (result,) = call(client.set_parameters([Parameter("r_throttle", value=5.0)])).results
    assert result.successful is False and "r_throttle" in result.reason and "restart" in result.reason
    (value,) = call(client.get_parameters(["r_throttle"])).values
    assert value.double_value == 20.0


# ------------------------------------------------------------------------------------------------ MPC

@pytest.fixture(scope="module")
def final_phase(paper):
    """The paper approach flown under LQTI to the first final-phase step: messages of that step and the one before."""
    approach = Approach(paper)
    before, first = approach.fly_lqti_until(paper.controller.final_phase_time_to_go)
    assert before[2].time_to_go > 6.0 >= first[2].time_to_go
    return SimpleNamespace(approach=approach, before=before, first=first)


def mpc_defaults() -> dict:
    return {s.name: s.default for s in mpc_node.SETTINGS}


def reference_input(scenario, uav, deck):
    return mpc_input(uav_from_msg(uav), deck_from_msg(deck), scenario.carrier_model(),
                     np.array([uav.throttle, uav.elevator]))


def publish_step(probe, msgs):
    uav, deck, guidance = msgs
    probe.publish(topics.UAV_STATE, uav)
    probe.publish(topics.DECK_STATE, deck)
    probe.publish(topics.GUIDANCE, guidance)


MPC_INPUTS = (topics.SCENARIO, topics.UAV_STATE, topics.DECK_STATE, topics.GUIDANCE)


def test_mpc_node_solves_only_in_the_final_phase_like_the_core(ros, paper, final_phase):
    ros.add(MpcNode(context=ros.ctx, parameter_overrides=[SIM_TIME]))
    probe = Probe(ros, publish=MPC_INPUTS, subscribe=(topics.MPC_COMMAND, topics.MPC_DIAGNOSTICS))
    probe.publish(topics.SCENARIO, scenario_msg(paper))     # the scenario says which deck input to subscribe
    probe.wait_matched()
    carrier = paper.carrier_model()
    reference = MpcController(UavModel(), carrier.heave, mpc_config(paper, **mpc_defaults()))

    publish_step(probe, final_phase.before)                  # time to go above 6 s: nothing
    plant = final_phase.approach.plant
    k = plant.step

    def check_step(msgs):
        uav, deck, guidance = msgs
        assert guidance.time_to_go <= 6.0
        publish_step(probe, msgs)
        expected = reference.solve(reference_input(paper, uav, deck))
        assert expected.command is not None
        command = probe.wait_for(topics.MPC_COMMAND, uav.step)
        diagnostics = probe.wait_for(topics.MPC_DIAGNOSTICS, uav.step)
        assert command.controller == "mpc" and command.header.stamp == uav.header.stamp == command.state_stamp
        assert (command.throttle, command.elevator) == tuple(expected.command), f"step {uav.step}"
        assert diagnostics.solved is True and diagnostics.solver_status == 1
        assert diagnostics.iterations == expected.iterations > 0
        assert diagnostics.cost == expected.cost and diagnostics.horizon == expected.horizon
        assert diagnostics.header.stamp == uav.header.stamp
        p = expected.prediction
        for name, want in (("prediction_time", p.time), ("predicted_altitude", p.altitude),
                           ("predicted_horizontal_range", p.horizontal_range),
                           ("predicted_deck_heave", p.deck_heave), ("predicted_deviation", p.deviation)):
            got = np.asarray(getattr(diagnostics, name))
            assert got.shape == (11,), name
            np.testing.assert_array_equal(got, want, err_msg=name)
        np.testing.assert_array_equal(diagnostics.planned_throttle, p.throttle)
        assert len(diagnostics.planned_elevator) == 10
        return command

    assert final_phase.first[0].step == k
    command = check_step(final_phase.first)
    plant.advance(np.array([command.throttle, command.elevator]))    # the next step, flown with the MPC's command
    check_step(final_phase.approach.messages())
    # Reliable and ordered: the answers to the first final step came first, so none was sent for the step before.
    assert probe.steps(topics.MPC_COMMAND) == probe.steps(topics.MPC_DIAGNOSTICS) == [k, k + 1]


def test_mpc_node_publishes_no_command_when_not_solved(ros, paper, final_phase):
    node = ros.add(MpcNode(context=ros.ctx, parameter_overrides=[SIM_TIME, Parameter("max_iter", value=1)]))
    assert node.params["max_iter"] == 1
    probe = Probe(ros, publish=MPC_INPUTS, subscribe=(topics.MPC_COMMAND, topics.MPC_DIAGNOSTICS))
    probe.publish(topics.SCENARIO, scenario_msg(paper))     # the scenario says which deck input to subscribe
    probe.wait_matched()
    uav, deck, _ = final_phase.first
    reference = MpcController(UavModel(), paper.carrier_model().heave,
                              mpc_config(paper, **dict(mpc_defaults(), max_iter=1)))
    expected = reference.solve(reference_input(paper, uav, deck))
    assert expected.command is None and expected.status != 1

    publish_step(probe, final_phase.first)
    diagnostics = probe.wait_for(topics.MPC_DIAGNOSTICS, uav.step)
    assert diagnostics.solved is False and diagnostics.solver_status == expected.status
    assert diagnostics.solver_status_text == expected.status_text and diagnostics.iterations == 1
    assert math.isnan(diagnostics.cost) and len(diagnostics.predicted_altitude) == 0
    ros.spin_for(QUIET)             # the command would have been published before the diagnostics
    assert probe.of(topics.MPC_COMMAND) == []


# ------------------------------------------------------------------------------------------------ supervisor

SUPERVISOR_INPUTS = (topics.SCENARIO, topics.UAV_STATE, topics.DECK_STATE, topics.GUIDANCE, topics.LQTI_COMMAND,
                     topics.MPC_COMMAND, topics.MPC_DIAGNOSTICS)


def test_supervisor_node_picks_the_command_and_declares_touchdown(ros, paper):
    assert paper.controller.kind == "lqti+mpc"
    node = ros.add(SupervisorNode(context=ros.ctx, parameter_overrides=[SIM_TIME]))
    probe = Probe(ros, publish=SUPERVISOR_INPUTS,
                  subscribe=(topics.COMMAND, topics.SUPERVISOR_STATUS, topics.TOUCHDOWN))
    probe.wait_matched()
    probe.publish(topics.SCENARIO, scenario_msg(paper))

    model, carrier = UavModel(), paper.carrier_model()
    dt = paper.simulation.time_step
    step_ns = step_duration_ns(dt)
    # (x, altitude) of the UAV, (x, heave) of the deck, time to go: the UAV crosses the deck's x in step 2..3
    track = {0: ((300.0, 21.0), (0.0, 5.0), 20.0), 1: ((120.0, 12.0), (-0.3, 5.02), 5.5),
             2: ((9.0, 5.9), (-0.6, 5.04), 0.3), 3: ((-12.0, 5.3), (-0.9, 5.06), 0.0),
             4: ((-33.0, 4.7), (-1.2, 5.08), 0.0)}
    states = {}

    def publish_states(k):
        (x, h), (deck_x, heave), _ = track[k]
        t = stamp(k, step_ns)
        uav = uav_state_msg(k, t, model, UavState(np.array([0.1, 0.0, -0.01, 0.0]), x, h), model.trim.inputs)
        deck = deck_state_msg(k, t, carrier, DeckState(deck_x, np.array([heave, 1.0])))
        states[k] = (uav, deck)
        probe.publish(topics.UAV_STATE, uav)
        probe.publish(topics.DECK_STATE, deck)
        return uav

    def publish_guidance(k):
        uav = states[k][0]
        g = guidance_msg(uav.header, k, glide_slope_guidance(uav.x, uav.altitude, uav.speed, states[k][1].x,
                                                             states[k][1].heave, carrier.ship_speed,
                                                             paper.controller.glide_slope))
        g.time_to_go = track[k][2]
        probe.publish(topics.GUIDANCE, g)

    def command(k, throttle, elevator, controller):
        t = stamp(k, step_ns)
        msg = ControlCommand(step=k, state_stamp=t, throttle=throttle, elevator=elevator, controller=controller)
        msg.header.stamp = t
        return msg

    def diagnostics(k, solved):
        msg = MpcDiagnostics(step=k, solved=solved, solver_status=1 if solved else 7,
                             solver_status_text="solved" if solved else "maximum iterations reached")
        msg.header.stamp = stamp(k, step_ns)
        return msg

    # Step 0, approach: the LQTI command is forwarded.
    uav0 = publish_states(0)
    publish_guidance(0)
    probe.publish(topics.LQTI_COMMAND, command(0, 0.55, 0.12, "lqti"))
    out = probe.wait_for(topics.COMMAND, 0)
    assert (out.throttle, out.elevator, out.controller) == (0.55, 0.12, "lqti")
    assert out.header.stamp == uav0.header.stamp == out.state_stamp
    status = probe.wait_for(topics.SUPERVISOR_STATUS, 0)
    assert (status.mode, status.mode_name, status.active_controller, status.time_to_go, status.fallback_count) == (
        Mode.APPROACH, "approach", "lqti", 20.0, 0)

    # Step 1, final phase: held until the MPC's diagnostics (and, solved, its command) are in.
    publish_states(1)
    publish_guidance(1)
    probe.publish(topics.LQTI_COMMAND, command(1, 0.5, 0.1, "lqti"))
    ros.spin_until(lambda: {"uav", "deck", "guidance", "lqti"} <= node.answers.pending.get(1, {}).keys(),
                   what="step 1 without the MPC at the supervisor")
    probe.publish(topics.MPC_DIAGNOSTICS, diagnostics(1, True))
    ros.spin_until(lambda: "mpc/diagnostics" in node.answers.pending.get(1, {}),
                   what="step 1 diagnostics at the supervisor")
    assert node.answers.next_step == 1 and probe.of(topics.COMMAND, 1) == []      # solved: waits for the MPC command
    probe.publish(topics.MPC_COMMAND, command(1, 0.8, -0.05, "mpc"))
    out = probe.wait_for(topics.COMMAND, 1)
    assert (out.throttle, out.elevator, out.controller) == (0.8, -0.05, "mpc")
    status = probe.wait_for(topics.SUPERVISOR_STATUS, 1)
    assert (status.mode, status.mode_name, status.active_controller, status.transition_step,
            status.fallback_count) == (Mode.FINAL, "final", "mpc", 1, 0)

    # Step 2, final phase, MPC not solved: the LQTI flies, counted as a fallback.
    publish_states(2)
    publish_guidance(2)
    probe.publish(topics.LQTI_COMMAND, command(2, 0.45, 0.09, "lqti"))
    probe.publish(topics.MPC_DIAGNOSTICS, diagnostics(2, False))
    out = probe.wait_for(topics.COMMAND, 2)
    assert (out.throttle, out.elevator, out.controller) == (0.45, 0.09, "lqti")
    status = probe.wait_for(topics.SUPERVISOR_STATUS, 2)
    assert (status.mode, status.active_controller, status.fallback_count) == (Mode.FINAL, "lqti", 1)

    # Step 3: the UAV is past the deck's x: touchdown inside step 2..3 is declared, and step 3 is not answered.
    uav3 = publish_states(3)
    assert uav3.x < states[3][1].x
    result = probe.wait_for(topics.TOUCHDOWN, 2, what="the touchdown result")
    (uav2, deck2), deck3 = states[2], states[3][1]
    td = detect_touchdown(2, dt, (uav2.x, uav2.altitude), (deck2.x, deck2.heave), (uav3.x, uav3.altitude),
                          (deck3.x, deck3.heave))
    assert result_from_message(result).outcome == result.outcome_name == "touchdown"
    assert result.outcome == TouchdownResult.OUTCOME_TOUCHDOWN and result.controller == "lqti+mpc"
    assert (result.vertical_error, result.time, result.x, result.horizontal_error, result.sink_rate_relative) == (
        td.vertical_error, td.time, td.x, td.horizontal_error, td.sink_rate_relative)
    assert (result.mode_switch_step, result.mode_switch_time) == (1, 1 * dt)
    assert stamp_ns(result.header.stamp) == round(td.time * 1e9)
    status = probe.wait_for(topics.SUPERVISOR_STATUS, 3)
    assert (status.mode, status.mode_name, status.active_controller) == (Mode.TOUCHDOWN, "touchdown", "none")
    publish_guidance(3)
    probe.publish(topics.LQTI_COMMAND, command(3, 0.4, 0.0, "lqti"))
    probe.publish(topics.MPC_DIAGNOSTICS, diagnostics(3, False))
    publish_states(4)
    publish_guidance(4)
    probe.publish(topics.LQTI_COMMAND, command(4, 0.4, 0.0, "lqti"))
    probe.publish(topics.MPC_DIAGNOSTICS, diagnostics(4, False))
    ros.spin_for(QUIET)
    assert probe.steps(topics.COMMAND) == [0, 1, 2]
    assert probe.steps(topics.SUPERVISOR_STATUS) == [0, 1, 2, 3] and len(probe.of(topics.TOUCHDOWN)) == 1
    assert node.finished.done() and node.answers.next_step == 3


# ------------------------------------------------------------------------------------------------ sim

def test_sim_node_steps_the_plant_in_lock_step_and_stops_at_the_result(ros, paper):
    sim = ros.add(SimNode(context=ros.ctx, parameter_overrides=[
        SIM_TIME, Parameter("lock_step", value=True), Parameter("min_subscribers", value=1)]))
    probe = Probe(ros, publish=(topics.COMMAND, topics.TOUCHDOWN),
                  subscribe=(topics.CLOCK, topics.DECK_STATE, topics.SCENARIO))
    probe.wait_matched()
    ros.spin_until(lambda: sim.command_sub.get_publisher_count() > 0, what="the sim's command subscription")
    ros.spin_until(lambda: probe.of(topics.SCENARIO), what="the latched scenario")
    scenario = scenario_from_msg(probe.of(topics.SCENARIO)[0])
    assert scenario == paper
    # With the command publisher matched but no UAV-state subscriber the run has not started.
    ros.spin_for(0.1)
    assert probe.of(topics.DECK_STATE) == [] and probe.of(topics.CLOCK) == [] and sim.plant.step == 0

    probe.subscribe(topics.UAV_STATE)
    reference = Plant(paper)
    step_ns = step_duration_ns(paper.simulation.time_step)

    def check_step(k):
        uav = probe.wait_for(topics.UAV_STATE, k)
        deck = probe.wait_for(topics.DECK_STATE, k)
        ros.spin_until(lambda: len(probe.of(topics.CLOCK)) > k, what=f"/clock for step {k}")
        t = stamp(k, step_ns)
        assert fields(uav) == fields(uav_state_msg(k, t, reference.model, reference.uav, reference.applied))
        assert fields(deck) == fields(deck_state_msg(k, t, reference.carrier, reference.deck))
        assert probe.of(topics.CLOCK)[k].clock == t
        return uav

    uav0 = check_step(0)
    assert (uav0.x, uav0.altitude) == (paper.uav.x, paper.uav.altitude)
    assert (uav0.throttle, uav0.elevator) == tuple(UavModel().trim.inputs)

    def command(k, throttle, elevator):
        msg = ControlCommand(step=k, state_stamp=stamp(k, step_ns), throttle=throttle, elevator=elevator,
                             controller="lqti")
        msg.header.stamp = msg.state_stamp
        return msg

    probe.publish(topics.COMMAND, command(3, 0.0, 0.0))           # not the current step: ignored
    probe.publish(topics.COMMAND, command(0, 0.61, math.radians(8.0)))
    reference.advance(np.array([0.61, math.radians(8.0)]))
    check_step(1)
    probe.publish(topics.COMMAND, command(0, 0.0, 0.0))           # stale: ignored
    probe.publish(topics.COMMAND, command(1, 1.4, math.radians(-30.0)))   # outside the limits: rejected, never flown
    probe.publish(topics.COMMAND, command(1, math.nan, 0.0))              # not finite: rejected
    ros.spin_until(lambda: sum(sim.rejected.values()) == 2, what="the sim rejecting two bad commands")
    assert sim.plant.step == 1
    probe.publish(topics.COMMAND, command(1, 1.0, math.radians(-20.0)))
    reference.advance(np.array([1.0, math.radians(-20.0)]))
    uav2 = check_step(2)
    assert (uav2.throttle, uav2.elevator) == (1.0, math.radians(-20.0))
    assert probe.steps(topics.UAV_STATE) == probe.steps(topics.DECK_STATE) == [0, 1, 2]

    result = run_result("touchdown", "test", "lqti", None, None, paper.simulation.time_step, 1)
    probe.publish(topics.TOUCHDOWN, result_msg(Header(stamp=stamp(1, step_ns)), result))
    ros.spin_until(lambda: sim.finished, what="the result at the sim")
    probe.publish(topics.COMMAND, command(2, 0.5, 0.0))
    ros.spin_for(QUIET)
    assert probe.steps(topics.UAV_STATE) == [0, 1, 2] and sim.plant.step == 2
    assert len(probe.of(topics.CLOCK)) == 3


def test_sim_node_refuses_a_bad_scenario_by_field_and_range(ros, paper, tmp_path):
    data = paper.to_dict()
    data["carrier"]["ship_speed"] = -1.0
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ParameterError) as error:
        SimNode(context=ros.ctx, parameter_overrides=[SIM_TIME, Parameter("scenario", value=str(path))])
    message = str(error.value)
    assert "parameter scenario" in message and "carrier.ship_speed" in message, message
    assert "got -1.0" in message and "allowed: a number in [0, 40] m/s" in message, message
    names = ", ".join(repr(n) for n in ("scenario", *controllers.names()))      # every registered kind's
    with pytest.raises(ParameterError, match=r"parameter controller: got 'pid'; allowed: one of " + re.escape(names)):
        SimNode(context=ros.ctx, parameter_overrides=[SIM_TIME, Parameter("controller", value="pid")])
    with pytest.raises(ParameterError, match="no shipped scenario 'nowhere'"):
        SimNode(context=ros.ctx, parameter_overrides=[SIM_TIME, Parameter("scenario", value="nowhere")])


# ------------------------------------------------------------------------------------------------ config files

NODE_SPECS = {s.name: s for s in launcher.NODES}
CONFIG_FILES = sorted(ROOT.glob("src/acls_bringup/config/*.yaml"))


def node_class_and_settings(spec):
    """The class the launcher constructs and the settings of its params file (a controller kind's own)."""
    if spec.kind is not None:
        return spec.node_class(), controllers.kind(spec.kind).load_settings()
    module = importlib.import_module(spec.module)
    return getattr(module, spec.class_name), module.SETTINGS


def test_every_node_the_launcher_starts_has_one_params_file_in_the_bringup_package():
    from acls_bringup.launcher.graph import config_path

    shipped = {p.name: next(iter(yaml.safe_load(p.read_text()))) for p in CONFIG_FILES}
    assert shipped == {spec.config: name for name, spec in NODE_SPECS.items()}
    # what the launcher reads is the installed copy of these files
    assert {config_path(spec).read_text() for spec in NODE_SPECS.values()} == {p.read_text() for p in CONFIG_FILES}


@pytest.mark.parametrize("path", CONFIG_FILES, ids=[p.name for p in CONFIG_FILES])
def test_params_file_loads_into_its_node_with_the_declared_settings(ros, path, paper, tmp_path, monkeypatch):
    data = yaml.safe_load(path.read_text())
    ((name, section),) = data.items()
    node_class, settings = node_class_and_settings(NODE_SPECS[name])
    params = section["ros__parameters"]
    assert set(params) == {s.name for s in settings} | {"use_sim_time"}
    assert params["use_sim_time"] is True
    for s in settings:
        # a float parameter written as an int would be refused by rclpy (type INTEGER, expecting DOUBLE)
        assert type(params[s.name]) is s.kind and params[s.name] == s.default, s.name

    # The file applies to the node of that name and rcl's own YAML parser reads the same values.
    monkeypatch.chdir(tmp_path)                       # the recorder opens its output (relative) at start
    node = node_class(context=ros.ctx, cli_args=["--ros-args", "--params-file", str(path)])
    ros.nodes.append(node)
    assert node.get_name() == name
    assert node.get_parameter("use_sim_time").value is True
    for s in settings:
        value = node.get_parameter(s.name).value
        assert type(value) is s.kind and value == s.default, s.name
    if node_class is LqtiNode:                        # the graph flies the runner's tuning
        assert node.config == lqti_config(paper) and lqti_config_from(params) == lqti_config(paper)
    if node_class is MpcNode:
        assert mpc_config(paper, **node.params) == mpc_config(paper)
    if name == "acls_node":                           # the baseline as tuned
        from acls_control.acls_baseline import acls_config
        assert acls_config(node.params) == acls_config()


def test_on_a_predicted_deck_no_controller_or_guidance_subscribes_to_the_true_deck(ros):
    """The graph's connections in predicted mode: guidance and MPC read the deck predictor's answer; the true deck
    state is left to the supervisor (touchdown) and the recorder."""
    from acls_control.nodes.deck_predictor_node import DeckPredictorNode
    from acls_sim.scenario import shipped_scenario

    scenario = shipped_scenario("ss5_frigate")
    assert scenario.controller.deck == "predicted"
    for node_class in (GuidanceNode, MpcNode, DeckPredictorNode, SupervisorNode):
        ros.add(node_class(context=ros.ctx, parameter_overrides=[SIM_TIME]))
    probe = Probe(ros, publish=(topics.SCENARIO,))
    probe.publish(topics.SCENARIO, scenario_msg(scenario))

    def readers(topic) -> set[str]:
        return {info.node_name for info in probe.node.get_subscriptions_info_by_topic(topic.name)}

    wanted = {"guidance_node", "mpc_node", "supervisor_node"}
    ros.spin_until(lambda: readers(topics.DECK_PREDICTION) >= wanted, what="the deck prediction's subscribers")
    assert readers(topics.DECK_PREDICTION) == wanted
    assert readers(topics.DECK_STATE) == {"supervisor_node"}
    # the MPC's ramp guard runs a prediction channel of its own on the ramp, fed the same measurement
    ros.spin_until(lambda: readers(topics.DECK_MEASUREMENT) >= {"deck_predictor_node", "mpc_node"},
                   what="the deck measurement's subscribers")
    assert readers(topics.DECK_MEASUREMENT) == {"deck_predictor_node", "mpc_node"}
