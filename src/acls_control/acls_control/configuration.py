"""From a scenario's controller options to the controller cores' configurations (one mapping for runner and nodes)."""
from __future__ import annotations

import math

from acls_sim.scenario import Scenario

from .burble_knowledge import BurbleKnowledge
from .lqti import LqtiConfig
from .mpc import MpcConfig
from .ramp_constraint import RampConstraintConfig
from .supervisor import SupervisorConfig


def measured_mean_wind(scenario: Scenario) -> float:
    """m/s along +x: the mean wind the controllers know (the ship's anemometer gives the wind over deck, the ship
    its own speed); never the gusts. 0 in still air."""
    if scenario.air is None:
        return 0.0
    return scenario.air.settings(scenario.carrier.ship_speed, scenario.sea).mean_wind


def burble_knowledge(scenario: Scenario) -> BurbleKnowledge | None:
    """The burble the MPC feeds forward (controller.mpc_burble_feed_forward); None when it is off."""
    if not scenario.controller.mpc_burble_feed_forward:
        return None
    known = known_burble(scenario)
    assert known is not None, "the scenario's rules refuse a burble feed-forward without the air's burble"
    return known


def known_burble(scenario: Scenario) -> BurbleKnowledge | None:
    """The steady burble a controller can know: from the measured wind over deck and its direction, and the
    touchdown point's place on the ship; None without an air section whose burble is on."""
    if scenario.air is None or not scenario.air.burble:
        return None
    air = scenario.air.settings(scenario.carrier.ship_speed, scenario.sea)
    return BurbleKnowledge(air.wind_over_deck, air.direction, air.lever_arm)


def mpc_config(scenario: Scenario, **overrides) -> MpcConfig:
    c = scenario.controller
    return MpcConfig(
        horizon=c.mpc_horizon, prediction_step=c.mpc_prediction_step, terminal_weight=c.mpc_terminal_weight,
        throttle_min=c.mpc_throttle_min, shrinking_horizon=c.mpc_shrinking_horizon, glide_slope=c.glide_slope,
        mean_wind=measured_mean_wind(scenario), burble=burble_knowledge(scenario), **overrides,
    )


def ramp_config(scenario: Scenario) -> RampConstraintConfig | None:
    """The ramp guard of the kinds that read the ramp: the ship's ramp, minimum clearance, sink-rate limit and the
    UAV's hook; None without a ship (the paper's heaving deck has no ramp to forecast) or with
    controller.ramp_guard off."""
    if not scenario.controller.ramp_guard or scenario.sea_deck() is None:
        return None
    deck = scenario.deck_geometry()
    return RampConstraintConfig(ramp_distance=deck.ramp_distance, clearance_min=deck.ramp_clearance_min,
                                k_sigma=scenario.controller.ramp_k_sigma, hook_offset=deck.hook_offset,
                                sink_rate_limit=deck.sink_rate_limit)


def supervisor_config(scenario: Scenario) -> SupervisorConfig:
    c, w = scenario.controller, scenario.wave_off
    return SupervisorConfig(
        controller=c.kind, final_phase_time_to_go=c.final_phase_time_to_go, window_enabled=w.window_enabled,
        window_start_time_to_go=w.window_start_time_to_go, window_end_time_to_go=w.window_end_time_to_go,
        vertical_window=w.vertical_window, stale_wave_off_time=w.stale_wave_off_time,
        max_mpc_failures=w.max_mpc_failures, wave_off_duration=w.wave_off_duration,
        wave_off_pitch=math.radians(w.wave_off_pitch_deg), deck=scenario.deck_geometry(),
    )


def lqti_config(scenario: Scenario, **overrides) -> LqtiConfig:
    return LqtiConfig(**overrides)
