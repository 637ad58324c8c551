"""Scenarios: initial conditions, ship and heave or sea, simulation and controller options, from YAML.

The `air:` section (wind over deck, the carrier airwake, turbulence) is
`acls_sim.air_spec`'s; without it the UAV flies in still air.
Files state angles in degrees (the edge); the `Scenario` keeps the file form and
hands out radians through properties. Every
field is declared in one table below with its range, so a bad or missing field
is reported by name with what is allowed, before anything starts.
"""
from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from acls_graph import controllers
from acls_graph.spec import (
    DEFAULT,
    Collector,
    Setting,
    SpecError,
    check_section,
    load_yaml,
    section,
    shown,
)

from .air_spec import AIR_SETTINGS, AirSpec, check_air
from .deck import Carrier, DeckState, HeaveModel
from .deck_geometry import DECK_SETTINGS, HOOK_OFFSET, PAPER_DECK, SPOT_DECK, DeckGeometry, deck_geometry
from .faults import FAULT_SETTINGS, FaultSpec, check_faults, faults_to_dict
from .scenario_base import resolved
from .scenario_rules import rule_message, rule_problems
from .sea_deck import DeckMeasurement, SeaDeck
from .sea_spec import (
    DECK_MEASUREMENT_SETTINGS,
    SEA_SETTINGS,
    DeckMeasurementSpec,
    SeaSpec,
    check_deck_measurement,
    check_sea,
)
from .ship import SHIPS
from .uav import UavState

DECK_MODES = ("oracle", "predicted")
GLIDE_SLOPE_REFERENCES = ("heaving", "stabilised")

