"""The ROS 2 nodes, one at a time, in real rclpy graphs (private contexts and domains, real DDS, no mocks).

Each test starts the node under test in-process next to a probe node that
plays the rest of the graph: it publishes the latched scenario and the
lock-step inputs with the graph's own QoS, and collects what the node
publishes. Every answer is compared, bit for bit, with the ROS-free core the
node wraps, fed the same numbers. "Nothing published" is checked with a
sentinel where the topic's ordering allows it (a later step's answer proves
the earlier one was never sent), otherwise with the node's own state plus a
short spin window.
"""
from __future__ import annotations

import contextlib
import itertools
import math
import os
import time
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import String

from acls_control.configuration import lqti_config, mpc_config
from acls_control.guidance import glide_slope_guidance
from acls_control.lqti import LqtiController
from acls_control.mpc import MpcController
from acls_control.nodes import guidance_node, lqti_node, mpc_node, supervisor_node
from acls_control.nodes.convert import guidance_msg
from acls_control.nodes.guidance_node import GuidanceNode
from acls_control.nodes.lqti_node import LqtiNode, lqti_config_from
from acls_control.nodes.mpc_node import MpcNode
from acls_control.nodes.supervisor_node import SupervisorNode
from acls_control.runner import fly, mpc_input
from acls_control.supervisor import detect_touchdown
from acls_msgs.msg import ControlCommand, MpcDiagnostics, SupervisorStatus, TouchdownResult
from acls_sim.deck import DeckState
from acls_sim.nodes import graph, sim_node
from acls_sim.nodes.convert import deck_from_msg, deck_state_msg, uav_from_msg, uav_state_msg
from acls_sim.nodes.parameters import ParameterError
from acls_sim.nodes.recorder_node import RECORDER_SETTINGS, RecorderNode
from acls_sim.nodes.runtime import stamp, stamp_ns, step_duration_ns
from acls_sim.nodes.sim_node import SimNode
from acls_sim.plant import Plant
from acls_sim.scenario import scenario_from_dict
from acls_sim.uav import UavModel, UavState

ROOT = Path(__file__).resolve().parent.parent
# 8 domain ids per pid (120..215, below Fast DDS's limit of 232), picked differently from test_recorder's
# (20 + (pid % 25) * 8). The graphs here are sequential, each shut down before the next starts, so the
# ids are reused in turn.
DOMAIN_FIRST = 120 + (os.getpid() % 12) * 8
DOMAIN_SLOTS = 8
_graphs = itertools.count()
SIM_TIME = Parameter("use_sim_time", value=True)
TIMEOUT = 10.0          # s, bound on every wait for discovery or an answer
QUIET = 0.25            # s, spin window for "nothing more is published" where no sentinel exists


# ------------------------------------------------------------------------------------------------ helpers

class Graph:
    """A private rclpy context on its own domain with a single-threaded executor."""

    def __init__(self, ctx, executor, domain_id):
        self.ctx, self.executor, self.domain_id = ctx, executor, domain_id
        self.nodes: list[Node] = []

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate, timeout: float = TIMEOUT, what: str = "condition") -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            assert time.monotonic() < deadline, f"timed out after {timeout} s waiting for {what}"
            self.executor.spin_once(timeout_sec=0.01)

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)


@contextlib.contextmanager
def ros_graph():
    domain_id = DOMAIN_FIRST + next(_graphs) % DOMAIN_SLOTS
    assert domain_id < 232
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    executor = SingleThreadedExecutor(context=ctx)
    g = Graph(ctx, executor, domain_id)
    try:
        yield g
    finally:
        for node in g.nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        ctx.try_shutdown()


@pytest.fixture
def ros():
    with ros_graph() as g:
        yield g


