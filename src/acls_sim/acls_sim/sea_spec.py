"""The scenario's `sea:` and `deck_measurement:` sections: declarations, presets filled in, cross-field checks.

`sea.kind` "paper_heave" (the default) keeps the paper's second-order heave model
of the `carrier:` section, and then no other sea field may be given. "spectrum"
puts the ship in a random sea: a sea-state preset (or "custom") supplies Hs and
Tp unless they are stated, JONSWAP's gamma defaults to the DNV rule, and a ship
preset supplies the length and the touchdown point's lever arm. Whatever the
presets filled in is stored, so `to_dict` gives a section that reads back to the
same values. Checks that involve two fields (Hs inside the sea state's band, Tp
inside the steepness limit for Hs, the lever arm on the ship) name the field and
the allowed range that the other field implies.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from acls_graph.spec import Setting, SpecError, check_section

from .sea import MAX_PEAK_PERIOD, SEA_STATES, SPECTRA, WaveSpectrum, dnv_gamma, shortest_peak_period
from .sea_deck import DEFAULT_COMPONENTS, MIN_COMPONENTS, DeckMeasurement, MeasurementNoise, SeaDeck
from .ship import REFERENCE_HULL, SHIPS

SEA_KINDS = ("paper_heave", "spectrum")
CUSTOM = "custom"

SEA_SETTINGS = (
    Setting("kind", str, "paper_heave", choices=SEA_KINDS, doc="the paper's heave model, or a random sea"),
    Setting("spectrum", str, "jonswap", choices=SPECTRA, doc="wave spectrum (with kind 'spectrum')"),
    Setting("sea_state", str, "SS5", choices=(*SEA_STATES, CUSTOM), doc="preset of Hs and Tp"),
    Setting("significant_height", float, minimum=0.05, maximum=15.0, unit="m",
            doc="Hs; default: the sea state's"),
    Setting("peak_period", float, minimum=2.0, maximum=MAX_PEAK_PERIOD, unit="s",
            doc="Tp; default: the sea state's; no shorter than the steepness limit for Hs"),
    Setting("gamma", float, minimum=1.0, maximum=7.0, doc="JONSWAP peak enhancement; default: the DNV rule"),
    Setting("heading_deg", float, 180.0, 0.0, 360.0, unit="deg", doc="wave direction against the ship's "
                                                                    "heading: 180 head seas, 0 following"),
    Setting("ship", str, "frigate", choices=(*SHIPS, CUSTOM), doc="preset of length and lever arm"),
    Setting("ship_length", float, minimum=20.0, maximum=500.0, unit="m", doc="default: the ship's"),
    Setting("lever_arm", float, minimum=-250.0, maximum=250.0, unit="m",
            doc="touchdown point forward of the centre of gravity (negative aft); default: the ship's"),
    Setting("seed", int, 0, 0, 2**31 - 1, doc="wave frequencies and phases"),
    Setting("components", int, DEFAULT_COMPONENTS, MIN_COMPONENTS, 5000, doc="wave components summed"),
)
DECK_MEASUREMENT_SETTINGS = (
    Setting("rate_hz", float, 20.0, 1.0, 200.0, unit="Hz", doc="samples per second of the deck measurement"),
    Setting("height_noise", float, 0.05, 0.0, 5.0, unit="m", doc="white noise std on the height"),
    Setting("rate_noise", float, 0.05, 0.0, 5.0, unit="m/s", doc="white noise std on the vertical rate"),
    Setting("pitch_noise_deg", float, 0.1, 0.0, 10.0, unit="deg", doc="white noise std on the pitch"),
    Setting("latency", float, 0.05, 0.0, 2.0, unit="s", doc="from a sample's time to its arrival"),
    Setting("prior_history", float, 300.0, 0.0, 3600.0, unit="s",
            doc="measurement before t = 0 (the ship measures its deck long before the approach)"),
    Setting("seed", int, 1, 0, 2**31 - 1, doc="measurement noise"),
)


@dataclass(frozen=True)
class SeaSpec:
    """The sea section as flown, presets resolved; with kind "paper_heave" only the kind is set."""

    kind: str = "paper_heave"
    spectrum: str | None = None
    sea_state: str | None = None
    significant_height: float | None = None    # m
    peak_period: float | None = None           # s
    gamma: float | None = None
    heading_deg: float | None = None
    ship: str | None = None
    ship_length: float | None = None           # m
    lever_arm: float | None = None             # m, forward of the centre of gravity
    seed: int | None = None
    components: int | None = None

    @property
    def is_spectrum(self) -> bool:
        return self.kind == "spectrum"

    @property
    def heading(self) -> float:
        """rad; pi is head seas."""
        return math.radians(self.heading_deg)

    def wave_spectrum(self) -> WaveSpectrum:
        return WaveSpectrum(self.spectrum, self.significant_height, self.peak_period, self.gamma)

    def sea_deck(self, ship_speed: float) -> SeaDeck:
        hull = SHIPS[self.ship].ship if self.ship != CUSTOM else REFERENCE_HULL
        if hull.length != self.ship_length:
            hull = REFERENCE_HULL.scaled(self.ship_length)
        return SeaDeck(self.wave_spectrum(), hull, ship_speed, self.heading, self.lever_arm, self.seed,
                       self.components)

    def to_dict(self) -> dict[str, Any]:
        """The file form: what the presets give is left out (so that another sea_state or ship in the same
        form takes its own values), and `check_sea` of it gives this spec back exactly."""
        if not self.is_spectrum:
            return {"kind": self.kind}
        full = asdict(self)
        keys = ["kind", "spectrum", "sea_state", "heading_deg", "ship", "seed", "components"]
        if self.sea_state == CUSTOM:        # no preset to give them back
            keys += ["significant_height", "peak_period"]
        if self.ship == CUSTOM:
            keys += ["ship_length", "lever_arm"]
        given = {k: full[k] for k in keys}
        derived = asdict(check_sea(given))
        return {k: v for k, v in full.items() if k in given or v != derived[k]}


@dataclass(frozen=True)
class DeckMeasurementSpec:
    """The deck measurement section (defaults in DECK_MEASUREMENT_SETTINGS)."""

    rate_hz: float
    height_noise: float
    rate_noise: float
    pitch_noise_deg: float
    latency: float
    prior_history: float
    seed: int

    def model(self, truth) -> DeckMeasurement:
        noise = MeasurementNoise(self.height_noise, self.rate_noise, math.radians(self.pitch_noise_deg))
        return DeckMeasurement(truth, self.rate_hz, noise, self.latency, self.seed)


def check_sea(values: Mapping[str, Any] | None, prefix: str = "sea.") -> SeaSpec:
    """The sea section validated, presets filled in; SpecError names the field and the allowed range."""
    values = {} if values is None else values
    if not isinstance(values, Mapping):
        raise SpecError(prefix.rstrip("."), f"expected a mapping, got {type(values).__name__}")
    settings = {s.name: s for s in SEA_SETTINGS}
    for key in values:
        if key not in settings:
            raise SpecError(prefix + str(key), "unknown key; allowed keys: " + ", ".join(sorted(settings)))

    def choice(name: str) -> str:
        return settings[name].check(values.get(name, settings[name].default), prefix)

    if choice("kind") == "paper_heave":
        for key in values:
            if key != "kind":
                raise SpecError(prefix + str(key), "only with sea.kind 'spectrum' (the paper's heave model "
                                                   "is set in the carrier section)")
        return SeaSpec()
    filled = dict(values)
    sea_state, ship, spectrum = choice("sea_state"), choice("ship"), choice("spectrum")
    if sea_state != CUSTOM:
        filled.setdefault("significant_height", SEA_STATES[sea_state].significant_height)
        filled.setdefault("peak_period", SEA_STATES[sea_state].peak_period)
    if ship != CUSTOM:
        filled.setdefault("ship_length", SHIPS[ship].ship.length)
        filled.setdefault("lever_arm", SHIPS[ship].lever_arm)
    filled.setdefault("gamma", 1.0)        # replaced by the DNV rule below when not stated
    checked = check_section(SEA_SETTINGS, filled, prefix)
    hs, tp = checked["significant_height"], checked["peak_period"]
    if sea_state != CUSTOM:
        low, high = SEA_STATES[sea_state].height_band
        if not low <= hs <= high:
            raise SpecError(prefix + "significant_height", f"got {hs!r}; allowed: a number in [{low:g}, {high:g}] m "
                                                           f"with sea_state {sea_state!r} (or sea_state 'custom')")
    shortest = shortest_peak_period(hs)
    if tp < shortest:
        raise SpecError(prefix + "peak_period", f"got {tp!r}; allowed: a number in [{shortest:.2f}, "
                                                f"{MAX_PEAK_PERIOD:g}] s for significant_height {hs:g} m "
                                                "(shorter is steeper than waves can be, DNV-RP-C205)")
    if spectrum == "pierson_moskowitz":
        if checked["gamma"] != 1.0:
            raise SpecError(prefix + "gamma", f"got {checked['gamma']!r}; allowed: 1 with spectrum "
                                              "'pierson_moskowitz' (or leave it out)")
    elif "gamma" not in values:
        checked["gamma"] = dnv_gamma(hs, tp)
    half = checked["ship_length"] / 2.0
    if not -half <= checked["lever_arm"] <= half:
        raise SpecError(prefix + "lever_arm", f"got {checked['lever_arm']!r}; allowed: a number in [{-half:g}, "
                                              f"{half:g}] m for ship_length {checked['ship_length']:g} m")
    return SeaSpec(**checked)


def check_deck_measurement(values: Mapping[str, Any] | None, prefix: str = "deck_measurement.") \
        -> DeckMeasurementSpec:
    return DeckMeasurementSpec(**check_section(DECK_MEASUREMENT_SETTINGS, values, prefix))