UAV_SETTINGS = (
    Setting("x", float, minimum=100.0, maximum=20000.0, unit="m", doc="initial horizontal position"),
    Setting("altitude", float, minimum=1.0, maximum=3000.0, unit="m", doc="initial height"),
    Setting("delta_speed", float, 0.0, -20.0, 20.0, unit="m/s", doc="initial speed perturbation"),
    Setting("delta_alpha_deg", float, 0.0, -10.0, 10.0, unit="deg", doc="initial angle-of-attack perturbation"),
    Setting("delta_theta_deg", float, 0.0, -20.0, 20.0, unit="deg", doc="initial pitch-attitude perturbation"),
    Setting("pitch_rate_deg_s", float, 0.0, -20.0, 20.0, unit="deg/s", doc="initial pitch rate q"),
    HOOK_OFFSET,            # the aircraft's, not the ship's: the deck judges where the hook goes
)
CARRIER_SETTINGS = (
    Setting("x", float, 0.0, -10000.0, 10000.0, unit="m", doc="initial touchdown point position"),
    Setting("heave", float, minimum=-20.0, maximum=20.0, unit="m", doc="initial heave z_C"),
    Setting("heave_rate", float, minimum=-20.0, maximum=20.0, unit="m/s", doc="initial heave rate"),
    Setting("ship_speed", float, minimum=0.0, maximum=40.0, unit="m/s", doc="speed toward -x"),
    Setting("heave_input", float, 0.0, -10.0, 10.0, doc="constant heave input u_s"),
    Setting("heave_gain", float, 0.6, 0.0, 10.0, unit="m/s", doc="g of G_s"),
    Setting("heave_damping", float, 0.06, 0.0, 10.0, unit="1/s", doc="a of G_s"),
    Setting("heave_stiffness", float, 0.36, 1e-4, 10.0, unit="1/s^2", doc="d of G_s"),
)
SIMULATION_SETTINGS = (
    Setting("time_step", float, 0.02, 1e-3, 0.1, unit="s", doc="control and integration step Ts"),
    Setting("max_time", float, 120.0, 1.0, 1000.0, unit="s", doc="run ends without touchdown after this"),
    Setting("seed", int, 0, 0, 2**31 - 1, doc="read by nothing today: the sea and the deck measurement have their "
                                              "own seeds"),
)
CONTROLLER_SETTINGS = (
    Setting("kind", str, "lqti+mpc", doc="the phases' controller kinds (acls_graph.controllers): the approach "
                                        "kind, or 'approach+final' (the paper's 'lqti+mpc')"),
    Setting("glide_slope_deg", float, 3.0, 0.5, 10.0, unit="deg", doc="gamma_R"),
    Setting("final_phase_time_to_go", float, 6.0, 0.1, 30.0, unit="s", doc="MPC takes over at t_go <= this"),
    Setting("mpc_horizon", float, 2.0, 0.2, 10.0, unit="s", doc="Te"),
    Setting("mpc_prediction_step", float, 0.2, 0.02, 2.0, unit="s", doc="Ts_p"),
    Setting("mpc_terminal_weight", float, 10.0, 0.0, 1e6, doc="p_d"),
    Setting("mpc_shrinking_horizon", bool, True, doc="end the horizon at the predicted touchdown"),
    Setting("mpc_throttle_min", float, 0.7, 0.0, 1.0, doc="throttle floor in the final phase"),
    Setting("mpc_burble_feed_forward", bool, False,
            doc="the MPC predicts the steady burble (MIL-F-8785C 3.7.4.2) along its plan from the measured wind "
                "over deck (needs air.burble on); never the other gusts"),
    Setting("ramp_guard", bool, True,
            doc="a kind that reads the ramp (the MPC) keeps the hook above it at the predicted crossing, by the "
                "ship's minimum clearance plus ramp_k_sigma of the ramp forecast's std, and its planned sink rate "
                "relative to the deck at touchdown within the ship's sink_rate_limit (ships only)"),
    Setting("ramp_k_sigma", float, 2.0, 0.0, 10.0, doc="the ramp guard's margin in standard deviations of the "
                                                       "ramp's forecast height"),
    Setting("deck", str, "oracle", choices=DECK_MODES,
            doc="what guidance and MPC know of the deck: its exact model and state (the paper) or its "
                "prediction from the deck measurement alone (needs sea.kind 'spectrum')"),
    Setting("glide_slope_reference", str, "heaving", choices=GLIDE_SLOPE_REFERENCES,
            doc="glide slope anchored at the deck's height now (the paper) or at its slowly varying mean "
                "(heave-stabilised: the approach does not chase each wave)"),
)
WAVE_OFF_SETTINGS = (
    Setting("window_enabled", bool, False, doc="wave off outside the vertical window (off for the paper runs)"),
    Setting("window_start_time_to_go", float, 12.5, 0.0, 60.0, unit="s", doc="window checked from this t_go"),
    Setting("window_end_time_to_go", float, 1.5, 0.0, 60.0, unit="s", doc="... down to this t_go (then committed)"),
    Setting("vertical_window", float, 5.0, 0.01, 100.0, unit="m", doc="allowed |glide-slope deviation|"),
    Setting("stale_wave_off_time", float, 2.0, 0.02, 60.0, unit="s", doc="wave off after this long without a "
                                                                             "valid command (sim time)"),
    Setting("max_mpc_failures", int, 10, 1, 100000, doc="consecutive unsolved MPC steps before waving off"),
    Setting("wave_off_duration", float, 5.0, 0.0, 120.0, unit="s", doc="climb-out flown before the run ends"),
    Setting("wave_off_pitch_deg", float, 10.0, 0.0, 30.0, unit="deg", doc="pitch held in the climb-out"),
)
SECTIONS = {
    "uav": UAV_SETTINGS,
    "carrier": CARRIER_SETTINGS,
    "simulation": SIMULATION_SETTINGS,
    "controller": CONTROLLER_SETTINGS,
    "wave_off": WAVE_OFF_SETTINGS,
    "sea": SEA_SETTINGS,
    "deck_measurement": DECK_MEASUREMENT_SETTINGS,
    "deck": DECK_SETTINGS,
}
# On a sea the deck's motion comes from the sea, so the paper heave's initial state and input must stay 0.
SEA_MOVES_THE_DECK = ("heave", "heave_rate", "heave_input")


class ScenarioError(ValueError):
    """A scenario that cannot be flown; the message names the file, the field and what is allowed. `errors`:
    each bad field's SpecError (empty for an error of the whole file, such as one that cannot be read)."""

    def __init__(self, message: str, errors: tuple[SpecError, ...] = ()):
        super().__init__(message)
        self.errors = tuple(errors)


# The sections as the file states them (angles in degrees: the file form is kept exactly, so a scenario
# carried in a recording gives back bit-identical radians). Their fields are typed here for readers and IDEs;
# defaults (`= DEFAULT`: its Setting's), ranges and units are in the tables above, checked against these.
@section(UAV_SETTINGS)
class UavInitial:
    """Initial UAV state."""

    x: float
    altitude: float
    delta_speed: float = DEFAULT
    delta_alpha_deg: float = DEFAULT
    delta_theta_deg: float = DEFAULT
    pitch_rate_deg_s: float = DEFAULT
    hook_offset: float = DEFAULT

    @property
    def perturbation(self) -> np.ndarray:
        """[delta V m/s, delta alpha rad, delta theta rad, q rad/s]."""
        return np.array([self.delta_speed, math.radians(self.delta_alpha_deg),
                         math.radians(self.delta_theta_deg), math.radians(self.pitch_rate_deg_s)])