class Probe:
    """The rest of the graph: publishes some topics, records what arrives on others (per topic, in order)."""

    def __init__(self, g: Graph, publish=(), subscribe=(), name="probe"):
        self.g = g
        self.node = g.add(Node(name, context=g.ctx))
        self.pubs = {t.name: self.node.create_publisher(t.msg_type, t.name, t.qos) for t in publish}
        self.received: dict[str, list] = {t.name: [] for t in subscribe}
        self.subs = {t.name: self.node.create_subscription(t.msg_type, t.name,
                                                           lambda m, n=t.name: self.received[n].append(m), t.qos)
                     for t in subscribe}

    def wait_matched(self, publishers=None, subscriptions=None) -> None:
        """Discovery: every (named) publisher has a subscriber and every (named) subscription a publisher."""
        pubs = [self.pubs[t.name] for t in publishers] if publishers is not None else list(self.pubs.values())
        subs = [self.subs[t.name] for t in subscriptions] if subscriptions is not None else list(self.subs.values())
        self.g.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs)
                          and all(s.get_publisher_count() > 0 for s in subs), what="discovery")

    def publish(self, topic: graph.Topic, msg) -> None:
        self.pubs[topic.name].publish(msg)

    def of(self, topic: graph.Topic, step: int | None = None) -> list:
        msgs = self.received[topic.name]
        return msgs if step is None else [m for m in msgs if m.step == step]

    def steps(self, topic: graph.Topic) -> list[int]:
        return [m.step for m in self.received[topic.name]]

    def wait_for(self, topic: graph.Topic, step: int, what: str = ""):
        """The one message of that step on the topic (waits for it)."""
        self.g.spin_until(lambda: self.of(topic, step), what=what or f"{topic.name} step {step}")
        (msg,) = self.of(topic, step)
        return msg


def scenario_msg(scenario) -> String:
    return String(data=yaml.safe_dump(scenario.to_dict()))


def fields(msg) -> dict:
    """A message's fields as plain values, for readable comparisons."""
    return {name: getattr(msg, name) for name in msg.get_fields_and_field_types()}


class Approach:
    """The LQTI approach of a scenario flown ROS-free, as the messages the sim and guidance nodes would publish."""

    def __init__(self, scenario):
        self.scenario = scenario
        self.plant = Plant(scenario)
        self.step_ns = step_duration_ns(scenario.simulation.time_step)
        self.lqti = LqtiController(self.plant.model, lqti_config(scenario), scenario.simulation.time_step)

    def messages(self):
        """(UavState, DeckState, GlideSlopeGuidance) of the plant's current step, with its guidance core value."""
        p, k = self.plant, self.plant.step
        t = stamp(k, self.step_ns)
        uav = uav_state_msg(k, t, p.model, p.uav, p.applied)
        deck = deck_state_msg(k, t, p.carrier, p.deck)
        g = glide_slope_guidance(uav.x, uav.altitude, uav.speed, deck.x, deck.heave, deck.ship_speed,
                                 self.scenario.controller.glide_slope)
        return uav, deck, guidance_msg(uav.header, k, g)

    def fly_lqti_until(self, final_time_to_go: float):
        """Advance under LQTI until the time to go is at or below the value; the messages of the last two steps."""
        previous = None
        while True:
            current = self.messages()
            if current[2].time_to_go <= final_time_to_go:
                return previous, current
            self.plant.advance(self.lqti.command(self.plant.uav.perturbation, current[2].deviation))
            previous = current


# ------------------------------------------------------------------------------------------------ guidance

