"""Deck-motion predictor: the touchdown point's future height and rate from its noisy, late measurement alone.

Method (chosen by measurement; figures: RMS error over the deck's std at 2 s / 4 s,
frigate 70 m aft, SS5 head seas, 15 kn, 5 cm noise, 3 seeds x 20 min): an
autoregressive model of the deck height with an intercept, AR(40) at 2 Hz (20 s
of lags), fitted online by recursive least squares with forgetting 0.999 (a
memory of about 500 samples, 4 min): 0.12 / 0.25. Against it: AR(20) (10 s of
lags) 0.16 / 0.27; AR(60) 0.12 / 0.25 for twice the cost; 4 Hz with the same 20 s
of lags (AR(80)) 0.12 / 0.24, with 10 s (AR(40)) 0.16 / 0.26; forgetting 0.995
0.13 / 0.26, 0.9995 the same as 0.999. The raw measurements (20 Hz) are averaged
in blocks of 0.5 s, which takes the noise down by sqrt(10) before the model sees
it; the deck's energy (encounter periods 5-12 s) passes the average untouched.
The intercept keeps a deck whose mean is not 0 (in a first trial,
subtracting a 60 s running mean instead let its ripple into the fit: 0.20 against
0.16 at 2 s). A Kalman filter on a few
modes was not built: the 40-lag linear predictor already meets the targets
without choosing mode frequencies for each sea and ship.

The h-step forecast iterates the model (scipy.signal.lfilter) and its standard
deviation follows from the one-step residual variance through the model's
impulse response (psi-weights): var(h) = sigma^2 sum_{j<h} psi_j^2 (against the
errors actually made it is within 10 %).

Latency: the forecast is for sim time t onwards although the newest measurement
is older. The model is fitted on a fixed 2 Hz grid, but each forecast starts
from a lag vector re-averaged to end at the newest measurement (the model is time
invariant, so any 2 Hz spacing serves). The forecast is therefore recomputed on
each new measurement (20 Hz) and read from its piecewise cubic between them.
That halves the age of the newest information (0.3 s instead of 0.3-0.8 s) and
took the 4 s error from 0.30 to 0.25.

Mean deck height (`status().mean_height`): a 60 s exponential average of the
block means, the reference for heave-stabilised guidance (a glide slope anchored
at the deck's mean height, not at each wave).

Bad input: a measurement with a non-finite field, or one not newer than the last
accepted, is rejected and counted, never used. Until the model has `min_history`
s of samples, when the newest measurement is older than `max_age`, or while a gap
of more than a block lies inside the lags, the forecast says it has not converged
(and why, in `status().reason`) and holds the last measured height with the
deck's measured spread as its standard deviation.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.linalg import hankel
from scipy.signal import lfilter

from .deck_forecast import DeckForecast


@dataclass(frozen=True)
class PredictorConfig:
    measurement_rate_hz: float = 20.0    # the measurement's sample grid (sample i taken at i / rate)
    sample_rate_hz: float = 2.0          # the AR model's rate; divides the measurement rate
    order: int = 40                      # AR lags (20 s at 2 Hz)
    forgetting: float = 0.999            # RLS forgetting factor per model sample
    grid_step: float = 0.2               # s, forecast spacing (the MPC's prediction step)
    horizon: float = 6.0                 # s, forecast span (>= the MPC horizon; 6 s covers the final phase)
    min_history: float = 90.0            # s of model samples before the forecast is trusted
    max_age: float = 1.0                 # s: an older newest measurement makes the forecast stale
    mean_time_constant: float = 60.0     # s, of the mean deck height
    prior_std: float = 1.0               # m, forecast std before any measurement

    def __post_init__(self) -> None:
        ratio = self.measurement_rate_hz / self.sample_rate_hz
        if not (ratio >= 1.0 and abs(ratio - round(ratio)) < 1e-9):
            raise ValueError("deck predictor: sample_rate_hz must divide measurement_rate_hz")
        if self.order < 1 or not 0.9 < self.forgetting <= 1.0 or not 0.0 < self.grid_step <= self.horizon:
            raise ValueError("deck predictor: order >= 1, forgetting in (0.9, 1], 0 < grid_step <= horizon")

    @cached_property
    def grid_offsets(self) -> np.ndarray:
        """s from a forecast's origin to each of its points (read-only)."""
        offsets = self.grid_step * np.arange(round(self.horizon / self.grid_step) + 1)
        offsets.setflags(write=False)
        return offsets

    @property
    def lead_steps(self) -> int:
        """Model steps of lead the forecast's variance covers: past the horizon by the oldest a converged
        forecast's newest measurement can be (max_age), with a margin."""
        return math.ceil((self.horizon + self.max_age + 0.5) * self.sample_rate_hz) + 3

    @property
    def block(self) -> int:
        """Measurements averaged into one model sample."""
        return round(self.measurement_rate_hz / self.sample_rate_hz)


