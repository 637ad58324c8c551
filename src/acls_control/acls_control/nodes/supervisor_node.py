"""supervisor_node: picks the command on time to go, forwards it to the sim, publishes its status and the result.

For step k it waits for the UAV and deck states, the guidance, the LQTI
command and, in the final phase of an "lqti+mpc" run, the MPC diagnostics
(and the MPC command when solved). Before deciding step k it looks for a
touchdown between k-1 and k; once found it declares the result and stops
answering, which ends the run.
"""
from __future__ import annotations

from acls_msgs.msg import (ControlCommand, DeckState, GlideSlopeGuidance, MpcDiagnostics, SupervisorStatus,
                           TouchdownResult, UavState)
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.task import Future

from acls_control.configuration import supervisor_config
from acls_control.supervisor import Mode, Supervisor, detect_touchdown, in_final_phase
from acls_sim.nodes.graph import (COMMAND, DECK_STATE, GUIDANCE, LQTI_COMMAND, MPC_COMMAND, MPC_DIAGNOSTICS,
                                  SUPERVISOR_STATUS, TOUCHDOWN, UAV_STATE)
from acls_sim.nodes.parameters import announce_parameters, declare_settings
from acls_sim.nodes.runtime import run_node, subscribe_scenario

from .convert import command_from_msg, command_msg, result_msg, status_msg

SETTINGS = ()


class SupervisorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("supervisor_node", **kwargs)
        self._parameters_pub = announce_parameters(self, declare_settings(self, SETTINGS))
        self.supervisor: Supervisor | None = None
        self.pending: dict[int, dict] = {}
        self.next_step = 0
        self.previous: tuple[UavState, DeckState] | None = None
        self.switch_step: int | None = None
        self.result: TouchdownResult | None = None
        self.finished = Future()    # done with the result: lets an executor spin until the run ends
        self.command_pub = self.create_publisher(ControlCommand, COMMAND.name, COMMAND.qos)
        self.status_pub = self.create_publisher(SupervisorStatus, SUPERVISOR_STATUS.name, SUPERVISOR_STATUS.qos)
        self.result_pub = self.create_publisher(TouchdownResult, TOUCHDOWN.name, TOUCHDOWN.qos)
        for name, msg_type, topic in (("uav", UavState, UAV_STATE), ("deck", DeckState, DECK_STATE),
                                      ("guidance", GlideSlopeGuidance, GUIDANCE),
                                      ("lqti", ControlCommand, LQTI_COMMAND), ("mpc", ControlCommand, MPC_COMMAND),
                                      ("diagnostics", MpcDiagnostics, MPC_DIAGNOSTICS)):
            self.create_subscription(msg_type, topic.name, lambda m, n=name: self._add(n, m), topic.qos)
        subscribe_scenario(self, self._configure)

    def _configure(self, scenario) -> None:
        self.scenario = scenario
        self.config = supervisor_config(scenario)
        self.supervisor = Supervisor(self.config)
        self.time_step = scenario.simulation.time_step
        self.max_steps = int(round(scenario.simulation.max_time / self.time_step))
        self._advance()

    def _add(self, name: str, msg) -> None:
        if self.result is None and msg.step >= self.next_step:
            self.pending.setdefault(msg.step, {})[name] = msg
            self._advance()

    def _ready(self, msgs: dict) -> bool:
        if not {"uav", "deck", "guidance", "lqti"} <= msgs.keys():
            return False
        if self.config.uses_mpc and in_final_phase(msgs["guidance"].time_to_go, self.config):
            diagnostics = msgs.get("diagnostics")
            return diagnostics is not None and (not diagnostics.solved or "mpc" in msgs)
        return True

    def _advance(self) -> None:
        while self.supervisor is not None and self.result is None:
            msgs = self.pending.get(self.next_step)
            if msgs is None or not {"uav", "deck"} <= msgs.keys():
                return
            step = self.next_step
            uav, deck = msgs["uav"], msgs["deck"]
            if self.previous is not None and self._ended(step, uav, deck):
                return
            if not self._ready(msgs):
                return
            del self.pending[step]
            self.previous = (uav, deck)
            guidance = msgs["guidance"]
            mpc = msgs.get("mpc")
            decision = self.supervisor.decide(step, guidance.time_to_go, command_from_msg(msgs["lqti"]),
                                              None if mpc is None else command_from_msg(mpc))
            if decision.mode is Mode.FINAL and self.switch_step is None:
                self.switch_step = decision.transition_step
            self.command_pub.publish(command_msg(uav.header, step, decision.command, decision.controller))
            self.status_pub.publish(status_msg(uav.header, step, decision, guidance.time_to_go))
            self.next_step = step + 1

    def _ended(self, step: int, uav: UavState, deck: DeckState) -> bool:
        """Touchdown between the previous step and this one, or the time limit: declare the result."""
        prev_uav, prev_deck = self.previous
        touchdown = detect_touchdown(step - 1, self.time_step, (prev_uav.x, prev_uav.altitude),
                                     (prev_deck.x, prev_deck.heave), (uav.x, uav.altitude), (deck.x, deck.heave))
        if touchdown is not None:
            self.supervisor.touchdown(step)
            outcome, reason = "touchdown", "UAV reached the touchdown point"
            ns = int(round(touchdown.time * 1e9))
            result_stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        elif step >= self.max_steps:
            outcome, reason = "aborted", f"no touchdown within max_time {self.scenario.simulation.max_time:g} s"
            result_stamp = uav.header.stamp
        else:
            return False
        mode = Mode.TOUCHDOWN if touchdown else self.supervisor.mode
        status = SupervisorStatus(header=uav.header, step=step, mode=int(mode),
                                  mode_name="touchdown" if touchdown else "aborted", reason=reason,
                                  transition_step=step, fallback_count=self.supervisor.fallback_count,
                                  active_controller="none")
        self.status_pub.publish(status)
        header = type(uav.header)(stamp=result_stamp, frame_id="world")
        self.result = result_msg(header, outcome, reason, self.config.controller, touchdown, self.switch_step,
                                 self.time_step, step - 1)
        self.result_pub.publish(self.result)
        self.finished.set_result(self.result)
        self.get_logger().info(f"{outcome}: {reason}")
        return True


def main(args=None) -> int:
    return run_node(SupervisorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