def test_guidance_node_answers_each_complete_step_with_the_core_guidance(ros, paper):
    node = ros.add(GuidanceNode(context=ros.ctx, parameter_overrides=[SIM_TIME]))
    probe = Probe(ros, publish=(graph.SCENARIO, graph.UAV_STATE, graph.DECK_STATE), subscribe=(graph.GUIDANCE,))
    probe.wait_matched()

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
    probe.publish(graph.UAV_STATE, uav7)
    probe.publish(graph.DECK_STATE, deck7)
    # Without the scenario (no glide slope yet) the complete step is held, not answered.
    ros.spin_until(lambda: len(node.join.pending.get(7, {})) == 2, what="step 7 at the guidance node")
    assert probe.of(graph.GUIDANCE) == []
    probe.publish(graph.SCENARIO, scenario_msg(paper))

    msg = probe.wait_for(graph.GUIDANCE, 7)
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
    probe.publish(graph.UAV_STATE, uav8)
    plant.advance(plant.applied)
    uav9, deck9 = states(9)
    probe.publish(graph.UAV_STATE, uav9)
    probe.publish(graph.DECK_STATE, deck9)
    msg9 = probe.wait_for(graph.GUIDANCE, 9)
    assert msg9.deviation == expected(uav9, deck9).deviation and msg9.header == uav9.header
    probe.publish(graph.DECK_STATE, deck8)
    plant.advance(plant.applied)
    uav10, deck10 = states(10)
    probe.publish(graph.DECK_STATE, deck10)
    probe.publish(graph.UAV_STATE, uav10)
    probe.wait_for(graph.GUIDANCE, 10)
    assert probe.steps(graph.GUIDANCE) == [7, 9, 10]


# ------------------------------------------------------------------------------------------------ LQTI

@pytest.fixture(scope="module")
def high_start(paper):
    """The paper's scenario started 70 m higher: the LQTI saturates at first (the anti-windup path), then not."""
    return replace(paper, uav=replace(paper.uav, altitude=150.0)).with_controller("lqti")


def fly_lqti_node(ros, scenario, steps):
    """Close the loop around an lqti_node for `steps` steps; each command checked against the core controller."""
    node = ros.add(LqtiNode(context=ros.ctx, parameter_overrides=[SIM_TIME]))
    probe = Probe(ros, publish=(graph.SCENARIO, graph.UAV_STATE, graph.GUIDANCE), subscribe=(graph.LQTI_COMMAND,))
    probe.wait_matched()
    probe.publish(graph.SCENARIO, scenario_msg(scenario))

    approach = Approach(scenario)
    reference = LqtiController(UavModel(), lqti_config(scenario), scenario.simulation.time_step)
    limits = UavModel().limits
    previous = None
    for k in range(steps):
        uav, _, guidance = approach.messages()
        if previous is not None and k % 10 == 5:         # a repeated old step must not advance the integrators
            probe.publish(graph.UAV_STATE, previous[0])
            probe.publish(graph.GUIDANCE, previous[1])
        first, second = ((graph.UAV_STATE, uav), (graph.GUIDANCE, guidance))[:: 1 if k % 2 else -1]
        probe.publish(*first)
        probe.publish(*second)
        expected = reference.command(uav_from_msg(uav).perturbation, guidance.deviation)
        msg = probe.wait_for(graph.LQTI_COMMAND, k)
        assert (msg.throttle, msg.elevator) == (expected[0], expected[1]), f"step {k}"
        assert msg.controller == "lqti" and msg.header.stamp == uav.header.stamp == msg.state_stamp
        assert limits.throttle_min <= msg.throttle <= limits.throttle_max
        assert limits.elevator_min <= msg.elevator <= limits.elevator_max
        approach.plant.advance(np.array([msg.throttle, msg.elevator]))
        previous = (uav, guidance)
    assert probe.steps(graph.LQTI_COMMAND) == list(range(steps))
    np.testing.assert_array_equal(node.lqti.integral, reference.integral)
    return np.array([[m.throttle, m.elevator] for m in probe.of(graph.LQTI_COMMAND)])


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
    ("r_elevator", -1.0, "allowed: a float in [1e-06, 1e+06]"),
    ("q_speed", "x", "allowed: a float in [0, 1e+06]"),
    ("anti_windup_time", 1000.0, "allowed: a float in [0.01, 100] s"),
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
    assert client.wait_for_services(timeout_sec=TIMEOUT), "lqti_node parameter services"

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
    probe.publish(graph.UAV_STATE, uav)
    probe.publish(graph.DECK_STATE, deck)
    probe.publish(graph.GUIDANCE, guidance)


MPC_INPUTS = (graph.SCENARIO, graph.UAV_STATE, graph.DECK_STATE, graph.GUIDANCE)