@section(CARRIER_SETTINGS)
class CarrierSpec:
    """The ship and its paper heave model."""

    heave: float
    heave_rate: float
    ship_speed: float
    x: float = DEFAULT
    heave_input: float = DEFAULT
    heave_gain: float = DEFAULT
    heave_damping: float = DEFAULT
    heave_stiffness: float = DEFAULT


@section(SIMULATION_SETTINGS)
class SimulationSpec:
    """Time step, time limit and seed of a run."""

    time_step: float = DEFAULT
    max_time: float = DEFAULT
    seed: int = DEFAULT


@section(CONTROLLER_SETTINGS)
class ControllerOptions:
    """Controller options of the scenario."""

    kind: str = DEFAULT
    glide_slope_deg: float = DEFAULT
    final_phase_time_to_go: float = DEFAULT
    mpc_horizon: float = DEFAULT
    mpc_prediction_step: float = DEFAULT
    mpc_terminal_weight: float = DEFAULT
    mpc_shrinking_horizon: bool = DEFAULT
    mpc_throttle_min: float = DEFAULT
    mpc_burble_feed_forward: bool = DEFAULT
    ramp_guard: bool = DEFAULT
    ramp_k_sigma: float = DEFAULT
    deck: str = DEFAULT
    glide_slope_reference: str = DEFAULT

    @property
    def glide_slope(self) -> float:
        """gamma_R, rad."""
        return math.radians(self.glide_slope_deg)

    @property
    def phases(self) -> controllers.Phases:
        """Who flies the approach and who the final phase (the kind validated against the registry)."""
        return controllers.phases(self.kind)


@section(WAVE_OFF_SETTINGS)
class WaveOffOptions:
    """When the supervisor abandons the approach (field practice)."""

    window_enabled: bool = DEFAULT
    window_start_time_to_go: float = DEFAULT
    window_end_time_to_go: float = DEFAULT
    vertical_window: float = DEFAULT
    stale_wave_off_time: float = DEFAULT
    max_mpc_failures: int = DEFAULT
    wave_off_duration: float = DEFAULT
    wave_off_pitch_deg: float = DEFAULT


@section(DECK_SETTINGS)
class DeckSpec:
    """The landing deck's fields the scenario states (None: the ship's, acls_sim.deck_geometry)."""

    ramp_distance: float | None = DEFAULT
    wire_count: int | None = DEFAULT
    wire_spacing: float | None = DEFAULT
    target_wire: int | None = DEFAULT
    target_wire_distance: float | None = DEFAULT
    ramp_clearance_min: float | None = DEFAULT
    sink_rate_limit: float | None = DEFAULT


