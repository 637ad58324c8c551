"""sim_node: owns time. Steps the plant and publishes /clock, the UAV state and the deck state.

Lock-step mode (default): step k+1 is flown only when the supervisor's command
answering step k has arrived, so the graph is deterministic and runs as fast
as its nodes allow. Real-time mode: a wall timer steps the plant every Ts
(divided by real_time_factor) with the latest command. The run stops when the
supervisor publishes the run's result.
"""
from __future__ import annotations

import numpy as np
from acls_msgs.msg import ControlCommand
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header

from acls_graph.node.parameters import ParameterError, announce_parameters, declare_settings
from acls_graph.node.qos import publisher, subscription
from acls_graph.node.runtime import guarded_subscription, run_node, stamp, step_duration_ns
from acls_graph.spec import Setting
from acls_graph.topics import CLOCK, COMMAND, DECK_MEASUREMENT, DECK_STATE, SCENARIO, TOUCHDOWN, UAV_STATE
from acls_sim.outcome import run_result
from acls_sim.plant import Plant
from acls_sim.scenario import CONTROLLERS, ScenarioError, resolve_scenario
from acls_sim.sea_deck import measurement_window
from acls_sim.validation import command_problem

from .convert import deck_measurement_msg, deck_state_msg, result_msg, scenario_msg, uav_state_msg

SETTINGS = (
    Setting("scenario", str, "paper", doc="shipped scenario name or path of a scenario YAML file"),
    Setting("controller", str, "scenario", choices=("scenario", *CONTROLLERS),
            doc="controller to fly; 'scenario' keeps the scenario's"),
    Setting("lock_step", bool, True, doc="advance only when the command answering the last state arrived"),
    Setting("real_time_factor", float, 1.0, 0.01, 100.0, doc="speed of the real-time mode"),
    Setting("min_subscribers", int, 1, 0, 100, doc="lock-step start waits for this many UAV-state subscribers"),
    Setting("command_timeout", float, 5.0, 0.1, 3600.0, unit="s",
            doc="lock-step: wall time without the command answering a step before the run is aborted"),
)


class SimNode(Node):
    def __init__(self, **kwargs):
        super().__init__("sim_node", **kwargs)
        params = declare_settings(self, SETTINGS)
        try:
            scenario = resolve_scenario(params["scenario"])
            if params["controller"] != "scenario":
                scenario = scenario.with_controller(params["controller"])
        except ScenarioError as error:
            raise ParameterError(f"{self.get_name()}: parameter scenario: {error}") from None
        self.scenario = scenario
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
        # the deck as the ship measures it (a sea only): every step, the samples that arrived during it
        self.measurement = scenario.deck_measurement_model()
        self.measurement_pub = publisher(self, DECK_MEASUREMENT) if self.measurement is not None else None
        self.scenario_pub = publisher(self, SCENARIO)
        self.scenario_pub.publish(scenario_msg(scenario))
        self.command_sub = guarded_subscription(self, COMMAND, command_problem, self._on_command)
        subscription(self, TOUCHDOWN, self._on_result)
        self.result_pub = publisher(self, TOUCHDOWN)
        self.command_timeout = params["command_timeout"]
        self.last_published: float | None = None

        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._wall = wall
        if self.lock_step:
            self._start_timer = self.create_timer(0.005, self._try_start, clock=wall)
            self.create_timer(min(0.1, self.command_timeout / 2), self._check_command_timeout, clock=wall)
        else:
            period = scenario.simulation.time_step / params["real_time_factor"]
            self._publish_state()
            self._tick_timer = self.create_timer(period, self._tick, clock=wall)
        self.get_logger().info(
            f"scenario {scenario.name!r}, controller {scenario.controller.kind}, "
            f"{'lock-step' if self.lock_step else 'real-time'}")

    def _try_start(self) -> None:
        """First state once the supervisor and the state's subscribers are matched (discovery waited for)."""
        if (self.command_sub.get_publisher_count() >= 1
                and self.uav_pub.get_subscription_count() >= self.min_subscribers):
            self._start_timer.cancel()
            self._publish_state()

    def _check_command_timeout(self) -> None:
        """A lock-step graph that stopped answering (the supervisor is gone) ends with an aborted result.

        Counted from the first answered step on: the answer to step 0 waits for every process to have
        connected (the supervisor's own start-up grace covers a controller that never comes).
        """
        if self.finished or self.last_published is None or self.plant.step == 0:
            return
        waited = self._wall.now().nanoseconds * 1e-9 - self.last_published
        if waited < self.command_timeout:
            return
        reason = (f"no command answering step {self.plant.step} within {self.command_timeout:g} s wall "
                  "(is the supervisor running?)")
        result = run_result("aborted", reason, self.scenario.controller.kind, None, None, self.plant.time_step,
                            max(self.plant.step - 1, 0))
        header = Header(stamp=stamp(self.plant.step, self.step_ns), frame_id="world")
        self.result_pub.publish(result_msg(header, result))
        self.get_logger().error(reason)
        self.finished = True

    def _publish_state(self) -> None:
        self.last_published = self._wall.now().nanoseconds * 1e-9
        t = stamp(self.plant.step, self.step_ns)
        self.clock_pub.publish(ClockMsg(clock=t))
        self.uav_pub.publish(uav_state_msg(self.plant.step, t, self.plant.model, self.plant.uav, self.plant.applied))
        self.deck_pub.publish(deck_state_msg(self.plant.step, t, self.plant.carrier, self.plant.deck))
        if self.measurement_pub is not None:
            prior = self.scenario.deck_measurement.prior_history
            window = measurement_window(self.plant.step, self.plant.time_step, prior)
            self.measurement_pub.publish(deck_measurement_msg(self.plant.step, t, self.plant.deck,
                                                              self.plant.carrier.ship_speed,
                                                              self.measurement.arrivals(*window)))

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
