"""Closed-loop runner: flies a scenario to touchdown with the same cores the ROS nodes wrap, without ROS.

One step k, in the order the node graph runs it: the plant's state at k gives
the glide-slope guidance; the approach kind's core (always) and, in the final
phase, the final kind's core (when the scenario's controller has one, e.g. the
MPC of "lqti+mpc") answer it; the supervisor picks one; the plant advances to
k+1 with it. `RunSupervisor` (shared with the supervisor node) ends the run:
touchdown between two steps, the flown wave-off, or the time limit. The kinds,
their cores, what each reads and whose answers it needs are the registry's
(`acls_graph.controllers`). The scenario's injected faults (`acls_sim.faults`)
are applied to the guidance, the answers and the deck measurement where the
nodes apply them, and each answer is checked as its receiving node checks it
and its cause worded by the supervisor node's function
(`acls_graph.controllers.cause_of`), so that a fault gives the node graph's
result and reason.
"""
from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from acls_graph.causes import injected, not_solved, rejected
from acls_graph.controllers import cause_of, kind, step_inputs
from acls_sim.deck import DeckState
from acls_sim.faults import FaultSchedule
from acls_sim.outcome import RunResult, Touchdown
from acls_sim.plant import Plant
from acls_sim.scenario import Scenario
from acls_sim.uav import UavModel, UavState, absolute_speed, flight_path_angle
from acls_sim.validation import command_values_problem, guidance_problem

from .configuration import measured_mean_wind, ramp_config, supervisor_config
from .controllers import Answer, ControlView, MpcCore, as_sent, make_core
from .deck_forecast import DeckForecast
from .deck_knowledge import DeckEstimate, DeckObserver
from .guidance import Guidance, glide_slope_guidance
from .injection import faulted_answer, faulted_guidance
from .mpc import MpcController, MpcResult
from .ramp_knowledge import RampListener
from .supervisor import Decision, RunSupervisor, StepInputs


class Row(NamedTuple):
    """One control step's values, as the series record them (a tuple underneath: rows become columns fast)."""

    time: float
    delta_speed: float
    delta_alpha: float
    delta_theta: float
    pitch_rate: float
    speed: float
    flight_path_angle: float
    x: float
    altitude: float
    deck_x: float
    deck_heave: float
    deck_heave_rate: float
    deck_pitch: float
    deck_reference: float
    deviation: float
    range: float
    time_to_go: float
    throttle: float
    elevator: float
    mode: int
    mpc_status: int
    mpc_iterations: int
    mpc_solve_time: float
    mpc_step_time: float


SERIES = Row._fields
NO_STEERING: tuple[float, float, float] = (math.nan,) * 3


# (sim time of the step, the plant at that step) -> the deck forecast the MPC lands on, or None for the heave
# model (the paper's exact-model assumption, the "oracle" mode). Called once for each step a kind that reads
# the deck flies (the MPC: its final phase); whether an unconverged forecast is handed on is the forecaster's.
DeckForecaster = Callable[[float, Plant], DeckForecast | None]


@dataclass
class Flight:
    """The time series of one run (one row per control step) and how it ended."""

    scenario: Scenario
    series: dict[str, np.ndarray]
    result: RunResult
    touchdown: Touchdown | None     # with outcome "wave_off": the pass over the deck, if it happened
    mpc_results: list[MpcResult] = field(default_factory=list)

    @property
    def outcome(self) -> str:       # "touchdown", "wave_off" or "aborted"
        return self.result.outcome

    @property
    def reason(self) -> str:
        return self.result.reason

    @property
    def mode_switch_step(self) -> int | None:
        return self.result.mode_switch_step

    @property
    def mode_switch_time(self) -> float:
        return math.nan if self.result.mode_switch_time is None else self.result.mode_switch_time