@dataclass(frozen=True)
class Scenario:
    name: str
    uav: UavInitial
    carrier: CarrierSpec
    simulation: SimulationSpec = field(default_factory=SimulationSpec)
    controller: ControllerOptions = field(default_factory=ControllerOptions)
    wave_off: WaveOffOptions = field(default_factory=WaveOffOptions)
    sea: SeaSpec = SeaSpec()
    deck_measurement: DeckMeasurementSpec = field(default_factory=lambda: check_deck_measurement(None))
    faults: tuple[FaultSpec, ...] = ()      # injected at exact sim times (acls_sim.faults)
    deck: DeckSpec = field(default_factory=DeckSpec)
    air: AirSpec | None = None              # None: still air (acls_sim.air_spec)

    def initial_uav(self) -> UavState:
        return UavState(perturbation=self.uav.perturbation, x=self.uav.x, altitude=self.uav.altitude)

    def carrier_model(self) -> Carrier:
        c = self.carrier
        return Carrier(
            heave=HeaveModel(gain=c.heave_gain, damping=c.heave_damping, stiffness=c.heave_stiffness),
            ship_speed=c.ship_speed,
            heave_input=c.heave_input,
        )

    def sea_deck(self) -> SeaDeck | None:
        """The deck on the scenario's sea (None with the paper's heave model)."""
        return self.sea.sea_deck(self.carrier.ship_speed) if self.sea.is_spectrum else None

    def deck_measurement_model(self, truth: SeaDeck | None = None) -> DeckMeasurement | None:
        """The deck's measurement (of `truth`, by default the scenario's sea deck); None without a sea."""
        truth = truth or self.sea_deck()
        return None if truth is None else self.deck_measurement.model(truth)

    def initial_deck(self) -> DeckState:
        sea = self.sea_deck()
        if sea is not None:
            return sea.state(self.carrier.x, 0.0)
        return DeckState(x=self.carrier.x, heave_state=self.carrier_model().initial_heave_state(
            self.carrier.heave, self.carrier.heave_rate))

    def deck_geometry(self) -> DeckGeometry:
        """The deck the landing is judged on: the ship's (the paper deck's without a sea), as `deck:` amends it."""
        return _deck_geometry(self.sea, self.deck, self.uav.hook_offset)

    def with_controller(self, kind: str) -> Scenario:
        try:
            kind = controllers.phases(kind).name
        except SpecError as error:
            raise ScenarioError(str(error)) from None
        return replace(self, controller=replace(self.controller, kind=kind))

    def to_dict(self) -> dict[str, Any]:
        """The scenario in its file form, so that `scenario_from_dict` gives it back exactly."""
        data: dict[str, Any] = {"name": self.name, "uav": asdict(self.uav), "carrier": asdict(self.carrier),
                "simulation": asdict(self.simulation), "controller": asdict(self.controller),
                "wave_off": asdict(self.wave_off), "sea": self.sea.to_dict(),
                "deck_measurement": asdict(self.deck_measurement)}
        if self.faults:         # only when there are any: a scenario without faults keeps its file form
            data["faults"] = faults_to_dict(self.faults)
        deck = {k: v for k, v in asdict(self.deck).items() if v is not None}
        if deck:                # likewise: a scenario on its ship's own deck keeps its file form
            data["deck"] = deck
        if self.air is not None:    # likewise: a scenario in still air keeps its file form
            data["air"] = self.air.to_dict()
        return data


def _deck_geometry(sea: SeaSpec, deck: DeckSpec, hook_offset: float) -> DeckGeometry:
    if not sea.is_spectrum:
        return deck_geometry(PAPER_DECK, None, None, asdict(deck), hook_offset)
    layout = SHIPS[sea.ship].deck if sea.ship in SHIPS else SPOT_DECK      # a custom ship: a spot unless stated
    return deck_geometry(layout, sea.ship_length, sea.lever_arm, asdict(deck), hook_offset)


def scenario_from_dict(data: Any, source: str = "scenario") -> Scenario:
    """A validated Scenario; ScenarioError names the source, the field and the allowed range. Every bad field
    and every broken rule across fields (`scenario_rules`) is found in one pass: the error's `errors` lists
    them (its message joins them)."""
    try:
        return _scenario(data, source)
    except SpecError as error:
        raise ScenarioError(f"{source}: {error}", error.errors) from None


