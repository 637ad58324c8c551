"""The landing deck of each ship: its ramp, wires and landing limits, and the hook's path over them.

`DeckLayout` is what a ship preset declares (`acls_sim.ship.SHIPS`); `DeckGeometry` is the
deck one landing is judged on, resolved once per scenario by `deck_geometry` from the ship's
layout, its length and the touchdown point's lever arm, the scenario's `deck:` section (each
field given there replaces the ship's) and the aircraft's hook offset (`uav.hook_offset`).
The scoring, the verdict, the reports and the supervisor read that one value.

Deck coordinate: metres along the deck from the aim point (the scenario's touchdown point,
where the glide slope meets the deck), positive forward, the way both vehicles fly (-x in the
world). The ramp, the stern's edge, lies `ramp_distance` aft of the aim point: for a ship
preset, half the ship's length plus the lever arm (negative aft): the carrier's 330 m and
-100 m give 65 m, the frigate's 175 m and -70 m give 17.5 m. The paper's heaving deck has no
ship; it keeps the carrier layout with the ramp 70 m aft (about 230 ft, a US carrier's).

Layouts and their sources (field practice of US carrier operations as publicly described):
- carrier: 4 arresting wires about 40 ft (12.2 m) apart, the hook aimed between wires 2 and 3
  (so the aim point lies midway between them: wire 3 is 6.1 m forward of it); hook-to-ramp
  clearance at least 10 ft (3.05 m); hard landing above 7.7 m/s of sink rate relative to the
  deck (the F-14's structural figure; about 3.3 m/s is a fighter's nominal touchdown).
- frigate (and a custom ship unless its `deck:` says otherwise): a landing spot, no wires (so
  never a bolter). Our assumptions, no published figure for a fixed-wing UAV on a frigate
  being at hand: 0.5 m over the stern, since the 3 deg glide slope crosses a stern 17.5 m aft
  of the aim point only 0.92 m above it (the carrier's 3.05 m would call every landing low),
  and the aircraft's 7.7 m/s.

The hook's height above the deck plane at `range` r (m, aft of the aim point, positive aft)
is z_hook - (z_aim - r theta): the deck pitches about the ship's centre of gravity with the
small-angle model the ship's RAOs use (a point d aft of the aim point is d theta lower when
the bow is up). `RampWatch` follows it step by step: the clearance as the UAV passes the ramp
(r = ramp_distance) and where the hook first meets the deck plane, both interpolated inside
the step (exact: within a forward-Euler step every position moves linearly). A hook that
meets the plane aft of the ramp meets the water or the stern: a ramp strike.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from acls_graph.spec import Setting, SpecError


@dataclass(frozen=True)
class DeckLayout:
    """What a ship's deck has (the ramp's distance comes from the ship's length unless stated)."""

    wire_count: int                  # 0: a landing spot
    wire_spacing: float              # m
    target_wire: int                 # counted from aft; 0 without wires
    target_wire_distance: float      # m, the target wire forward of the aim point
    ramp_clearance_min: float        # m
    sink_rate_limit: float           # m/s
    ramp_distance: float | None = None   # m aft of the aim point; None: the stern


CARRIER_DECK = DeckLayout(wire_count=4, wire_spacing=12.2, target_wire=3, target_wire_distance=6.1,
                          ramp_clearance_min=3.05, sink_rate_limit=7.7)
SPOT_DECK = DeckLayout(wire_count=0, wire_spacing=12.2, target_wire=0, target_wire_distance=0.0,
                       ramp_clearance_min=0.5, sink_rate_limit=7.7)
PAPER_DECK = DeckLayout(**{**CARRIER_DECK.__dict__, "ramp_distance": 70.0})

# The scenario's `deck:` section; a field left out (None) is the ship's.
DECK_SETTINGS = (
    Setting("ramp_distance", float, None, 0.0, 1000.0, unit="m",
            doc="ramp (the stern) aft of the aim point; default: half the ship's length plus its lever arm"),
    Setting("wire_count", int, None, 0, 20, doc="arresting wires; 0: a landing spot (no bolters); default: the ship's"),
    Setting("wire_spacing", float, None, 0.1, 200.0, unit="m", doc="between wires (carrier: about 40 ft)"),
    Setting("target_wire", int, None, 0, 20, doc="the wire the approach is flown to catch, counted from aft "
                                                 "(0 without wires)"),
    Setting("target_wire_distance", float, None, -500.0, 500.0, unit="m",
            doc="target wire forward of the aim point (carrier: the hook aims between wires 2 and 3)"),
    Setting("ramp_clearance_min", float, None, 0.0, 100.0, unit="m",
            doc="minimum hook-to-ramp clearance (field practice: 10 ft)"),
    Setting("sink_rate_limit", float, None, 0.01, 100.0, unit="m/s",
            doc="hard landing above this sink rate relative to the deck (F-14 structural figure 7.7 m/s)"),
)
HOOK_OFFSET = Setting("hook_offset", float, 0.0, 0.0, 20.0, unit="m",
                      doc="the aircraft's hook below its reference point (0: the paper's point mass lands on it)")


