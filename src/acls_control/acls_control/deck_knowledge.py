"""What the landing system knows of the deck, by the scenario's deck mode, for guidance, MPC and supervisor.

- "oracle" (the paper's assumption): on the paper's heave the MPC predicts the deck with the exact heave
  model from its true state (no forecast); on a sea it is handed the sea's true future at the touchdown
  point (standard deviation zero). The guidance reads the true deck.
- "predicted": the deck predictor, fed only by the deck measurement (samples that arrived by each step,
  starting with the measured history before the approach), gives the forecast; the supervisor does not
  enter the final phase until it has converged.

The glide slope is anchored at the deck's height now ("heaving", the paper: the approach follows each
wave) or at its slowly varying mean ("stabilised", as carrier systems fly it: the MPC alone meets the
wave in the final phase). On a sea the true mean is zero by construction.

The runner uses `DeckObserver` (measurement and predictor in one object); the graph splits the same calls
between the sim (measurement), deck_predictor_node (predictor) and the guidance and MPC nodes (the rest),
so both give the same numbers.
"""
from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from acls_graph.record import record
from acls_sim.faults import FaultSchedule, faulted_samples
from acls_sim.scenario import Scenario
from acls_sim.sea_deck import DeckSample, SeaTrack, measurement_window

from .deck_forecast import DeckForecast
from .deck_predictor import DeckPredictor, PredictorConfig
from .mpc import MpcInput


@record
class DeckEstimate:
    """The deck as the landing system knows it at one step."""

    x: float                          # m, touchdown point (ship navigation: taken as exact)
    ship_speed: float                 # m/s toward -x
    forecast: DeckForecast | None     # None: the MPC's own heave model (the paper's oracle)
    mean_height: float                # m, the deck's slowly varying mean height
    converged: bool
    status: str                       # why not converged ("" when it is)

    def glide_slope_height(self, reference: str, height_now: float | None = None) -> float:
        """The deck height the glide slope is anchored at (`height_now`: the true deck, oracle mode)."""
        if reference == "stabilised":
            return self.mean_height
        if height_now is not None:
            return height_now
        assert self.forecast is not None, "without the true deck (oracle mode) there is a forecast"
        return float(self.forecast.height[0])


def predictor_config(scenario: Scenario) -> PredictorConfig:
    """The predictor's grid is the MPC's prediction step, out to at least the final phase and the horizon."""
    c = scenario.controller
    return PredictorConfig(measurement_rate_hz=scenario.deck_measurement.rate_hz, grid_step=c.mpc_prediction_step,
                           horizon=max(c.mpc_horizon, c.final_phase_time_to_go))


def oracle_forecast(sea: SeaTrack, step: int, config: PredictorConfig) -> DeckForecast:
    """The sea deck's true future on the predictor's grid from step k (read at whole steps where the grid
    falls on them, as it does for the shipped grids; evaluated at the grid's instants otherwise)."""
    grid = step * sea.time_step + config.grid_offsets
    points = len(grid)
    stride = config.grid_step / sea.time_step
    if abs(stride - round(stride)) < 1e-9:
        height, rate, _ = sea.at_steps(step + round(stride) * np.arange(points)).T
    else:
        height, rate, _ = sea.sea.evaluate(grid)
    return DeckForecast(grid, np.asarray(height), np.asarray(rate), np.zeros(points), True)


BULK_FEED = 20      # samples above which a feed goes in blocks (the prior history at step 0: 2400)


class SampleSink(Protocol):
    """What `feed` gives samples to: the deck predictor, or the ramp's (`ramp_knowledge.RampPredictor`)."""

    def add(self, time: float, height: float, rate: float = 0.0, pitch: float = 0.0) -> bool: ...

    def add_many(self, time: np.ndarray, height: np.ndarray, rate: np.ndarray, pitch: np.ndarray) -> int: ...


def feed(predictor: SampleSink, samples) -> None:
    """Every sample to the predictor, oldest first; it refuses (and counts) what is not finite or not newer."""
    if len(samples) > BULK_FEED:
        columns = dict(zip(DeckSample._fields, np.array(samples).T, strict=True))
        predictor.add_many(columns["time"], columns["height"], columns["rate"], columns["pitch"])
    else:                       # a step's one or two samples: the arrays would cost more than they save
        for s in samples:
            predictor.add(s.time, s.height, s.rate, s.pitch)


