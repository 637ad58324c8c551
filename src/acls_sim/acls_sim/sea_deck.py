"""The deck on a real sea, and the deck as a ship's motion sensor measures it.

`SeaDeck`: the touchdown point's height, vertical rate and the ship's pitch,
as closed-form sums of wave components (frequency jittered in each bin, seeded
phase) seen at the encounter frequency and passed through the ship's RAOs. Any
time t can be asked, in any order, at any step size: the deck at t is the same.

`DeckMeasurement`: what the ship sends the aircraft. Samples taken on a fixed
grid (rate_hz), each with white noise drawn from the sample's index alone, each
arriving `latency` s after it was taken. `arrivals(t_start, t_end)` gives the
samples that arrived in (t_start, t_end], so a runner and a sim node asking for
the same steps get the same samples, whoever asks and however often.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from .deck import DeckState
from .sea import HarmonicSum, WaveSpectrum, encounter_frequency, synthesise
from .ship import Ship, touchdown_motion

MIN_COMPONENTS = 300
DEFAULT_COMPONENTS = 400     # a deck predictor's errors change by under 3 % from 400 to 3000


class DeckTruth(Protocol):
    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(height m, vertical rate m/s, pitch rad) of the touchdown point at sim time(s) t."""

    def evaluate_grid(self, start: float, spacing: float, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`evaluate` at t = start + k * spacing, k = 0..count-1."""


class SeaDeck:
    """Touchdown point of a ship under way in a long-crested random sea (z up, pitch bow-up, SI units)."""

    def __init__(self, spectrum: WaveSpectrum, ship: Ship, ship_speed: float, heading: float, lever_arm: float,
                 seed: int, components: int = DEFAULT_COMPONENTS):
        if components < MIN_COMPONENTS:
            raise ValueError(f"sea deck: {components} components; at least {MIN_COMPONENTS} (fewer repeat or "
                             "miss the spectrum's shape)")
        self.spectrum, self.ship = spectrum, ship
        self.ship_speed, self.heading, self.lever_arm = ship_speed, heading, lever_arm
        omega, wave = synthesise(spectrum, components, seed)
        heave, pitch = ship.raos(omega, ship_speed, heading)
        self.wave_frequency = omega
        self.encounter = encounter_frequency(omega, ship_speed, heading)
        self._wave = HarmonicSum(omega, wave[np.newaxis, :])
        # Heave and pitch combined per component before summing: one sum gives the point's height.
        self._deck = HarmonicSum(self.encounter,
                                 np.stack([wave * touchdown_motion(heave, pitch, lever_arm), wave * pitch]))
        self.pitch_coefficients = wave * pitch     # the pitch alone: Re sum c e^{j omega_e t}, rad

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(height m, vertical rate m/s, pitch rad) at sim time(s) t; arrays take the shape of t."""
        value, rate = self._deck.evaluate(t)
        return value[0], rate[0], value[1]

    def evaluate_grid(self, start: float, spacing: float, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`evaluate` at t = start + k * spacing, k = 0..count-1 (how the sim's blocks of instants are made)."""
        value, rate = self._deck.evaluate_grid(start, spacing, count)
        return value[0], rate[0], value[1]

    def state(self, x: float, t: float) -> DeckState:
        """The deck state at sim time t with the touchdown point at x: [z_C, w] is [height, rate]."""
        height, rate, pitch = self.evaluate(t)
        return DeckState(x=x, heave_state=np.array([float(height), float(rate)]), pitch=float(pitch))

    def height(self, t: np.ndarray | float) -> np.ndarray:
        return self.evaluate(t)[0]

    def rate(self, t: np.ndarray | float) -> np.ndarray:
        return self.evaluate(t)[1]

    def pitch(self, t: np.ndarray | float) -> np.ndarray:
        return self.evaluate(t)[2]

    def elevation(self, t: np.ndarray | float) -> np.ndarray:
        """m: the undisturbed wave at a fixed point (where the centre of gravity is at t = 0)."""
        return self._wave.evaluate(t)[0][0]


class PitchTrack:
    """The ship's pitch at any sim time, asked one instant at a time at times off the sim's grid (the air behind
    the ship carries the pitch of a moment ago): cubic Hermite between the closed form's values and rates on a
    fixed grid, evaluated a block at a time. Within 1e-7 of the pitch's standard deviation of the closed form (the
    50 ms grid is short against the shortest pitch period); the same t gives the same value however it was reached.
    """

    SPACING = 0.05      # s
    BLOCK = 512         # grid intervals per block

    def __init__(self, sea: SeaDeck):
        self._sum = HarmonicSum(sea.encounter, sea.pitch_coefficients[np.newaxis, :])
        self._blocks: dict[int, tuple[list[float], list[float]]] = {}

    def _block(self, b: int) -> tuple[list[float], list[float]]:
        if b not in self._blocks:
            if len(self._blocks) > 4:
                self._blocks.pop(min(self._blocks))
            value, rate = self._sum.evaluate_grid(b * self.BLOCK * self.SPACING, self.SPACING, self.BLOCK + 1)
            self._blocks[b] = value[0].tolist(), (rate[0] * self.SPACING).tolist()
        return self._blocks[b]

    def __call__(self, t: float) -> float:
        position = t / self.SPACING
        i = math.floor(position)
        b = i // self.BLOCK
        values, slopes = self._block(b)
        j, s = i - b * self.BLOCK, position - i
        s2, s3 = s * s, s * s * s
        return ((2 * s3 - 3 * s2 + 1) * values[j] + (s3 - 2 * s2 + s) * slopes[j]
                + (3 * s2 - 2 * s3) * values[j + 1] + (s3 - s2) * slopes[j + 1])


class DeckSample(NamedTuple):
    """One measurement of the touchdown point: taken at `time`, received at `arrival` (sim time, s).

    A named tuple, not a dataclass: thousands are made per landing (2400 for the prior history alone).
    """

    # the sample number on the measurement grid (time = index / rate_hz); the name hides tuple.index
    index: int          # type: ignore[assignment]
    time: float         # s
    arrival: float      # s
    height: float       # m
    rate: float         # m/s
    pitch: float        # rad


@dataclass(frozen=True)
class MeasurementNoise:
    """Standard deviations of the white noise on each measured quantity."""

    height: float     # m
    rate: float       # m/s
    pitch: float      # rad


class DeckMeasurement:
    """The ship's deck-motion sensor and data link: sampled, noisy, late; deterministic per sample index."""

    BLOCK = 512       # samples measured together (one vectorised truth evaluation, one noise draw)

    def __init__(self, truth: DeckTruth, rate_hz: float, noise: MeasurementNoise, latency: float, seed: int):
        if rate_hz <= 0.0 or latency < 0.0:
            raise ValueError("deck measurement: rate_hz > 0 and latency >= 0")
        self.truth, self.rate_hz, self.noise, self.latency, self.seed = truth, rate_hz, noise, latency, seed
        self._scale = np.array([noise.height, noise.rate, noise.pitch])
        self._blocks: dict[int, np.ndarray] = {}

    def _block(self, b: int) -> np.ndarray:
        """Measured [height, rate, pitch] (BLOCK, 3) of samples b*BLOCK...; noise from the block's own stream."""
        if b not in self._blocks:
            if len(self._blocks) > 8:
                self._blocks.clear()
            stream = np.random.SeedSequence(self.seed, spawn_key=(b + 2**31,))
            noise = np.random.default_rng(stream).standard_normal((self.BLOCK, 3))
            truth = self.truth.evaluate_grid(b * self.BLOCK / self.rate_hz, 1.0 / self.rate_hz, self.BLOCK)
            self._blocks[b] = np.stack(truth, axis=-1) + noise * self._scale
        return self._blocks[b]

    def _index_before(self, t: float) -> int:
        """Largest sample index that has arrived by sim time t (the 1e-9 absorbs the grid's rounding)."""
        return math.floor((t - self.latency) * self.rate_hz + 1e-9)

    def _rows(self, first: int, last: int) -> np.ndarray:
        """Measured [height, rate, pitch] (n, 3) of samples first..last (inclusive)."""
        first_block, last_block = first // self.BLOCK, last // self.BLOCK
        if first_block == last_block:       # one block (a step's sample or two): a view of it
            offset = first_block * self.BLOCK
            return self._block(first_block)[first - offset:last - offset + 1]
        parts = [self._block(b)[max(first, b * self.BLOCK) - b * self.BLOCK:min(last, (b + 1) * self.BLOCK - 1)
                                - b * self.BLOCK + 1] for b in range(first_block, last_block + 1)]
        return np.concatenate(parts) if parts else np.empty((0, 3))

    def samples(self, first: int, last: int) -> list[DeckSample]:
        """Samples first..last (inclusive) of the measurement grid, oldest first."""
        if first > last:
            return []
        rate_hz, latency = self.rate_hz, self.latency
        return [DeckSample(i, i / rate_hz, i / rate_hz + latency, height, rate, pitch)
                for i, (height, rate, pitch) in enumerate(self._rows(first, last).tolist(), first)]

    def arrivals(self, t_start: float, t_end: float) -> list[DeckSample]:
        """The samples that arrived in (t_start, t_end] of sim time, oldest first."""
        return self.samples(self._index_before(t_start) + 1, self._index_before(t_end))

    def arrival_columns(self, t_start: float, t_end: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """`arrivals` as the arrays (time, height, rate, pitch): the same numbers, for a window of thousands of
        samples (the prior history) without a tuple per sample."""
        first, last = self._index_before(t_start) + 1, self._index_before(t_end)
        rows = self._rows(first, last)
        return np.arange(first, first + len(rows)) / self.rate_hz, rows[:, 0], rows[:, 1], rows[:, 2]


def measurement_window(step: int, time_step: float, prior_history: float) -> tuple[float, float]:
    """(t_start, t_end]: the sim times whose arrivals step k carries; step 0 also brings the prior history."""
    t = step * time_step
    return (-prior_history if step == 0 else (step - 1) * time_step), t


class SeaTrack:
    """A sea deck's height, rate and pitch at the simulation's step instants k * time_step, evaluated a block of
    steps at a time (one vectorised sum; the closed form at the same instants to 1e-12 m over an hour). The
    plant reads its deck from it, and an oracle forecast on a grid of whole steps reads the same numbers, in
    the runner and in the nodes.
    """

    BLOCK = 250          # steps (5 s at 50 Hz)

    def __init__(self, sea: SeaDeck, time_step: float):
        self.sea, self.time_step = sea, time_step
        self._blocks: dict[int, np.ndarray] = {}
        self._rows: tuple[int, list[list[float]]] | None = None     # the plant's block as floats

    def _block(self, b: int) -> np.ndarray:
        if b not in self._blocks:
            if len(self._blocks) > 4:
                self._blocks.pop(min(self._blocks))
            grid = self.sea.evaluate_grid(b * self.BLOCK * self.time_step, self.time_step, self.BLOCK)
            self._blocks[b] = np.stack(grid, axis=-1)
        return self._blocks[b]

    def at_steps(self, steps: np.ndarray) -> np.ndarray:
        """(len(steps), 3): [height m, rate m/s, pitch rad] at each step (>= 0)."""
        steps = np.asarray(steps)
        blocks = steps // self.BLOCK
        out = np.empty((len(steps), 3))
        for b in np.unique(blocks):
            chosen = blocks == b
            out[chosen] = self._block(int(b))[steps[chosen] - b * self.BLOCK]
        return out

    def state(self, step: int, x: float) -> DeckState:
        b = step // self.BLOCK
        if self._rows is None or self._rows[0] != b:        # read a step at a time: as Python floats
            self._rows = (b, self._block(b).tolist())
        height, rate, pitch = self._rows[1][step - b * self.BLOCK]
        return DeckState(x=x, heave_state=np.array([height, rate]), pitch=pitch)
