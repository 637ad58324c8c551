"""sim_node: owns time. Steps the plant and publishes /clock, the UAV state, the deck state (and the air at the UAV).

Lock-step mode (default): step k+1 is flown only when the supervisor's command
answering step k has arrived, so the graph is deterministic and runs as fast
as its nodes allow. Real-time mode: a wall timer steps the plant every Ts
(divided by real_time_factor) with the latest command. The run stops when the
supervisor publishes the run's result.

Nothing waits on the wall clock for the supervisor: the sim judges it by DDS
liveliness (`acls_graph.node.qos.LivelinessWatch`, lease `liveliness_lease`),
and a supervisor that is lost (its liveliness lapsed, or it left the graph)
ends the run as aborted, naming it and the step it was lost at ("supervisor
lost (liveliness lapsed at step k)"); a slow or paused one is waited for.
"""
from __future__ import annotations

import numpy as np
from acls_msgs.msg import ControlCommand
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header

from acls_graph import controllers
from acls_graph.causes import lost, missing
from acls_graph.node import signals
from acls_graph.node.domain import node_frame
from acls_graph.node.parameters import (
    LIVELINESS_LEASE,
    LOCK_STEP,
    ParameterError,
    announce_parameters,
    declare_settings,
    liveliness_lease,
)
from acls_graph.node.qos import LivelinessWatch, publisher, subscription
from acls_graph.node.runtime import guarded_subscription, run_node, stamp, step_duration_ns
from acls_graph.spec import Setting
from acls_graph.topics import AIR, CLOCK, COMMAND, DECK_MEASUREMENT, DECK_STATE, SCENARIO, TOUCHDOWN, UAV_STATE
from acls_sim.faults import FaultSchedule, faulted_samples
from acls_sim.outcome import run_result
from acls_sim.plant import Plant
from acls_sim.scenario import ScenarioError, resolve_scenario
from acls_sim.sea_deck import measurement_window
from acls_sim.validation import command_problem

from .convert import air_state_msg, deck_measurement_msg, deck_state_msg, result_msg, scenario_msg, uav_state_msg

SETTINGS = (
    Setting("scenario", str, "paper", doc="shipped scenario name or path of a scenario YAML file"),
    Setting("controller", str, "scenario",
            doc="controller to fly (its phases' kinds, e.g. 'lqti+mpc'); 'scenario' keeps the scenario's"),
    LOCK_STEP,
    Setting("real_time_factor", float, 1.0, 0.01, 100.0, doc="speed of the real-time mode"),
    Setting("min_subscribers", int, 1, 0, 100, doc="lock-step start waits for this many UAV-state subscribers"),
    LIVELINESS_LEASE,
)

# s of wall time between two looks at the graph before the start: each look (three matched counts) costs about
# 0.4 ms, so the 5 ms of before kept a sim waiting at its handshake at 7 % of a core; this is under 0.5 %, and
# the start comes at most this much later after discovery (which takes far longer)
START_POLL = 0.1
WAITING_NOTE = 5.0     # s between the log lines of a start that is still waiting (discovery takes about 1 s)


