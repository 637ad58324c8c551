"""Supervisor logic: which controller flies, when the final phase starts, when to wave off, and touchdown.

The scenario's controller names the kinds of the two phases
(`acls_graph.controllers.Phases`): the approach kind flies the approach; once
the time to go is at or below the switch value the final phase starts and the
final kind flies to the deck (the paper's "lqti+mpc": the LQTI, then the MPC;
"lqti" keeps the LQTI to the end). A final-phase step without a command (the
MPC not solved) is flown by the approach kind for that step; too many in a row
command a wave-off. Each step's inputs say why an answer is missing (`StepInputs.causes`,
worded by `acls_graph.causes`: lost, not solved, rejected, late), and the hold,
fallback and wave-off reasons name the sender and that cause. Guarding as
carrier landing systems do: a missing or stale command is replaced by a safe
hold (trim: the steady 3 deg descent), and after `stale_wave_off_time` of sim
time without a valid command the supervisor waves off; outside the vertical window between `window_start_time_to_go` and
`window_end_time_to_go` it waves off, and there too when the final kind's plan passes the ramp below the
ship's minimum clearance ("low at the ramp": its ramp guard found no feasible correction). A wave-off is full
throttle and a
pitch-up hold, flown for `wave_off_duration` (or until the UAV passes the
deck), and ends the run with a wave-off result. Touchdown is the instant the
UAV reaches the touchdown point's x, found inside the step by interpolation.

`RunSupervisor` is the lock-step loop's bookkeeping around the mode machine,
shared by the ROS-free runner and the supervisor node so that both end a run
the same way: for step k it tells whether the run ended between k-1 and k
(touchdown, the pass over the deck while waving off, the time limit), which
answers step k needs (the final kind's only in the final phase of a run whose
final phase has a kind of its own, not while waving off), the decision, and the run's result with the
field's verdict on it (`acls_sim.verdict`, from the hook's pass over the ship's deck,
`acls_sim.deck_geometry.RampWatch`, fed the same states).
"""
from __future__ import annotations

import enum
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from acls_graph.causes import missing
from acls_graph.controllers import Phases, phases
from acls_graph.record import record
from acls_sim.deck_geometry import DeckGeometry, RampWatch
from acls_sim.outcome import RunResult, Touchdown, detect_touchdown, no_landing, run_result
from acls_sim.scenario import setting_at
from acls_sim.verdict import judge


class Mode(enum.IntEnum):
    APPROACH = 0
    FINAL = 1
    WAVE_OFF = 2
    TOUCHDOWN = 3

    @property
    def label(self) -> str:
        return self.name.lower()


def declared(path: str) -> Any:
    """The default the scenario declares for a field ('wave_off.max_mpc_failures'): its one declaration."""
    setting = setting_at(path)
    assert setting is not None, f"{path}: no such scenario field"
    return setting.default


@dataclass(frozen=True)
class SupervisorConfig:
    """The scenario's controller and wave_off fields the supervisor reads (`configuration.supervisor_config`);
    each default, unit and range is the scenario's declaration (docs/reference.md)."""

    controller: str = declared("controller.kind")             # the phases' kinds (acls_graph.controllers)
    final_phase_time_to_go: float = declared("controller.final_phase_time_to_go")             # s
    window_enabled: bool = declared("wave_off.window_enabled")
    window_start_time_to_go: float = declared("wave_off.window_start_time_to_go")   # s, checked from here ...
    window_end_time_to_go: float = declared("wave_off.window_end_time_to_go")       # s, ... down to here
    vertical_window: float = declared("wave_off.vertical_window")                   # m, |glide-slope deviation|
    stale_wave_off_time: float = declared("wave_off.stale_wave_off_time")           # s of sim time
    max_mpc_failures: int = declared("wave_off.max_mpc_failures")                   # unsolved MPC steps in a row
    wave_off_duration: float = declared("wave_off.wave_off_duration")               # s flown in the climb-out
    wave_off_pitch: float = math.radians(declared("wave_off.wave_off_pitch_deg"))   # rad, held in the climb-out
    deck: DeckGeometry = DeckGeometry()    # the ship's deck the landing is judged on (Scenario.deck_geometry)

    @functools.cached_property
    def phases(self) -> Phases:
        return phases(self.controller)


@record
class Decision:
    mode: Mode
    command: np.ndarray        # absolute [throttle, elevator]
    controller: str            # who produced the command
    reason: str                # why the last transition happened; on a held or fallback step, why this one is
    transition_step: int       # step of the last transition
    fallback_count: int        # final-phase steps so far without a final command, flown by the approach kind


def in_final_phase(time_to_go: float, config: SupervisorConfig) -> bool:
    """The final phase starts at t_go <= the switch value (shared by the supervisor and the MPC)."""
    return time_to_go <= config.final_phase_time_to_go


