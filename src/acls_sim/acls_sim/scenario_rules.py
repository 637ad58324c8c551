"""Rules across a scenario's fields: what no single field's range can say, declared beside the settings.

Each `Rule` names the fields it ties (the first is the one an error names), says
in words what it requires, and finds the problem of a scenario whose fields are
each in range. `scenario_from_dict` checks every rule in the same pass as the
ranges (so `validate` lists every broken rule at once), for a file, a campaign's
case and a scenario carried over /acls/scenario alike.

The capture region is where a start lies from which the approach can capture
the glide slope before the final phase: a range to the touchdown point, a height
above the glide path there and a line-of-sight angle, each stated below. It was
measured, not derived (the numbers below say how); `tests/test_bad_input.py`
flies its corners. Outside it, the issue's 3000 m start or one 100 m out
"touched down" thousands or tens of metres off the deck.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

# The capture region, measured on the paper scenario with the runner (max_time raised): from ranges of 1000,
# 2000, 4000 and 8000 m and heights of -50 to +100 m above the glide path, LQTI touches down within 2.9 m and
# LQTI+MPC within 0.01 m. From 500 m and +50 m LQTI meets the deck 17 m low: nearer than 1000 m the approach
# has too little time to capture the path. Beyond 8000 m nothing was measured.
CAPTURE_MIN_RANGE = 1000.0                # m, UAV x minus touchdown point x at t = 0
CAPTURE_MAX_RANGE = 8000.0                # m
CAPTURE_MIN_HEIGHT_ABOVE_PATH = -50.0     # m, height above the glide path at the start's range
CAPTURE_MAX_HEIGHT_ABOVE_PATH = 100.0     # m
CAPTURE_LOS_BELOW_SLOPE_DEG = 2.5         # deg: line of sight at least max(0.25 deg, slope - this)
CAPTURE_LOS_ABOVE_SLOPE_DEG = 6.0         # deg: line of sight at most slope + this
CAPTURE_MIN_LOS_DEG = 0.25
HORIZON_MIN_STEPS = 2                     # an MPC horizon of one prediction step has nothing to optimise
WHOLE = 1e-9                              # relative slack of "a whole number of steps" (0.6 / 0.2 = 2.9999...)


@dataclass(frozen=True)
class Rule:
    fields: tuple[str, ...]                 # dotted paths; the first is the one an error names
    requires: str                           # in words, what the rule allows
    problem: Callable[[Any], str | None]    # the scenario's breach in words, or None


def _horizon(s) -> str | None:
    c = s.controller
    steps = c.mpc_horizon / c.mpc_prediction_step
    if steps < HORIZON_MIN_STEPS - WHOLE:
        return (f"mpc_horizon {c.mpc_horizon:g} s is {steps:.3g} prediction steps of {c.mpc_prediction_step:g} s, "
                f"fewer than {HORIZON_MIN_STEPS}")
    if abs(steps - round(steps)) > WHOLE * steps:
        return (f"mpc_horizon {c.mpc_horizon:g} s is {steps:.4g} prediction steps of {c.mpc_prediction_step:g} s, "
                "not a whole number (the MPC would cut it without a word)")
    return None


def _window_order(s) -> str | None:
    w = s.wave_off
    if w.window_start_time_to_go <= w.window_end_time_to_go:
        return (f"window_start_time_to_go {w.window_start_time_to_go:g} s is not above window_end_time_to_go "
                f"{w.window_end_time_to_go:g} s (time to go falls: the window would never be checked)")
    return None


def _final_phase_in_window(s) -> str | None:
    w, t = s.wave_off, s.controller.final_phase_time_to_go
    if _window_order(s) is None and w.window_enabled and not w.window_end_time_to_go <= t <= w.window_start_time_to_go:
        return (f"final_phase_time_to_go {t:g} s is outside the wave-off window "
                f"[{w.window_end_time_to_go:g}, {w.window_start_time_to_go:g}] s of time to go")
    return None


def _burble_known(s) -> str | None:
    if s.controller.mpc_burble_feed_forward and (s.air is None or not s.air.burble):
        where = "the scenario has no air section" if s.air is None else "air.burble is off"
        return f"mpc_burble_feed_forward is on but {where} (there is no burble to feed forward)"
    return None


def capture_geometry(s) -> tuple[float, float, float]:
    """(range m, height above the glide path m, line-of-sight angle rad) of the start."""
    deck = s.initial_deck()
    deck_height = float(deck.heave)
    reach = s.uav.x - deck.x
    above_path = s.uav.altitude - (deck_height + reach * math.tan(s.controller.glide_slope))
    line_of_sight = math.atan2(s.uav.altitude - deck_height, reach)
    return reach, above_path, line_of_sight


def capture_region(glide_slope_deg: float) -> str:
    low = max(CAPTURE_MIN_LOS_DEG, glide_slope_deg - CAPTURE_LOS_BELOW_SLOPE_DEG)
    return (f"the capture region: range to the touchdown point in [{CAPTURE_MIN_RANGE:g}, {CAPTURE_MAX_RANGE:g}] m, "
            f"height above the glide path in [{CAPTURE_MIN_HEIGHT_ABOVE_PATH:g}, {CAPTURE_MAX_HEIGHT_ABOVE_PATH:g}] m, "
            f"line of sight in [{low:g}, {glide_slope_deg + CAPTURE_LOS_ABOVE_SLOPE_DEG:g}] deg above the deck")


def _capture(s) -> str | None:
    reach, above, los = capture_geometry(s)
    slope = s.controller.glide_slope_deg
    los_deg = math.degrees(los)
    low = max(CAPTURE_MIN_LOS_DEG, slope - CAPTURE_LOS_BELOW_SLOPE_DEG)
    if not CAPTURE_MIN_RANGE <= reach <= CAPTURE_MAX_RANGE:
        what = f"range {reach:.1f} m"
    elif not CAPTURE_MIN_HEIGHT_ABOVE_PATH <= above <= CAPTURE_MAX_HEIGHT_ABOVE_PATH:
        what = f"height above the glide path {above:+.1f} m"
    elif not low <= los_deg <= slope + CAPTURE_LOS_ABOVE_SLOPE_DEG:
        what = f"line of sight {los_deg:.2f} deg"
    else:
        return None
    return f"the start (uav.x {s.uav.x:g} m, uav.altitude {s.uav.altitude:g} m) has {what}: outside the region"


RULES = (
    Rule(("controller.mpc_horizon", "controller.mpc_prediction_step"),
         f"mpc_horizon a whole number, at least {HORIZON_MIN_STEPS}, of mpc_prediction_step", _horizon),
    Rule(("wave_off.window_start_time_to_go", "wave_off.window_end_time_to_go"),
         "window_start_time_to_go above window_end_time_to_go (the window starts first)", _window_order),
    Rule(("controller.final_phase_time_to_go", "wave_off.window_start_time_to_go", "wave_off.window_end_time_to_go"),
         "with wave_off.window_enabled, the final phase starting inside the window", _final_phase_in_window),
    Rule(("controller.mpc_burble_feed_forward", "air.burble"),
         "mpc_burble_feed_forward only with air.burble on", _burble_known),
    Rule(("uav.altitude", "uav.x", "carrier.x", "carrier.heave", "controller.glide_slope_deg"),
         "a start inside the capture region", _capture),
)


def rule_problems(scenario) -> list[tuple[Rule, str]]:
    """Every rule the scenario breaks, with the breach in words."""
    found = []
    for rule in RULES:
        problem = rule.problem(scenario)
        if problem is not None:
            found.append((rule, problem))
    return found


def rule_message(rule: Rule, problem: str, scenario) -> str:
    allowed = capture_region(scenario.controller.glide_slope_deg) if rule.problem is _capture else rule.requires
    return f"{problem}; allowed: {allowed}"
