"""What the landing system knows of the ramp's height: its forecast on the MPC's grid, predicted or true.

The ramp lies `ramp_distance` d aft of the touchdown point (acls_sim.deck_geometry), so its
height is z_ramp = z_TD - d theta (pitch bow-up, the small-angle model of the ship's RAOs):
at a carrier's 65 m a 1 deg pitch moves it 1.1 m, more than the heave does at short periods.

- "predicted": a second channel of the deck predictor (`acls_control.deck_predictor`, the same
  AR model fitted online by RLS, with its psi-weight standard deviation), fed the ramp height
  computed from each measured touchdown-point height and pitch. The pitch noise enters it as
  d times its std (0.1 deg at 65 m: 0.11 m), and the channel's own residuals say so in its std.
  A second channel rather than heave and pitch forecast apart: one model, one honest std,
  without a cross-covariance of two forecasts to estimate.
- "oracle": the sea deck's true ramp height and rate on the same grid (std 0), as the
  touchdown point's oracle forecast is made.

`RampListener` is what a flight knows (the runner's `DeckObserver` feeds it the samples it
feeds the touchdown point's predictor, the MPC node each measurement message's: the same
numbers); `RampObserver` the same with a measurement of its own, for a ramp studied alone.
The forecast has the `DeckForecast` form (height = the ramp's), so whatever reads the touchdown
point's forecast reads this one the same way.
"""
from __future__ import annotations

import numpy as np

from acls_sim.faults import FaultSchedule, faulted_samples
from acls_sim.scenario import Scenario
from acls_sim.sea_deck import SeaTrack, measurement_window

from .deck_forecast import DeckForecast
from .deck_knowledge import feed, oracle_forecast, predictor_config
from .deck_predictor import DeckPredictor, PredictorConfig, PredictorStatus


def ramp_height(height, pitch, ramp_distance: float):
    """Height of the point `ramp_distance` m aft of the touchdown point (arrays or floats)."""
    return height - ramp_distance * pitch


class RampPredictor:
    """The deck predictor's method on the ramp's height: `add` takes the touchdown point's measurement."""

    def __init__(self, ramp_distance: float, config: PredictorConfig | None = None):
        self.ramp_distance = ramp_distance
        self.channel = DeckPredictor(config or PredictorConfig())

    @property
    def config(self) -> PredictorConfig:
        return self.channel.config

    def add(self, time: float, height: float, rate: float = 0.0, pitch: float = 0.0) -> bool:
        # the rate is not the ramp's (its pitch rate is not measured); the model reads heights alone
        return self.channel.add(time, ramp_height(float(height), float(pitch), self.ramp_distance), rate, pitch)

    def add_many(self, time: np.ndarray, height: np.ndarray, rate: np.ndarray, pitch: np.ndarray) -> int:
        pitch = np.asarray(pitch, dtype=float)
        return self.channel.add_many(time, ramp_height(np.asarray(height, dtype=float), pitch, self.ramp_distance),
                                     rate, pitch)

    def status(self, t: float) -> PredictorStatus:
        return self.channel.status(t)

    def forecast(self, t: float) -> DeckForecast:
        """The ramp's height, rate and std on the grid t, t + grid_step, ... (sim time)."""
        return self.channel.forecast(t)


def oracle_ramp_forecast(sea: SeaTrack, step: int, config: PredictorConfig, ramp_distance: float) -> DeckForecast:
    """The sea deck's true ramp on the predictor's grid from step k (the touchdown point's oracle, moved aft)."""
    touchdown = oracle_forecast(sea, step, config)
    grid = touchdown.time
    stride = config.grid_step / sea.time_step
    if abs(stride - round(stride)) < 1e-9:      # the plant's own numbers, as the touchdown point's oracle
        pitch = sea.at_steps(step + round(stride) * np.arange(len(grid)))[:, 2]
    else:
        pitch = sea.sea.evaluate(grid)[2]
    # the track keeps no pitch rate: the closed form's central difference (1 ms: error ~1e-9 rad/s)
    h = 1e-3
    pitch_rate = (sea.sea.evaluate(grid + h)[2] - sea.sea.evaluate(grid - h)[2]) / (2.0 * h)
    return DeckForecast(grid, ramp_height(touchdown.height, pitch, ramp_distance),
                        touchdown.rate - ramp_distance * pitch_rate, np.zeros(len(grid)), True)