def wave_off_command(perturbation: np.ndarray, trim_theta: float, pitch: float,
                     elevator_limits: tuple[float, float], trim_elevator: float) -> np.ndarray:
    """Full throttle and a pitch-attitude hold (elevator trailing edge up is positive here: nose up)."""
    theta = trim_theta + float(perturbation[2])
    elevator = trim_elevator + 5.0 * (pitch - theta) - 1.5 * float(perturbation[3])
    return np.array([1.0, min(max(elevator, elevator_limits[0]), elevator_limits[1])])


@record
class StepInputs:
    """What the supervisor has for one step; None where a command is missing or was rejected, and why."""

    step: int
    time: float                          # s, sim time of the step
    time_to_go: float | None             # s (None: no guidance this step)
    deviation: float | None              # m
    approach_command: np.ndarray | None  # the approach kind's (also the final phase's fallback)
    final_command: np.ndarray | None     # the final kind's; None: no command, missing or not run
    perturbation: np.ndarray             # UAV state, for the wave-off hold
    deck_unknown: str = ""               # why the deck prediction cannot be trusted yet ("": it can)
    # sender ("guidance", a kind) -> why its answer is missing this step (acls_graph.causes wording)
    causes: Mapping[str, str] = field(default_factory=dict)
    # m, the hook's clearance over the ramp at the predicted crossing in the final kind's plan flown this step
    # (its ramp guard's); NaN: no ramp in its horizon, or no guard
    final_ramp_clearance: float = math.nan


class Supervisor:
    """Mode machine over the control steps; `decide` once per step."""

    def __init__(self, config: SupervisorConfig = SupervisorConfig(), model=None):
        from acls_sim.uav import UavModel

        self.config = config
        self.model = model or UavModel()
        self.mode = Mode.APPROACH
        self.reason = "start of the approach"
        self.transition_step = 0
        self.fallback_count = 0
        self.consecutive_mpc_failures = 0
        self.last_valid_time = 0.0
        self.wave_off_time: float | None = None
        self.ended: str | None = None      # outcome once the run is over ("wave_off")

    def decide(self, inputs: StepInputs) -> Decision:
        """The command for this step from the controllers' commands."""
        c, p = self.config, self.config.phases
        if self.mode is Mode.WAVE_OFF:
            assert self.wave_off_time is not None, "set on entering the wave-off"
            if inputs.time - self.wave_off_time >= c.wave_off_duration - 1e-9:
                self.ended = "wave_off"
            return self._wave_off_decision(inputs)
        if inputs.approach_command is None or inputs.time_to_go is None:
            stale = inputs.time - self.last_valid_time
            sender = "guidance" if inputs.time_to_go is None else p.approach
            cause = inputs.causes.get(sender)
            if stale >= c.stale_wave_off_time - 1e-9:
                self._wave_off(inputs, f"no valid command for {stale:.2f} s (limit {c.stale_wave_off_time:g} s)"
                                       + (f": {missing(sender, cause)}" if cause else ""))
                return self._wave_off_decision(inputs)
            return Decision(self.mode, self.model.trim.inputs.copy(), "hold",
                            f"holding trim for {stale:.2f} s: "
                            + (missing(sender, cause) if cause else "command missing or invalid"),
                            self.transition_step, self.fallback_count)
        self.last_valid_time = inputs.time
        t_go, deviation = inputs.time_to_go, inputs.deviation
        assert deviation is not None, "the guidance gives the deviation with the time to go"
        if (c.window_enabled and c.window_end_time_to_go <= t_go <= c.window_start_time_to_go
                and abs(deviation) > c.vertical_window):
            self._wave_off(inputs, f"outside the vertical window: |d| {abs(deviation):.2f} m > {c.vertical_window:g} m "
                                   f"at time to go {t_go:.2f} s")
            return self._wave_off_decision(inputs)
        minimum = c.deck.ramp_clearance_min
        if (c.window_enabled and c.window_end_time_to_go <= t_go <= c.window_start_time_to_go
                and inputs.final_command is not None and inputs.final_ramp_clearance < minimum):
            # the plan that keeps the hook highest still passes the ramp below the ship's minimum: no feasible
            # correction is left, and the field waves off rather than fly into the stern
            self._wave_off(inputs, f"low at the ramp: planned hook clearance {inputs.final_ramp_clearance:.2f} m "
                                   f"< {minimum:g} m at time to go {t_go:.2f} s")
            return self._wave_off_decision(inputs)
        if self.mode is Mode.APPROACH and in_final_phase(t_go, c):
            if inputs.deck_unknown:       # the final phase would land on a deck nobody can predict
                self._wave_off(inputs, f"deck prediction not converged at the final phase ({inputs.deck_unknown})")
                return self._wave_off_decision(inputs)
            self._transition(Mode.FINAL, inputs.step, f"time to go {t_go:.3f} s <= {c.final_phase_time_to_go:g} s")
        command, controller = inputs.approach_command, p.approach
        if self.mode is Mode.FINAL and p.has_final_kind:
            if inputs.final_command is not None:
                command, controller = inputs.final_command, p.final
                self.consecutive_mpc_failures = 0
            else:
                # the cause of the last of the failures in a row names the wave-off
                cause = missing(p.final, inputs.causes.get(p.final))
                self.fallback_count += 1
                self.consecutive_mpc_failures += 1
                if self.consecutive_mpc_failures >= c.max_mpc_failures:
                    self._wave_off(inputs, f"{cause} for {self.consecutive_mpc_failures} steps in a row")
                    return self._wave_off_decision(inputs)
                return Decision(self.mode, command, controller, f"{p.approach} flies this step: {cause}",
                                self.transition_step, self.fallback_count)
        return Decision(self.mode, command, controller, self.reason, self.transition_step, self.fallback_count)

    def touchdown(self, step: int) -> None:
        self._transition(Mode.TOUCHDOWN, step, "UAV reached the touchdown point")

    def _wave_off(self, inputs: StepInputs, reason: str) -> None:
        self._transition(Mode.WAVE_OFF, inputs.step, "wave-off: " + reason)
        self.wave_off_time = inputs.time

    def _wave_off_decision(self, inputs: StepInputs) -> Decision:
        m = self.model
        command = wave_off_command(inputs.perturbation, m.trim.theta, self.config.wave_off_pitch,
                                   (m.limits.elevator_min, m.limits.elevator_max), m.trim.elevator)
        return Decision(self.mode, command, "wave_off", self.reason, self.transition_step, self.fallback_count)

    def _transition(self, mode: Mode, step: int, reason: str) -> None:
        self.mode, self.reason, self.transition_step = mode, reason, step


