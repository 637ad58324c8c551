"""The field's verdict on a landing: one word for what the deck saw, the same everywhere.

`outcome` (acls_sim.outcome) says what the flight did (reached the touchdown point, waved
off, was aborted); the verdict says how a landing signal officer would log it, from the
outcome, the hook's pass over the ramp and deck (`acls_sim.deck_geometry.RampPass`) and the
ship's limits. In order, the first that holds:

- `ramp_strike`: the hook passed the ramp below it, or met the deck plane aft of it (short,
  in the stern or the water), whatever the flight did next: a low wave-off can strike it too;
- `wave_off`: the supervisor waved off (the result's reason says why);
- `no_landing`: any other end without reaching the touchdown point (time limit, fault);
- `hard_landing`: sink rate relative to the deck above the ship's limit;
- `low_clearance`: the hook cleared the ramp by less than the ship's minimum;
- `bolter`: the hook met the deck beyond the last wire (only a ship with wires has them);
- `trap`: the hook caught a wire (`wire`, 1 the aftmost);
- `landed`: a clean touchdown on a ship without wires (a landing spot).

Only `trap` and `landed` are successes (`SUCCESSES`): no landing whose clearance is below
the minimum is ever called one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .deck_geometry import DeckGeometry, RampPass

VERDICTS = ("trap", "landed", "bolter", "ramp_strike", "hard_landing", "low_clearance", "wave_off", "no_landing")
SUCCESSES = ("trap", "landed")
WORDS = {"trap": "trap", "landed": "landed on the spot", "bolter": "bolter", "ramp_strike": "ramp strike",
         "hard_landing": "hard landing", "low_clearance": "clearance below the minimum", "wave_off": "wave-off",
         "no_landing": "no landing"}


@dataclass(frozen=True)
class Verdict:
    name: str                 # one of VERDICTS
    wire: int                 # the wire caught (trap), else 0

    @property
    def success(self) -> bool:
        return self.name in SUCCESSES

    def describe(self, ramp_clearance: float | None, geometry: DeckGeometry, reason: str = "") -> str:
        """One line: 'trap, wire 3; ramp clearance 3.42 m (minimum 3.05 m)', the wave-off's reason after it."""
        text = WORDS[self.name] + (f", wire {self.wire}" if self.name == "trap" else "")
        if self.name in ("wave_off", "no_landing") and reason:
            text += f" ({reason.removeprefix('wave-off: ')})"
        if ramp_clearance is not None and math.isfinite(ramp_clearance):
            text += f"; ramp clearance {ramp_clearance:.2f} m (minimum {geometry.ramp_clearance_min:g} m)"
        return text


def judge(outcome: str, ramp: RampPass, sink_rate_relative: float | None, geometry: DeckGeometry) -> Verdict:
    """The verdict on one run (see the module docstring for the order)."""
    if ramp.ramp_clearance < 0.0 or ramp.x_on_deck < -geometry.ramp_distance:    # NaN compares False
        return Verdict("ramp_strike", 0)
    if outcome == "wave_off":
        return Verdict("wave_off", 0)
    if outcome != "touchdown":
        return Verdict("no_landing", 0)
    if sink_rate_relative is not None and sink_rate_relative > geometry.sink_rate_limit:
        return Verdict("hard_landing", 0)
    if ramp.ramp_clearance < geometry.ramp_clearance_min:
        return Verdict("low_clearance", 0)
    if not geometry.has_wires:
        return Verdict("landed", 0)
    wire = 0 if math.isnan(ramp.x_on_deck) else geometry.wire_caught(ramp.x_on_deck)
    if wire == 0:               # beyond the last wire (or never down on the deck)
        return Verdict("bolter", 0)
    return Verdict("trap", wire)
