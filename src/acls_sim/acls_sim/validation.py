"""Physical plausibility of what crosses the graph: a state or command that is not finite or out of range.

Each check returns None when the values are fine, or a reason naming the
first bad field. A node rejects (drops, counts and logs) what fails, so no
NaN or absurd value is ever flown; the supervisor's hold and wave-off logic
then treats it as missing.
"""
from __future__ import annotations

import math
import operator
from collections.abc import Mapping

import numpy as np

# (low, high) per field; SI units, radians. Generous: they catch corruption, not bad flying.
UAV_STATE_RANGES = {
    "delta_speed": (-50.0, 100.0), "delta_alpha": (-0.6, 0.6), "delta_theta": (-1.2, 1.2),
    "pitch_rate": (-3.0, 3.0), "speed": (1.0, 150.0), "x": (-1e6, 1e6), "altitude": (-100.0, 10000.0),
    "throttle": (0.0, 1.0), "elevator": (math.radians(-20.0), math.radians(20.0)),
}
DECK_STATE_RANGES = {
    "x": (-1e6, 1e6), "heave": (-50.0, 50.0), "heave_state_w": (-50.0, 50.0), "heave_rate": (-50.0, 50.0),
    "ship_speed": (0.0, 40.0), "pitch": (-0.5, 0.5),
}
DECK_POSITION_RANGES = {"x": (-1e6, 1e6), "ship_speed": (0.0, 40.0)}
DECK_PREDICTION_RANGES = {**DECK_POSITION_RANGES, "mean_height": (-50.0, 50.0)}
COMMAND_RANGES = {"throttle": (0.0, 1.0), "elevator": (math.radians(-20.0), math.radians(20.0))}
SLACK = 1e-9        # a value on its bound, rounded, is inside
GUIDANCE_FIELDS = ("deviation", "range", "line_of_sight_angle", "horizontal_range", "height_above_deck")
_guidance_values = operator.attrgetter(*GUIDANCE_FIELDS)


def range_problem(values: Mapping[str, float], ranges: Mapping[str, tuple[float, float]]) -> str | None:
    for name, (low, high) in ranges.items():
        value = values[name]
        if not math.isfinite(value):
            return f"{name} is {value}"
        if not low - SLACK <= value <= high + SLACK:
            return f"{name} = {value:g} outside [{low:g}, {high:g}]"
    return None


def fields(msg, names) -> dict[str, float]:
    return {name: getattr(msg, name) for name in names}


def uav_state_problem(msg) -> str | None:
    return range_problem(fields(msg, UAV_STATE_RANGES), UAV_STATE_RANGES)


def deck_state_problem(msg) -> str | None:
    return range_problem(fields(msg, DECK_STATE_RANGES), DECK_STATE_RANGES)


def command_problem(msg) -> str | None:
    return range_problem(fields(msg, COMMAND_RANGES), COMMAND_RANGES)


_COMMAND_BOUNDS = tuple((low - SLACK, high + SLACK) for low, high in COMMAND_RANGES.values())


def command_values_problem(command) -> str | None:
    """`command_problem` of [throttle, elevator] (the runner's command, as the receiving node checks it)."""
    throttle, elevator = np.asarray(command, dtype=float).tolist()
    (throttle_low, throttle_high), (elevator_low, elevator_high) = _COMMAND_BOUNDS
    # Asked twice a step by the runner: a good command (NaN fails both comparisons) is waved through.
    if throttle_low <= throttle <= throttle_high and elevator_low <= elevator <= elevator_high:
        return None
    return range_problem(dict(zip(COMMAND_RANGES, (throttle, elevator), strict=True)), COMMAND_RANGES)


def guidance_problem(msg) -> str | None:
    # Asked every step: a sum is finite only if every term is (a NaN or an infinity spreads), so the common
    # case needs no loop; a sum of finite values that overflows goes on to the loop, which then finds nothing.
    if math.isfinite(sum(_guidance_values(msg))) and not math.isnan(msg.time_to_go):
        return None
    for name in GUIDANCE_FIELDS:
        if not math.isfinite(getattr(msg, name)):
            return f"{name} is {getattr(msg, name)}"
    if math.isnan(msg.time_to_go):
        return "time_to_go is nan"
    return None


def deck_measurement_problem(msg) -> str | None:
    """The ship's position and the sample arrays' shape; the samples' values are the predictor's to refuse
    one by one (it counts them), so that one bad sample does not cost the step."""
    n = len(msg.sample_time)
    if not all(len(a) == n for a in (msg.height, msg.vertical_rate, msg.pitch)):
        return "sample arrays of different lengths"
    return range_problem(fields(msg, DECK_POSITION_RANGES), DECK_POSITION_RANGES)


def deck_prediction_problem(msg) -> str | None:
    n = len(msg.time)
    if n < 2 or not all(len(a) == n for a in (msg.height, msg.vertical_rate, msg.height_std)):
        return "forecast arrays of different lengths, or fewer than 2 points"
    for name in ("time", "height", "vertical_rate", "height_std"):
        if not all(math.isfinite(v) for v in getattr(msg, name)):
            return f"{name} is not finite"
    return range_problem(fields(msg, DECK_PREDICTION_RANGES), DECK_PREDICTION_RANGES)
