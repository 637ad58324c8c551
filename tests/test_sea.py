"""The sea and the ship: spectra, synthesis, encounter, RAOs, the sea deck in the plant, the sea section."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml
from scipy.integrate import quad
from scipy.signal import welch

from acls_sim.plant import Plant
from acls_sim.scenario import ScenarioError, scenario_from_dict, scenarios_dir, shipped_scenario
from acls_sim.sea import GRAVITY, SEA_STATES, HarmonicSum, WaveSpectrum, dnv_gamma, encounter_frequency
from acls_sim.sea_deck import DeckMeasurement, MeasurementNoise, SeaDeck
from acls_sim.ship import REFERENCE_HULL, SHIPS

KNOT = 1852.0 / 3600.0
HEAD, FOLLOWING = math.pi, 0.0
SS5 = WaveSpectrum("jonswap", 3.25, 9.7, dnv_gamma(3.25, 9.7))


def frigate_deck(spectrum=SS5, speed=15 * KNOT, heading=HEAD, lever_arm=-70.0, seed=11, components=400):
    return SeaDeck(spectrum, REFERENCE_HULL, speed, heading, lever_arm, seed, components)


@pytest.mark.parametrize("kind, gamma", [("pierson_moskowitz", 1.0), ("jonswap", 2.0), ("jonswap", 3.3),
                                         ("jonswap", 7.0)])
def test_spectra_hold_the_significant_height(kind, gamma):
    spectrum = WaveSpectrum(kind, 3.25, 9.7, gamma)
    m0 = quad(spectrum.density, 1e-3, 50.0, limit=400, points=[spectrum.peak_frequency])[0]
    assert m0 == pytest.approx(3.25 ** 2 / 16.0, rel=0.02)          # JONSWAP's normalisation is approximate
    w = np.linspace(0.2, 3.0, 20001)
    assert w[np.argmax(spectrum.density(w))] == pytest.approx(spectrum.peak_frequency, rel=1e-3)


def test_dnv_gamma_rule_and_presets():
    assert dnv_gamma(4.0, 7.0) == 5.0 and dnv_gamma(1.0, 12.0) == 1.0
    assert 1.0 < dnv_gamma(4.0, 9.0) < 5.0
    for preset in SEA_STATES.values():
        low, high = preset.height_band
        assert low <= preset.significant_height <= high


@pytest.mark.parametrize("name", sorted(SEA_STATES))
def test_synthesised_elevation_has_variance_hs2_over_16(name):
    preset = SEA_STATES[name]
    spectrum = WaveSpectrum("jonswap", preset.significant_height, preset.peak_period,
                            dnv_gamma(preset.significant_height, preset.peak_period))
    elevation = frigate_deck(spectrum, seed=3).elevation(np.arange(0.0, 3 * 3600.0, 0.5))
    assert elevation.var() == pytest.approx(preset.significant_height ** 2 / 16.0, rel=0.03)


def deck_spectrum(heading, seeds=4, hours=1.0, components=1000):
    """Welch's spectrum (per rad/s, against encounter frequency) of the synthesised deck, averaged over seeds
    (one realisation holds only a few dozen components where the ship responds), and the theory:
    |H_TD(w)|^2 S(w) dw of each wave frequency, at its encounter frequency."""
    fs = 2.0
    psd = []
    for seed in range(seeds):
        deck = frigate_deck(heading=heading, seed=seed, components=components)
        f, p = welch(deck.height(np.arange(0.0, hours * 3600.0, 1.0 / fs)), fs=fs, nperseg=2048)
        psd.append(p)
    w = np.linspace(*SS5.band(), 400001)
    power = np.abs(REFERENCE_HULL.touchdown_rao(w, 15 * KNOT, heading, -70.0)) ** 2 * SS5.density(w) * (w[1] - w[0])
    we = np.abs(encounter_frequency(w, 15 * KNOT, heading))
    return 2.0 * math.pi * f, np.mean(psd, axis=0) / (2.0 * math.pi), we, power


@pytest.mark.parametrize("heading", [HEAD, math.radians(135.0)])
def test_deck_spectrum_is_rao_squared_times_the_wave_spectrum_at_encounter(heading):
    measured_we, measured, we, power = deck_spectrum(heading)
    step = measured_we[1] - measured_we[0]
    assert measured.sum() * step == pytest.approx(power.sum(), rel=0.05)
    order = np.argsort(we)
    for fraction in (0.25, 0.5, 0.75):                # where the theory has a quarter, half, ... of the power
        edge = np.interp(fraction, np.cumsum(power[order]) / power.sum(), we[order])
        assert measured[measured_we < edge].sum() / measured.sum() == pytest.approx(fraction, abs=0.04)


def test_following_seas_are_met_no_faster_than_g_over_4u():
    """Waves faster than the ship (w < g / U) overtake it and are met at w - w^2 U / g <= g / (4 U); the
    slower, short ones the ship overtakes barely move it. So the deck's power lies below g / (4 U)."""
    measured_we, measured, we, power = deck_spectrum(FOLLOWING, seeds=1)
    ceiling = GRAVITY / (4 * 15 * KNOT)
    faster = np.linspace(0.01, GRAVITY / (15 * KNOT), 10001)
    assert np.all(np.abs(encounter_frequency(faster, 15 * KNOT, FOLLOWING)) <= ceiling + 1e-12)
    assert measured[measured_we <= ceiling + 2 * (measured_we[1] - measured_we[0])].sum() > 0.99 * measured.sum()