class SimNode(Node):
    def __init__(self, **kwargs):
        super().__init__("sim_node", **kwargs)
        params = declare_settings(self, SETTINGS)
        try:
            scenario = resolve_scenario(params["scenario"])
        except ScenarioError as error:
            raise ParameterError(f"{self.get_name()}: parameter scenario: {error}") from None
        if params["controller"] != "scenario":
            try:
                scenario = scenario.with_controller(params["controller"])
            except ScenarioError:
                raise ParameterError(f"{self.get_name()}: parameter controller: got {params['controller']!r}; "
                                     "allowed: one of 'scenario', " + ", ".join(map(repr, controllers.names()))
                                     + " (the kind of both phases, or 'approach+final')") from None
        self.scenario = scenario
        self.frame = node_frame(self)      # the run's frame on every state (acls_graph.node.domain)
        self.lock_step = params["lock_step"]
        self.min_subscribers = params["min_subscribers"]
        self.plant = Plant(scenario)
        self.step_ns = step_duration_ns(scenario.simulation.time_step)
        self.finished = False
        self.latest_command: np.ndarray | None = None
        self._parameters_pub = announce_parameters(self, params)

        self.clock_pub = publisher(self, CLOCK)
        self.uav_pub = publisher(self, UAV_STATE)
        self.deck_pub = publisher(self, DECK_STATE)
        self.air_pub, self.winds = None, (0.0, 0.0)     # the air at the UAV, with an air section
        if scenario.air is not None and self.plant.disturbance is not None:
            self.air_pub, self.winds = publisher(self, AIR), (scenario.air.wind_over_deck,
                                                              self.plant.disturbance.mean_wind)
        # the deck as the ship measures it (a sea only): every step, the samples that arrived during it
        self.measurement = scenario.deck_measurement_model()
        self.measurement_pub = publisher(self, DECK_MEASUREMENT) if self.measurement is not None else None
        self.faults = FaultSchedule(scenario.faults, scenario.simulation.time_step)    # on the measurement
        self.scenario_pub = publisher(self, SCENARIO)
        self.scenario_pub.publish(scenario_msg(scenario))
        self.supervisor = LivelinessWatch(liveliness_lease(self, params["liveliness_lease"]), self._supervisor_lost,
                                          lambda: None)
        self.command_sub = guarded_subscription(self, COMMAND, command_problem, self._on_command,
                                                liveliness=self.supervisor)
        subscription(self, TOUCHDOWN, self._on_result)
        self.result_pub = publisher(self, TOUCHDOWN)

        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._wall = wall
        # real time too starts once the graph is connected: else its first seconds pass unanswered
        self._period = scenario.simulation.time_step / params["real_time_factor"]
        self._waited = 0
        self._start_timer = self.create_timer(START_POLL, self._try_start, clock=wall)
        self.get_logger().info(
            f"scenario {scenario.name!r}, controller {scenario.controller.kind}, "
            f"{'lock-step' if self.lock_step else 'real-time'}")

    def _try_start(self) -> None:
        """First state once the supervisor (its liveliness too) and the state's subscribers are matched; every
        WAITING_NOTE s of waiting, a log line says which of them is still missing."""
        commands, subscribers = self.command_sub.get_publisher_count(), self.uav_pub.get_subscription_count()
        alive = self.supervisor.matched()
        if not (commands >= 1 and alive and subscribers >= self.min_subscribers):
            self._waited += 1
            if self._waited % round(WAITING_NOTE / START_POLL) == 0:
                self.get_logger().info(
                    f"waiting {self._waited * START_POLL:.0f} s to start: command publishers {commands} of 1, "
                    f"supervisor liveliness {'matched' if alive else 'not matched'}, UAV-state subscribers "
                    f"{subscribers} of {self.min_subscribers}")
            return
        self._start_timer.cancel()
        self._publish_state()
        if not self.lock_step:
            self._tick_timer = self.create_timer(self._period, self._tick, clock=self._wall)

    def _supervisor_lost(self, how: str) -> None:
        """Without its supervisor the graph cannot go on: the run ends as aborted, naming it and the step. Not
        once this process was told to stop: a graph being stopped is interrupted, and its supervisor leaving
        then is the stop, not a loss (the launcher signals the sim first)."""
        if self.finished or signals.noted():
            return
        self.finished = True
        reason = missing("supervisor", lost(self.plant.step, how))
        result = run_result("aborted", reason, self.scenario.controller.kind, None, None, self.plant.time_step,
                            max(self.plant.step - 1, 0))
        header = Header(stamp=stamp(self.plant.step, self.step_ns), frame_id=self.frame)
        self.result_pub.publish(result_msg(header, result))
        self.get_logger().error(reason)

    def _publish_state(self) -> None:
        t = stamp(self.plant.step, self.step_ns)
        self.clock_pub.publish(ClockMsg(clock=t))
        self.uav_pub.publish(uav_state_msg(self.plant.step, t, self.plant.model, self.plant.uav, self.plant.applied,
                                           self.frame))
        self.deck_pub.publish(deck_state_msg(self.plant.step, t, self.plant.carrier, self.plant.deck, self.frame))
        if self.air_pub is not None:
            self.air_pub.publish(air_state_msg(self.plant.step, t, *self.winds, self.plant.gust, self.frame))
        if self.measurement_pub is not None:
            prior = self.scenario.deck_measurement.prior_history
            window = measurement_window(self.plant.step, self.plant.time_step, prior)
            self.measurement_pub.publish(deck_measurement_msg(self.plant.step, t, self.plant.deck,
                                                              self.plant.carrier.ship_speed,
                                                              faulted_samples(self.faults, self.plant.step,
                                                                              self.measurement.arrivals(*window)),
                                                              self.frame))

    def _on_command(self, msg: ControlCommand) -> None:
        command = np.array([msg.throttle, msg.elevator])
        if not self.lock_step:
            self.latest_command = command
            return
        if self.finished or msg.step != self.plant.step:
            return
        self.plant.advance(command)
        self._publish_state()

    def _tick(self) -> None:
        if self.finished:
            return
        self.plant.advance(self.latest_command if self.latest_command is not None else self.plant.applied)
        self._publish_state()

    def _on_result(self, msg) -> None:
        if not self.finished:
            self.finished = True
            self.get_logger().info(f"run ended at step {self.plant.step}: {msg.outcome_name} ({msg.reason})")


def main(args=None) -> int:
    return run_node(SimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
