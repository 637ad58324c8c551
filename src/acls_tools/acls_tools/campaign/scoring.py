"""Scoring one landing: the metrics a campaign keeps per flight, on its ship's deck (Durand-Teper's inputs).

The deck is the case scenario's own (`Scenario.deck_geometry`, acls_sim.deck_geometry): its
ship's ramp, wires and limits, the aircraft's hook offset, and whatever the campaign's
`scoring:` section names (the campaign writes those into each case's `deck:` section and
`uav.hook_offset`, so the flight is judged, and later guarded, on the deck it is scored on).
Every row records that geometry (`GEOMETRY`), so a dispersed lever arm moves the ramp row by row.

The hook's pass over the deck (ramp clearance, where the hook met the deck plane) and the
field's verdict come from the run itself (`RunResult`, computed while it flew by the same
`RampWatch` and `judge` the node graph runs). `score_flight` with another geometry replays the
flight's series through a `RampWatch` of it: the same results, except that a wave-off ended
at its climb-out's duration misses its last step (the series holds the steps it flew from).

Flags beside the verdict: a bolter (a ship with wires: the hook met the deck beyond the last
one), a ramp strike (hook below the ramp as it passed it, or down on the deck plane aft of it,
any outcome), a hard landing (touchdown sink rate relative to the deck above the ship's limit).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from acls_sim.deck_geometry import DECK_SETTINGS, HOOK_OFFSET, DeckGeometry, RampPass, RampWatch
from acls_sim.verdict import judge

FLOAT, INT, BOOL, STR = "float64", "int64", "bool", "string"

# A campaign's `scoring:` section: each named field replaces the case's (deck.<name>, uav.hook_offset).
SCORING_SETTINGS = (*DECK_SETTINGS, replace(HOOK_OFFSET, default=None))


def scoring_path(name: str) -> str:
    """The scenario field a `scoring:` key replaces."""
    return "uav.hook_offset" if name == "hook_offset" else f"deck.{name}"


@dataclass(frozen=True)
class Column:
    """One column of a campaign's result rows."""

    name: str
    kind: str            # FLOAT, INT, BOOL or STR
    unit: str = ""
    doc: str = ""


GEOMETRY = (
    Column("ramp_distance", FLOAT, "m", "ramp (the stern) aft of the aim point, as scored"),
    Column("ramp_clearance_min", FLOAT, "m", "minimum hook-to-ramp clearance, as scored"),
    Column("sink_rate_limit", FLOAT, "m/s", "hard-landing sink rate, as scored"),
    Column("wire_count", INT, "", "arresting wires (0: a landing spot)"),
    Column("wire_spacing", FLOAT, "m", "between wires"),
    Column("target_wire", INT, "", "the wire aimed at, from aft (0: none)"),
    Column("target_wire_distance", FLOAT, "m", "the target wire forward of the aim point"),
    Column("last_wire", FLOAT, "m", "the most forward wire, from the aim point (NaN: no wires)"),
    Column("hook_offset", FLOAT, "m", "the hook below the UAV's reference point"),
)
METRICS = (
    Column("verdict", STR, "", "the field's verdict (acls_sim.verdict): trap, landed, bolter, ramp_strike, ..."),
    Column("touchdown_time", FLOAT, "s", "sim time the UAV reached the aim point's x"),
    Column("vertical_error", FLOAT, "m", "UAV height above the deck there (positive above)"),
    Column("sink_rate_relative", FLOAT, "m/s", "descent rate relative to the deck there, positive down"),
    Column("closing_speed", FLOAT, "m/s", "horizontal speed relative to the deck there"),
    Column("touchdown_x_on_deck", FLOAT, "m", "where the hook meets the deck, from the aim point, forward"),
    Column("distance_to_target_wire", FLOAT, "m", "touchdown_x_on_deck minus the target wire's position"),
    Column("wire", INT, "", "wire the hook catches (first at or forward of the touchdown point), 0: none"),
    Column("hook_to_ramp", FLOAT, "m", "hook height above the ramp (heave and pitch) as the UAV passes it"),
    Column("ramp_margin", FLOAT, "m", "hook_to_ramp minus the minimum clearance (negative: below it)"),
    Column("bolter", BOOL, "", "touchdown beyond the last wire"),
    Column("ramp_strike", BOOL, "", "hook below the ramp as it passed it, or on the deck plane aft of it"),
    Column("hard_landing", BOOL, "", "touchdown sink rate above the limit"),
    Column("max_throttle", FLOAT, "", "largest throttle applied"),
    Column("max_abs_elevator", FLOAT, "rad", "largest |elevator| applied"),
    Column("throttle_at_limit", FLOAT, "", "fraction of steps with the throttle on a limit"),
    Column("elevator_at_limit", FLOAT, "", "fraction of steps with the elevator on a limit"),
    Column("steps", INT, "", "control steps flown"),
    Column("mpc_steps", INT, "", "steps the MPC was solved for"),
    Column("mpc_fallbacks", INT, "", "MPC steps not solved (the LQTI flew them)"),
    Column("mpc_step_time_p99", FLOAT, "s", "99th percentile of the MPC's build + solve time (wall clock)"),
    Column("mpc_step_time_max", FLOAT, "s", "largest MPC build + solve time (wall clock)"),
) + GEOMETRY
MISSING = {FLOAT: math.nan, INT: None, BOOL: None, STR: None}