@pytest.mark.parametrize("heading, speed", [(HEAD, 15 * KNOT), (FOLLOWING, 15 * KNOT), (HEAD, 0.0)])
def test_deck_oscillates_at_the_doppler_shifted_wave_frequency(heading, speed):
    """A narrow sea (gamma 7): the deck's zero up-crossings come at the rate the ship meets wave crests,
    (c - U cos beta) / lambda, faster in head seas, slower in following seas."""
    spectrum = WaveSpectrum("jonswap", 2.0, 12.0, 7.0)
    k = spectrum.peak_frequency ** 2 / GRAVITY
    crests_met = abs(spectrum.peak_frequency / k - speed * math.cos(heading)) * k     # 2 pi (c - U cos b) / lambda
    height = frigate_deck(spectrum, speed, heading, seed=3).height(np.arange(0.0, 3600.0, 0.1))
    up_crossings = np.count_nonzero((height[:-1] < 0.0) & (height[1:] >= 0.0))
    assert 2.0 * math.pi * up_crossings / 3600.0 == pytest.approx(crests_met, rel=0.04)
    assert abs(encounter_frequency(spectrum.peak_frequency, speed, heading)) == pytest.approx(crests_met, rel=1e-12)


def test_raos_near_the_published_ones_for_a_175_m_hull():
    """Notes (175 m hull, head seas): heave 0.58 m/m at 12.5 s and 0 kn, 1.08 at 11.5 s and 15 kn; pitch 1.21
    and 1.82 deg/m. The fit leaves under 1 %; 5 % allows the published two-digit rounding with margin, and
    still fails an encounter frequency with the wrong sign (1.08 becomes 0.2)."""
    cases = [(12.5, 0.0, 0.58, 1.21), (11.5, 15 * KNOT, 1.08, 1.82)]
    for period, speed, heave_published, pitch_published in cases:
        heave, pitch = REFERENCE_HULL.raos(np.array([2.0 * math.pi / period]), speed, HEAD)
        assert abs(heave[0]) == pytest.approx(heave_published, rel=0.05)
        assert math.degrees(abs(pitch[0])) == pytest.approx(pitch_published, rel=0.05)


