"""supervisor_node: picks the command on time to go, forwards it to the sim, publishes its status and the result.

For step k it waits for the UAV and deck states, the guidance, the LQTI
command and, in the final phase of an "lqti+mpc" run, the MPC diagnostics
(and the MPC command when solved). Before deciding step k it looks for a
touchdown between k-1 and k; once found it declares the result and stops
answering, which ends the run.

Faults: a message that is not finite or out of range is rejected. An answer
that has not come `answer_timeout` wall seconds after the step's states (in
lock-step, sim time stands still while the graph waits, so only a wall
timeout can tell a dead node; a sender not heard from yet gets the longer
`startup_timeout`) is taken as missing and its sender as silent:
later steps do not wait for it until it speaks again. The supervisor core
then holds trim and, once no valid command has come for
stale_wave_off_time of sim time (stamps, not wall time), waves off.
"""
from __future__ import annotations

from acls_msgs.msg import (ControlCommand, DeckState, GlideSlopeGuidance, MpcDiagnostics, SupervisorStatus,
                           TouchdownResult, UavState)
from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future

from acls_control.configuration import supervisor_config
from acls_control.supervisor import Mode, StepInputs, Supervisor, detect_touchdown, in_final_phase
from acls_sim.nodes.convert import uav_from_msg
from acls_sim.nodes.graph import (COMMAND, DECK_STATE, GUIDANCE, LQTI_COMMAND, MPC_COMMAND, MPC_DIAGNOSTICS,
                                  SUPERVISOR_STATUS, TOUCHDOWN, UAV_STATE)
from acls_sim.nodes.parameters import announce_parameters, declare_settings
from acls_sim.nodes.runtime import guarded, run_node, subscribe_scenario
from acls_sim.spec import Setting
from acls_sim.validation import command_problem, deck_state_problem, guidance_problem, uav_state_problem

from .convert import command_from_msg, command_msg, result_msg, status_msg

SETTINGS = (
    Setting("answer_timeout", float, 0.5, 0.01, 60.0, unit="s",
            doc="wall time to wait for a step's answers before taking them as missing"),
    Setting("startup_timeout", float, 3.0, 0.01, 600.0, unit="s",
            doc="the same for a sender not heard from yet (its process may still be connecting)"),
)


class SupervisorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("supervisor_node", **kwargs)
        params = declare_settings(self, SETTINGS)
        self.answer_timeout = params["answer_timeout"]
        self.startup_timeout = params["startup_timeout"]
        self.heard: set[str] = set()          # senders heard from at least once
        self._parameters_pub = announce_parameters(self, params)
        self.supervisor: Supervisor | None = None
        self.pending: dict[int, dict] = {}
        self.next_step = 0
        self.silent: set[str] = set()        # senders that missed an answer and have not spoken since
        self.waiting_since: float | None = None
        self.previous: tuple[UavState, DeckState] | None = None
        self.switch_step: int | None = None
        self.result: TouchdownResult | None = None
        self.finished = Future()    # done with the result: lets an executor spin until the run ends
        self.command_pub = self.create_publisher(ControlCommand, COMMAND.name, COMMAND.qos)
        self.status_pub = self.create_publisher(SupervisorStatus, SUPERVISOR_STATUS.name, SUPERVISOR_STATUS.qos)
        self.result_pub = self.create_publisher(TouchdownResult, TOUCHDOWN.name, TOUCHDOWN.qos)
        for name, msg_type, topic, check in (
                ("uav", UavState, UAV_STATE, uav_state_problem), ("deck", DeckState, DECK_STATE, deck_state_problem),
                ("guidance", GlideSlopeGuidance, GUIDANCE, guidance_problem),
                ("lqti", ControlCommand, LQTI_COMMAND, command_problem),
                ("mpc", ControlCommand, MPC_COMMAND, command_problem),
                ("diagnostics", MpcDiagnostics, MPC_DIAGNOSTICS, lambda m: None)):
            self.create_subscription(msg_type, topic.name, guarded(self, check, lambda m, n=name: self._add(n, m),
                                                                   topic.name), topic.qos)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(min(0.05, self.answer_timeout / 2), self._check_timeout, clock=self._wall)
        subscribe_scenario(self, self._configure)

    def _configure(self, scenario) -> None:
        self.scenario = scenario
        self.config = supervisor_config(scenario)
        self.time_step = scenario.simulation.time_step
        self.supervisor = Supervisor(self.config)
        self.max_steps = int(round(scenario.simulation.max_time / self.time_step))
        self._advance()

    def _add(self, name: str, msg) -> None:
        sender = "mpc" if name == "diagnostics" else name
        self.silent.discard(sender)
        self.heard.add(sender)
        if self.result is None and msg.step >= self.next_step:
            self.pending.setdefault(msg.step, {})[name] = msg
            self._advance()

    def _missing(self, msgs: dict) -> set[str]:
        """The answers step k still lacks ('mpc' stands for diagnostics plus, when solved, the command)."""
        missing = {n for n in ("guidance", "lqti") if n not in msgs}
        guidance = msgs.get("guidance")
        if (guidance is not None and self.config.uses_mpc and in_final_phase(guidance.time_to_go, self.config)
                and self.supervisor.mode is not Mode.WAVE_OFF):
            diagnostics = msgs.get("diagnostics")
            if diagnostics is None or (diagnostics.solved and "mpc" not in msgs):
                missing.add("mpc")
        return missing

    def _check_timeout(self) -> None:
        if self.waiting_since is None:
            return
        msgs = self.pending.get(self.next_step, {})
        # A sender never heard from may still be connecting: it gets the longer start-up grace.
        limit = (self.answer_timeout if self._missing(msgs) <= self.heard else self.startup_timeout)
        if self._wall.now().nanoseconds * 1e-9 - self.waiting_since >= limit:
            self._advance(give_up=True)

    def _advance(self, give_up: bool = False) -> None:
        while self.supervisor is not None and self.result is None:
            msgs = self.pending.get(self.next_step)
            if msgs is None or not {"uav", "deck"} <= msgs.keys():
                return
            step = self.next_step
            uav, deck = msgs["uav"], msgs["deck"]
            if self.previous is not None and self._ended(step, uav, deck):
                return
            missing = self._missing(msgs) - self.silent
            newer = any(s > step and {"uav", "deck"} <= m.keys() for s, m in self.pending.items())
            if missing and not (give_up or newer):
                if self.waiting_since is None:
                    self.waiting_since = self._wall.now().nanoseconds * 1e-9
                return
            if missing:
                self.silent |= missing
                self.get_logger().warning(f"step {step}: no answer from {', '.join(sorted(missing))}")
            give_up = False
            self.waiting_since = None
            self._decide(step, self.pending.pop(step))

    def _decide(self, step: int, msgs: dict) -> None:
        uav = msgs["uav"]
        self.previous = (uav, msgs["deck"])
        guidance, lqti, mpc, diagnostics = (msgs.get(n) for n in ("guidance", "lqti", "mpc", "diagnostics"))
        mpc_command = mpc if diagnostics is not None and diagnostics.solved else None
        decision = self.supervisor.decide(StepInputs(
            step, step * self.time_step, None if guidance is None else guidance.time_to_go,
            None if guidance is None else guidance.deviation, None if lqti is None else command_from_msg(lqti),
            None if mpc_command is None else command_from_msg(mpc_command), uav_from_msg(uav).perturbation))
        if decision.mode is Mode.FINAL and self.switch_step is None:
            self.switch_step = decision.transition_step
        time_to_go = float("nan") if guidance is None else guidance.time_to_go
        if self.supervisor.ended:
            self._declare(uav.header, step, "wave_off", self.supervisor.reason, None, uav.header.stamp,
                          Mode.WAVE_OFF)
            return
        self.command_pub.publish(command_msg(uav.header, step, decision.command, decision.controller))
        self.status_pub.publish(status_msg(uav.header, step, decision, time_to_go))
        self.next_step = step + 1

    def _ended(self, step: int, uav: UavState, deck: DeckState) -> bool:
        """Touchdown (or, waving off, the pass over the deck) between the previous step and this one, or the
        time limit: declare the result."""
        prev_uav, prev_deck = self.previous
        touchdown = detect_touchdown(step - 1, self.time_step, (prev_uav.x, prev_uav.altitude),
                                     (prev_deck.x, prev_deck.heave), (uav.x, uav.altitude), (deck.x, deck.heave))
        if touchdown is not None:
            ns = int(round(touchdown.time * 1e9))
            stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
            if self.supervisor.mode is Mode.WAVE_OFF:
                self._declare(uav.header, step, "wave_off", self.supervisor.reason + "; passed over the deck",
                              touchdown, stamp, Mode.WAVE_OFF)
            else:
                self.supervisor.touchdown(step)
                self._declare(uav.header, step, "touchdown", "UAV reached the touchdown point", touchdown, stamp,
                              Mode.TOUCHDOWN)
            return True
        if step >= self.max_steps:
            self._declare(uav.header, step, "aborted",
                          f"no touchdown within max_time {self.scenario.simulation.max_time:g} s", None,
                          uav.header.stamp, self.supervisor.mode)
            return True
        return False

    def _declare(self, state_header, step: int, outcome: str, reason: str, touchdown, stamp, mode: Mode) -> None:
        """Publish the final status (answering the state of `step`) and the run's result; nothing after it.

        The result's step is the last step that was given a command (step - 1).
        """
        status = SupervisorStatus(header=state_header, step=step, mode=int(mode), mode_name=outcome, reason=reason,
                                  transition_step=step, fallback_count=self.supervisor.fallback_count,
                                  active_controller="none", time_to_go=float("nan"))
        header = type(state_header)(stamp=stamp, frame_id="world")
        self.result = result_msg(header, outcome, reason, self.config.controller, touchdown, self.switch_step,
                                 self.time_step, step - 1)
        self.status_pub.publish(status)
        self.result_pub.publish(self.result)
        self.finished.set_result(self.result)
        self.get_logger().info(f"{outcome}: {reason}")


def main(args=None) -> int:
    return run_node(SupervisorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