def test_mpc_node_solves_only_in_the_final_phase_like_the_core(ros, paper, final_phase):
    ros.add(MpcNode(context=ros.ctx, parameter_overrides=[SIM_TIME]))
    probe = Probe(ros, publish=MPC_INPUTS, subscribe=(graph.MPC_COMMAND, graph.MPC_DIAGNOSTICS))
    probe.wait_matched()
    probe.publish(graph.SCENARIO, scenario_msg(paper))
    carrier = paper.carrier_model()
    reference = MpcController(UavModel(), carrier.heave, mpc_config(paper, **mpc_defaults()))

    publish_step(probe, final_phase.before)                  # time to go above 6 s: nothing
    plant = final_phase.approach.plant
    k = plant.step
    for j, msgs in enumerate((final_phase.first, None)):
        if msgs is None:                                     # the next step, flown with the MPC's command
            plant.advance(np.array([command.throttle, command.elevator]))
            msgs = final_phase.approach.messages()
        uav, deck, guidance = msgs
        assert uav.step == k + j and guidance.time_to_go <= 6.0
        publish_step(probe, msgs)
        expected = reference.solve(reference_input(paper, uav, deck))
        assert expected.command is not None
        command = probe.wait_for(graph.MPC_COMMAND, k + j)
        diagnostics = probe.wait_for(graph.MPC_DIAGNOSTICS, k + j)
        assert command.controller == "mpc" and command.header.stamp == uav.header.stamp == command.state_stamp
        assert (command.throttle, command.elevator) == tuple(expected.command), f"step {k + j}"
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
    # Reliable and ordered: the answers to the first final step came first, so none was sent for the step before.
    assert probe.steps(graph.MPC_COMMAND) == probe.steps(graph.MPC_DIAGNOSTICS) == [k, k + 1]


def test_mpc_node_publishes_no_command_when_not_solved(ros, paper, final_phase):
    node = ros.add(MpcNode(context=ros.ctx, parameter_overrides=[SIM_TIME, Parameter("max_iter", value=1)]))
    assert node.params["max_iter"] == 1
    probe = Probe(ros, publish=MPC_INPUTS, subscribe=(graph.MPC_COMMAND, graph.MPC_DIAGNOSTICS))
    probe.wait_matched()
    probe.publish(graph.SCENARIO, scenario_msg(paper))
    uav, deck, _ = final_phase.first
    reference = MpcController(UavModel(), paper.carrier_model().heave,
                              mpc_config(paper, **dict(mpc_defaults(), max_iter=1)))
    expected = reference.solve(reference_input(paper, uav, deck))
    assert expected.command is None and expected.status != 1

    publish_step(probe, final_phase.first)
    diagnostics = probe.wait_for(graph.MPC_DIAGNOSTICS, uav.step)
    assert diagnostics.solved is False and diagnostics.solver_status == expected.status
    assert diagnostics.solver_status_text == expected.status_text and diagnostics.iterations == 1
    assert math.isnan(diagnostics.cost) and len(diagnostics.predicted_altitude) == 0
    ros.spin_for(QUIET)             # the command would have been published before the diagnostics
    assert probe.of(graph.MPC_COMMAND) == []


# ------------------------------------------------------------------------------------------------ supervisor

SUPERVISOR_INPUTS = (graph.SCENARIO, graph.UAV_STATE, graph.DECK_STATE, graph.GUIDANCE, graph.LQTI_COMMAND,
                     graph.MPC_COMMAND, graph.MPC_DIAGNOSTICS)