def test_long_waves_are_ridden_and_the_aft_touchdown_point_meets_them_later():
    """Waves much longer than the ship: heave follows the wave, pitch is its slope, and a point 70 m aft in
    head seas moves like the wave there, which reaches it after the centre of gravity (phase -k_x x)."""
    w = np.array([2.0 * math.pi / 60.0])
    k = w[0] ** 2 / GRAVITY
    heave, pitch = REFERENCE_HULL.raos(w, 0.0, HEAD)
    assert abs(heave[0]) == pytest.approx(1.0, abs=0.02)
    assert abs(pitch[0]) == pytest.approx(k, rel=0.02)                          # the slope's amplitude, rad/m
    assert math.degrees(np.angle(pitch[0])) == pytest.approx(90.0, abs=5.0)    # bow up a quarter period ahead
    touchdown = REFERENCE_HULL.touchdown_rao(w, 0.0, HEAD, -70.0)[0]
    assert np.angle(touchdown / heave[0]) == pytest.approx(-70.0 * k, rel=0.05)   # lags: the wave comes from ahead


def test_expected_deck_motion_and_a_carrier_moves_less():
    """Notes' deck 70 m aft of the 175 m hull, SS5 head seas, 15 kn: 0.85 m, 0.76 m/s, pitch 0.78 deg RMS.
    Their ship model is not ours (ours is fitted to the RAO points), so 20 %."""
    t = np.arange(0.0, 3 * 3600.0, 0.25)
    height, rate, pitch = frigate_deck().evaluate(t)
    assert height.std() == pytest.approx(0.85, rel=0.2)
    assert rate.std() == pytest.approx(0.76, rel=0.2)
    assert math.degrees(pitch.std()) == pytest.approx(0.78, rel=0.2)
    carrier = SHIPS["carrier"]
    carrier_height = SeaDeck(SS5, carrier.ship, 15 * KNOT, HEAD, carrier.lever_arm, 11).height(t)
    assert carrier_height.std() < height.std() / 3.0


def test_rate_is_the_derivative_of_height_also_overtaking_following_waves():
    """A fast ship in a short following sea meets components from behind (negative encounter frequency)."""
    spectrum = WaveSpectrum("pierson_moskowitz", 0.875, 7.5)
    deck = frigate_deck(spectrum, speed=15.0, heading=FOLLOWING)
    assert np.any(deck.encounter < 0.0)
    t = np.arange(100.0, 160.0, 0.37)
    h = 1e-4
    numeric = (deck.height(t + h) - deck.height(t - h)) / (2 * h)
    assert np.max(np.abs(deck.rate(t) - numeric)) < 1e-6 * np.max(np.abs(numeric)) + 1e-9


def test_no_repetition_where_equal_spacing_repeats():
    deck = frigate_deck()
    low, high = SS5.band()
    period = 2.0 * math.pi / ((high - low) / 400)                      # repeat time of 400 equally spaced bins
    t = np.arange(0.0, 300.0, 0.5)
    assert abs(np.corrcoef(deck.height(t), deck.height(t + period))[0, 1]) < 0.5
    step = (high - low) / 400
    centres = step * (np.round(low / step) + np.arange(400))             # multiples of the spacing
    equal = HarmonicSum(centres, np.exp(1j * np.random.default_rng(0).uniform(0, 2 * np.pi, 400)))
    assert np.corrcoef(equal.evaluate(t)[0][0], equal.evaluate(t + period)[0][0])[0, 1] > 0.99


def test_seeded_and_closed_form_at_any_time():
    a, b, c = frigate_deck(seed=5), frigate_deck(seed=5), frigate_deck(seed=6)
    t = np.linspace(0.0, 500.0, 1001)
    assert np.array_equal(a.height(t), b.height(t)) and not np.allclose(a.height(t), c.height(t))
    one_by_one = np.array([float(a.rate(x)) for x in t[::-1]])[::-1]       # any order, any batch
    assert np.allclose(a.evaluate(t)[1], one_by_one, rtol=0.0, atol=1e-12)
    with pytest.raises(ValueError, match="at least 300"):
        frigate_deck(components=100)