@dataclass(frozen=True)
class PredictorStatus:
    converged: bool
    reason: str              # why not converged ("" when converged)
    accepted: int            # measurements used
    rejected: int            # measurements refused (non-finite, or not newer than the last)
    history: float           # s of model samples since the start
    mean_height: float       # m, slow mean of the deck height (nan before any measurement)
    residual_std: float      # m, one-step residual of the model (nan before it is fitted)


class DeckPredictor:
    def __init__(self, config: PredictorConfig = PredictorConfig()):
        self.config = c = config
        k, p = c.block, c.order
        self._raw_len = (p + 2) * k
        self._raw = np.full(self._raw_len, np.nan)     # height by measurement index modulo _raw_len
        self._newest: int | None = None                 # index of the newest accepted measurement
        self._processed = 0                             # model samples made up to this block
        self._y = np.full(p + 1, np.nan)                # newest model samples, oldest first
        self._finite_run = 0                            # how many of the newest model samples are finite
        self._coefficients = np.zeros(p + 1)            # [a_1 .. a_p, c] of y_j = c + sum a_i y_{j-i}
        self._phi = np.ones(p + 1)                      # the regressors [y_{j-1} .. y_{j-p}, 1]
        self._P = np.eye(p + 1) * 1e3
        self._residual_var = math.nan
        self._signal = (math.nan, math.nan)              # slow mean and variance of the model samples
        self._blocks = 0
        self._updates = 0
        self.accepted = 0
        self.rejected = 0
        self._cache: tuple | None = None
        self._status: tuple | None = None                 # (what it depends on, the status)
        self._variance_steps = np.arange(c.lead_steps + 1)     # the variance's abscissa, in model steps
        self._model_cache: tuple | None = None
        self._last_height = math.nan
        self._gap_end: int | None = None                  # index ending the last outage longer than a block

    # -- input -------------------------------------------------------------------------------------------
    def add(self, time: float, height: float, rate: float = 0.0, pitch: float = 0.0) -> bool:
        """One measurement taken at sim `time`; False (and counted) if refused."""
        try:
            time, height = float(time), float(height)
            finite = (math.isfinite(time) and math.isfinite(height) and math.isfinite(float(rate))
                      and math.isfinite(float(pitch)))
        except (TypeError, ValueError):
            finite = False
        if not finite:
            self.rejected += 1
            return False
        index = round(time * self.config.measurement_rate_hz)
        if self._newest is not None and index <= self._newest:
            self.rejected += 1
            return False
        k = self.config.block
        if self._newest is None:
            self._processed = index // k - 1        # a first, partial block still counts
        else:
            if index - self._newest > k:           # a block's worth lost: the lags bridge no such gap
                self._gap_end = index
            for missing in range(max(self._newest + 1, index - self._raw_len), index):
                self._raw[missing % self._raw_len] = np.nan
        self._raw[index % self._raw_len] = height
        self._newest = index
        self._last_height = height
        self.accepted += 1
        done = (index + 1) // k - 1                 # the newest block whose last measurement is due
        oldest_held = (index - self._raw_len) // k + 1
        for block in range(max(self._processed + 1, done - self.config.order), done + 1):
            self._model_sample(block if block >= oldest_held else None)
        self._processed = max(self._processed, done)
        return True

    def add_many(self, time: np.ndarray, height: np.ndarray, rate: np.ndarray, pitch: np.ndarray) -> int:
        """Measurements oldest first, exactly as `add` one by one would take them; the number accepted.

        A run of consecutive, finite samples (the prior history at the start, 2400 of them) goes in a block at
        a time: the model sees the same block means in the same order, but without `add`'s per-sample work.
        """
        time, height = np.asarray(time, dtype=float), np.asarray(height, dtype=float)
        n = len(time)
        index = np.rint(time * self.config.measurement_rate_hz).astype(np.int64)
        consecutive = (n > 1 and bool(np.all(np.diff(index) == 1))
                       and (self._newest is None or int(index[0]) == self._newest + 1)
                       and all(np.all(np.isfinite(v)) for v in (time, height, rate, pitch)))
        if not consecutive:
            return sum(self.add(*values) for values in zip(time, height, rate, pitch, strict=True))
        k, first = self.config.block, int(index[0])
        if self._newest is None:
            self._processed = first // k - 1
        written = first                    # the next index to write into the ring
        blocks = range(self._processed + 1, (first + n) // k)
        if blocks and first > blocks[0] * k:     # a first block begun before these samples: through the ring
            end = (blocks[0] + 1) * k
            self._raw[np.arange(written, end) % self._raw_len] = height[:end - first]
            written = end
            self._model_sample(blocks[0])
            blocks = blocks[1:]
        if blocks:                               # whole blocks of these samples: their means at once
            start, end = blocks[0] * k - first, (blocks[-1] + 1) * k - first
            for mean in (height[start:end].reshape(-1, k).sum(axis=1) / k).tolist():
                self._model_value(mean)
        last = first + n                         # the ring keeps the newest of the rest
        tail = np.arange(max(written, last - self._raw_len), last)
        self._raw[tail % self._raw_len] = height[tail - first]
        self._newest = last - 1
        self._last_height = float(height[-1])
        self.accepted += n
        self._processed = max(self._processed, last // k - 1)
        return n

    def _block_mean(self, last_index: int, count: int) -> np.ndarray:
        """Means of `count` consecutive blocks of measurements ending at `last_index`, oldest first (nan: empty)."""
        k = self.config.block
        first = (last_index - count * k + 1) % self._raw_len
        if first + count * k <= self._raw_len:      # not across the ring's end: a view
            values = self._raw[first:first + count * k].reshape(count, k)
        else:
            values = self._raw[np.arange(first, first + count * k) % self._raw_len].reshape(count, k)
        valid = np.isfinite(values)
        if valid.all():
            return values.sum(axis=1) / k
        n = valid.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(n > 0, np.where(valid, values, 0.0).sum(axis=1) / n, np.nan)

    def _model_sample(self, block: int | None) -> None:
        """The block's mean becomes the newest model sample (None: a block lost in an outage longer than the
        buffer); the RLS takes it when its regressors are all there."""
        self._model_value(math.nan if block is None else
                          float(self._block_mean((block + 1) * self.config.block - 1, 1)[0]))

    def _model_value(self, y: float) -> None:
        """A block mean y (nan: none) as the newest model sample; the RLS update."""
        c = self.config
        self._y[:-1] = self._y[1:]
        self._y[-1] = y
        if not math.isfinite(y):
            self._finite_run = 0
            return
        self._finite_run += 1
        self._blocks += 1
        window = c.mean_time_constant * c.sample_rate_hz
        # A plain average until the window is full, then exponential: the first samples do not linger.
        alpha = 1.0 / min(self._blocks, window)
        mean, var = self._signal
        if math.isnan(mean):
            mean, var = y, 0.0
        else:
            mean += alpha * (y - mean)
            var += alpha * ((y - mean) ** 2 - var)
        self._signal = (mean, var)
        if self._finite_run <= c.order:                # a lag is missing: no regressors
            return
        phi = self._phi
        phi[:-1] = self._y[-2::-1]                      # newest lag first, then the intercept's regressor
        error = float(y - phi @ self._coefficients)
        p_phi = self._P @ phi
        denominator = float(c.forgetting + phi @ p_phi)
        self._coefficients = self._coefficients + p_phi / denominator * error
        # P - P phi phi' P / den, as the outer product of one vector with itself: exactly symmetric
        # (s_i s_j == s_j s_i), so P stays symmetric without re-symmetrising it each update.
        scaled = p_phi / math.sqrt(denominator)
        self._P -= scaled[:, np.newaxis] * scaled
        self._P /= c.forgetting
        self._updates += 1
        # One-step residual variance from a priori errors (honest), once the coefficients have settled
        # (2 x order updates), averaged over the mean's time constant.
        settled = self._updates - 2 * c.order
        if settled > 0:
            weight = 1.0 / min(settled, window)
            self._residual_var = error * error if settled == 1 else (
                self._residual_var + weight * (error * error - self._residual_var))

    @property
    def _theta(self) -> np.ndarray:
        return self._coefficients[:-1]

    @property
    def _offset(self) -> float:
        return float(self._coefficients[-1])

    # -- output ------------------------------------------------------------------------------------------
    def status(self, t: float) -> PredictorStatus:
        c = self.config
        stale = self._newest is not None and t - self._newest / c.measurement_rate_hz > c.max_age
        # Asked every step, and unchanged until a measurement is taken or refused (unless stale: its reason
        # says the age); every change of the model's state comes with one of the two counts.
        key = (self.accepted, self.rejected)
        if not stale and self._status is not None and self._status[0] == key:
            return self._status[1]
        history = self._blocks / c.sample_rate_hz
        reason = ""
        if self._newest is None:
            reason = "no deck measurement yet"
        elif history < c.min_history or not math.isfinite(self._residual_var):
            reason = f"warming up: {history:.1f} of {c.min_history:g} s of deck history"
        elif stale:
            reason = f"stale: newest deck measurement {t - self._newest / c.measurement_rate_hz:.2f} s old"
        elif self._gap_end is not None and self._newest - self._gap_end < c.order * c.block:
            since = (self._newest - self._gap_end) / c.measurement_rate_hz
            reason = (f"recovering: a gap in the deck measurement {since:.1f} s ago, inside the model's "
                      f"{c.order / c.sample_rate_hz:g} s of lags")
        status = PredictorStatus(reason == "", reason, self.accepted, self.rejected, history, self._signal[0],
                                 math.sqrt(self._residual_var) if math.isfinite(self._residual_var) else math.nan)
        self._status = None if stale else (key, status)
        return status

    def forecast(self, t: float) -> DeckForecast:
        """The deck on the grid t, t + grid_step, ... t + horizon (sim time)."""
        c = self.config
        grid = t + c.grid_offsets
        if not self.status(t).converged:
            return self._hold(grid)
        path, variance, origin = self._path()
        lead = (grid - origin) * c.sample_rate_hz
        std = np.sqrt(np.interp(lead, self._variance_steps, variance))
        height, slope = _evaluate(path, lead + _PAST)
        return DeckForecast(grid, height, slope * c.sample_rate_hz, std, True)

    def _hold(self, grid: np.ndarray) -> DeckForecast:
        height = self._last_height if self._newest is not None else 0.0
        _, var = self._signal
        std = math.sqrt(var) if math.isfinite(var) and var > 0.0 else self.config.prior_std
        n = len(grid)
        return DeckForecast(grid, np.full(n, height), np.zeros(n), np.full(n, std), False)

    def _path(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The forecast from the newest measurement: its interpolant's coefficients over model samples counted
        from _PAST before the origin, the variance per model step of lead, and the origin (newest block's centre)."""
        if self._cache is not None and self._cache[0] == self._newest:
            return self._cache[1:]
        c, newest = self.config, self._newest
        assert newest is not None, "a forecast is only asked for once a measurement is in"
        lags = self._block_mean(newest, c.order)    # never empty: a longer gap unconverges
        origin = (newest - (c.block - 1) / 2.0) / c.measurement_rate_hz
        a, continuation, variance = self._model()
        future = lfilter([1.0], a, np.full(len(variance), self._offset), zi=continuation @ lags[::-1])[0]
        path = _interpolant(np.concatenate([lags[-_PAST - 1:], future]))
        self._cache = (self._newest, path, variance, origin)
        return path, variance, origin

    def _model(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per model update: the AR polynomial, the map from lags to the filter state that continues them
        (what lfiltic computes), and the forecast variance per step of lead."""
        if self._model_cache is not None and self._model_cache[0] == self._updates:
            return self._model_cache[1:]
        c = self.config
        steps = c.lead_steps
        a = np.concatenate([[1.0], -self._theta])
        impulse = np.zeros(steps)
        impulse[0] = 1.0
        psi = lfilter([1.0], a, impulse)
        variance = self._residual_var * np.concatenate([[0.0], np.cumsum(psi * psi)])
        self._model_cache = (self._updates, a, hankel(self._theta), variance)
        return self._model_cache[1:]


_PAST = 2      # model samples kept before the origin, so that the interpolation starts centred
# Four-point Lagrange cubic on each interval [i, i + 1] from the samples i - 1 ... i + 2, as coefficients of
# u^3, u^2, u, 1 (u the position inside the interval, in samples).
_LAGRANGE = np.array([[-1 / 6, 1 / 2, -1 / 2, 1 / 6], [1 / 2, -1.0, 1 / 2, 0.0], [-1 / 3, -1 / 2, 1.0, -1 / 6],
                      [0.0, 1.0, 0.0, 0.0]])


def _interpolant(values: np.ndarray) -> np.ndarray:
    """Piecewise cubic through equally spaced values (position in samples): (4, intervals) coefficients of
    u^3, u^2, u, 1 on the intervals [1, 2], [2, 3], ... (u the position inside the interval).

    Local four-point cubics rather than a scipy interpolating spline: the spline's solve (70-200 us) would
    be paid at every measurement, 20 times a second; this costs a few us and errs by (w dt)^4 / 40, about
    0.1 % of the deck's amplitude at 2 Hz.
    """
    return _LAGRANGE @ values[_windows(len(values))].T


@functools.cache
def _windows(length: int) -> np.ndarray:
    """Indices (length - 3, 4) of the four samples around each interval (a sliding window, as one gather)."""
    return np.arange(length - 3)[:, None] + np.arange(4)


def _evaluate(coefficients: np.ndarray, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The piecewise cubic and its slope at positions (in samples), extended by the end intervals beyond them.

    The sum in ascending powers, as scipy's PPoly evaluates it (the same numbers to the last bit), without
    PPoly's per-call overhead: the MPC reads a forecast every step of the final phase.
    """
    interval = np.minimum(np.maximum(np.floor(position).astype(np.intp) - 1, 0), coefficients.shape[1] - 1)
    u = position - (interval + 1.0)
    c3, c2, c1, c0 = coefficients[:, interval]
    u2 = u * u
    return c0 + c1 * u + c2 * u2 + c3 * (u2 * u), c1 + (2.0 * c2) * u + (3.0 * c3) * u2