@dataclass(frozen=True)
class DeckGeometry:
    """The deck a landing is judged on, and the aircraft's hook; defaults: the paper deck's."""

    ramp_distance: float = 70.0
    wire_count: int = 4
    wire_spacing: float = 12.2
    target_wire: int = 3
    target_wire_distance: float = 6.1
    ramp_clearance_min: float = 3.05
    sink_rate_limit: float = 7.7
    hook_offset: float = 0.0

    @property
    def wires(self) -> np.ndarray:
        """m along the deck of wires 1..wire_count (aft to forward); empty for a landing spot."""
        n = np.arange(1, self.wire_count + 1)
        return self.target_wire_distance + (n - self.target_wire) * self.wire_spacing

    @property
    def has_wires(self) -> bool:
        return self.wire_count > 0

    @property
    def last_wire(self) -> float:
        """m along the deck of the most forward wire; NaN without wires."""
        return float(self.wires[-1]) if self.has_wires else math.nan

    def wire_caught(self, x_on_deck: float) -> int:
        """The first wire at or forward of where the hook meets the deck (1 is the aftmost), 0: none."""
        caught = np.flatnonzero(self.wires >= x_on_deck)
        return int(caught[0]) + 1 if caught.size else 0

    def to_row(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def deck_geometry(layout: DeckLayout, ship_length: float | None, lever_arm: float | None,
                  given: Mapping[str, Any], hook_offset: float, prefix: str = "deck.") -> DeckGeometry:
    """The deck a scenario's landing is judged on; SpecError names a field the others make impossible."""
    values = {f.name: getattr(layout, f.name) for f in fields(layout)}
    values.update({k: v for k, v in given.items() if v is not None})
    if values["ramp_distance"] is None:
        assert ship_length is not None and lever_arm is not None, "a layout without a ramp distance is a ship's"
        values["ramp_distance"] = ship_length / 2.0 + lever_arm
    count, target = values["wire_count"], values["target_wire"]
    if count == 0 and "target_wire" not in {k for k, v in given.items() if v is not None}:
        target = values["target_wire"] = 0
    if not (1 <= target <= count if count else target == 0):
        allowed = f"an integer in [1, {count}] (wire_count {count})" if count else "0 (a deck without wires)"
        raise SpecError(prefix + "target_wire", f"got {target}; allowed: {allowed}")
    return DeckGeometry(hook_offset=hook_offset, **values)


def hook_above_deck(range_aft, altitude, deck_height, deck_pitch, hook_offset: float):
    """The hook's height above the deck plane at its own position `range_aft` m aft of the aim point."""
    return altitude - hook_offset - deck_height + range_aft * deck_pitch


@dataclass(frozen=True)
class RampPass:
    """What the hook did over the deck in one run."""

    ramp_clearance: float     # m, hook above the ramp as the UAV passed it; NaN: it never did
    x_on_deck: float          # m forward of the aim point where the hook met the deck plane; NaN: it never did
                              # (+inf: above the deck at the aim point and not sinking towards it)


class RampWatch:
    """The hook over the deck, one sample (UAV x, altitude; deck x, height, pitch) per step; `close` at touchdown.

    A sample is observed at every step the run goes on from; the touchdown instant (the
    aim point reached, interpolated inside its step) closes the path.
    """

    def __init__(self, geometry: DeckGeometry):
        self.geometry = geometry
        self.previous: tuple[float, float, float] | None = None      # (range aft, hook above deck, pitch)
        self.ramp_clearance = math.nan
        self.x_on_deck = math.nan

    def observe(self, uav_x: float, altitude: float, deck_x: float, deck_height: float, deck_pitch: float) -> None:
        r = uav_x - deck_x
        self._advance(r, hook_above_deck(r, altitude, deck_height, deck_pitch, self.geometry.hook_offset),
                      deck_pitch)

    def close(self, vertical_error: float, sink_rate_relative: float, closing_speed: float) -> RampPass:
        """The path closed at the aim point (range 0), where the UAV is `vertical_error` above the deck."""
        pitch = self.previous[2] if self.previous is not None else 0.0
        hook = vertical_error - self.geometry.hook_offset
        self._advance(0.0, hook, pitch)
        if math.isnan(self.x_on_deck) and hook > 0.0:
            # still above the deck: it goes on at this step's sink rate and closing speed
            self.x_on_deck = hook * closing_speed / sink_rate_relative if sink_rate_relative > 0.0 else math.inf
        return self.result

    @property
    def result(self) -> RampPass:
        return RampPass(self.ramp_clearance, self.x_on_deck)

    def _advance(self, r: float, hook: float, pitch: float) -> None:
        # the first step whose samples straddle the level, interpolated inside it; in floats: every step runs it
        if self.previous is not None:
            r0, hook0, pitch0 = self.previous
            d = self.geometry.ramp_distance
            if math.isnan(self.ramp_clearance) and r0 > d >= r:
                above0, above = hook0 + (d - r0) * pitch0, hook + (d - r) * pitch
                self.ramp_clearance = above0 + (r0 - d) / (r0 - r) * (above - above0)
            if math.isnan(self.x_on_deck) and hook0 > 0.0 >= hook:
                self.x_on_deck = -(r0 + hook0 / (hook0 - hook) * (r - r0))
            elif hook0 <= 0.0 < hook and r0 > d and self.x_on_deck < -d:
                # risen above the plane again before the ramp: aft of the ship the deck plane runs on through
                # the air (1 deg of pitch moves it 7 m at 400 m aft), and where the hook met it there it met
                # nothing; it is judged where it meets the plane next (or at the ramp, if still below it there)
                self.x_on_deck = math.nan
        self.previous = (r, hook, pitch)
