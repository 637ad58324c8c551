"""The supervisor node's waiting: which answers step k waits for, which count as missing and why, and when to decide.

For step k the supervisor needs the UAV and deck states and the answers to them:
the guidance, the approach kind's command, the deck prediction (predicted deck
only) and, when `RunSupervisor.expects_final`, the final kind's answer (for the
MPC: its diagnostics, and its command when solved). Which kinds those are, their
answers and whose answers each needs are the registry's
(`acls_graph.controllers`). `StepAnswers` is fed what arrives (`add`), the senders DDS declares
gone (`lose`) or back (`back`), and the wall clock's ticks (`give_up_late`,
`stall`); it asks the `RunSupervisor` (the runner's too) whether the run ended
between k-1 and k and for the decision, and returns what happened as events
(`Lost`, `Back`, `Decided`, `Ended`) for the node to log and publish. Plain
values in and out: the node converts the messages (`UavAnswer`, `Guidance`, a
command array, ...) and reads the wall clock it is given.

Lock-step (the default) times nothing on the wall clock: a step waits for every
answer it expects from a live sender, however late (sim time stands still
meanwhile, so a slow, paused or debugged node changes nothing). A sender is lost
only when DDS says it is gone (the node's liveliness watch). From the step being
waited for when the loss is seen, its answers count as missing, with the cause
"lost (liveliness lapsed at step k)", and so do those of the senders that need
its answers (`acls_graph.controllers.step_inputs`: the LQTI and the MPC the
guidance's; guidance and MPC the prediction's; worded by `cause_of`, the
runner's too). A lost sender whose liveliness comes back rejoins from the step
after the one then waited for. An answer that fails its check is missing too
("rejected (...)"). Real time (`lock_step` false): late is late: an answer not in
when the next step's states are, or `answer_timeout` wall seconds after its own
step's states, is missing ("late (...)"). A sender silent at a step by the
scenario's injected faults (`acls_sim.faults`) is not waited for either, and
neither are the senders that need its answer: "mpc silent (injected)".

The core then falls back (a final step missing or not solved: the approach kind flies it),
holds trim, and once no valid command has come for stale_wave_off_time of sim
time (stamps, not wall time) waves off, naming the sender and cause. ROS-free.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from acls_control.guidance import Guidance
from acls_control.supervisor import Decision, Mode, RunSupervisor, StepInputs
from acls_graph.causes import injected, late, lost, missing, not_solved, rejected
from acls_graph.controllers import ControllerKind, cause_of, kinds, senders, step_inputs
from acls_sim.faults import FaultSchedule
from acls_sim.outcome import RunResult
from acls_sim.uav import UavState

STALL_LOG = 5.0     # s of wall time between "still waiting" reports in lock-step (a log only, never a decision)


def status_name(k: ControllerKind) -> str | None:
    """The input name of the kind's status ("mpc/diagnostics"), None for a kind without one."""
    return None if k.status_topic is None else k.status_topic.name.removeprefix("/acls/")


def answer_names(sender: str) -> tuple[str, ...]:
    """The input names a sender answers with: a kind's status (if it has one) and its command; else its name."""
    k = kinds().get(sender)
    status = None if k is None else status_name(k)
    return (sender,) if status is None else (status, sender)


def sender_of(name: str) -> str:
    """The node that sends input `name`; its liveliness decides whether the input is waited for."""
    for k in kinds().values():
        if name == status_name(k):
            return k.name
    return name


# ------------------------------------------------------------------ what comes in

@dataclass(frozen=True)
class UavAnswer:
    """A step's UAV state; `tag` comes back with the step's decision (the node stamps its answers with it)."""

    state: UavState
    tag: object = None


@dataclass(frozen=True)
class DiagnosticsAnswer:
    """The MPC's diagnostics as the supervisor reads them: solved (then its command follows) or why not."""

    solved: bool
    status_text: str
    ramp_clearance: float = math.nan     # m, the plan's hook clearance over the ramp (its guard's); NaN: none


@dataclass(frozen=True)
class PredictionAnswer:
    converged: bool
    status: str


@dataclass(frozen=True)
class Rejected:
    """An answer that failed its check: it came (nothing more will), but it is not used."""

    problem: str


@dataclass
class Loss:
    """A sender lost from `step` on (its answers count as missing), until it rejoins at `until`."""

    step: int
    cause: str
    until: int | None = None

    def covers(self, step: int) -> bool:
        return self.step <= step and (self.until is None or step < self.until)


# ------------------------------------------------------------------ what goes out