def missing_metrics() -> dict[str, Any]:
    """The metrics of a landing that was not flown (an error or a crash)."""
    return {c.name: MISSING[c.kind] for c in METRICS}


def _fraction_at_limit(values: np.ndarray, low: float, high: float) -> float:
    if values.size == 0:
        return math.nan
    return float(np.mean((values <= low + 1e-12) | (values >= high - 1e-12)))


def replay(flight, geometry: DeckGeometry) -> RampPass:
    """The hook's pass over `geometry` from the flight's series (see the module docstring)."""
    s, td = flight.series, flight.touchdown
    watch = RampWatch(geometry)
    for row in zip(s["x"], s["altitude"], s["deck_x"], s["deck_heave"], s["deck_pitch"], strict=True):
        watch.observe(*(float(v) for v in row))
    if td is not None and s["time"].size:
        closing = float(s["x"][-1] - s["deck_x"][-1]) / (td.time - float(s["time"][-1]))
        watch.close(td.vertical_error, td.sink_rate_relative, closing)
    return watch.result


def score_flight(flight, geometry: DeckGeometry | None = None) -> dict[str, Any]:
    """The metrics of one runner Flight (acls_control.runner.Flight), on its own deck unless `geometry` is given."""
    from acls_control.qp_solver import OSQP_SOLVED
    from acls_sim.uav import InputLimits

    s = flight.series
    row = missing_metrics()
    own = flight.scenario.deck_geometry()
    geometry = own if geometry is None else geometry
    result, td = flight.result, flight.touchdown if flight.outcome == "touchdown" else None
    if geometry == own:
        ramp = RampPass(math.nan if result.ramp_clearance is None else result.ramp_clearance,
                        math.inf if result.x_on_deck is None and td is not None else
                        math.nan if result.x_on_deck is None else result.x_on_deck)
        verdict = result.verdict, result.wire
    else:
        ramp = replay(flight, geometry)
        judged = judge(flight.outcome, ramp, None if td is None else td.sink_rate_relative, geometry)
        verdict = judged.name, judged.wire
    row.update(geometry.to_row(), last_wire=geometry.last_wire, verdict=verdict[0])
    row["hook_to_ramp"] = ramp.ramp_clearance
    row["ramp_margin"] = ramp.ramp_clearance - geometry.ramp_clearance_min
    row["ramp_strike"] = verdict[0] == "ramp_strike"

    limits = InputLimits()
    row["steps"] = int(s["time"].size)
    if s["time"].size:
        row["max_throttle"] = float(np.max(s["throttle"]))
        row["max_abs_elevator"] = float(np.max(np.abs(s["elevator"])))
    row["throttle_at_limit"] = _fraction_at_limit(s["throttle"], limits.throttle_min, limits.throttle_max)
    row["elevator_at_limit"] = _fraction_at_limit(s["elevator"], limits.elevator_min, limits.elevator_max)
    ran = s["mpc_status"] != 0          # 0: no MPC this step (OSQP statuses are never 0)
    row["mpc_steps"] = int(np.count_nonzero(ran))
    row["mpc_fallbacks"] = int(np.count_nonzero(ran & (s["mpc_status"] != OSQP_SOLVED)))
    if row["mpc_steps"]:
        times = s["mpc_step_time"][ran]
        row["mpc_step_time_p99"] = float(np.percentile(times, 99))
        row["mpc_step_time_max"] = float(np.max(times))

    if td is None or s["time"].size < 2:
        return row
    dt = flight.scenario.simulation.time_step
    closing = float(s["speed"][-1] * math.cos(s["flight_path_angle"][-1])
                    + (s["deck_x"][-1] - s["deck_x"][-2]) / dt)
    x_on_deck = ramp.x_on_deck
    wire_position = (geometry.wires[geometry.target_wire - 1] if geometry.has_wires else 0.0)
    row.update(
        touchdown_time=float(td.time), vertical_error=float(td.vertical_error),
        sink_rate_relative=float(td.sink_rate_relative), closing_speed=closing,
        touchdown_x_on_deck=float(x_on_deck), distance_to_target_wire=float(x_on_deck - wire_position),
        wire=0 if row["ramp_strike"] or math.isnan(x_on_deck) else geometry.wire_caught(x_on_deck),
        bolter=bool(geometry.has_wires and not row["ramp_strike"] and x_on_deck > geometry.last_wire),
        hard_landing=bool(td.sink_rate_relative > geometry.sink_rate_limit),
    )
    return row
