"""supervisor_node: picks the command on time to go, forwards it to the sim, publishes its status and the result.

For step k it waits for the UAV and deck states, the guidance, the LQTI
command and, when `RunSupervisor.expects_mpc`, the MPC diagnostics (and the
MPC command when solved). The core (`acls_control.supervisor.RunSupervisor`,
the runner's too) says whether the run ended between k-1 and k and decides;
once the run has ended the node declares the result and stops answering.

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

from acls_msgs.msg import SupervisorStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future

from acls_control.configuration import supervisor_config
from acls_control.supervisor import Mode, RunSupervisor, StepInputs
from acls_graph.node.parameters import announce_parameters, declare_settings
from acls_graph.node.qos import publisher
from acls_graph.node.runtime import guarded_subscription, run_node, stamp_of_time, subscribe_once
from acls_graph.spec import Setting
from acls_graph.topics import (
    COMMAND,
    DECK_PREDICTION,
    DECK_STATE,
    GUIDANCE,
    LQTI_COMMAND,
    MPC_COMMAND,
    MPC_DIAGNOSTICS,
    SCENARIO,
    SUPERVISOR_STATUS,
    TOUCHDOWN,
    UAV_STATE,
)
from acls_sim.nodes.convert import result_msg, scenario_from_msg, uav_from_msg
from acls_sim.outcome import RunResult
from acls_sim.validation import (
    command_problem,
    deck_prediction_problem,
    deck_state_problem,
    guidance_problem,
    uav_state_problem,
)

from .convert import command_from_msg, command_msg, status_msg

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
        self.run: RunSupervisor | None = None
        self.pending: dict[int, dict] = {}
        self.next_step = 0
        self.silent: set[str] = set()        # senders that missed an answer and have not spoken since
        self.waiting_since: float | None = None
        self.result = None                   # the TouchdownResult message once the run has ended
        self.finished = Future()    # done with the result: lets an executor spin until the run ends
        self.command_pub = publisher(self, COMMAND)
        self.status_pub = publisher(self, SUPERVISOR_STATUS)
        self.result_pub = publisher(self, TOUCHDOWN)
        for name, topic, check in (
                ("uav", UAV_STATE, uav_state_problem), ("deck", DECK_STATE, deck_state_problem),
                ("guidance", GUIDANCE, guidance_problem), ("lqti", LQTI_COMMAND, command_problem),
                ("mpc", MPC_COMMAND, command_problem), ("diagnostics", MPC_DIAGNOSTICS, lambda m: None)):
            guarded_subscription(self, topic, check, lambda m, n=name: self._add(n, m))
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(min(0.05, self.answer_timeout / 2), self._check_timeout, clock=self._wall)
        subscribe_once(self, SCENARIO, lambda m: self._configure(scenario_from_msg(m)))

    def _configure(self, scenario) -> None:
        self.time_step = scenario.simulation.time_step
        self.run = RunSupervisor(supervisor_config(scenario), self.time_step, scenario.simulation.max_time)
        self.predicted = scenario.controller.deck == "predicted"
        if self.predicted:          # the final phase waits for a converged deck prediction
            guarded_subscription(self, DECK_PREDICTION, deck_prediction_problem, lambda m: self._add("prediction", m))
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
        missing = {n for n in ("guidance", "lqti", *(("prediction",) if self.predicted else ())) if n not in msgs}
        guidance = msgs.get("guidance")
        if guidance is not None and self.run.expects_mpc(guidance.time_to_go):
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
        while self.run is not None and self.result is None:
            msgs = self.pending.get(self.next_step)
            if msgs is None or not {"uav", "deck"} <= msgs.keys():
                return
            step = self.next_step
            uav, deck = msgs["uav"], msgs["deck"]
            ended = self.run.observe(step, (uav.x, uav.altitude), (deck.x, deck.heave))
            if ended is not None:
                self._declare(uav.header, step, ended)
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
        guidance, lqti, mpc, diagnostics = (msgs.get(n) for n in ("guidance", "lqti", "mpc", "diagnostics"))
        prediction = msgs.get("prediction")
        deck_unknown = ("" if not self.predicted else "no deck prediction" if prediction is None
                        else "" if prediction.converged else prediction.status)
        mpc_command = mpc if diagnostics is not None and diagnostics.solved else None
        decision = self.run.decide(StepInputs(
            step, step * self.time_step, None if guidance is None else guidance.time_to_go,
            None if guidance is None else guidance.deviation, None if lqti is None else command_from_msg(lqti),
            None if mpc_command is None else command_from_msg(mpc_command), uav_from_msg(uav).perturbation,
            deck_unknown))
        if isinstance(decision, RunResult):
            self._declare(uav.header, step, decision)
            return
        time_to_go = float("nan") if guidance is None else guidance.time_to_go
        self.command_pub.publish(command_msg(uav.header, step, decision.command, decision.controller))
        self.status_pub.publish(status_msg(uav.header, step, decision, time_to_go))
        self.next_step = step + 1

    def _declare(self, state_header, step: int, result: RunResult) -> None:
        """Publish the final status (answering the state of `step`) and the run's result; nothing after it.

        The result is stamped at the touchdown instant, or else at the state that ended the run.
        """
        mode = {"touchdown": Mode.TOUCHDOWN, "wave_off": Mode.WAVE_OFF}.get(result.outcome, self.run.mode)
        status = SupervisorStatus(header=state_header, step=step, mode=int(mode), mode_name=result.outcome,
                                  reason=result.reason, transition_step=step,
                                  fallback_count=self.run.supervisor.fallback_count, active_controller="none",
                                  time_to_go=float("nan"))
        stamp = stamp_of_time(self.run.touchdown.time) if self.run.touchdown is not None else state_header.stamp
        self.result = result_msg(type(state_header)(stamp=stamp, frame_id="world"), result)
        self.status_pub.publish(status)
        self.result_pub.publish(self.result)
        self.finished.set_result(self.result)
        self.get_logger().info(f"{result.outcome}: {result.reason}")


def main(args=None) -> int:
    return run_node(SupervisorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
