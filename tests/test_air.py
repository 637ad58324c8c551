"""The air behind the ship against MIL-F-8785C's own numbers (3.7.4, 3.7.3), the `air:` section, the gust entry.

Check values are the specification's (ft, ft/s, kt), converted here; statistics come from long seeded series
with tolerances of several standard errors of the estimate.
"""
from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov
from scipy.signal import welch

from acls_control.configuration import measured_mean_wind, mpc_config
from acls_control.guidance import glide_slope_guidance
from acls_control.mpc import MpcController, mpc_input
from acls_control.runner import fly
from acls_sim.air import (
    COMPONENTS,
    DRYDEN_W_A,
    DRYDEN_W_NOISE,
    DRYDEN_W_STATIONARY,
    AirModel,
    AirSettings,
    Gust,
    dryden_w_step,
    van_loan,
)
from acls_sim.deck import DeckState
from acls_sim.plant import Plant
from acls_sim.scenario import ScenarioError, scenario_from_dict, shipped_scenario
from acls_sim.sea_deck import PitchTrack
from acls_sim.uav import UavModel, UavState, airspeed

FT = 0.3048
KT = 1852.0 / 3600.0
WOD = 30.0 * KT
V0 = UavModel().trim.speed
DT = 0.02


def air(**options) -> AirModel:
    """An air model over a ship at rest whose centre of pitch is at x = 0 (the UAV's x is then -X)."""
    time_step = options.pop("time_step", DT)
    pitch = options.pop("pitch", None)
    return AirModel(AirSettings(WOD, **options), time_step, V0, pitch)


def hover(model: AirModel, x_ft: float, steps: int, altitude: float = 30.0, start: int = 0) -> tuple:
    """(u parts, w parts) in ft/s, shape (steps, components), the UAV held at range X (ft) and altitude (m)."""
    uav, deck = UavState(np.zeros(4), -x_ft * FT, altitude), DeckState(0.0, np.zeros(2))
    gusts = [model.gust(k, uav, deck) for k in range(start, start + steps)]
    return np.array([g.u_parts for g in gusts]) / FT, np.array([g.w_parts for g in gusts]) / FT


def correlation_time(series: np.ndarray, dt: float, guess: float) -> float:
    """Time constant of an exponential autocorrelation, from the slope of log rho over lags up to `guess`."""
    x = series - series.mean()
    lags = np.arange(1, max(int(guess / dt), 3))
    rho = np.array([np.dot(x[:-k], x[k:]) / np.dot(x, x) for k in lags])
    slope = np.dot(lags * dt, np.log(rho)) / np.dot(lags * dt, lags * dt)
    return -1.0 / slope


def test_free_air_turbulence_has_the_specs_sigmas_and_correlation_time():
    u, w = hover(air(free_air=True, seed=3), -1000.0, 100_000)      # 2000 s: sigma to about 1.2 %
    assert u[:, 0].std() == pytest.approx(1.772, rel=0.04)
    assert w[:, 0].std() == pytest.approx(1.061, rel=0.04)
    tau = 100.0 / (V0 / FT)                                           # 100 ft / V, s
    assert correlation_time(u[:, 0], DT, tau) == pytest.approx(tau, rel=0.06)
    assert correlation_time(w[:, 0], DT, tau) == pytest.approx(tau, rel=0.06)
    assert np.all(u[:, 1:] == 0.0) and np.all(w[:, 1:] == 0.0)       # nothing else was switched on


def test_burble_at_30_kt_has_the_specs_peaks():
    x_ft = np.arange(-3040.0, 600.0, 1.0)
    model = air(burble=True)
    parts = [hover(model, x, 1, start=k) for k, x in enumerate(x_ft)]
    u = np.array([p[0][0, 1] for p in parts])
    w = np.array([p[1][0, 1] for p in parts])
    assert u.max() == pytest.approx(7.4, abs=0.1) and x_ft[u.argmax()] == pytest.approx(-420.0, abs=15.0)
    assert w.min() == pytest.approx(-4.3, abs=0.1) and x_ft[w.argmin()] == pytest.approx(-2200.0, abs=15.0)
    near = (x_ft > -1000.0) & (x_ft < -400.0)                         # the small downwash behind the island
    assert w[near].max() == pytest.approx(0.87, abs=0.03)
    assert x_ft[near][w[near].argmax()] == pytest.approx(-740.0, abs=15.0)
    assert np.all(u[x_ft < -1800.0] == 0.0) and np.all(w[x_ft < -2630.0] == 0.0)