def ramp_forecast(predictor: RampPredictor | None, sea: SeaTrack | None, step: int, time_step: float,
                  config: PredictorConfig, ramp_distance: float) -> DeckForecast | None:
    """Step k's ramp forecast: its prediction channel's (predicted), the sea's true ramp (oracle), or None."""
    if predictor is not None:
        return predictor.forecast(step * time_step)
    if sea is not None:
        return oracle_ramp_forecast(sea, step, config, ramp_distance)
    return None


class RampListener:
    """The ramp as a flight knows it: a prediction channel fed the deck measurement's samples (predicted; a
    `SampleSink`: the runner's `DeckObserver` feeds it the samples it feeds the deck predictor, the MPC node
    those of each step's measurement message, so both give the same numbers), or the sea's true ramp (oracle)."""

    def __init__(self, scenario: Scenario, sea: SeaTrack | None):
        self.ramp_distance = scenario.deck_geometry().ramp_distance
        self.time_step = scenario.simulation.time_step
        self.config = predictor_config(scenario)
        self.sea = sea
        predicted = scenario.controller.deck == "predicted"
        self.predictor = RampPredictor(self.ramp_distance, self.config) if predicted else None

    def add(self, time: float, height: float, rate: float = 0.0, pitch: float = 0.0) -> bool:
        assert self.predictor is not None, "only a predicted deck's ramp is fed samples"
        return self.predictor.add(time, height, rate, pitch)

    def add_many(self, time: np.ndarray, height: np.ndarray, rate: np.ndarray, pitch: np.ndarray) -> int:
        assert self.predictor is not None, "only a predicted deck's ramp is fed samples"
        return self.predictor.add_many(time, height, rate, pitch)

    def forecast(self, step: int) -> DeckForecast | None:
        return ramp_forecast(self.predictor, self.sea, step, self.time_step, self.config, self.ramp_distance)


class RampObserver:
    """The ramp as the runner knows it: `observe(step)` once a step, then `forecast(step)`.

    Predicted: its own channel fed the measurement samples that arrived by each step (the prior history
    first), exactly those the touchdown point's predictor gets. Oracle: the sea's true ramp. None of this
    exists on the paper's heave (no ship, no pitch): `forecast` gives None.
    """

    def __init__(self, scenario: Scenario, sea: SeaTrack | None = None):
        self.ramp_distance = scenario.deck_geometry().ramp_distance
        self.time_step = scenario.simulation.time_step
        self.config = predictor_config(scenario)
        if sea is None and (deck := scenario.sea_deck()) is not None:
            sea = SeaTrack(deck, self.time_step)
        self.sea = sea
        predicted = scenario.controller.deck == "predicted"
        self.measurement = scenario.deck_measurement_model(sea.sea) if predicted and sea is not None else None
        self.prior_history = scenario.deck_measurement.prior_history
        self.faults = FaultSchedule(scenario.faults, self.time_step)     # the sim's, on the measurement
        self.predictor = RampPredictor(self.ramp_distance, self.config) if self.measurement is not None else None

    def observe(self, step: int) -> None:
        if self.predictor is None:
            return
        assert self.measurement is not None, "a predictor is made only with its measurement"
        window = measurement_window(step, self.time_step, self.prior_history)
        if step == 0 and not self.faults.faults:
            self.predictor.add_many(*self.measurement.arrival_columns(*window))
        else:
            feed(self.predictor, faulted_samples(self.faults, step, self.measurement.arrivals(*window)))

    def forecast(self, step: int) -> DeckForecast | None:
        return ramp_forecast(self.predictor, self.sea, step, self.time_step, self.config, self.ramp_distance)
