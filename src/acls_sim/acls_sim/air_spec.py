"""The scenario's `air:` section: wind over deck and each air component, declared, checked against the ship.

Without an `air:` section the UAV flies in still air, as the paper does (every
existing scenario, Table 2 and figure unchanged). With it:

- `wind_over_deck` (m/s, the air's speed relative to the ship; the ship's own
  speed is part of it, so the mean wind over the sea is the WOD's component
  along the deck less the ship's speed) and `direction_deg` (where the WOD comes
  from relative to the ship's heading: 0 straight over the bow, within +-30 deg,
  the longitudinal model flying the component along the deck);
- each component switched on alone: `free_air` (MIL-F-8785C 3.7.4.1),
  `burble` (3.7.4.2, Fig. 12), `periodic` (3.7.4.3, driven by the ship's own
  pitch carried aft at 0.85 WOD), `random_wake` (3.7.4.4, Fig. 13), `dryden`
  (3.7.3 low-altitude turbulence: "off" or the u20 preset light 15 kt, moderate
  30 kt, severe 45 kt);
- `seed`: each random component draws from its own child of this seed's
  sequence (free air 0, random wake 1, Dryden 2), so switching one off leaves
  the others' draws unchanged.

The random wake's "Input" is read as zero-mean, unit-intensity white noise (the
reading that reproduces Fig. 13's sigma), not literally as noise through the
washout s / (s + 0.1) times sin(10 pi t), which would give about 0.707 of it.

The 3.7.4 wake (burble, periodic, random wake) is a carrier's (CVA): its ranges
are measured from the carrier's centre of pitch and its ramp. It is refused on a
ship it does not describe (sea.ship 'frigate' or 'custom': a frigate's wake is a
bluff superstructure's), while wind over deck, free-air and Dryden turbulence
stay available there. The paper's heave model (sea.kind 'paper_heave') is read
as the paper's carrier: the burble and random wake are measured from a centre of
pitch the carrier preset's lever arm forward of the touchdown point; it has no
pitch, so the periodic component, which the ship's pitch drives, is refused there.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

from acls_graph.spec import Setting, SpecError, check_section

from .air import AirModel, AirSettings
from .airwake_data import DRYDEN_PRESETS
from .sea_spec import SeaSpec
from .ship import SHIPS

WAKE_SHIP = "carrier"
DRYDEN_CHOICES = ("off", *DRYDEN_PRESETS)
WAKE_COMPONENTS = ("burble", "periodic", "random_wake")

AIR_SETTINGS = (
    Setting("wind_over_deck", float, 15.43, 0.0, 30.0, unit="m/s",
            doc="the air's speed relative to the ship (15.43 m/s = 30 kt); the ship's speed is part of it"),
    Setting("direction_deg", float, 0.0, -30.0, 30.0, unit="deg",
            doc="where the wind over deck comes from relative to the ship's heading: 0 over the bow"),
    Setting("free_air", bool, False, doc="free-air turbulence (MIL-F-8785C 3.7.4.1)"),
    Setting("burble", bool, False, doc="steady ship burble (3.7.4.2, Fig. 12): carrier only"),
    Setting("periodic", bool, False, doc="periodic component locked to the ship's pitch (3.7.4.3): carrier "
                                         "on a sea only"),
    Setting("random_wake", bool, False, doc="random wake component (3.7.4.4, Fig. 13): carrier only"),
    Setting("dryden", str, "off", choices=DRYDEN_CHOICES,
            doc="low-altitude Dryden turbulence (3.7.3) of the u20 preset: light 15, moderate 30, severe 45 kt"),
    Setting("seed", int, 0, 0, 2**31 - 1, doc="root of the components' noise (each its own child)"),
)


@dataclass(frozen=True)
class AirSpec:
    """The air section as the file states it (degrees); `settings` gives the model's SI form."""

    wind_over_deck: float
    direction_deg: float
    free_air: bool
    burble: bool
    periodic: bool
    random_wake: bool
    dryden: str
    seed: int

    @property
    def direction(self) -> float:
        """rad."""
        return math.radians(self.direction_deg)

    def settings(self, ship_speed: float, sea: SeaSpec) -> AirSettings:
        lever_arm = sea.lever_arm if sea.is_spectrum else SHIPS[WAKE_SHIP].lever_arm
        assert lever_arm is not None, "a spectrum's sea has its ship's lever arm (filled from the ship)"
        return AirSettings(self.wind_over_deck, self.direction, ship_speed, lever_arm, self.free_air, self.burble,
                           self.periodic, self.random_wake, DRYDEN_PRESETS.get(self.dryden, 0.0), self.seed)

    def model(self, ship_speed: float, sea: SeaSpec, time_step: float, trim_speed: float,
              pitch: Callable[[float], float] | None) -> AirModel:
        return AirModel(self.settings(ship_speed, sea), time_step, trim_speed, pitch)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def check_air(values: Mapping[str, Any] | None, sea: SeaSpec, prefix: str = "air.") -> AirSpec | None:
    """The air section validated against the ship it blows over (None without one: still air); SpecError names
    the field and what is allowed."""
    if values is None:
        return None
    air = AirSpec(**check_section(AIR_SETTINGS, values, prefix))
    ship = sea.ship if sea.is_spectrum else None
    for name in WAKE_COMPONENTS:
        if not getattr(air, name):
            continue
        if ship is not None and ship != WAKE_SHIP:
            raise SpecError(prefix + name, f"got true; allowed: false on sea.ship {ship!r}: the MIL-F-8785C "
                                           "3.7.4 wake is a carrier's, measured from its centre of pitch and "
                                           "ramp, and does not describe this ship's (a bluff superstructure's); "
                                           "wind_over_deck, free_air and dryden stay available")
        if name == "periodic" and ship is None:
            raise SpecError(prefix + name, "got true; allowed: false with sea.kind 'paper_heave': the paper's "
                                           "heave model has no ship pitch to drive it (use sea.kind 'spectrum' "
                                           "with sea.ship 'carrier')")
    if air.periodic and air.wind_over_deck <= 0.0:
        raise SpecError(prefix + "wind_over_deck", f"got {air.wind_over_deck!r}; allowed: a float in (0, 30] m/s "
                                                   "with air.periodic (the ship's motion is carried aft at 0.85 "
                                                   "of it)")
    return air