def test_supervisor_node_picks_the_command_and_declares_touchdown(ros, paper):
    assert paper.controller.kind == "lqti+mpc"
    node = ros.add(SupervisorNode(context=ros.ctx, parameter_overrides=[SIM_TIME]))
    probe = Probe(ros, publish=SUPERVISOR_INPUTS,
                  subscribe=(graph.COMMAND, graph.SUPERVISOR_STATUS, graph.TOUCHDOWN))
    probe.wait_matched()
    probe.publish(graph.SCENARIO, scenario_msg(paper))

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
        probe.publish(graph.UAV_STATE, uav)
        probe.publish(graph.DECK_STATE, deck)
        return uav

    def publish_guidance(k):
        uav = states[k][0]
        g = guidance_msg(uav.header, k, glide_slope_guidance(uav.x, uav.altitude, uav.speed, states[k][1].x,
                                                             states[k][1].heave, carrier.ship_speed,
                                                             paper.controller.glide_slope))
        g.time_to_go = track[k][2]
        probe.publish(graph.GUIDANCE, g)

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
    probe.publish(graph.LQTI_COMMAND, command(0, 0.55, 0.12, "lqti"))
    out = probe.wait_for(graph.COMMAND, 0)
    assert (out.throttle, out.elevator, out.controller) == (0.55, 0.12, "lqti")
    assert out.header.stamp == uav0.header.stamp == out.state_stamp
    status = probe.wait_for(graph.SUPERVISOR_STATUS, 0)
    assert (status.mode, status.mode_name, status.active_controller, status.time_to_go, status.fallback_count) == (
        SupervisorStatus.MODE_APPROACH, "approach", "lqti", 20.0, 0)

    # Step 1, final phase: held until the MPC's diagnostics (and, solved, its command) are in.
    publish_states(1)
    publish_guidance(1)
    probe.publish(graph.LQTI_COMMAND, command(1, 0.5, 0.1, "lqti"))
    ros.spin_until(lambda: {"uav", "deck", "guidance", "lqti"} <= node.pending.get(1, {}).keys(),
                   what="step 1 without the MPC at the supervisor")
    probe.publish(graph.MPC_DIAGNOSTICS, diagnostics(1, True))
    ros.spin_until(lambda: "diagnostics" in node.pending.get(1, {}), what="step 1 diagnostics at the supervisor")
    assert node.next_step == 1 and probe.of(graph.COMMAND, 1) == []      # solved: waits for the MPC command
    probe.publish(graph.MPC_COMMAND, command(1, 0.8, -0.05, "mpc"))
    out = probe.wait_for(graph.COMMAND, 1)
    assert (out.throttle, out.elevator, out.controller) == (0.8, -0.05, "mpc")
    status = probe.wait_for(graph.SUPERVISOR_STATUS, 1)
    assert (status.mode, status.mode_name, status.active_controller, status.transition_step,
            status.fallback_count) == (SupervisorStatus.MODE_FINAL, "final", "mpc", 1, 0)

    # Step 2, final phase, MPC not solved: the LQTI flies, counted as a fallback.
    publish_states(2)
    publish_guidance(2)
    probe.publish(graph.LQTI_COMMAND, command(2, 0.45, 0.09, "lqti"))
    probe.publish(graph.MPC_DIAGNOSTICS, diagnostics(2, False))
    out = probe.wait_for(graph.COMMAND, 2)
    assert (out.throttle, out.elevator, out.controller) == (0.45, 0.09, "lqti")
    status = probe.wait_for(graph.SUPERVISOR_STATUS, 2)
    assert (status.mode, status.active_controller, status.fallback_count) == (SupervisorStatus.MODE_FINAL, "lqti", 1)

    # Step 3: the UAV is past the deck's x: touchdown inside step 2..3 is declared, and step 3 is not answered.
    uav3 = publish_states(3)
    assert uav3.x < states[3][1].x
    result = probe.wait_for(graph.TOUCHDOWN, 2, what="the touchdown result")
    (uav2, deck2), deck3 = states[2], states[3][1]
    td = detect_touchdown(2, dt, (uav2.x, uav2.altitude), (deck2.x, deck2.heave), (uav3.x, uav3.altitude),
                          (deck3.x, deck3.heave))
    assert (result.outcome, result.outcome_name, result.controller) == (TouchdownResult.OUTCOME_TOUCHDOWN,
                                                                        "touchdown", "lqti+mpc")
    assert (result.vertical_error, result.time, result.x, result.horizontal_error, result.sink_rate_relative) == (
        td.vertical_error, td.time, td.x, td.horizontal_error, td.sink_rate_relative)
    assert (result.mode_switch_step, result.mode_switch_time) == (1, 1 * dt)
    assert stamp_ns(result.header.stamp) == round(td.time * 1e9)
    status = probe.wait_for(graph.SUPERVISOR_STATUS, 3)
    assert (status.mode, status.mode_name, status.active_controller) == (SupervisorStatus.MODE_TOUCHDOWN,
                                                                         "touchdown", "none")
    publish_guidance(3)
    probe.publish(graph.LQTI_COMMAND, command(3, 0.4, 0.0, "lqti"))
    probe.publish(graph.MPC_DIAGNOSTICS, diagnostics(3, False))
    publish_states(4)
    publish_guidance(4)
    probe.publish(graph.LQTI_COMMAND, command(4, 0.4, 0.0, "lqti"))
    probe.publish(graph.MPC_DIAGNOSTICS, diagnostics(4, False))
    ros.spin_for(QUIET)
    assert probe.steps(graph.COMMAND) == [0, 1, 2]
    assert probe.steps(graph.SUPERVISOR_STATUS) == [0, 1, 2, 3] and len(probe.of(graph.TOUCHDOWN)) == 1
    assert node.finished.done() and node.next_step == 3


