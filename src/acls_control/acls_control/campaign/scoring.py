"""Scoring one landing: the metrics a campaign keeps per flight, on the deck's geometry (Durand-Teper's inputs).

Deck coordinate: metres along the deck from the aim point (the scenario's touchdown point,
where the glide slope meets the deck), positive forward, the way both vehicles fly (-x in
the world). The ramp lies `ramp_distance` aft of it; the wires lie around the target wire.
The hook is `hook_offset` below the UAV's reference point (the point the runner flies).

Touchdown point along the deck, `touchdown_x_on_deck`: where the hook first meets the deck.
- The runner stops when the UAV reaches the aim point's x (the paper's touchdown instant).
  If the hook is still above the deck there, by h = vertical_error - hook_offset, it goes on
  at that instant's relative sink rate and closing speed and meets the deck further on:
  x = h * closing_speed / sink_rate_relative (+inf, beyond reach, if it is not sinking
  relative to the deck).
- If the hook is at or below the deck there, it met the deck earlier: x = minus the
  horizontal range at the first instant the hook's height above the deck reached zero,
  found in the flight's series by interpolation inside the step (exact: within a forward
  Euler step every position moves linearly).
Hook-to-ramp clearance: the hook's height above the ramp at the instant the UAV passes the
ramp's x (horizontal range = ramp_distance), interpolated inside the step. The ramp moves
with the aim point and with the ship's pitch by its distance aft, z_ramp = z_aim - d theta
(pitch bow-up; the small-angle model the ship's RAOs use for the touchdown point): a stern
pitched up by 1 deg raises a ramp 70 m aft by 1.2 m, a third of the field's clearance.

A landing is a bolter when the hook meets the deck beyond the last wire, a ramp strike when
its clearance at the ramp is negative (any outcome: a low wave-off can strike it too), a
hard landing when the sink rate relative to the deck exceeds the limit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from acls_graph.spec import Setting

FLOAT, INT, BOOL, STR = "float64", "int64", "bool", "string"

SCORING_SETTINGS = (
    Setting("hook_offset", float, 0.0, 0.0, 20.0, unit="m",
            doc="hook below the UAV's reference point (0: the paper's point-mass UAV lands on that point)"),
    Setting("ramp_distance", float, 70.0, 0.0, 1000.0, unit="m",
            doc="ramp aft of the aim point (US carrier about 230 ft: 14 ft of hook-to-ramp clearance at 3.5 deg)"),
    Setting("wire_count", int, 4, 1, 20, doc="arresting wires (4 on most US carriers)"),
    Setting("wire_spacing", float, 12.2, 0.1, 200.0, unit="m", doc="between wires (about 40 ft)"),
    Setting("target_wire", int, 3, 1, 20, doc="the wire the approach is flown to catch, counted from aft"),
    Setting("target_wire_distance", float, 6.1, -500.0, 500.0, unit="m",
            doc="target wire forward of the aim point (the hook aims between the wire before and it)"),
    Setting("ramp_clearance_min", float, 3.05, 0.0, 100.0, unit="m", doc="field minimum hook-to-ramp clearance"),
    Setting("sink_rate_limit", float, 7.7, 0.01, 100.0, unit="m/s",
            doc="hard landing above this sink rate relative to the deck (F-14 structural figure)"),
)


@dataclass(frozen=True)
class DeckGeometry:
    """Ramp, wires and hook; defaults from US carrier practice (each Setting above says its source), one per Setting."""

    hook_offset: float = 0.0
    ramp_distance: float = 70.0
    wire_count: int = 4
    wire_spacing: float = 12.2
    target_wire: int = 3
    target_wire_distance: float = 6.1
    ramp_clearance_min: float = 3.05
    sink_rate_limit: float = 7.7

    @property
    def wires(self) -> np.ndarray:
        """m along the deck of wires 1..wire_count (aft to forward)."""
        n = np.arange(1, self.wire_count + 1)
        return self.target_wire_distance + (n - self.target_wire) * self.wire_spacing

    @property
    def last_wire(self) -> float:
        return float(self.wires[-1])


@dataclass(frozen=True)
class Column:
    """One column of a campaign's result rows."""

    name: str
    kind: str            # FLOAT, INT, BOOL or STR
    unit: str = ""
    doc: str = ""


