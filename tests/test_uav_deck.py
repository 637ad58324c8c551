"""The plant: UAV perturbation model, kinematics, limits, and the carrier heave model against scipy."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from acls_sim.deck import Carrier, DeckState, HeaveModel
from acls_sim.uav import InputLimits, Trim, UavModel, UavState, step_uav, velocity


def test_uav_modes_are_the_papers_short_period_and_phugoid():
    eig = np.linalg.eigvals(UavModel().A)
    eig = sorted(eig, key=lambda z: abs(z.real))
    phugoid, short_period = eig[0], eig[2]
    assert phugoid.real == pytest.approx(-0.023, abs=0.005)
    assert abs(phugoid.imag) == pytest.approx(0.239, abs=0.01)
    assert short_period.real == pytest.approx(-1.75, abs=0.02)
    assert abs(short_period.imag) == pytest.approx(2.79, abs=0.02)


def test_trim_is_a_three_degree_descent():
    assert math.degrees(Trim().flight_path_angle) == pytest.approx(-3.0755, abs=1e-4)


def test_kinematics_fly_toward_minus_x_and_descend_at_trim():
    model = UavModel()
    x_dot, h_dot = velocity(model, np.zeros(4))
    gamma = Trim().flight_path_angle
    assert x_dot == pytest.approx(-51.44 * math.cos(gamma))
    assert h_dot == pytest.approx(51.44 * math.sin(gamma))
    assert h_dot < 0


def test_trim_is_an_equilibrium_of_the_perturbation_model():
    model = UavModel()
    state = UavState(np.zeros(4), 1000.0, 80.0)
    after = step_uav(model, state, model.trim.inputs, 0.02)
    np.testing.assert_array_equal(after.perturbation, np.zeros(4))


def test_forward_euler_step_matches_its_definition():
    model = UavModel()
    p = np.array([1.0, 0.01, -0.02, 0.03])
    u = np.array([0.6, math.radians(5)])
    after = step_uav(model, UavState(p, 0.0, 0.0), u, 0.02)
    np.testing.assert_allclose(after.perturbation, p + 0.02 * (model.A @ p + model.B @ (u - model.trim.inputs)))


def test_limits_clip_absolute_inputs():
    lim = InputLimits()
    np.testing.assert_allclose(lim.clip(np.array([1.5, math.radians(-30)])), [1.0, math.radians(-20)])
    np.testing.assert_allclose(lim.clip(np.array([-0.2, math.radians(30)])), [0.0, math.radians(20)])


def test_heave_state_space_is_the_papers_transfer_function():
    h = HeaveModel()
    num, den = signal.ss2tf(h.A, h.B[:, None], np.array([[1.0, 0.0]]), np.zeros((1, 1)))
    np.testing.assert_allclose(den, [1.0, 0.06, 0.36], atol=1e-12)
    np.testing.assert_allclose(num[0], [0.0, 0.6, 0.0], atol=1e-12)


@pytest.mark.parametrize("dt, tolerance", [(0.001, 0.003), (0.02, 0.03)])
def test_stepped_heave_follows_scipys_response_of_the_transfer_function(dt, tolerance):
    """The model is the transfer function (tight at a small step); at the paper's 50 Hz, Euler stays close."""
    u_s, duration = 0.5, 12.0
    carrier = Carrier(heave_input=u_s)
    deck = DeckState(0.0, np.zeros(2))
    heave = []
    for _ in range(int(duration / dt)):
        heave.append(deck.heave)
        deck = carrier.step(deck, dt)
    t = np.arange(len(heave)) * dt
    _, expected = signal.step(signal.TransferFunction([0.6, 0.0], [1.0, 0.06, 0.36]), T=t)
    expected = u_s * expected
    assert np.max(np.abs(np.array(heave) - expected)) < tolerance * np.max(np.abs(expected))


def test_free_heave_of_the_paper_scenario_has_six_metre_amplitude(paper):
    carrier = paper.carrier_model()
    deck = paper.initial_deck()
    peak = 0.0
    for _ in range(int(11.0 / 0.02)):       # about one period (10.5 s)
        peak = max(peak, abs(deck.heave))
        deck = carrier.step(deck, 0.02)
    assert peak == pytest.approx(math.hypot(5.0, 2.0 / 0.6), rel=0.03)
    assert carrier.heave.natural_frequency == pytest.approx(0.6)


def test_ship_moves_toward_minus_x_at_its_speed():
    carrier = Carrier(ship_speed=15.43)
    deck = carrier.step(DeckState(0.0, np.zeros(2)), 0.02)
    assert deck.x == pytest.approx(-15.43 * 0.02)
