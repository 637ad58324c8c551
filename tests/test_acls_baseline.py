"""The ACLS baseline: tuned loops stable with the figures its docstring quotes, DMC filter as designed, the
10 Hz hold and link delay, the fade and the freeze, and landings on the paper's heaving deck inside the input
limits, with DMC bringing the touchdown height error down."""
from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
import pytest

from acls_control.acls_baseline import AclsConfig, AclsController, acls_config, dmc_filter
from acls_control.acls_baseline_tuning import closed_loop_figures, design_dmc, dmc_response
from acls_control.guidance import Guidance, glide_slope_guidance
from acls_graph.spec import SpecError
from acls_sim.outcome import Touchdown, detect_touchdown
from acls_sim.plant import Plant
from acls_sim.scenario import shipped_scenario
from acls_sim.uav import UavModel, UavState, absolute_speed

MODEL = UavModel()


@functools.cache      # a landing per config, shared by the tests that read it
def land(config: AclsConfig) -> tuple[Touchdown, np.ndarray, list[tuple[float, float, float, str]]]:
    """The paper's scenario flown by the baseline alone, on the glide slope stabilised at the deck's mean height
    (0: the paper's heave oscillates about it), reading the true deck as its measurement.

    Returns the touchdown, the commands and (time to go, rate command, DMC weight, status) of every step.
    """
    scenario = shipped_scenario("paper")
    dt = scenario.simulation.time_step
    carrier = scenario.carrier_model()
    plant = Plant(scenario, MODEL)
    controller = AclsController(MODEL, config, dt)
    commands, trace = [], []
    for k in range(round(scenario.simulation.max_time / dt)):
        uav, deck = plant.uav, plant.deck
        guidance = glide_slope_guidance(uav.x, uav.altitude, absolute_speed(MODEL, uav.perturbation), deck.x, 0.0,
                                        carrier.ship_speed, scenario.controller.glide_slope)
        command = controller.command(k * dt, uav, guidance, deck.heave, carrier.heave_rate(deck))
        commands.append(command)
        trace.append((guidance.time_to_go, controller.rate_command, controller.dmc_weight, controller.status))
        plant.advance(command)
        (uav_before, deck_before), after = plant.previous, (plant.uav, plant.deck)
        touchdown = detect_touchdown(k, dt, (uav_before.x, uav_before.altitude), (deck_before.x, deck_before.heave),
                                     (after[0].x, after[0].altitude), (after[1].x, after[1].heave))
        if touchdown is not None:
            return touchdown, np.array(commands), trace
    raise AssertionError("no touchdown")


def test_settings_default_and_a_bad_value_is_named_with_its_range():
    assert acls_config() == AclsConfig()
    assert acls_config({"link_delay": 0.3}).link_delay == 0.3
    with pytest.raises(SpecError, match=r"acls\.link_delay: got -1.*\[0, 2\] s"):
        acls_config({"link_delay": -1.0}, prefix="acls.")
    with pytest.raises(SpecError, match="unknown key"):
        acls_config({"dmc_gain": 1.0})


def test_tuned_loops_are_stable_with_the_figures_the_docstring_quotes():
    f = closed_loop_figures(MODEL, AclsConfig())
    assert f.slowest_decay == pytest.approx(-0.053, abs=0.003)         # every mode decays
    assert f.pitch_frequency == pytest.approx(4.9, abs=0.1) and f.pitch_damping == pytest.approx(0.79, abs=0.02)
    assert f.path_bandwidth == pytest.approx(3.7, abs=0.1)
    assert f.height_bandwidth == pytest.approx(1.07, abs=0.03) and f.height_peak == pytest.approx(1.14, abs=0.02)
    assert f.min_damping >= 0.7
    assert f.residual_dmc == pytest.approx((0.37, 0.33, 0.40), abs=0.01)
    assert f.residual_without_filter == pytest.approx((0.66, 1.13, 1.49), abs=0.01)


def test_a_faster_glide_path_gain_gives_a_faster_height_loop():
    slow = closed_loop_figures(MODEL, acls_config({"glide_path_gain": 0.3}))
    fast = closed_loop_figures(MODEL, acls_config({"glide_path_gain": 0.6}))
    assert fast.height_bandwidth > 1.2 * slow.height_bandwidth


def test_the_default_dmc_filter_is_the_design_for_the_default_loop():
    """design_dmc finds the shipped w_n and z again for the shipped gains, hold and delay (change a gain or the
    delay and this says the filter must be recomputed); on a loop with a longer delay, the filter recomputed for
    it leaves a smaller worst residual over the band than the shipped one."""
    config = AclsConfig()
    natural_frequency, damping = design_dmc(MODEL, config)
    assert natural_frequency == pytest.approx(config.dmc_natural_frequency, abs=0.005)
    assert damping == pytest.approx(config.dmc_damping, abs=0.005)
    late = acls_config({"link_delay": 0.5})
    natural_frequency, damping = design_dmc(MODEL, late)
    redesigned = replace(late, dmc_natural_frequency=natural_frequency, dmc_damping=damping)
    assert max(closed_loop_figures(MODEL, redesigned).residual_dmc) < 0.8 * max(
        closed_loop_figures(MODEL, late).residual_dmc)