METRICS = (
    Column("touchdown_time", FLOAT, "s", "sim time the UAV reached the aim point's x"),
    Column("vertical_error", FLOAT, "m", "UAV height above the deck there (positive above)"),
    Column("sink_rate_relative", FLOAT, "m/s", "descent rate relative to the deck there, positive down"),
    Column("closing_speed", FLOAT, "m/s", "horizontal speed relative to the deck there"),
    Column("touchdown_x_on_deck", FLOAT, "m", "where the hook meets the deck, from the aim point, forward"),
    Column("distance_to_target_wire", FLOAT, "m", "touchdown_x_on_deck minus the target wire's position"),
    Column("wire", INT, "", "wire the hook catches (first at or forward of the touchdown point), 0: none"),
    Column("hook_to_ramp", FLOAT, "m", "hook height above the ramp (heave and pitch) as the UAV passes it"),
    Column("bolter", BOOL, "", "touchdown beyond the last wire"),
    Column("ramp_strike", BOOL, "", "hook below the deck at the ramp"),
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
)
MISSING = {FLOAT: math.nan, INT: None, BOOL: None, STR: None}


def missing_metrics() -> dict[str, Any]:
    """The metrics of a landing that was not flown (an error or a crash)."""
    return {c.name: MISSING[c.kind] for c in METRICS}


def first_crossing(key: np.ndarray, level: float, value: np.ndarray) -> float:
    """`value` interpolated at the first sample interval where `key` falls from above `level` to at or below it."""
    above = key > level
    hits = np.flatnonzero(above[:-1] & ~above[1:])
    if hits.size == 0:
        return math.nan
    i = int(hits[0])
    fraction = (key[i] - level) / (key[i] - key[i + 1])
    return float(value[i] + fraction * (value[i + 1] - value[i]))


def _fraction_at_limit(values: np.ndarray, low: float, high: float) -> float:
    if values.size == 0:
        return math.nan
    return float(np.mean((values <= low + 1e-12) | (values >= high - 1e-12)))


def score_flight(flight, geometry: DeckGeometry = DeckGeometry()) -> dict[str, Any]:
    """The metrics of one runner Flight (acls_control.runner.Flight) on the deck geometry."""
    from acls_sim.uav import InputLimits

    from ..qp_solver import OSQP_SOLVED

    s = flight.series
    row = missing_metrics()
    dt = flight.scenario.simulation.time_step
    hook = s["altitude"] - geometry.hook_offset - s["deck_heave"]
    horizontal = s["x"] - s["deck_x"]
    td = flight.touchdown if flight.outcome == "touchdown" else None
    pitch = s["deck_pitch"]
    if td is not None:          # the aim point itself closes the series
        hook = np.append(hook, td.vertical_error - geometry.hook_offset)
        horizontal = np.append(horizontal, 0.0)
        pitch = np.append(pitch, pitch[-1] if pitch.size else 0.0)     # the ramp lies far behind by then
    above_ramp = hook + geometry.ramp_distance * pitch
    row["hook_to_ramp"] = first_crossing(horizontal, geometry.ramp_distance, above_ramp)
    row["ramp_strike"] = bool(row["hook_to_ramp"] < 0.0)   # NaN (never passed the ramp) is not a strike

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
    closing = float(s["speed"][-1] * math.cos(s["flight_path_angle"][-1])
                    + (s["deck_x"][-1] - s["deck_x"][-2]) / dt)
    height = td.vertical_error - geometry.hook_offset
    if height > 0.0:
        x_on_deck = height * closing / td.sink_rate_relative if td.sink_rate_relative > 0.0 else math.inf
    else:
        x_on_deck = -first_crossing(hook, 0.0, horizontal)
    wires = geometry.wires
    caught = np.flatnonzero(wires >= x_on_deck)
    bolter = bool(x_on_deck > geometry.last_wire)
    row.update(
        touchdown_time=float(td.time), vertical_error=float(td.vertical_error),
        sink_rate_relative=float(td.sink_rate_relative), closing_speed=closing,
        touchdown_x_on_deck=float(x_on_deck),
        distance_to_target_wire=float(x_on_deck - wires[geometry.target_wire - 1]),
        wire=0 if bolter or row["ramp_strike"] or caught.size == 0 else int(caught[0]) + 1,
        bolter=bolter, hard_landing=bool(td.sink_rate_relative > geometry.sink_rate_limit),
    )
    return row