class _Run:
    """One flight's cores and state; `step(k)` flies step k and says whether the run has ended."""

    def __init__(self, scenario: Scenario, model: UavModel, mpc: MpcController | None, keep_mpc_results: bool,
                 deck_forecaster: DeckForecaster | None, params: Mapping[str, Mapping[str, Any]]):
        self.scenario, self.model, self.deck_forecaster = scenario, model, deck_forecaster
        self.dt = scenario.simulation.time_step
        self.carrier = scenario.carrier_model()
        supervisor_cfg = supervisor_config(scenario)
        self.phases = supervisor_cfg.phases
        self.run = RunSupervisor(supervisor_cfg, self.dt, scenario.simulation.max_time, model)
        self.cores = {name: (MpcCore(mpc, scenario) if name == "mpc" and mpc is not None
                             else make_core(name, scenario, model, params.get(name))) for name in self.phases.kinds}
        unknown = set(params) - set(self.cores)
        if unknown:
            raise ValueError(f"params for {', '.join(sorted(unknown))}: not a kind of {self.phases.name!r}")
        for core in self.cores.values():
            if hasattr(core, "diagnostics"):      # the solve's costly extras only when they are kept
                core.diagnostics = keep_mpc_results
        self.kinds = {name: kind(name) for name in self.phases.kinds}
        self.plant = Plant(scenario, model)
        self.faults = FaultSchedule(scenario.faults, self.dt)
        reads_ramp = any(k.reads_ramp for k in self.kinds.values())
        self.ramp = RampListener(scenario, self.plant.sea) if reads_ramp and ramp_config(scenario) else None
        fed = () if self.ramp is None or self.ramp.predictor is None else (self.ramp,)
        self.observer = DeckObserver(scenario, self.plant.sea, channels=fed)
        c = scenario.controller
        self.oracle, self.reference, self.glide_slope = c.deck == "oracle", c.glide_slope_reference, c.glide_slope
        self.wind = measured_mean_wind(scenario)       # the ship's anemometer's mean wind, never the gusts
        self.inputs = step_inputs(self.phases, predicted=not self.oracle)
        p = self.phases         # read every step: as plain attributes
        self.approach, self.final, self.has_final = p.approach, p.final, p.has_final_kind
        self.senders = ("guidance", *p.kinds)
        self.rows: list[Row] = []
        self.keep_mpc_results = keep_mpc_results
        self.mpc_results: list[MpcResult] = []

    def step(self, k: int) -> bool:
        uav, deck, run = self.plant.uav, self.plant.deck, self.run
        if run.observe(k, (uav.x, uav.altitude), (deck.x, deck.heave, deck.pitch)) is not None:
            return True
        speed = absolute_speed(self.model, uav.perturbation)
        self.observer.observe(k)
        estimate = self.observer.estimate(k, deck, self.carrier.ship_speed,
                                          forecast=not self.oracle and self.reference == "heaving")
        deck_reference = estimate.glide_slope_height(self.reference, deck.heave if self.oracle else None)
        guidance = faulted_guidance(self.faults, k, glide_slope_guidance(
            uav.x, uav.altitude, speed, estimate.x, deck_reference, estimate.ship_speed, self.glide_slope,
            self.wind))
        # the guidance checked as its receivers check it
        problem = None if guidance is None else guidance_problem(guidance)
        guidance_cause = injected("silent") if guidance is None else None if problem is None else rejected(problem)
        if guidance_cause is not None:
            guidance = None
        answers = {} if guidance is None else self._answers(k, guidance, estimate)
        causes, approach, final = self._commands(k, guidance_cause, answers)
        decision = run.decide(StepInputs(k, k * self.dt, None if guidance is None else guidance.time_to_go,
                                         None if guidance is None else guidance.deviation, approach, final,
                                         uav.perturbation, estimate.status, causes,
                                         self._ramp_clearance(answers.get(self.final)) if final is not None
                                         else math.nan))
        if run.result is not None:          # the climb-out has been flown for its duration
            return True
        assert isinstance(decision, Decision), "a RunResult is only returned once the run has its result"
        self.plant.advance(decision.command)
        self.rows.append(self._row(k, uav, deck, speed, deck_reference, guidance, decision,
                                   answers.get(self.final)))
        return False

    def _deck(self, k: int, estimate: DeckEstimate) -> tuple:
        """What the kinds that read the deck are given at step k: (true deck, its forecast, the prediction)."""
        plant = self.plant
        if self.deck_forecaster is not None:
            return plant.deck, self.deck_forecaster(k * self.dt, plant), None
        if self.oracle:
            return plant.deck, self.observer.with_forecast(k, estimate).forecast, None
        return None, None, self.observer.with_forecast(k, estimate)

    def _answers(self, k: int, guidance: Guidance, estimate: DeckEstimate) -> dict[str, Answer | None]:
        """The answers of the kinds flying step k (the approach kind's always; the final kind's in its phase)."""
        flying = [self.approach]
        if self.has_final and self.run.expects_final(guidance.time_to_go):
            flying.append(self.final)
        answers, deck = {}, None
        for name in flying:
            kind = self.kinds[name]
            view = ControlView(k, k * self.dt, self.plant.uav, self.plant.applied, guidance)
            if kind.reads_deck:
                deck = deck or self._deck(k, estimate)         # once a step, whoever reads it
                view.deck, view.forecast, view.estimate = deck
            if kind.reads_ramp and self.ramp is not None:
                view.ramp = functools.partial(self.ramp.forecast, k)
            answer = as_sent(kind, self.cores[name].answer(view))
            if self.keep_mpc_results and isinstance(answer.detail, MpcResult):
                self.mpc_results.append(answer.detail)
            answers[name] = faulted_answer(self.faults, name, k, answer)
        return answers

    @staticmethod
    def _ramp_clearance(final: Answer | None) -> float:
        """The final kind's planned hook clearance over the ramp (its ramp guard's), as its diagnostics say it."""
        mpc = None if final is None else final.detail
        plan = mpc.ramp if isinstance(mpc, MpcResult) else None
        return plan.predicted_clearance if plan is not None and plan.active else math.nan

    def _commands(self, k: int, guidance_cause: str | None, answers: dict[str, Answer | None]):
        """Each sender's cause, as the supervisor node words it, and the approach and final commands used."""

        def own(sender: str) -> str | None:
            if sender == "guidance":
                return guidance_cause
            if "silent" in self.faults.kinds(sender, k):
                return injected("silent")
            answer = answers.get(sender)
            problem = None if answer is None or answer.command is None else command_values_problem(answer.command)
            return None if problem is None else rejected(problem)

        senders = self.senders
        owns = {sender: own(sender) for sender in senders}
        causes = {}
        if any(owns.values()):          # else nothing is missing, of its own or for want of an input
            for sender in senders:
                cause = cause_of(sender, self.inputs, owns.get)
                if cause is not None:
                    causes[sender] = cause
        approach, final = answers.get(self.approach), answers.get(self.final)
        approach_command = None if approach is None or self.approach in causes else approach.command
        final_command = None
        if self.has_final and final is not None and self.final not in causes:
            final_command = final.command
            if final.command is None:
                causes[self.final] = not_solved(kind(self.final).worded_status(final.status_text))
        return causes, approach_command, final_command

    def _row(self, k: int, uav: UavState, deck: DeckState, speed: float, deck_reference: float,
             guidance: Guidance | None, decision: Decision, final: Answer | None) -> Row:
        """Step k's states (before the step is flown), its guidance and the command flown."""
        model = self.model
        steering = NO_STEERING if guidance is None else (guidance.deviation, guidance.range, guidance.time_to_go)
        mpc = final.detail if final is not None and isinstance(final.detail, MpcResult) else None
        # as Python floats, which the columns convert from several times faster than from numpy scalars
        delta_speed, delta_alpha, delta_theta, pitch_rate = uav.perturbation.tolist()
        throttle, elevator = self.plant.applied.tolist()
        return Row(k * self.dt, delta_speed, delta_alpha, delta_theta, pitch_rate, speed,
                   flight_path_angle(model, uav.perturbation), uav.x, uav.altitude, deck.x, deck.heave,
                   self.carrier.heave_rate(deck), deck.pitch,
                   deck_reference, *steering, throttle, elevator, int(decision.mode),
                   mpc.status if mpc else 0, mpc.iterations if mpc else 0,
                   mpc.solve_time if mpc else math.nan, mpc.step_time if mpc else math.nan)

    def flight(self) -> Flight:
        assert self.run.result is not None, "a flight is made once its run has ended"
        columns = zip(*self.rows, strict=True) if self.rows else [()] * len(SERIES)
        series = {name: np.asarray(values) for name, values in zip(SERIES, columns, strict=True)}
        return Flight(self.scenario, series, self.run.result, self.run.touchdown, mpc_results=self.mpc_results)


