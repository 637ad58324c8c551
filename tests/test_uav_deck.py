"""The plant: UAV perturbation model, kinematics, limits, and the carrier heave model against scipy."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import solve_ivp

from acls_sim.deck import Carrier, DeckState, HeaveModel
from acls_sim.uav import InputLimits, UavModel, UavState, step_uav, velocity


def test_uav_modes_are_the_papers_short_period_and_phugoid():
    eig = np.linalg.eigvals(UavModel().A)
    eig = sorted(eig, key=lambda z: abs(z.real))
    phugoid, short_period = eig[0], eig[2]
    assert phugoid.real == pytest.approx(-0.023, abs=0.005)
    assert abs(phugoid.imag) == pytest.approx(0.239, abs=0.01)
    assert short_period.real == pytest.approx(-1.75, abs=0.02)
    assert abs(short_period.imag) == pytest.approx(2.79, abs=0.02)


def test_flown_at_trim_the_uav_descends_the_3_deg_glide_slope_at_constant_speed():
    """The trim is an equilibrium of the perturbation model, and the path it flies is the paper's 3 deg approach:
    a straight line at the trim speed whose angle is within 0.1 deg of the glide slope."""
    model = UavModel()
    start = UavState(np.zeros(4), 1000.0, 80.0)
    state, dt, steps = start, 0.02, 500                      # 10 s
    for _ in range(steps):
        state = step_uav(model, state, model.trim.inputs, dt)
    np.testing.assert_array_equal(state.perturbation, np.zeros(4))
    run, drop = start.x - state.x, start.altitude - state.altitude
    assert run > 0 and drop > 0                              # toward -x, descending
    assert math.hypot(run, drop) == pytest.approx(model.trim.speed * steps * dt, rel=1e-12)
    assert math.degrees(math.atan2(drop, run)) == pytest.approx(3.0, abs=0.1)


def test_a_pitch_up_climbs_relative_to_the_trim_path():
    model = UavModel()
    level = velocity(model, np.zeros(4))
    pitched = velocity(model, np.array([0.0, 0.0, math.radians(2.0), 0.0]))
    assert pitched[1] > level[1]                              # sinks less
    assert math.hypot(*pitched) == pytest.approx(math.hypot(*level))      # the same airspeed


def test_the_perturbation_step_converges_to_the_exact_linear_response_at_first_order():
    """Stepped with smaller and smaller steps, the perturbation approaches scipy's accurate solution of
    dx/dt = A x + B (u - u_trim), the error halving with the step: a consistent first-order integrator."""
    model = UavModel()
    p0 = np.array([1.0, 0.01, -0.02, 0.03])
    u = model.trim.inputs + np.array([0.05, math.radians(1.0)])
    duration = 2.0
    exact = solve_ivp(lambda t, x: model.A @ x + model.B @ (u - model.trim.inputs), (0.0, duration), p0,
                      rtol=1e-11, atol=1e-12).y[:, -1]
    errors = []
    for dt in (0.02, 0.01, 0.005):
        state = UavState(p0, 0.0, 0.0)
        for _ in range(int(round(duration / dt))):
            state = step_uav(model, state, u, dt)
        errors.append(np.linalg.norm(state.perturbation - exact))
    assert errors[0] < 0.02 * np.linalg.norm(exact - p0)
    for coarse, fine in itertools.pairwise(errors):
        assert coarse / fine == pytest.approx(2.0, rel=0.1)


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


def test_ship_sails_toward_minus_x_at_its_speed_whatever_the_heave():
    carrier = Carrier(ship_speed=15.43)
    deck = DeckState(0.0, np.array([5.0, 1.0]))
    for _ in range(500):                                      # 10 s
        deck = carrier.step(deck, 0.02)
    assert deck.x == pytest.approx(-154.3, rel=1e-12)