def test_the_discrete_dmc_filter_on_height_and_rate_is_g_dmc():
    """Driven by a measured sinusoidal heave (height and rate), the exact discretisation settles to G_DMC(j w)
    times the heave, with the half-period lag of its hold."""
    config = AclsConfig()
    period, omega = 0.1, 0.6
    Ad, Bd, Cd, Dd = dmc_filter(config, period)
    state = np.zeros(len(Ad))
    times = np.arange(0.0, 200.0, period)
    out = []
    for t in times:
        u = np.array((math.sin(omega * t), omega * math.cos(omega * t)))
        out.append(float((Cd @ state + Dd @ u)[0]))
        state = Ad @ state + Bd @ u
    expected = dmc_response(config.dmc_natural_frequency, config.dmc_damping, config.dmc_roll_off, [omega])[0]
    expected *= np.exp(-1j * omega * period / 2)
    late = times > 100.0
    fitted = np.linalg.lstsq(np.column_stack([np.sin(omega * times[late]), np.cos(omega * times[late])]),
                             np.array(out)[late], rcond=None)[0]
    assert complex(fitted[0], fitted[1]) == pytest.approx(expected, abs=0.02 * abs(expected))


def _guidance(deviation: float) -> Guidance:
    return Guidance(deviation=deviation, range=500.0, line_of_sight_angle=math.radians(3.0), horizontal_range=500.0,
                    height_above_deck=26.2, time_to_go=20.0, glide_slope_angle=math.radians(3.0))


def test_the_rate_command_is_held_for_the_period_and_arrives_after_the_link_delay():
    """A height error that appears at step 10 changes the altitude-rate command at step 10 + 0.2 s / 0.02 s = 20,
    and the command only changes on the 10 Hz grid (plus the delay)."""
    controller = AclsController(MODEL, acls_config({"vertical_acceleration_limit": 20.0}), 0.02)
    uav = UavState(np.zeros(4), 500.0, 26.2)
    commands = []
    for k in range(40):
        controller.command(0.02 * k, uav, _guidance(0.0 if k < 10 else 1.0), 0.0, 0.0)
        commands.append(controller.rate_command)
    changes = [k for k in range(1, 40) if commands[k] != commands[k - 1]]
    assert changes[0] == 20
    assert all(k % 5 == 0 for k in changes)


def test_a_landing_stays_inside_the_input_limits_and_dmc_cuts_the_touchdown_height_error():
    without, commands_without, _ = land(acls_config({"dmc_enabled": False}))
    with_dmc, commands, trace = land(AclsConfig())
    for flown in (commands_without, commands):
        assert np.all(flown >= MODEL.limits.lower) and np.all(flown <= MODEL.limits.upper)
        assert np.all(np.isfinite(flown))
    # the paper's deck heaves about 6 m at 0.6 rad/s: without DMC the stabilised approach meets it metres off
    assert abs(without.vertical_error) > 1.5
    assert abs(with_dmc.vertical_error) < 0.25 * abs(without.vertical_error)
    assert any(status.startswith("deck motion compensation") for *_, status in trace)


def test_the_fade_gives_no_step_in_the_rate_command():
    """With the acceleration limit out of the way, the largest change of the altitude-rate command between two
    samples around the DMC's start is several times smaller with the 2.5 s fade than with none."""
    free = {"vertical_acceleration_limit": 20.0}

    def largest_change(fade: float) -> float:
        _, _, trace = land(acls_config({**free, "dmc_fade_time": fade}))
        window = [rate for time_to_go, rate, _, _ in trace if 9.0 <= time_to_go <= 13.0]
        return float(np.max(np.abs(np.diff(window))))

    _, _, trace = land(acls_config({**free, "dmc_fade_time": 2.5}))
    weights = [weight for *_, weight, _ in trace]
    assert weights[0] == 0.0 and weights[-1] == 1.0 and np.all(np.diff(weights) >= 0.0)
    assert largest_change(2.5) < 0.3 * largest_change(0.0)


def test_the_freeze_holds_the_vertical_command_from_its_time_to_go():
    _, _, trace = land(acls_config({"freeze_enabled": True}))
    frozen = [rate for time_to_go, rate, _, status in trace if time_to_go <= 1.2]
    assert len(set(frozen)) == 1
    assert trace[-1][3] == "vertical command frozen"


def test_against_a_heaving_glide_slope_dmc_adds_next_to_nothing():
    """The DMC's input is the measured heave about the height the guidance anchored its glide slope at: a glide
    slope anchored at the heaving deck itself leaves it next to nothing to compensate (the anchor's rate is
    differenced over the hold period), while against the stabilised one it moves the command by metres a second."""

    def rates(enabled: bool, heaving: bool) -> np.ndarray:
        controller = AclsController(MODEL, acls_config({"dmc_enabled": enabled}), 0.02)
        flown = []
        for k in range(750):
            t = 0.02 * k
            heave, rate = 3.0 * math.sin(0.6 * t), 1.8 * math.cos(0.6 * t)
            guidance = replace(_guidance(0.5), height_above_deck=26.2 - (heave if heaving else 0.0),
                               time_to_go=15.0 - t)
            controller.command(t, UavState(np.zeros(4), 500.0, 26.2), guidance, heave, rate)
            flown.append(controller.rate_command)
        assert controller.dmc_weight == 1.0 or not enabled
        return np.array(flown)

    assert np.max(np.abs(rates(True, heaving=True) - rates(False, heaving=True))) < 0.1
    assert np.max(np.abs(rates(True, heaving=False) - rates(False, heaving=False))) > 0.5