def one_degree(omega: float = 0.6):
    return lambda t: math.radians(1.0) * math.sin(omega * t)


@pytest.mark.parametrize("x_ft, amplitude_u, amplitude_w", [(-1000.0, 1.17, 2.81), (-500.0, 1.56, 3.61)])
def test_periodic_component_per_degree_of_ship_pitch_at_30_kt(x_ft, amplitude_u, amplitude_w):
    u, w = hover(air(periodic=True, pitch=one_degree()), x_ft, 1500)      # 30 s, several pitch periods
    assert np.abs(u[:, 2]).max() == pytest.approx(amplitude_u, abs=0.01)
    assert np.abs(w[:, 2]).max() == pytest.approx(amplitude_w, abs=0.01)


def test_periodic_component_carries_the_ships_pitch_aft_at_0_85_wod_and_stops_at_its_cut_offs():
    u, w = hover(air(periodic=True, pitch=one_degree()), -1000.0, 1500)
    delay = 1000.0 / (0.85 * WOD / FT)                               # s: 23.2 s from the centre of pitch
    pitch_then = np.sin(0.6 * (DT * np.arange(1500) - delay))
    assert np.corrcoef(w[:, 2], pitch_then)[0, 1] > 1.0 - 1e-9       # the air at X moves with the pitch of then
    u, w = hover(air(periodic=True, pitch=one_degree()), -2300.0, 500)
    assert np.all(u[:, 2] == 0.0) and np.abs(w[:, 2]).max() > 0.1   # aft of -2236 ft: w only
    u, w = hover(air(periodic=True, pitch=one_degree()), -2600.0, 500)
    assert np.all(u[:, 2] == 0.0) and np.all(w[:, 2] == 0.0)         # aft of -2536 ft: nothing


def test_the_periodic_component_reads_the_sea_decks_own_pitch():
    sea = scenario_from_dict(CARRIER).sea_deck()
    track = PitchTrack(sea)
    t = np.random.default_rng(3).uniform(-60.0, 200.0, 2000)
    exact = sea.pitch(t)
    assert np.abs([track(float(ti)) for ti in t] - exact).max() < 1e-7 * exact.std()


def test_random_wake_at_30_kt_has_fig_13s_sigmas_and_time_constants():
    u, w = hover(air(random_wake=True, seed=5), -1040.0, 150_000)   # 3000 s
    assert u[:, 3].std() == pytest.approx(1.89, rel=0.04)
    assert correlation_time(u[:, 3], DT, 0.84) == pytest.approx(0.84, rel=0.06)
    assert w[:, 3].std() == pytest.approx(1.77, rel=0.06)            # tau 3.33 s: fewer independent samples
    assert correlation_time(w[:, 3], DT, 3.33) == pytest.approx(3.33, rel=0.1)
    aft_u, aft_w = hover(air(random_wake=True, seed=5), -2800.0, 5000)   # aft of Fig. 13's u; w4 everywhere
    assert np.all(aft_u[:, 3] == 0.0) and np.array_equal(aft_w[:, 3], w[:5000, 3])


def dryden_numbers(h_ft: float, u20_kt: float) -> tuple[float, float, float, float]:
    """(sigma_u, sigma_w ft/s, L_u, L_w ft): MIL-F-8785C 3.7.3 figures for the test heights."""
    return {(100.0, 30.0): (8.688, 5.063, 505.2, 100.0), (30.0, 45.0): (14.41, 7.595, 204.9, 30.0)}[(h_ft, u20_kt)]


def step_matrices(ratio: float) -> tuple[np.ndarray, np.ndarray]:
    (a11, a21, a22), (l11, l21, l22) = dryden_w_step(ratio)
    return np.array([[a11, 0.0], [a21, a22]]), np.array([[l11, 0.0], [l21, l22]])


@pytest.mark.parametrize("ratio", [1e-3, 0.013, 0.1, 0.34, 1.0, 3.0])
def test_dryden_w_steps_are_van_loans(ratio):
    ad, factor = step_matrices(ratio)
    expected_ad, expected_qd = van_loan(DRYDEN_W_A, DRYDEN_W_NOISE, ratio)     # scipy's expm
    assert ad == pytest.approx(expected_ad, abs=1e-13)
    assert factor @ factor.T == pytest.approx(expected_qd, abs=1e-13)