def predicted_estimate(predictor: DeckPredictor, t: float, x: float, ship_speed: float,
                       forecast: bool = True) -> DeckEstimate:
    status = predictor.status(t)
    mean = status.mean_height if math.isfinite(status.mean_height) else 0.0
    return DeckEstimate(x, ship_speed, predictor.forecast(t) if forecast else None, mean, status.converged,
                        status.reason)


def mpc_input_from_estimate(uav, estimate: DeckEstimate, last_command: np.ndarray, time: float) -> MpcInput:
    """The MPC's input from the estimated deck (its heave states are not used with a forecast)."""
    f = estimate.forecast
    assert f is not None, "an estimate made from the measurement has a forecast"
    return MpcInput(perturbation=uav.perturbation, uav_x=uav.x, altitude=uav.altitude, deck_x=estimate.x,
                    heave_state=np.array([f.height[0], f.rate[0]]), ship_speed=estimate.ship_speed,
                    heave_input=0.0, last_command=last_command, time=time, deck_forecast=f)


class DeckObserver:
    """The runner's deck knowledge: measurement and predictor (predicted), or the truth (oracle).

    `observe(step)` once a step feeds the predictor; `estimate(...)` may then be asked with or without the
    forecast, which only the MPC (and a heaving glide slope on a predicted deck) reads: it is the same
    forecast whenever it is computed, so the runner computes it only when it is read.
    """

    def __init__(self, scenario: Scenario, sea: SeaTrack | None = None, channels: tuple[SampleSink, ...] = ()):
        """`sea`: the plant's own track of the scenario's sea deck, so that its blocks are summed once;
        `channels`: further predictors fed the very samples the deck predictor is (the ramp's)."""
        self.mode = scenario.controller.deck
        self.time_step = scenario.simulation.time_step
        self.config = predictor_config(scenario)
        if sea is None and (deck := scenario.sea_deck()) is not None:
            sea = SeaTrack(deck, self.time_step)
        self.sea = sea
        self.measurement = (scenario.deck_measurement_model(None if sea is None else sea.sea)
                            if self.mode == "predicted" else None)
        self.prior_history = scenario.deck_measurement.prior_history
        self.predictor = DeckPredictor(self.config) if self.mode == "predicted" else None
        self.faults = FaultSchedule(scenario.faults, self.time_step)     # the sim's, on the measurement
        self.sinks: tuple[SampleSink, ...] = () if self.predictor is None else (self.predictor, *channels)

    def arrivals(self, step: int) -> list[DeckSample]:
        assert self.measurement is not None, "only the predicted deck is measured"
        arrivals = self.measurement.arrivals(*measurement_window(step, self.time_step, self.prior_history))
        return faulted_samples(self.faults, step, arrivals)

    def observe(self, step: int) -> None:
        """The measurement samples that arrived during the step, to the predictor."""
        if self.predictor is None or self.measurement is None:
            return
        if step == 0 and not self.faults.faults:    # the prior history, thousands of samples: as arrays
            window = measurement_window(step, self.time_step, self.prior_history)
            columns = self.measurement.arrival_columns(*window)
            for sink in self.sinks:
                sink.add_many(*columns)
        else:
            samples = self.arrivals(step)
            for sink in self.sinks:
                feed(sink, samples)

    def with_forecast(self, step: int, estimate: DeckEstimate) -> DeckEstimate:
        """`estimate` (this step's) with its forecast, computed now if it was asked without."""
        if estimate.forecast is not None:
            return estimate
        if self.predictor is not None:
            forecast = self.predictor.forecast(step * self.time_step)
        elif self.sea is not None:
            forecast = oracle_forecast(self.sea, step, self.config)
        else:                   # the paper's heave: the MPC's own model, no forecast
            return estimate
        # not dataclasses.replace, whose generic copy costs several times this, every final-phase step
        return DeckEstimate(estimate.x, estimate.ship_speed, forecast, estimate.mean_height, estimate.converged,
                            estimate.status)

    def estimate(self, step: int, deck, ship_speed: float, forecast: bool = True) -> DeckEstimate:
        if self.predictor is not None:
            known = predicted_estimate(self.predictor, step * self.time_step, deck.x, ship_speed, forecast=False)
        else:
            known = DeckEstimate(deck.x, ship_speed, None, 0.0, True, "")
        return self.with_forecast(step, known) if forecast else known