def fly(scenario: Scenario, model: UavModel | None = None, mpc: MpcController | None = None,
        keep_mpc_results: bool = False, deck_forecaster: DeckForecaster | None = None,
        params: Mapping[str, Mapping[str, Any]] | None = None) -> Flight:
    """Fly the scenario with its controller (its phases' kinds: "lqti", "lqti+mpc", ...) until the run ends
    (touchdown, wave-off, or max_time).

    `mpc`: the MPC to fly with (else one from the scenario). With `deck_forecaster` the kinds that read the
    deck land on its forecast whenever it gives one. `params`: kind -> its settings changed from their defaults
    (what its node's params file sets in the graph).
    """
    run = _Run(scenario, model or UavModel(), mpc, keep_mpc_results, deck_forecaster, params or {})
    for k in itertools.count():
        if run.step(k):
            break
    return run.flight()


def true_deck_forecaster(scenario: Scenario, offset: float = 0.0) -> DeckForecaster:
    """The deck's true future over the MPC horizon as a forecast (std 0), raised by `offset` m.

    The deck's motion does not depend on the UAV, so it is flown once, ahead, with the plant's own carrier.
    """
    carrier, dt = scenario.carrier_model(), scenario.simulation.time_step
    ahead = math.ceil(scenario.controller.mpc_horizon / dt) + 1
    steps = round(scenario.simulation.max_time / dt) + ahead + 1
    deck, height, rate = scenario.initial_deck(), np.empty(steps), np.empty(steps)
    for k in range(steps):
        height[k], rate[k] = deck.heave, carrier.heave_rate(deck)
        deck = carrier.step(deck, dt)
    time = dt * np.arange(steps)

    def forecast(step_time: float, plant: Plant) -> DeckForecast:
        window = slice(plant.step, plant.step + ahead + 1)
        return DeckForecast(time[window], height[window] + offset, rate[window], np.zeros(ahead + 1), True)

    return forecast