@pytest.mark.parametrize("time_step", [0.02, 0.005])
@pytest.mark.parametrize("h_ft", [30.0, 100.0, 900.0])
def test_dryden_w_steps_are_exact_its_stationary_variance_is_sigma_squared_at_any_step(time_step, h_ft):
    # near touchdown V dt / L_w nears 1 at 20 ms: where an Euler form breaks down, the exact step holds
    ad, factor = step_matrices(time_step * V0 / (h_ft * FT))
    stationary = solve_discrete_lyapunov(ad, factor @ factor.T)
    assert stationary == pytest.approx(DRYDEN_W_STATIONARY, abs=1e-12)      # where every run starts, any step
    output = np.array([math.sqrt(1.5), (1.0 - math.sqrt(3.0)) / math.sqrt(2.0)])
    assert output @ stationary @ output == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("time_step, duration", [(0.02, 1600.0), (0.005, 1000.0)])
def test_dryden_series_follow_the_dryden_variance_and_spectrum(time_step, duration):
    u, w = hover(air(dryden_wind=30.0 * KT, seed=8, time_step=time_step), -5000.0, round(duration / time_step),
                 altitude=100.0 * FT)
    sigma_u, sigma_w, scale_u, scale_w = dryden_numbers(100.0, 30.0)
    assert w[:, 4].std() == pytest.approx(sigma_w, rel=0.05)
    assert u[:, 4].std() == pytest.approx(sigma_u, rel=0.15)          # L_u / V = 3 s: few independent samples
    if time_step != 0.02:
        return
    speed = V0 / FT
    f, measured_w = welch(w[:, 4], fs=1.0 / time_step, nperseg=4096)
    f, measured_u = welch(u[:, 4], fs=1.0 / time_step, nperseg=4096)
    omega = 2.0 * math.pi * f / speed                                 # rad/ft
    # the one-sided spatial spectra (3.7.3), per Hz: Phi(Omega) dOmega/df
    phi_w = sigma_w ** 2 * scale_w / math.pi * (1 + 3 * (scale_w * omega) ** 2) / (1 + (scale_w * omega) ** 2) ** 2
    phi_u = sigma_u ** 2 * 2 * scale_u / math.pi / (1 + (scale_u * omega) ** 2)
    for low, high in ((0.05, 0.2), (0.2, 0.5), (0.5, 1.0), (1.0, 3.0)):
        band = (f >= low) & (f < high)
        assert measured_w[band].mean() == pytest.approx((phi_w * 2 * math.pi / speed)[band].mean(), rel=0.12)
        assert measured_u[band].mean() == pytest.approx((phi_u * 2 * math.pi / speed)[band].mean(), rel=0.15)


def test_dryden_presets_set_sigma_w_to_a_tenth_of_u20():
    for preset, u20 in (("light", 15.0), ("moderate", 30.0), ("severe", 45.0)):
        spec = scenario_from_dict({**PAPER, "air": {"dryden": preset}})
        assert spec.air.settings(15.43, spec.sea).dryden_wind == pytest.approx(u20 * KT)
    _, w = hover(air(dryden_wind=45.0 * KT, seed=2), -5000.0, 100_000, altitude=30.0 * FT)
    assert w[:, 4].std() == pytest.approx(dryden_numbers(30.0, 45.0)[1], rel=0.04)


def test_a_case_reruns_bit_for_bit_and_each_component_keeps_its_draws():
    everything = dict(free_air=True, random_wake=True, dryden_wind=15.0 * KT, burble=True, seed=11)
    first, again = hover(air(**everything), -1200.0, 2000), hover(air(**everything), -1200.0, 2000)
    assert np.array_equal(first[0], again[0]) and np.array_equal(first[1], again[1])
    without_free_air = hover(air(**{**everything, "free_air": False}), -1200.0, 2000)
    assert np.array_equal(first[0][:, 3:], without_free_air[0][:, 3:])     # the wake and Dryden unchanged
    assert np.array_equal(first[1][:, 3:], without_free_air[1][:, 3:])
    other_seed = hover(air(**{**everything, "seed": 12}), -1200.0, 2000)
    assert not np.array_equal(first[0][:, 3], other_seed[0][:, 3])


def test_steps_come_one_at_a_time():
    model = air(free_air=True)
    hover(model, -1000.0, 3)
    with pytest.raises(ValueError, match="step 5, next is 3"):
        hover(model, -1000.0, 1, start=5)


# --- the scenario's air section ---

PAPER = shipped_scenario("paper").to_dict()
CARRIER = shipped_scenario("ss5_carrier").to_dict()
FRIGATE = shipped_scenario("ss5_frigate").to_dict()


def test_without_an_air_section_the_scenario_is_in_still_air_and_keeps_its_file_form():
    scenario = scenario_from_dict(PAPER)
    assert scenario.air is None and "air" not in scenario.to_dict()
    assert Plant(scenario).disturbance is None