# ------------------------------------------------------------------------------------------------ sim

def test_sim_node_steps_the_plant_in_lock_step_and_stops_at_the_result(ros, paper):
    sim = ros.add(SimNode(context=ros.ctx, parameter_overrides=[
        SIM_TIME, Parameter("lock_step", value=True), Parameter("min_subscribers", value=1)]))
    probe = Probe(ros, publish=(graph.COMMAND, graph.TOUCHDOWN),
                  subscribe=(graph.CLOCK_TOPIC, graph.DECK_STATE, graph.SCENARIO))
    probe.wait_matched()
    ros.spin_until(lambda: sim.command_sub.get_publisher_count() > 0, what="the sim's command subscription")
    ros.spin_until(lambda: probe.of(graph.SCENARIO), what="the latched scenario")
    scenario = scenario_from_dict(yaml.safe_load(probe.of(graph.SCENARIO)[0].data))
    assert scenario == paper
    # With the command publisher matched but no UAV-state subscriber the run has not started.
    ros.spin_for(0.1)
    assert probe.of(graph.DECK_STATE) == [] and probe.of(graph.CLOCK_TOPIC) == [] and sim.plant.step == 0

    uav_sub = probe.node.create_subscription(graph.UAV_STATE.msg_type, graph.UAV_STATE.name,
                                             lambda m: probe.received[graph.UAV_STATE.name].append(m),
                                             graph.UAV_STATE.qos)
    probe.received[graph.UAV_STATE.name] = []
    probe.subs[graph.UAV_STATE.name] = uav_sub
    reference = Plant(paper)
    step_ns = step_duration_ns(paper.simulation.time_step)

    def check_step(k):
        uav = probe.wait_for(graph.UAV_STATE, k)
        deck = probe.wait_for(graph.DECK_STATE, k)
        ros.spin_until(lambda: len(probe.of(graph.CLOCK_TOPIC)) > k, what=f"/clock for step {k}")
        t = stamp(k, step_ns)
        assert fields(uav) == fields(uav_state_msg(k, t, reference.model, reference.uav, reference.applied))
        assert fields(deck) == fields(deck_state_msg(k, t, reference.carrier, reference.deck))
        assert probe.of(graph.CLOCK_TOPIC)[k].clock == t
        return uav

    uav0 = check_step(0)
    assert (uav0.x, uav0.altitude) == (paper.uav.x, paper.uav.altitude)
    assert (uav0.throttle, uav0.elevator) == tuple(UavModel().trim.inputs)

    def command(k, throttle, elevator):
        msg = ControlCommand(step=k, state_stamp=stamp(k, step_ns), throttle=throttle, elevator=elevator,
                             controller="lqti")
        msg.header.stamp = msg.state_stamp
        return msg

    probe.publish(graph.COMMAND, command(3, 0.0, 0.0))           # not the current step: ignored
    probe.publish(graph.COMMAND, command(0, 0.61, math.radians(8.0)))
    reference.advance(np.array([0.61, math.radians(8.0)]))
    check_step(1)
    probe.publish(graph.COMMAND, command(0, 0.0, 0.0))           # stale: ignored
    probe.publish(graph.COMMAND, command(1, 1.4, math.radians(-30.0)))   # outside the limits: rejected, never flown
    probe.publish(graph.COMMAND, command(1, math.nan, 0.0))              # not finite: rejected
    ros.spin_until(lambda: sum(sim.rejected.values()) == 2, what="the sim rejecting two bad commands")
    assert sim.plant.step == 1
    probe.publish(graph.COMMAND, command(1, 1.0, math.radians(-20.0)))
    reference.advance(np.array([1.0, math.radians(-20.0)]))
    uav2 = check_step(2)
    assert (uav2.throttle, uav2.elevator) == (1.0, math.radians(-20.0))
    assert probe.steps(graph.UAV_STATE) == probe.steps(graph.DECK_STATE) == [0, 1, 2]

    result = TouchdownResult(outcome=TouchdownResult.OUTCOME_TOUCHDOWN, outcome_name="touchdown",
                             reason="test", controller="lqti", step=1)
    probe.publish(graph.TOUCHDOWN, result)
    ros.spin_until(lambda: sim.finished, what="the result at the sim")
    probe.publish(graph.COMMAND, command(2, 0.5, 0.0))
    ros.spin_for(QUIET)
    assert probe.steps(graph.UAV_STATE) == [0, 1, 2] and sim.plant.step == 2
    assert len(probe.of(graph.CLOCK_TOPIC)) == 3


