"""Deck predictor: accuracy on a seeded SS5 deck, honest standard deviations, latency, bad input, convergence."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from acls_control.deck_predictor import DeckPredictor, PredictorConfig
from acls_sim.scenario import shipped_scenario

HORIZONS = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])


def sea_and_measurement(seed=3, latency=None, name="ss5_frigate"):
    scenario = shipped_scenario(name)
    measurement = dataclasses.replace(scenario.deck_measurement, seed=seed + 50)
    if latency is not None:
        measurement = dataclasses.replace(measurement, latency=latency)
    scenario = dataclasses.replace(scenario, sea=dataclasses.replace(scenario.sea, seed=seed),
                                   deck_measurement=measurement)
    deck = scenario.sea_deck()
    return deck, scenario.deck_measurement_model(deck)


class Feed:
    """Hands the predictor the measurements that have arrived by each sim time, as a runner would."""

    def __init__(self, measurement, predictor, start):
        self.measurement, self.predictor, self.last, self.newest = measurement, predictor, start, None

    def until(self, t):
        for s in self.measurement.arrivals(self.last, t):
            self.predictor.add(s.time, s.height, s.rate, s.pitch)
            self.newest = s
        self.last = t


def forecast_errors(seed=3, duration=600.0, history=150.0, latency=None):
    """(forecast errors, holding-the-last-value errors, forecast stds) at HORIZONS, one forecast per second."""
    deck, measurement = sea_and_measurement(seed, latency)
    predictor = DeckPredictor()
    feed = Feed(measurement, predictor, -history)
    errors, held, stds = [], [], []
    for t in np.arange(0.0, duration, 1.0):
        feed.until(t)
        forecast = predictor.forecast(t)
        assert forecast.converged, predictor.status(t).reason
        truth = deck.height(t + HORIZONS)
        errors.append(forecast.height_at(t + HORIZONS) - truth)
        held.append(feed.newest.height - truth)
        stds.append(forecast.std_at(t + HORIZONS))
    deck_std = deck.height(np.arange(0.0, duration, 0.5)).std()
    rms = [np.sqrt(np.mean(np.square(x), axis=0)) for x in (errors, held, stds)]
    return rms[0] / deck_std, rms[1] / deck_std, rms[2] / deck_std


def test_ss5_forecast_meets_the_targets_and_beats_holding_the_last_value():
    """Frigate, SS5 head seas, 15 kn, 70 m aft, 5 cm noise, 50 ms latency: RMS error over the deck's std at
    most 0.20 at 2 s and 0.30 at 4 s (issue 9); holding the newest measurement errs by more than the deck moves."""
    ratio, held, _ = forecast_errors()
    assert ratio[1] <= 0.20 and ratio[3] <= 0.30, ratio
    assert np.all(ratio < held / 3.0) and held[1] > 1.0


def test_forecast_standard_deviation_is_honest():
    """The psi-weight standard deviation against the errors actually made, 1-6 s ahead, two seeds."""
    for seed in (3, 4):
        ratio, _, std = forecast_errors(seed, duration=400.0)
        assert np.all((std > 0.8 * ratio) & (std < 1.25 * ratio)), (seed, ratio, std)
        assert np.all(np.diff(std) >= 0.0)          # less is known further ahead


def test_forecast_is_for_now_although_the_measurement_is_late():
    """With 0.5 s of latency the forecast's value at t (its first point) is much nearer the deck at t than the
    newest measurement, which shows the deck 0.5 s ago."""
    deck, measurement = sea_and_measurement(latency=0.5)
    predictor = DeckPredictor()
    feed = Feed(measurement, predictor, -150.0)
    now, late = [], []
    for t in np.arange(0.0, 200.0, 0.5):
        feed.until(t)
        forecast = predictor.forecast(t)
        assert forecast.time[0] == t and forecast.span >= 6.0 - 1e-9
        now.append(forecast.height[0] - deck.height(t))
        late.append(feed.newest.height - deck.height(t))
    assert np.sqrt(np.mean(np.square(now))) < 0.3 * np.sqrt(np.mean(np.square(late)))


def test_rate_forecast_follows_the_deck_rate():
    deck, measurement = sea_and_measurement()
    predictor = DeckPredictor()
    feed = Feed(measurement, predictor, -150.0)
    errors = []
    for t in np.arange(0.0, 200.0, 1.0):
        feed.until(t)
        forecast = predictor.forecast(t)
        errors.append(forecast.rate_at(t + 2.0) - deck.rate(t + 2.0))
    assert np.sqrt(np.mean(np.square(errors))) < 0.25 * deck.rate(np.arange(0.0, 200.0, 0.5)).std()


def test_bad_measurements_are_rejected_counted_and_never_used():
    _, measurement = sea_and_measurement()
    clean, dirty = DeckPredictor(), DeckPredictor()
    bad = [(math.nan, 0.0, 0.0), (math.inf, 0.0, 0.0), (0.0, math.nan, 0.0), (0.0, 0.0, -math.inf)]
    samples = measurement.arrivals(-120.0, 10.0)
    for k, s in enumerate(samples):
        clean.add(s.time, s.height, s.rate, s.pitch)
        if k % 7 == 0:                                   # a corrupt copy arrives first
            height, rate, pitch = bad[(k // 7) % len(bad)]
            assert not dirty.add(s.time, s.height + height, s.rate + rate, s.pitch + pitch)
        assert dirty.add(s.time, s.height, s.rate, s.pitch)
        if k % 11 == 0:                                  # a repeat, and one from the past
            assert not dirty.add(s.time, s.height, s.rate, s.pitch)
            assert not dirty.add(s.time - 1.0, s.height, s.rate, s.pitch)
    assert not dirty.add(float("nan"), 0.0) and not dirty.add("a", 0.0)
    expected_rejected = len(range(0, len(samples), 7)) + 2 * len(range(0, len(samples), 11)) + 2
    assert dirty.status(10.0).rejected == expected_rejected and clean.status(10.0).rejected == 0
    assert dirty.status(10.0).accepted == clean.status(10.0).accepted == len(samples)
    a, b = clean.forecast(10.0), dirty.forecast(10.0)
    assert a.converged and np.array_equal(a.height, b.height) and np.array_equal(a.std, b.std)


def test_not_converged_until_enough_history_and_says_why():
    deck, measurement = sea_and_measurement()
    predictor = DeckPredictor()
    first = predictor.forecast(0.0)
    assert not first.converged and "no deck measurement" in predictor.status(0.0).reason
    assert np.all(np.isfinite(first.std)) and np.all(first.std > 0.0)
    feed = Feed(measurement, predictor, 0.0)
    feed.until(30.0)
    forecast = predictor.forecast(30.0)
    status = predictor.status(30.0)
    assert not forecast.converged and status.reason.startswith("warming up")
    assert np.all(forecast.height == feed.newest.height)            # holds the newest, with the deck's spread
    assert forecast.std[0] == pytest.approx(deck.height(np.arange(0.0, 30.0, 0.5)).std(), rel=0.3)
    feed.until(PredictorConfig().min_history + 5.0)
    assert predictor.forecast(PredictorConfig().min_history + 5.0).converged


def test_an_outage_makes_the_forecast_stale_then_recovering():
    _, measurement = sea_and_measurement()
    predictor = DeckPredictor()
    for s in measurement.arrivals(-200.0, 0.0):
        predictor.add(s.time, s.height, s.rate, s.pitch)
    assert predictor.forecast(0.0).converged
    assert not predictor.forecast(1.5).converged and predictor.status(1.5).reason.startswith("stale")
    for s in measurement.arrivals(3.0, 10.0):                         # 3 s lost
        predictor.add(s.time, s.height, s.rate, s.pitch)
    assert predictor.status(10.0).reason.startswith("recovering")
    for s in measurement.arrivals(10.0, 30.0):
        predictor.add(s.time, s.height, s.rate, s.pitch)
    assert predictor.forecast(30.0).converged


def test_mean_deck_height_and_an_offset_deck():
    """A deck whose mean is 2 m up: the slow mean finds it and the forecast keeps it (the model's intercept)."""
    deck, measurement = sea_and_measurement()
    predictor = DeckPredictor()
    for s in measurement.arrivals(-300.0, 0.0):
        predictor.add(s.time, s.height + 2.0, s.rate, s.pitch)
    assert predictor.status(0.0).mean_height == pytest.approx(2.0, abs=0.1)
    forecast = predictor.forecast(0.0)
    errors = forecast.height - (deck.height(forecast.time) + 2.0)
    assert abs(errors.mean()) < 0.2 and np.sqrt(np.mean(errors ** 2)) < 0.5 * deck.height(
        np.arange(0.0, 300.0, 0.5)).std()


def test_deterministic_and_independent_of_how_often_it_is_asked():
    _, measurement = sea_and_measurement()
    every_step, every_second = DeckPredictor(), DeckPredictor()
    feeds = [Feed(measurement, p, -150.0) for p in (every_step, every_second)]
    results = {}
    for k in range(1000):
        t = k * 0.02
        feeds[0].until(t)
        forecast = every_step.forecast(t)
        if k % 50 == 0:
            feeds[1].until(t)
            again = every_second.forecast(t)
            results[k] = (forecast, again)
    for forecast, again in results.values():
        assert np.array_equal(forecast.height, again.height) and np.array_equal(forecast.rate, again.rate)


def predictor_state(p: DeckPredictor) -> list:
    return [p._raw, p._y, p._theta, p._offset, p._P, p._residual_var, p._signal, p._newest, p._processed,
            p._blocks, p._updates, p.accepted, p.rejected, p._last_height, p._gap_end]


def test_a_bulk_feed_is_the_same_predictor_as_one_sample_at_a_time():
    """add_many (the prior history at step 0, each step's arrivals) equals add one by one, bit for bit, also
    across an outage, a refused sample and a sample out of order."""
    _, measurement = sea_and_measurement()
    one, bulk = DeckPredictor(), DeckPredictor()
    windows = [(-120.0, 0.0)] + [(k * 0.02, (k + 1) * 0.02) for k in range(3000)]
    for n, (start, end) in enumerate(windows):
        samples = measurement.arrivals(start, end)
        if 1000 <= n < 1040:              # a 0.8 s outage: longer than a block
            samples = []
        if n == 1500 and samples:         # a sample that is not finite
            samples = [samples[0]._replace(height=math.nan), *samples[1:]]
        if n == 2000 and samples:         # one sent again: not newer than the last
            samples = [*samples, samples[-1]]
        for s in samples:
            one.add(s.time, s.height, s.rate, s.pitch)
        if samples:
            bulk.add_many(*np.array([(s.time, s.height, s.rate, s.pitch) for s in samples]).T)
        if n in (0, 999, 1040, 1100, 1501, 2001, 3000):
            for a, b in zip(predictor_state(one), predictor_state(bulk), strict=True):
                assert (a is None and b is None) or np.array_equal(np.asarray(a, dtype=float),
                                                                   np.asarray(b, dtype=float), equal_nan=True), n
            t = end
            assert np.array_equal(one.forecast(t).height, bulk.forecast(t).height)
    assert one.rejected == 2 and one.status(3000 * 0.02).converged


def test_the_forecast_cubic_is_scipys_ppoly_to_the_last_bit():
    """The predictor evaluates its local cubics itself (PPoly's per-call cost, every control step): the values
    and slopes are PPoly's, inside the intervals, on their ends and beyond them."""
    from scipy.interpolate import PPoly

    from acls_control.deck_predictor import _evaluate, _interpolant

    values = np.random.default_rng(5).standard_normal(24)
    coefficients = _interpolant(values)
    curve = PPoly(coefficients, np.arange(1.0, len(values) - 1.0))
    position = np.concatenate([np.random.default_rng(6).uniform(-1.0, 25.0, 500), np.arange(0.0, 25.0)])
    height, slope = _evaluate(coefficients, position)
    assert np.array_equal(height, curve(position)) and np.array_equal(slope, curve.derivative()(position))


def test_the_status_follows_every_measurement_and_the_clock():
    """The status is kept between measurements: a refused sample, a new one and the passing of time still show."""
    _, measurement = sea_and_measurement()
    predictor = DeckPredictor()
    for s in measurement.arrivals(-120.0, 0.0):
        predictor.add(s.time, s.height, s.rate, s.pitch)
    before = predictor.status(0.0)
    assert before.converged and predictor.status(0.0) is before
    predictor.add(0.05, math.nan)
    assert predictor.status(0.0).rejected == before.rejected + 1
    (s,) = measurement.arrivals(0.0, 0.06)
    predictor.add(s.time, s.height, s.rate, s.pitch)
    assert predictor.status(0.06).accepted == before.accepted + 1
    old = [predictor.status(t).reason for t in (1.5, 2.5)]
    assert old[0] != old[1] and all(reason.startswith("stale") for reason in old)
    assert predictor.status(0.06).converged


def test_the_rls_covariance_stays_exactly_symmetric():
    _, measurement = sea_and_measurement()
    predictor = DeckPredictor()
    for s in measurement.arrivals(-300.0, 0.0):
        predictor.add(s.time, s.height, s.rate, s.pitch)
    assert predictor._updates > 500 and np.array_equal(predictor._P, predictor._P.T)