def test_the_air_section_reads_back_exactly():
    section = {"wind_over_deck": 17.0, "direction_deg": 8.0, "free_air": True, "burble": True, "periodic": True,
               "random_wake": True, "dryden": "moderate", "seed": 9}
    scenario = scenario_from_dict({**CARRIER, "air": section})
    assert scenario.to_dict()["air"] == section
    assert scenario_from_dict(scenario.to_dict()) == scenario
    assert scenario_from_dict({**CARRIER, "air": {}}).air.wind_over_deck == pytest.approx(30.0 * KT, abs=0.01)


@pytest.mark.parametrize("base, section, field, allowed", [
    (FRIGATE, {"burble": True}, "air.burble", "sea.ship 'frigate'"),
    (FRIGATE, {"random_wake": True}, "air.random_wake", "carrier's"),
    (FRIGATE, {"periodic": True}, "air.periodic", "does not describe"),
    (PAPER, {"periodic": True}, "air.periodic", "no ship pitch"),
    (CARRIER, {"periodic": True, "wind_over_deck": 0.0}, "air.wind_over_deck", "(0, 30] m/s"),
    (CARRIER, {"wind_over_deck": 40.0}, "air.wind_over_deck", "[0, 30] m/s"),
    (CARRIER, {"direction_deg": 90.0}, "air.direction_deg", "[-30, 30] deg"),
    (CARRIER, {"dryden": "strong"}, "air.dryden", "'light', 'moderate', 'severe'"),
    (CARRIER, {"gusts": True}, "air.gusts", "unknown key"),
    (CARRIER, {"free_air": "yes"}, "air.free_air", "true or false"),
])
def test_bad_air_sections_are_refused_with_the_field_named(base, section, field, allowed):
    with pytest.raises(ScenarioError, match=rf"{re.escape(field)}: .*{re.escape(allowed)}"):
        scenario_from_dict({**base, "air": section})


def test_on_the_frigate_wind_over_deck_free_air_and_dryden_stay_available():
    scenario = scenario_from_dict({**FRIGATE, "air": {"free_air": True, "dryden": "light", "wind_over_deck": 12.0}})
    assert scenario.air.free_air and scenario.air.dryden == "light"


# --- gusts through the aerodynamic terms only ---

class SteadyGust:
    """A sharp-edged, steady gust from the first step: another disturbance through the plant's one seam."""

    def __init__(self, u: float = 0.0, w: float = 0.0, mean_wind: float = 0.0):
        self.u, self.w, self.mean_wind = u, w, mean_wind

    def gust(self, step, uav, deck):
        return Gust(self.u, self.w, math.nan, (0.0,) * len(COMPONENTS), (0.0,) * len(COMPONENTS))


def first_step(disturbance=None, shift=(0.0, 0.0, 0.0, 0.0)) -> tuple[UavState, UavState]:
    scenario = scenario_from_dict(PAPER)
    plant = Plant(scenario, disturbance=disturbance)
    plant.uav = dataclasses.replace(plant.uav, perturbation=plant.uav.perturbation + np.array(shift))
    before = plant.uav
    plant.advance(plant.model.trim.inputs)
    return before, plant.uav


def test_a_steady_headwind_step_changes_airspeed_not_ground_speed_at_the_first_step():
    headwind = SteadyGust(u=-5.0)
    (calm_0, calm_1), (gust_0, gust_1) = first_step(), first_step(headwind)
    model = UavModel()
    assert airspeed(model, gust_0.perturbation, headwind.u) == airspeed(model, calm_0.perturbation, 0.0) + 5.0
    assert gust_1.x - gust_0.x == calm_1.x - calm_0.x and gust_1.altitude == calm_1.altitude   # ground speed
    # ... and the aerodynamics respond as to 5 m/s more airspeed, nothing else
    _, faster_1 = first_step(shift=np.array([5.0, 0.0, 0.0, 0.0]))
    assert gust_1.perturbation == pytest.approx(faster_1.perturbation - [5.0, 0.0, 0.0, 0.0], abs=1e-14)


def test_a_steady_updraft_changes_alpha_by_w_g_over_v0():
    updraft = SteadyGust(w=-2.0)                                      # w positive down
    (_, calm_1), (_, gust_1) = first_step(), first_step(updraft)
    alpha_change = np.array([0.0, 2.0 / V0, 0.0, 0.0])
    _, steeper_1 = first_step(shift=alpha_change)
    assert gust_1.perturbation == pytest.approx(steeper_1.perturbation - alpha_change, abs=1e-14)
    assert gust_1.perturbation[1] < calm_1.perturbation[1]            # the lift it adds turns the path up
    assert (gust_1.x, gust_1.altitude) == (calm_1.x, calm_1.altitude)   # kinematics: the inertial velocity


