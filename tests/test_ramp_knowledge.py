"""The ramp's height forecast (predicted channel and oracle) against the sea deck's true ramp (no ROS)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from acls_control.deck_knowledge import DeckObserver
from acls_control.ramp_knowledge import RampObserver, RampPredictor, ramp_height
from acls_sim.plant import Plant
from acls_sim.scenario import shipped_scenario
from acls_sim.uav import UavModel

HORIZONS = np.array([1.0, 2.0, 3.0, 4.0])


def seeded(name: str, seed: int, **controller):
    scenario = shipped_scenario(name)
    return dataclasses.replace(scenario, sea=dataclasses.replace(scenario.sea, seed=seed),
                               deck_measurement=dataclasses.replace(scenario.deck_measurement, seed=seed + 50),
                               controller=dataclasses.replace(scenario.controller, **controller))


def ramp_errors(name: str, seed: int, duration: float = 300.0, history: float = 150.0):
    """RMS over one forecast a second of (forecast error, holding the newest ramp height, forecast std), m."""
    scenario = seeded(name, seed)
    deck = scenario.sea_deck()
    measurement = scenario.deck_measurement_model(deck)
    d = scenario.deck_geometry().ramp_distance
    predictor, last, newest = RampPredictor(d), -history, None
    errors, held, stds = [], [], []
    for t in np.arange(0.0, duration, 1.0):
        for s in measurement.arrivals(last, t):
            predictor.add(s.time, s.height, s.rate, s.pitch)
            newest = ramp_height(s.height, s.pitch, d)
        last = t
        forecast = predictor.forecast(t)
        assert forecast.converged, predictor.status(t).reason
        height, _, pitch = deck.evaluate(t + HORIZONS)
        truth = ramp_height(height, pitch, d)
        errors.append(forecast.height_at(t + HORIZONS) - truth)
        held.append(newest - truth)
        stds.append(forecast.std_at(t + HORIZONS))
    return tuple(np.sqrt(np.mean(np.square(x), axis=0)) for x in (errors, held, stds))


@pytest.mark.parametrize("name, seed, bound", [("ss5_carrier", 3, 0.12), ("ss5_carrier", 4, 0.12),
                                               ("ss5_frigate", 3, 0.30)])
def test_the_ramp_forecast_meets_the_true_ramp_1_to_4_s_ahead_with_an_honest_std(name, seed, bound):
    """SS5 head seas, 50 ms latency, 5 cm and 0.1 deg of noise. The carrier's ramp (65 m aft) moves a std of
    0.22 m, the frigate's (17.5 m aft) 1.1 m: errors in metres, against the 3.05 m of clearance they eat into,
    and against holding the newest measured ramp height; the std the forecast states within 0.75-1.35 of the
    errors made (the pitch noise, 0.11 m at 65 m, is part of the ramp channel's residual)."""
    rms, held, std = ramp_errors(name, seed)
    assert np.all(rms <= bound), rms
    assert np.all(rms < held / 2.0), (rms, held)
    assert np.all((std > 0.75 * rms) & (std < 1.35 * rms)), (rms, std)


def test_the_oracle_gives_the_true_ramp_on_the_mpcs_grid_and_the_observer_predicts_it():
    oracle = seeded("ss5_carrier", 3, deck="oracle")
    plant = Plant(oracle, UavModel())
    observer = RampObserver(oracle, plant.sea)
    d = oracle.deck_geometry().ramp_distance
    assert d == 65.0
    step = 300
    forecast = observer.forecast(step)
    assert np.allclose(np.diff(forecast.time), oracle.controller.mpc_prediction_step)
    assert forecast.span >= oracle.controller.mpc_horizon and np.all(forecast.std == 0.0)
    height, rate, pitch = oracle.sea_deck().evaluate(forecast.time)
    assert np.allclose(forecast.height, ramp_height(height, pitch, d), atol=1e-9)
    # the ramp's rate is the derivative of its height
    h = 1e-4
    up = ramp_height(*np.array(oracle.sea_deck().evaluate(forecast.time + h))[[0, 2]], d)
    down = ramp_height(*np.array(oracle.sea_deck().evaluate(forecast.time - h))[[0, 2]], d)
    assert np.allclose(forecast.rate, (up - down) / (2 * h), atol=1e-6)
    # predicted: the same samples the touchdown point's predictor is fed, so the same convergence
    predicted = seeded("ss5_carrier", 3, deck="predicted")
    ramp, touchdown = RampObserver(predicted), DeckObserver(predicted)
    for k in range(step + 1):
        ramp.observe(k)
        touchdown.observe(k)
    assert ramp.predictor.status(step * 0.02).accepted == touchdown.predictor.status(step * 0.02).accepted
    f = ramp.forecast(step)
    assert f.converged and np.all(np.abs(f.height - forecast.height) < 4 * f.std + 0.05)
    assert RampObserver(shipped_scenario("paper")).forecast(0) is None         # no ship, no ramp