def test_sim_node_refuses_a_bad_scenario_by_field_and_range(ros, paper, tmp_path):
    data = paper.to_dict()
    data["carrier"]["ship_speed"] = -1.0
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ParameterError) as error:
        SimNode(context=ros.ctx, parameter_overrides=[SIM_TIME, Parameter("scenario", value=str(path))])
    message = str(error.value)
    assert "parameter scenario" in message and "carrier.ship_speed" in message, message
    assert "got -1.0" in message and "allowed: a float in [0, 40] m/s" in message, message
    with pytest.raises(ParameterError, match=r"parameter controller: .*one of 'scenario', 'lqti', 'lqti\+mpc'"):
        SimNode(context=ros.ctx, parameter_overrides=[SIM_TIME, Parameter("controller", value="pid")])
    with pytest.raises(ParameterError, match="no shipped scenario 'nowhere'"):
        SimNode(context=ros.ctx, parameter_overrides=[SIM_TIME, Parameter("scenario", value="nowhere")])


# ------------------------------------------------------------------------------------------------ config files

NODES = {
    "sim_node": (SimNode, sim_node.SETTINGS),
    "recorder": (RecorderNode, RECORDER_SETTINGS),
    "guidance_node": (GuidanceNode, guidance_node.SETTINGS),
    "lqti_node": (LqtiNode, lqti_node.SETTINGS),
    "mpc_node": (MpcNode, mpc_node.SETTINGS),
    "supervisor_node": (SupervisorNode, supervisor_node.SETTINGS),
}
CONFIG_FILES = sorted(ROOT.glob("src/*/config/*.yaml"))


def test_every_node_has_one_config_file():
    names = [next(iter(yaml.safe_load(p.read_text()))) for p in CONFIG_FILES]
    assert sorted(names) == sorted(NODES)


@pytest.mark.parametrize("path", CONFIG_FILES, ids=[p.name for p in CONFIG_FILES])
def test_config_file_declares_exactly_the_settings_with_their_defaults(ros, path, paper, tmp_path, monkeypatch):
    data = yaml.safe_load(path.read_text())
    ((name, section),) = data.items()
    node_class, settings = NODES[name]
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