def test_plant_deck_on_a_sea_does_not_depend_on_the_step_size():
    scenario = shipped_scenario("ss5_frigate")
    fine = dataclasses.replace(scenario, simulation=dataclasses.replace(scenario.simulation, time_step=0.01))
    coarse_plant, fine_plant = Plant(scenario), Plant(fine)
    trim = coarse_plant.model.trim.inputs
    for _ in range(150):
        coarse_plant.advance(trim)
        fine_plant.advance(trim)
        fine_plant.advance(trim)
    deck, sea = coarse_plant.deck, scenario.sea_deck()
    assert deck.heave == pytest.approx(fine_plant.deck.heave, abs=1e-12)
    assert deck.heave_state[1] == pytest.approx(fine_plant.deck.heave_state[1], abs=1e-12)
    height, rate, pitch = sea.evaluate(3.0)
    assert (deck.heave, deck.pitch) == pytest.approx((height, pitch), abs=1e-12)
    assert coarse_plant.carrier.heave_rate(deck) == pytest.approx(rate, abs=1e-12)
    assert deck.x == pytest.approx(scenario.carrier.x - scenario.carrier.ship_speed * 3.0, abs=1e-9)


def test_measurement_is_the_same_whoever_asks_and_however_often():
    truth = frigate_deck()
    measurement = DeckMeasurement(truth, 20.0, MeasurementNoise(0.05, 0.05, 0.002), 0.05, seed=7)
    again = DeckMeasurement(truth, 20.0, MeasurementNoise(0.05, 0.05, 0.002), 0.05, seed=7)
    by_step = [s for k in range(1, 1001) for s in measurement.arrivals((k - 1) * 0.02, k * 0.02)]
    by_fine_step = [s for k in range(1, 2001) for s in again.arrivals((k - 1) * 0.01, k * 0.01)]
    at_once = again.arrivals(0.0, 20.0)
    assert by_step == by_fine_step == at_once
    assert [s.index for s in at_once] == list(range(0, 400))     # sample 0 arrives at 0.05, sample 399 at 20.0
    assert all(s.arrival == pytest.approx(s.time + 0.05) and 0.0 < s.arrival <= 20.0 for s in at_once)
    many = measurement.arrivals(-2000.0, 0.0)                       # before the run: the ship measured then too
    height, rate, _ = truth.evaluate(np.array([s.time for s in many]))
    error = np.array([[s.height for s in many], [s.rate for s in many]]).T - np.array([height, rate]).T
    assert error.std(axis=0) == pytest.approx([0.05, 0.05], rel=0.03)
    assert abs(np.corrcoef(error[:-1, 0], error[1:, 0])[0, 1]) < 0.03    # white
    # the prior history's columns (the runner feeds them as arrays) are the same samples, bit for bit, across
    # the measurement's blocks of 512
    time, height, rate, pitch = measurement.arrival_columns(-120.0, 0.02)
    samples = measurement.arrivals(-120.0, 0.02)
    assert len(samples) == len(time) == 2400          # taken from -120.0 to -0.05 s
    assert np.array_equal(np.array([[s.time, s.height, s.rate, s.pitch] for s in samples]),
                          np.column_stack([time, height, rate, pitch]))


# -- the scenario's sea section ---------------------------------------------------------------------------------

def ship_dict(name="ss5_frigate"):
    return yaml.safe_load((scenarios_dir() / f"{name}.yaml").read_text())


@pytest.mark.parametrize("name", ["ss4_frigate", "ss5_frigate", "ss5_carrier"])
def test_ship_scenarios_round_trip_and_fill_their_presets(name):
    scenario = shipped_scenario(name)
    assert scenario_from_dict(yaml.safe_load(yaml.safe_dump(scenario.to_dict()))) == scenario
    sea = scenario.sea
    preset = SEA_STATES[sea.sea_state]
    assert (sea.significant_height, sea.peak_period) == (preset.significant_height, preset.peak_period)
    assert sea.gamma == dnv_gamma(sea.significant_height, sea.peak_period) and sea.heading_deg == 180.0
    assert scenario.carrier.ship_speed == pytest.approx(15 * KNOT, abs=0.01)


def test_paper_scenario_keeps_the_paper_heave(paper):
    assert paper.sea.kind == "paper_heave" and paper.sea_deck() is None and paper.deck_measurement_model() is None
    assert paper.to_dict()["sea"] == {"kind": "paper_heave"}
    assert Plant(paper).sea is None