@dataclass(frozen=True)
class Lost:
    sender: str
    step: int            # its answers count as missing from this step
    cause: str


@dataclass(frozen=True)
class Back:
    sender: str
    waited: int          # the step waited for when its liveliness came back
    until: int           # expected again from this step


@dataclass(frozen=True)
class Decided:
    step: int
    decision: Decision
    time_to_go: float    # nan without guidance
    tag: object


@dataclass(frozen=True)
class Ended:
    """The run's result, declared at the states of `step` (which get no command)."""

    step: int
    result: RunResult
    mode: Mode
    fallback_count: int
    touchdown_time: float | None     # s of sim time; None: the run ended without meeting the deck
    tag: object


@dataclass(frozen=True)
class Stall:
    step: int
    waited: float        # s of wall time
    awaited: list[str]   # the senders still waited for (empty: the states themselves)


Event = Lost | Back | Decided | Ended


class StepAnswers:
    """The answers of the steps not yet decided; every feeding method returns the events it caused, in order."""

    def __init__(self, lock_step: bool, answer_timeout: float, wall: Callable[[], float]):
        self.lock_step = lock_step
        self.answer_timeout = answer_timeout       # s, real time only
        self.wall = wall                           # s, a steady clock: only real time's give-up and the stall log
        self.run: RunSupervisor | None = None      # None until the scenario arrives (answers are kept meanwhile)
        self.predicted = False
        self.inputs: dict[str, tuple[str, ...]] = {}   # sender -> whose answers it needs (acls_graph.controllers)
        self.senders: tuple[str, ...] = ()
        self.faults = FaultSchedule((), 1.0)       # a sender silent by injection is not waited for
        self.pending: dict[int, dict] = {}         # step -> input name -> its answer
        self.next_step = 0                         # the step waited for
        self.observed = -1                         # the last step whose states the run has observed
        self.losses: dict[str, Loss] = {}          # sender -> its latest loss
        self.waiting_since: float | None = None
        self.result: RunResult | None = None
        self._stall_reports = 0                    # "still waiting" reports made for the step waited for

    def configure(self, run: RunSupervisor, predicted: bool, faults: FaultSchedule) -> list[Event]:
        self.run, self.predicted, self.faults = run, predicted, faults
        phases = run.config.phases
        self.inputs, self.senders = step_inputs(phases, predicted), senders(phases, predicted)
        return self._advance()

    # ------------------------------------------------------------------ what has come, what is lost

    def add(self, name: str, step: int, answer) -> list[Event]:
        """An answer (or a `Rejected`) to input `name` of `step`; too old, or from a lost sender: dropped."""
        loss = self.losses.get(sender_of(name))
        if self.result is None and step >= self.next_step and not (loss and loss.covers(step)):
            self.pending.setdefault(step, {})[name] = answer
            return self._advance()
        return []

    def lose(self, sender: str, how: str) -> list[Event]:
        if self.result is not None:
            return []
        step = self.next_step
        self.losses[sender] = loss = Loss(step, lost(step, how))
        return [Lost(sender, step, loss.cause), *self._advance()]

    def back(self, sender: str) -> list[Event]:
        loss = self.losses.get(sender)
        if self.result is not None or loss is None:
            return []
        loss.until = self.next_step + 1     # the step waited for may already count it as missing: keep that
        return [Back(sender, self.next_step, loss.until)]

    def cause(self, sender: str, step: int, msgs: dict) -> str | None:
        """Why the sender's answer to the step is (or will be) unusable: lost, rejected, or an input missing."""

        def own(sender: str) -> str | None:
            loss = self.losses.get(sender)
            if loss is not None and loss.covers(step):
                return loss.cause
            if "silent" in self.faults.kinds(sender, step):
                return injected("silent")
            for name in answer_names(sender):
                if isinstance(msgs.get(name), Rejected):
                    return rejected(msgs[name].problem)
            return None

        return cause_of(sender, self.inputs, own)

    @staticmethod
    def _has(sender: str, msgs: dict) -> bool:
        names = answer_names(sender)
        if len(names) == 1:
            return sender in msgs
        status = msgs.get(names[0])     # a kind's status plus, when solved, its command
        return status is not None and (not status.solved or sender in msgs)

    def awaited(self, step: int, msgs: dict) -> set[str]:
        """The answers step k still waits for: expected, from a sender not lost, and not in yet."""
        assert self.run is not None, "steps are waited for and decided only once the scenario configured the run"
        phases = self.run.config.phases
        senders = ["guidance", phases.approach, *(("prediction",) if self.predicted else ())]
        guidance = msgs.get("guidance")
        if (guidance is not None and not isinstance(guidance, Rejected)
                and self.run.expects_final(guidance.time_to_go)):
            senders.append(phases.final)
        return {s for s in senders if not self._has(s, msgs) and self.cause(s, step, msgs) is None}

    # ------------------------------------------------------------------ the wall clock

    def give_up_late(self) -> list[Event]:
        """Real time: decide the step waited for without what is not in `answer_timeout` after its states."""
        if self.waiting_since is not None and self.wall() - self.waiting_since >= self.answer_timeout:
            return self._advance(give_up=True)
        return []

    def stall(self) -> Stall | None:
        """Lock-step: a report every STALL_LOG s of waiting for one step (what it waits for), else None."""
        waited = 0.0 if self.waiting_since is None else self.wall() - self.waiting_since
        if waited < STALL_LOG:
            self._stall_reports = 0
        elif self.run is not None and self.result is None and waited >= STALL_LOG * (self._stall_reports + 1):
            self._stall_reports = int(waited // STALL_LOG)
            step = self.next_step
            return Stall(step, waited, sorted(self.awaited(step, self.pending.get(step, {}))))
        return None

    # ------------------------------------------------------------------ deciding a step

    def _advance(self, give_up: bool = False) -> list[Event]:
        events: list[Event] = []
        while self.run is not None and self.result is None:
            msgs = self.pending.get(self.next_step)
            if msgs is None or not {"uav", "deck"} <= msgs.keys():
                break
            step = self.next_step
            uav = msgs["uav"]
            if self.observed < step:
                self.observed = step
                ended = self.run.observe(step, (uav.state.x, uav.state.altitude), msgs["deck"])
                if ended is not None:
                    events.append(self._end(step, ended, uav.tag))
                    break
            awaited = self.awaited(step, msgs)
            if awaited:
                # real time: a newer step's states make this step's missing answers late
                newer = not self.lock_step and any(s > step and {"uav", "deck"} <= m.keys()
                                                   for s, m in self.pending.items())
                if self.lock_step or not (give_up or newer):
                    if self.waiting_since is None:
                        self.waiting_since = self.wall()
                    break
            give_up = False
            self.waiting_since = None
            events.append(self._decide(step, self.pending.pop(step), awaited))
        return events

    def _decide(self, step: int, msgs: dict, late_answers: set[str]) -> Decided | Ended:
        assert self.run is not None, "steps are waited for and decided only once the scenario configured the run"
        causes = {}
        for sender in self.senders:
            cause = self.cause(sender, step, msgs)
            if cause is None and sender in late_answers:
                cause = late(self.answer_timeout)
            if cause is not None:
                causes[sender] = cause

        def usable(name):
            return None if sender_of(name) in causes else msgs.get(name)

        uav: UavAnswer = msgs["uav"]
        guidance: Guidance | None = usable("guidance")
        phases = self.run.config.phases
        prediction = usable("prediction")
        final_command, final_ramp = None, math.nan
        if phases.has_final_kind:
            final_command, names = usable(phases.final), answer_names(phases.final)
            if len(names) > 1:        # a kind with a status: its command only when solved
                status = usable(names[0])
                if status is not None and not status.solved:
                    causes[phases.final] = not_solved(kinds()[phases.final].worded_status(status.status_text))
                final_command = final_command if status is not None and status.solved else None
                if final_command is not None:
                    final_ramp = status.ramp_clearance
        deck_unknown = ("" if not self.predicted
                        else missing("prediction", causes.get("prediction")) if prediction is None
                        else "" if prediction.converged else prediction.status)
        decision = self.run.decide(StepInputs(
            step, step * self.run.time_step, None if guidance is None else guidance.time_to_go,
            None if guidance is None else guidance.deviation, usable(phases.approach), final_command,
            uav.state.perturbation, deck_unknown=deck_unknown, causes=causes, final_ramp_clearance=final_ramp))
        if isinstance(decision, RunResult):
            return self._end(step, decision, uav.tag)
        self.next_step = step + 1
        return Decided(step, decision, float("nan") if guidance is None else guidance.time_to_go, uav.tag)

    def _end(self, step: int, result: RunResult, tag) -> Ended:
        assert self.run is not None, "steps are waited for and decided only once the scenario configured the run"
        self.result = result
        mode = {"touchdown": Mode.TOUCHDOWN, "wave_off": Mode.WAVE_OFF}.get(result.outcome, self.run.mode)
        touchdown = self.run.touchdown
        return Ended(step, result, mode, self.run.supervisor.fallback_count,
                     None if touchdown is None else touchdown.time, tag)

