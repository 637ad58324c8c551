"""Closed-loop runner: flies a scenario to touchdown with the same cores the ROS nodes wrap, without ROS.

One step k, in the order the node graph runs it: the plant's state at k gives
the glide-slope guidance; the LQTI (always) and, in the final phase, the MPC
compute their commands; the supervisor picks one; the plant advances to k+1
with it. `RunSupervisor` (shared with the supervisor node) ends the run:
touchdown between two steps, the flown wave-off, or the time limit.
The scenario's injected faults (`acls_sim.faults`) are applied to the guidance,
the commands and the deck measurement where the nodes apply them, and each
answer is checked as its receiving node checks it, so that a fault gives the
node graph's result and reason.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from acls_graph.causes import injected, not_solved, rejected, without
from acls_sim.faults import FaultSchedule
from acls_sim.outcome import RunResult, Touchdown
from acls_sim.plant import Plant
from acls_sim.scenario import Scenario
from acls_sim.uav import UavModel, absolute_speed, flight_path_angle
from acls_sim.validation import command_values_problem, guidance_problem

from .configuration import lqti_config, measured_mean_wind, mpc_config, supervisor_config
from .deck_forecast import DeckForecast
from .deck_knowledge import DeckObserver, mpc_input_from_estimate
from .guidance import glide_slope_guidance
from .injection import faulted_command, faulted_guidance, faulted_mpc
from .lqti import LqtiController
from .mpc import MpcController, MpcResult, mpc_input
from .supervisor import RunSupervisor, StepInputs

SERIES = (
    "time", "delta_speed", "delta_alpha", "delta_theta", "pitch_rate", "speed", "flight_path_angle",
    "x", "altitude", "deck_x", "deck_heave", "deck_heave_rate", "deck_pitch", "deck_reference", "deviation", "range",
    "time_to_go",
    "throttle", "elevator", "mode", "mpc_status", "mpc_iterations", "mpc_solve_time", "mpc_step_time",
)


# (sim time of the step, the plant at that step) -> the deck forecast the MPC lands on, or None for the heave
# model (the paper's exact-model assumption, the "oracle" mode). Called every step, so that a predictor sees
# the whole deck history; whether an unconverged forecast is handed on is the forecaster's choice.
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


def fly(scenario: Scenario, model: UavModel | None = None, mpc: MpcController | None = None,
        keep_mpc_results: bool = False, deck_forecaster: DeckForecaster | None = None) -> Flight:
    """Fly the scenario with its controller ("lqti" or "lqti+mpc") until the run ends (touchdown, wave-off,
    or max_time).

    With `deck_forecaster` the MPC lands on its forecast of the deck whenever it gives one.
    """
    model = model or UavModel()
    dt = scenario.simulation.time_step
    carrier = scenario.carrier_model()
    gamma_r, wind = scenario.controller.glide_slope, measured_mean_wind(scenario)
    lqti = LqtiController(model, lqti_config(scenario), dt)
    supervisor_cfg = supervisor_config(scenario)
    run = RunSupervisor(supervisor_cfg, dt, scenario.simulation.max_time, model)
    if supervisor_cfg.uses_mpc and mpc is None:
        mpc = MpcController(model, carrier.heave, mpc_config(scenario))

    plant = Plant(scenario, model)
    faults = FaultSchedule(scenario.faults, dt)
    observer = DeckObserver(scenario, plant.sea)
    oracle, reference = scenario.controller.deck == "oracle", scenario.controller.glide_slope_reference
    guidance_reads_forecast = not oracle and reference == "heaving"
    rows: list[tuple] = []          # one per step, in SERIES order
    results: list[MpcResult] = []
    for k in itertools.count():
        uav, deck = plant.uav, plant.deck
        if run.observe(k, (uav.x, uav.altitude), (deck.x, deck.heave)) is not None:
            break
        speed = absolute_speed(model, uav.perturbation)
        observer.observe(k)
        estimate = observer.estimate(k, deck, carrier.ship_speed, forecast=guidance_reads_forecast)
        deck_reference = estimate.glide_slope_height(reference, deck.heave if oracle else None)
        guidance = faulted_guidance(faults, k, glide_slope_guidance(uav.x, uav.altitude, speed, estimate.x,
                                                                    deck_reference, estimate.ship_speed, gamma_r, wind))
        # each answer checked as its receiving node checks it; the causes worded as the supervisor node words them
        causes: dict[str, str] = {}
        problem = None if guidance is None else guidance_problem(guidance)
        if guidance is None or problem is not None:
            causes["guidance"] = injected("silent") if guidance is None else rejected(problem)
            guidance = None
        lqti_command = result = None
        if guidance is not None:
            lqti_command = faulted_command(faults, "lqti", k, lqti.command(uav.perturbation, guidance.deviation))
            if run.expects_mpc(guidance.time_to_go):
                if deck_forecaster is not None:
                    inputs = mpc_input(uav, deck, carrier, plant.applied, k * dt, deck_forecaster(k * dt, plant))
                else:
                    estimate = observer.with_forecast(k, estimate)
                    inputs = (mpc_input(uav, deck, carrier, plant.applied, k * dt, estimate.forecast) if oracle
                              else mpc_input_from_estimate(uav, estimate, plant.applied, k * dt))
                result = mpc.solve(inputs, diagnostics=keep_mpc_results)
                if keep_mpc_results:
                    results.append(result)
                result = faulted_mpc(faults, k, result)
        for sender, answer in (("lqti", lqti_command), ("mpc", None if result is None else result.command)):
            problem = None if answer is None else command_values_problem(answer)
            if "silent" in faults.kinds(sender, k):
                causes[sender] = injected("silent")
            elif "guidance" in causes:
                causes[sender] = without("guidance", causes["guidance"])
            elif problem is not None:
                causes[sender] = rejected(problem)
        if "lqti" in causes:
            lqti_command = None
        mpc_command = None if result is None or "mpc" in causes else result.command
        if result is not None and result.command is None and "mpc" not in causes:
            causes["mpc"] = not_solved(result.status_text)
        decision = run.decide(StepInputs(k, k * dt, None if guidance is None else guidance.time_to_go,
                                         None if guidance is None else guidance.deviation, lqti_command,
                                         mpc_command, uav.perturbation, estimate.status, causes))
        if run.result is not None:          # the climb-out has been flown for its duration
            break
        plant.advance(decision.command)

        steering = (math.nan,) * 3 if guidance is None else (guidance.deviation, guidance.range, guidance.time_to_go)
        # as Python floats, which the columns convert from several times faster than from numpy scalars
        rows.append((k * dt, *uav.perturbation.tolist(), speed, flight_path_angle(model, uav.perturbation), uav.x,
                     uav.altitude, deck.x, deck.heave, carrier.heave_rate(deck), deck.pitch, deck_reference,
                     *steering, *plant.applied.tolist(), int(decision.mode),
                     result.status if result else 0, result.iterations if result else 0,
                     result.solve_time if result else math.nan, result.step_time if result else math.nan))
    columns = zip(*rows, strict=True) if rows else [()] * len(SERIES)
    series = {name: np.asarray(values) for name, values in zip(SERIES, columns, strict=True)}
    return Flight(scenario, series, run.result, run.touchdown, mpc_results=results)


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
