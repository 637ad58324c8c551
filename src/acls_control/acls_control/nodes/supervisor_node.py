"""supervisor_node: picks the command on time to go, forwards it to the sim, publishes its status and the result.

For step k it waits for the UAV and deck states and the answers to them: the
guidance, the LQTI command, the deck prediction (predicted deck only) and,
when `RunSupervisor.expects_mpc`, the MPC diagnostics (and the MPC command
when solved). The core (`acls_control.supervisor.RunSupervisor`, the runner's
too) says whether the run ended between k-1 and k and decides; once the run
has ended the node declares the result and stops answering.

Lock-step (the default) times nothing on the wall clock: the node waits for
every answer it expects from a live sender, however late (sim time stands
still meanwhile, so a slow, paused or debugged node changes nothing). A sender
is lost only when DDS says it is gone (`acls_graph.node.qos.LivelinessWatch`:
no liveliness assertion for `liveliness_lease` wall seconds, or it left the
graph). From the step being waited for when the loss is seen, its answers
count as missing, with the cause "lost (liveliness lapsed at step k)" (logged
with that step), and so do those of the senders that need its answers (the
LQTI and the MPC the guidance's; guidance and MPC the prediction's). A lost
sender whose liveliness comes back rejoins from the step after the one then
waited for. An answer that fails its check is missing too ("rejected (...)").
Real time (`lock_step` false): late is late: an answer not in when the next
step's states are, or `real_time_answer_timeout` wall seconds after its own
step's states, is missing ("late (...)").
A sender silent at a step by the scenario's injected faults (`acls_sim.faults`) is not waited for either,
and neither are the senders that need its answer: "mpc silent (injected)".

The core then falls back (an MPC step missing or not solved: the LQTI flies
it), holds trim, and once no valid command has come for stale_wave_off_time
of sim time (stamps, not wall time) waves off, naming the sender and cause.
"""
from __future__ import annotations

from dataclasses import dataclass

from acls_msgs.msg import SupervisorStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future

from acls_control.configuration import supervisor_config
from acls_control.supervisor import Mode, RunSupervisor, StepInputs
from acls_graph.causes import injected, late, lost, missing, not_solved, rejected, without
from acls_graph.node.parameters import (
    LIVELINESS_LEASE,
    LOCK_STEP,
    announce_parameters,
    declare_settings,
    liveliness_lease,
)
from acls_graph.node.qos import LivelinessWatch, publisher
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
from acls_sim.faults import FaultSchedule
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
    LOCK_STEP,
    LIVELINESS_LEASE,
    Setting("real_time_answer_timeout", float, 0.1, 0.001, 60.0, unit="s",
            doc="real time only: wall time after a step's states within which its answers must come (one not in "
                "by then, or when the next step's states are, is missing); lock-step waits for live nodes instead"),
)
SENDER = {"diagnostics": "mpc"}                # input name -> the node that sends it (else the same name)
ANSWERS = {"mpc": ("diagnostics", "mpc")}      # sender -> its input names (else its own name)
STALL_LOG = 5.0     # s of wall time between "still waiting" log lines in lock-step (a log only, never a decision)


@dataclass
class Loss:
    """A sender lost from `step` on (its answers count as missing), until it rejoins at `until`."""

    step: int
    cause: str
    until: int | None = None

    def covers(self, step: int) -> bool:
        return self.step <= step and (self.until is None or step < self.until)


@dataclass(frozen=True)
class Rejected:
    """An answer that failed its check: it came (nothing more will), but it is not used."""

    problem: str


class SupervisorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("supervisor_node", **kwargs)
        params = declare_settings(self, SETTINGS)
        self.lock_step = params["lock_step"]
        self.answer_timeout = params["real_time_answer_timeout"]
        self.lease = liveliness_lease(self, params["liveliness_lease"])
        self._parameters_pub = announce_parameters(self, params)
        self.run: RunSupervisor | None = None
        self.predicted = False
        self.inputs: dict[str, tuple[str, ...]] = {"lqti": ("guidance",), "mpc": ("guidance",)}
        self.faults = FaultSchedule((), 1.0)     # the scenario's injected faults: a silent sender is not waited for
        self.pending: dict[int, dict] = {}
        self.next_step = 0
        self.observed = -1                   # the last step whose states the core has observed
        self.losses: dict[str, Loss] = {}    # sender -> its latest loss
        self.waiting_since: float | None = None
        self._stall_logs = 0                 # "still waiting" lines logged for the step waited for
        self.result = None                   # the TouchdownResult message once the run has ended
        self.finished = Future()    # done with the result: lets an executor spin until the run ends
        self.command_pub = publisher(self, COMMAND)
        self.status_pub = publisher(self, SUPERVISOR_STATUS)
        self.result_pub = publisher(self, TOUCHDOWN)
        for name, topic, check in (
                ("uav", UAV_STATE, uav_state_problem), ("deck", DECK_STATE, deck_state_problem),
                ("guidance", GUIDANCE, guidance_problem), ("lqti", LQTI_COMMAND, command_problem),
                ("mpc", MPC_COMMAND, command_problem), ("diagnostics", MPC_DIAGNOSTICS, lambda m: None)):
            self._subscribe(name, topic, check, answer=name not in ("uav", "deck"),
                            judged=name in ("guidance", "lqti", "diagnostics"))
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        if self.lock_step:
            self.create_timer(1.0, self._log_stall, clock=self._wall)
        else:
            self.create_timer(min(0.05, self.answer_timeout / 2), self._check_timeout, clock=self._wall)
        subscribe_once(self, SCENARIO, lambda m: self._configure(scenario_from_msg(m)))

    def _subscribe(self, name: str, topic, check, answer: bool = True, judged: bool = False) -> None:
        """A rejected answer is kept as such (the step does not wait for it); a sender is judged by one topic."""
        sender = SENDER.get(name, name)
        watch = (LivelinessWatch(self.lease, lambda how: self._lost(sender, how), lambda: self._back(sender))
                 if judged else None)
        on_rejected = (lambda m, problem: self._add(name, m, Rejected(problem))) if answer else None
        guarded_subscription(self, topic, check, lambda m: self._add(name, m), on_rejected=on_rejected,
                             liveliness=watch)

    def _configure(self, scenario) -> None:
        self.time_step = scenario.simulation.time_step
        self.run = RunSupervisor(supervisor_config(scenario), self.time_step, scenario.simulation.max_time)
        self.predicted = scenario.controller.deck == "predicted"
        self.faults = FaultSchedule(scenario.faults, self.time_step)
        if self.predicted:          # the final phase waits for a converged deck prediction
            self.inputs = {"guidance": ("prediction",), "lqti": ("guidance",), "mpc": ("guidance", "prediction")}
            self._subscribe("prediction", DECK_PREDICTION, deck_prediction_problem, judged=True)
        self._advance()

    # ------------------------------------------------------------------ what has come, what is lost

    def _add(self, name: str, msg, value=None) -> None:
        loss = self.losses.get(SENDER.get(name, name))
        if self.result is None and msg.step >= self.next_step and not (loss and loss.covers(msg.step)):
            self.pending.setdefault(msg.step, {})[name] = msg if value is None else value
            self._advance()

    def _lost(self, sender: str, how: str) -> None:
        if self.result is not None:
            return
        step = self.next_step
        self.losses[sender] = Loss(step, lost(step, how))
        self.get_logger().warning(f"{missing(sender, self.losses[sender].cause)}: its answers count as missing "
                                  f"from step {step}")
        self._advance()

    def _back(self, sender: str) -> None:
        loss = self.losses.get(sender)
        if self.result is not None or loss is None:
            return
        loss.until = self.next_step + 1
        self.get_logger().warning(f"{sender} back (liveliness regained while step {self.next_step} was waited "
                                  f"for): expected again from step {loss.until}")

    def _cause(self, sender: str, step: int, msgs: dict) -> str | None:
        """Why the sender's answer to the step is (or will be) unusable: lost, rejected, or an input missing."""
        loss = self.losses.get(sender)
        if loss is not None and loss.covers(step):
            return loss.cause
        if "silent" in self.faults.kinds(sender, step):
            return injected("silent")
        for name in ANSWERS.get(sender, (sender,)):
            if isinstance(msgs.get(name), Rejected):
                return rejected(msgs[name].problem)
        for source in self.inputs.get(sender, ()):
            cause = self._cause(source, step, msgs)
            if cause is not None:
                return without(source, cause)
        return None

    def _has(self, sender: str, msgs: dict) -> bool:
        if sender != "mpc":
            return sender in msgs
        diagnostics = msgs.get("diagnostics")     # 'mpc': diagnostics plus, when solved, the command
        return diagnostics is not None and (not diagnostics.solved or "mpc" in msgs)

    def _awaited(self, step: int, msgs: dict) -> set[str]:
        """The answers step k still waits for: expected, from a sender not lost, and not in yet."""
        senders = ["guidance", "lqti", *(("prediction",) if self.predicted else ())]
        guidance = msgs.get("guidance")
        if guidance is not None and not isinstance(guidance, Rejected) and self.run.expects_mpc(guidance.time_to_go):
            senders.append("mpc")
        return {s for s in senders if not self._has(s, msgs) and self._cause(s, step, msgs) is None}

    # ------------------------------------------------------------------ deciding a step

    def _now(self) -> float:
        return self._wall.now().nanoseconds * 1e-9

    def _check_timeout(self) -> None:
        if self.waiting_since is not None and self._now() - self.waiting_since >= self.answer_timeout:
            self._advance(give_up=True)

    def _log_stall(self) -> None:
        waited = 0.0 if self.waiting_since is None else self._now() - self.waiting_since
        if waited < STALL_LOG:
            self._stall_logs = 0
        elif self.run is not None and self.result is None and waited >= STALL_LOG * (self._stall_logs + 1):
            self._stall_logs = int(waited // STALL_LOG)
            msgs = self.pending.get(self.next_step, {})
            self.get_logger().info(
                f"step {self.next_step}: waiting {waited:.0f} s for "
                f"{', '.join(sorted(self._awaited(self.next_step, msgs))) or 'the states'} (lock-step waits for "
                f"live nodes; one is lost only when its liveliness lapses, lease "
                + ("unlimited" if self.lease is None else f"{self.lease:g} s") + ")")

    def _advance(self, give_up: bool = False) -> None:
        while self.run is not None and self.result is None:
            msgs = self.pending.get(self.next_step)
            if msgs is None or not {"uav", "deck"} <= msgs.keys():
                return
            step = self.next_step
            uav, deck = msgs["uav"], msgs["deck"]
            if self.observed < step:
                self.observed = step
                ended = self.run.observe(step, (uav.x, uav.altitude), (deck.x, deck.heave))
                if ended is not None:
                    self._declare(uav.header, step, ended)
                    return
            awaited = self._awaited(step, msgs)
            if awaited:
                newer = not self.lock_step and any(s > step and {"uav", "deck"} <= m.keys()
                                                   for s, m in self.pending.items())
                if self.lock_step or not (give_up or newer):
                    if self.waiting_since is None:
                        self.waiting_since = self._now()
                    return
            give_up = False
            self.waiting_since = None
            self._decide(step, self.pending.pop(step), awaited)

    def _decide(self, step: int, msgs: dict, late_answers: set[str]) -> None:
        causes = {}
        for sender in ("prediction", "guidance", "lqti", "mpc"):
            cause = self._cause(sender, step, msgs)
            if cause is None and sender in late_answers:
                cause = late(self.answer_timeout)
            if cause is not None:
                causes[sender] = cause

        def usable(name):
            return None if SENDER.get(name, name) in causes else msgs.get(name)

        uav = msgs["uav"]
        guidance, lqti, mpc, diagnostics, prediction = map(usable, ("guidance", "lqti", "mpc", "diagnostics",
                                                                    "prediction"))
        if diagnostics is not None and not diagnostics.solved:
            causes["mpc"] = not_solved(diagnostics.solver_status_text)
        deck_unknown = ("" if not self.predicted
                        else missing("prediction", causes.get("prediction")) if prediction is None
                        else "" if prediction.converged else prediction.status)
        mpc_command = mpc if diagnostics is not None and diagnostics.solved else None
        decision = self.run.decide(StepInputs(
            step, step * self.time_step, None if guidance is None else guidance.time_to_go,
            None if guidance is None else guidance.deviation, None if lqti is None else command_from_msg(lqti),
            None if mpc_command is None else command_from_msg(mpc_command), uav_from_msg(uav).perturbation,
            deck_unknown=deck_unknown, causes=causes))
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