def _scenario(data: Any, source: str) -> Scenario:
    if not isinstance(data, Mapping):
        raise SpecError("<root>", f"expected a mapping of sections, got {type(data).__name__}")
    found = Collector()
    allowed_top = {"name", "faults", "air", *SECTIONS}
    for key in data:
        if key not in allowed_top:
            found.errors.append(SpecError(shown(key).strip("'"), "unknown section; allowed: "
                                          + ", ".join(sorted(allowed_top))))
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        found.errors.append(SpecError("name", f"got {shown(name)}; allowed: a non-empty string"))
    controller = data.get("controller")
    if isinstance(controller, Mapping) and isinstance(controller.get("kind"), list | tuple):
        data = {**data, "controller": {**controller, "kind": "+".join(map(str, controller["kind"]))}}
    sea = None
    with found.check():
        sea = check_sea(data.get("sea"))
    spectrum = sea is not None and sea.is_spectrum
    carrier_settings: tuple[Setting, ...] = CARRIER_SETTINGS
    if spectrum:
        carrier_settings = tuple(replace(s, default=0.0) if s.name in SEA_MOVES_THE_DECK else s
                                 for s in CARRIER_SETTINGS)
    sections: dict[str, dict] = {}
    for key, settings in SECTIONS.items():
        if key in ("sea", "deck_measurement"):
            continue
        with found.check():
            sections[key] = check_section(carrier_settings if key == "carrier" else settings, data.get(key),
                                          prefix=f"{key}.")
    if sea is not None and "deck" in sections and "uav" in sections:
        with found.check():     # what the deck section implies on this ship (e.g. a wire it does not have)
            _deck_geometry(sea, DeckSpec(**sections["deck"]), sections["uav"]["hook_offset"])
    for field_name in SEA_MOVES_THE_DECK if spectrum and "carrier" in sections else ():
        value = sections["carrier"][field_name]
        if value != 0.0:
            found.errors.append(SpecError(f"carrier.{field_name}", f"got {value!r}; allowed: 0 (or leave it out) "
                                          "with sea.kind 'spectrum': the sea moves the deck"))
    if "controller" in sections:
        with found.check():     # a list of the phases' kinds is the same controller as their name
            sections["controller"]["kind"] = controllers.phases(sections["controller"]["kind"],
                                                                "controller.kind").name
    measurement = None
    with found.check():
        measurement = check_deck_measurement(data.get("deck_measurement"))
    deck = sections.get("controller", {}).get("deck")
    if deck == "predicted" and sea is not None and not spectrum:
        found.errors.append(SpecError("controller.deck", "got 'predicted'; allowed: 'oracle' with sea.kind "
                                      "'paper_heave' (the paper's heave has no measurement to predict from)"))
    faults: tuple[FaultSpec, ...] = ()
    with found.check():
        faults = check_faults(data.get("faults"))
    air: AirSpec | None = None
    if sea is not None:
        with found.check():
            air = check_air(data.get("air"), sea)
    for i, fault in enumerate(faults):
        if fault.target == "deck_measurement" and deck is not None and deck != "predicted":
            found.errors.append(SpecError(f"faults[{i}].target", "got 'deck_measurement'; allowed: with "
                                          "controller.deck 'predicted' only (nobody else reads the measurement)"))
    found.raise_any()
    assert sea is not None and measurement is not None     # raise_any raised if either check failed
    scenario = Scenario(
        name=name,
        uav=UavInitial(**sections["uav"]),
        carrier=CarrierSpec(**sections["carrier"]),
        simulation=SimulationSpec(**sections["simulation"]),
        controller=ControllerOptions(**sections["controller"]),
        wave_off=WaveOffOptions(**sections["wave_off"]),
        sea=sea,
        deck_measurement=measurement,
        faults=faults,
        deck=DeckSpec(**sections["deck"]),
        air=air,
    )
    for rule, problem in rule_problems(scenario):
        found.errors.append(SpecError(rule.fields[0], rule_message(rule, problem, scenario)))
    found.raise_any()
    return scenario


def setting_at(path: str) -> Setting | None:
    """The declaration of a dotted scenario path such as 'sea.seed' or 'faults[0].start' (None for no such
    field)."""
    section, _, name = path.partition(".")
    settings = (FAULT_SETTINGS if re.fullmatch(r"faults\[\d+\]", section) else
                AIR_SETTINGS if section == "air" else SECTIONS.get(section, ()))
    return next((s for s in settings if s.name == name), None)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file (its `base:` resolved: acls_sim.scenario_base)."""
    path = Path(path)

    def read(file: Path) -> Any:
        return load_yaml(file, ScenarioError, "scenario file")

    def fail(message: str) -> ScenarioError:
        return ScenarioError(f"{path}: {message}")

    def shipped(name: str) -> Path:
        base = scenarios_dir() / f"{name}.yaml"
        if not base.is_file():
            raise fail(f"base: no shipped scenario {name!r}; shipped: "
                       + ", ".join(sorted(p.stem for p in scenarios_dir().glob("*.yaml"))))
        return base

    return scenario_from_dict(resolved(read(path), path, read, shipped, fail), source=str(path))


def scenarios_dir() -> Path:
    """Folder of the scenarios shipped with acls_sim (next to the package in the source tree, or its share dir)."""
    here = Path(__file__).resolve().parent.parent / "scenarios"
    if here.is_dir():
        return here
    from ament_index_python.packages import get_package_share_directory  # only where installed without sources
    return Path(get_package_share_directory("acls_sim")) / "scenarios"


def shipped_scenario(name: str) -> Scenario:
    """One of the shipped scenarios by name (e.g. 'paper')."""
    path = scenarios_dir() / f"{name}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in scenarios_dir().glob("*.yaml"))
        raise ScenarioError(f"no shipped scenario {name!r}; shipped: {', '.join(known)}")
    return load_scenario(path)


def resolve_scenario(reference: str) -> Scenario:
    """A shipped scenario by name, or a scenario file by path."""
    if reference.endswith((".yaml", ".yml")) or "/" in reference:
        return load_scenario(Path(reference))
    return shipped_scenario(reference)