def test_the_mean_wind_moves_the_uav_over_the_sea_and_the_ships_speed_is_part_of_the_wind_over_deck():
    paper = scenario_from_dict(PAPER)                                 # the ship makes 15.43 m/s: 30 kt over deck
    still, calm_air = Plant(paper), Plant(scenario_from_dict({**PAPER, "air": {"wind_over_deck": 15.43}}))
    breeze = Plant(scenario_from_dict({**PAPER, "air": {"wind_over_deck": 20.43}}))
    for plant in (still, calm_air, breeze):
        for _ in range(50):
            plant.advance(plant.model.trim.inputs)
    assert (calm_air.uav.x, calm_air.uav.altitude) == (still.uav.x, still.uav.altitude)   # still air over the sea
    assert np.array_equal(calm_air.uav.perturbation, still.uav.perturbation)            # ... the same flight
    assert (breeze.uav.x - still.uav.x) == pytest.approx(5.0 * 50 * DT, rel=1e-9)   # 5 m/s headwind over the sea
    assert np.array_equal(breeze.uav.perturbation, still.uav.perturbation)


def test_the_air_over_the_carrier_flies_in_the_plant_and_reruns_bit_for_bit():
    section = {"free_air": True, "burble": True, "periodic": True, "random_wake": True, "dryden": "moderate",
               "seed": 4}
    runs = []
    for _ in range(2):
        plant = Plant(scenario_from_dict({**CARRIER, "air": section}))
        gusts = []
        for _ in range(1200):
            plant.advance(plant.model.trim.inputs)
            gusts.append((plant.gust.u, plant.gust.w, plant.gust.range, *plant.gust.w_parts))
        runs.append(np.array(gusts))
    assert np.array_equal(runs[0], runs[1])
    periodic = runs[0][:, 5]
    assert np.abs(periodic).max() > 0.0 and np.all(periodic[runs[0][:, 2] < -2536.0 * FT] == 0.0)


# --- what the controllers know: the measured mean wind, never the gusts ---

def test_with_a_headwind_over_the_sea_the_time_to_go_is_the_time_the_uav_takes_to_reach_the_deck():
    for wind_over_deck in (7.72, 15.43, 18.0):                      # the ship's own speed: no wind over the sea
        scenario = scenario_from_dict({**CARRIER, "air": {"wind_over_deck": wind_over_deck}})
        plant = Plant(scenario)
        speed = plant.model.trim.speed
        first = glide_slope_guidance(plant.uav.x, plant.uav.altitude, speed, plant.deck.x, 0.0,
                                     scenario.carrier.ship_speed, scenario.controller.glide_slope,
                                     measured_mean_wind(scenario))
        while plant.uav.x > plant.deck.x:
            plant.advance(plant.model.trim.inputs)                   # at trim: the airspeed stays V0
        assert plant.step * DT == pytest.approx(first.time_to_go, abs=0.1)


def test_the_mpc_predicts_the_range_with_the_measured_mean_wind():
    scenario = scenario_from_dict({**CARRIER, "air": {"wind_over_deck": 18.0}})
    plant = Plant(scenario)
    mpc = MpcController(plant.model, scenario.carrier_model().heave, mpc_config(scenario))
    for _ in range(100):
        plant.advance(plant.model.trim.inputs)
    state = mpc_input(plant.uav, plant.deck, scenario.carrier_model(), plant.applied, 100 * DT)
    K, c = mpc.predictor.kinematics(state)
    before = plant.uav.x - plant.deck.x
    plant.advance(plant.model.trim.inputs)
    assert (K @ state.perturbation + c)[0] == pytest.approx((plant.uav.x - plant.deck.x - before) / DT, rel=1e-9)


@pytest.mark.parametrize("seed", [1, 2])
def test_the_ss5_carrier_landing_in_a_30_kt_airwake_meets_the_deck(seed):
    section = {"free_air": True, "burble": True, "periodic": True, "random_wake": True, "seed": seed}
    flight = fly(scenario_from_dict({**CARRIER, "air": section}))
    assert flight.outcome == "touchdown" and abs(flight.result.vertical_error) < 0.4
    assert flight.series["time"][-1] > fly(scenario_from_dict(CARRIER)).series["time"][-1] + 3.0   # a headwind