@pytest.mark.parametrize("change, expected", [
    ({"significant_height": -1.0}, r"sea\.significant_height: got -1\.0; allowed: a number in \[0\.05, 15\] m"),
    ({"sea_state": "SS9"}, r"sea\.sea_state: got 'SS9'; allowed: one of 'SS3', 'SS4', 'SS5', 'SS6', 'custom'"),
    ({"ship": "tanker"}, r"sea\.ship: got 'tanker'; allowed: one of 'frigate', 'carrier', 'custom'"),
    ({"significant_height": 5.0}, r"sea\.significant_height: got 5\.0; allowed: a number in \[2\.5, 4\] m with "
                                  r"sea_state 'SS5'"),
    ({"peak_period": 4.0}, r"sea\.peak_period: got 4\.0; allowed: a number in \[5\.59, 25\] s for "
                           r"significant_height 3\.25 m"),
    ({"peak_period": 40.0}, r"sea\.peak_period: got 40\.0; allowed: a number in \[2, 25\] s"),
    ({"sea_state": "custom"}, r"sea\.significant_height: missing; allowed: a number in \[0\.05, 15\] m"),
    ({"spectrum": "pierson_moskowitz", "gamma": 3.3}, r"sea\.gamma: got 3\.3; allowed: 1 with spectrum"),
    ({"lever_arm": -120.0}, r"sea\.lever_arm: got -120\.0; allowed: a number in \[-87\.5, 87\.5\] m for ship_length"),
    ({"heading_deg": 400.0}, r"sea\.heading_deg: got 400\.0; allowed: a number in \[0, 360\] deg"),
    ({"components": 50}, r"sea\.components: got 50; allowed: an integer in \[300, 5000\]"),
    ({"wind": 3.0}, r"sea\.wind: unknown key; allowed keys: components, "),
])
def test_bad_sea_sections_are_refused_by_field_and_range(change, expected):
    data = ship_dict()
    data["sea"].update(change)
    with pytest.raises(ScenarioError, match=r"bad\.yaml: " + expected):
        scenario_from_dict(data, source="bad.yaml")


def test_sea_fields_need_a_sea_and_a_sea_owns_the_deck():
    data = yaml.safe_load((scenarios_dir() / "paper.yaml").read_text())
    data["sea"] = {"kind": "paper_heave", "significant_height": 2.0}
    with pytest.raises(ScenarioError, match=r"sea\.significant_height: only with sea\.kind 'spectrum'"):
        scenario_from_dict(data)
    data = ship_dict()
    data["carrier"]["heave"] = 5.0
    with pytest.raises(ScenarioError, match=r"carrier\.heave: got 5\.0; allowed: 0 \(or leave it out\) with sea"):
        scenario_from_dict(data)
    data = ship_dict()
    data["deck_measurement"]["latency"] = -0.1
    with pytest.raises(ScenarioError, match=r"deck_measurement\.latency: got -0\.1; allowed: a number in \[0, 2\] s"):
        scenario_from_dict(data)


def test_custom_sea_and_ship():
    data = ship_dict()
    data["sea"].update(sea_state="custom", significant_height=2.0, peak_period=7.0, ship="custom",
                       ship_length=120.0, lever_arm=-40.0)
    scenario = scenario_from_dict(data)
    assert scenario.sea.gamma == dnv_gamma(2.0, 7.0) > 1.0
    deck = scenario.sea_deck()
    assert deck.ship.length == 120.0 and deck.ship.heave_period == pytest.approx(
        REFERENCE_HULL.heave_period * math.sqrt(120.0 / 175.0))


@pytest.mark.parametrize("start", [0.0, 900.0, 3600.0])
def test_a_grid_of_instants_is_the_closed_form_at_them(start):
    """The sea deck's blocks of instants (one complex product each, the plant's and the measurement's) give
    the closed form at each instant, also an hour into the run (the product's rounding grows with t)."""
    deck = frigate_deck()
    grid = deck.evaluate_grid(start, 0.02, 250)
    closed = deck.evaluate(start + 0.02 * np.arange(250))
    for block, exact in zip(grid, closed, strict=True):
        np.testing.assert_allclose(block, exact, rtol=0.0, atol=1e-11)