Point = tuple[float, ...]     # UAV (x, altitude); deck (x, touchdown-point height, pitch rad)


class RunSupervisor:
    """One run of the supervisor: `observe` each step's states, `expects_final`, then `decide`; `result` at the end."""

    def __init__(self, config: SupervisorConfig, time_step: float, max_time: float, model=None):
        self.config = config
        self.supervisor = Supervisor(config, model)
        self.time_step = time_step
        self.max_time = max_time
        self.max_steps = int(round(max_time / time_step))
        self.previous: tuple[Point, Point] | None = None
        self.switch_step: int | None = None
        self.touchdown: Touchdown | None = None     # also the pass over the deck of a wave-off
        self.result: RunResult | None = None
        self.ramp = RampWatch(config.deck)

    @property
    def mode(self) -> Mode:
        return self.supervisor.mode

    def observe(self, step: int, uav: Point, deck: Point) -> RunResult | None:
        """The states of step k: the run's result if it ended between k-1 and k, else None."""
        if self.previous is not None:
            touchdown = detect_touchdown(step - 1, self.time_step, *self.previous, uav, deck)
            if touchdown is not None:
                self.touchdown = touchdown
                (uav0, deck0), dt = self.previous, self.time_step
                closing = ((uav0[0] - deck0[0]) - (uav[0] - deck[0])) / dt
                self.ramp.close(touchdown.vertical_error, touchdown.sink_rate_relative, closing)
                if self.mode is Mode.WAVE_OFF:
                    return self._end("wave_off", self.supervisor.reason + "; passed over the deck", step)
                missed = no_landing(touchdown)
                if missed is not None:        # the pass is kept as the result's errors: they say how far
                    return self._end("wave_off", missed, step)
                self.supervisor.touchdown(step)
                return self._end("touchdown", "UAV reached the touchdown point", step)
        if step >= self.max_steps:
            return self._end("aborted", f"no touchdown within max_time {self.max_time:g} s", step)
        self.previous = (uav, deck)
        self.ramp.observe(uav[0], uav[1], deck[0], deck[1], deck[2] if len(deck) > 2 else 0.0)
        return None

    def expects_final(self, time_to_go: float) -> bool:
        """Whether step k waits for (and the runner runs) the final kind (when it is not the approach kind)."""
        return (self.config.phases.has_final_kind and in_final_phase(time_to_go, self.config)
                and self.mode is not Mode.WAVE_OFF)

    def decide(self, inputs: StepInputs) -> Decision | RunResult:
        """The decision for step k, or the run's result once the wave-off has been flown for its duration."""
        decision = self.supervisor.decide(inputs)
        if decision.mode is Mode.FINAL and self.switch_step is None:
            self.switch_step = decision.transition_step
        if self.supervisor.ended:
            return self._end("wave_off", self.supervisor.reason, inputs.step)
        return decision

    def _end(self, outcome: str, reason: str, step: int) -> RunResult:
        """The result, declared at the states of `step`: the last step given a command is step - 1."""
        touchdown = self.touchdown if outcome != "aborted" else None
        ramp = self.ramp.result
        verdict = judge(outcome, ramp, None if touchdown is None else touchdown.sink_rate_relative, self.config.deck)
        self.result = run_result(outcome, reason, self.config.controller, touchdown, self.switch_step,
                                 self.time_step, step - 1, verdict.name, verdict.wire, ramp.ramp_clearance,
                                 ramp.x_on_deck)
        return self.result
