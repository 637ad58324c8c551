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
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from acls_graph.spec import Setting, SpecError, check_section, load_yaml, settings_dataclass

from .air_spec import AirSpec, check_air
from .deck import Carrier, DeckState, HeaveModel
from .faults import FaultSpec, check_faults, faults_to_dict
from .sea_deck import DeckMeasurement, SeaDeck
from .sea_spec import (
    DECK_MEASUREMENT_SETTINGS,
    SEA_SETTINGS,
    DeckMeasurementSpec,
    SeaSpec,
    check_deck_measurement,
    check_sea,
)
from .uav import UavState

CONTROLLERS = ("lqti", "lqti+mpc")
DECK_MODES = ("oracle", "predicted")
GLIDE_SLOPE_REFERENCES = ("heaving", "stabilised")

UAV_SETTINGS = (
    Setting("x", float, minimum=100.0, maximum=20000.0, unit="m", doc="initial horizontal position"),
    Setting("altitude", float, minimum=1.0, maximum=3000.0, unit="m", doc="initial height"),
    Setting("delta_speed", float, 0.0, -20.0, 20.0, unit="m/s", doc="initial speed perturbation"),
    Setting("delta_alpha_deg", float, 0.0, -10.0, 10.0, unit="deg"),
    Setting("delta_theta_deg", float, 0.0, -20.0, 20.0, unit="deg"),
    Setting("pitch_rate_deg_s", float, 0.0, -20.0, 20.0, unit="deg/s"),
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
    Setting("time_step", float, 0.02, 1e-3, 0.1, unit="s"),
    Setting("max_time", float, 120.0, 1.0, 1000.0, unit="s", doc="run ends without touchdown after this"),
    Setting("seed", int, 0, 0, 2**31 - 1),
)
CONTROLLER_SETTINGS = (
    Setting("kind", str, "lqti+mpc", choices=CONTROLLERS),
    Setting("glide_slope_deg", float, 3.0, 0.5, 10.0, unit="deg", doc="gamma_R"),
    Setting("final_phase_time_to_go", float, 6.0, 0.1, 30.0, unit="s", doc="MPC takes over at t_go <= this"),
    Setting("mpc_horizon", float, 2.0, 0.2, 10.0, unit="s", doc="Te"),
    Setting("mpc_prediction_step", float, 0.2, 0.02, 2.0, unit="s", doc="Ts_p"),
    Setting("mpc_terminal_weight", float, 10.0, 0.0, 1e6, doc="p_d"),
    Setting("mpc_shrinking_horizon", bool, True, doc="end the horizon at the predicted touchdown"),
    Setting("mpc_throttle_min", float, 0.7, 0.0, 1.0, doc="throttle floor in the final phase"),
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
}
# On a sea the deck's motion comes from the sea, so the paper heave's initial state and input must stay 0.
SEA_MOVES_THE_DECK = ("heave", "heave_rate", "heave_input")


class ScenarioError(ValueError):
    """A scenario that cannot be flown; the message names the file, the field and what is allowed."""


def _perturbation(self) -> np.ndarray:
    """[delta V m/s, delta alpha rad, delta theta rad, q rad/s]."""
    return np.array([self.delta_speed, math.radians(self.delta_alpha_deg),
                     math.radians(self.delta_theta_deg), math.radians(self.pitch_rate_deg_s)])


def _glide_slope(self) -> float:
    """gamma_R, rad."""
    return math.radians(self.glide_slope_deg)


# The sections as the file states them (angles in degrees: the file form is kept exactly, so a scenario
# carried in a recording gives back bit-identical radians); fields and defaults come from the tables above.
UavInitial = settings_dataclass("UavInitial", UAV_SETTINGS, "Initial UAV state.",
                                {"perturbation": property(_perturbation)})
CarrierSpec = settings_dataclass("CarrierSpec", CARRIER_SETTINGS, "The ship and its paper heave model.")
SimulationSpec = settings_dataclass("SimulationSpec", SIMULATION_SETTINGS)
ControllerOptions = settings_dataclass("ControllerOptions", CONTROLLER_SETTINGS,
                                       "Controller options of the scenario.", {"glide_slope": property(_glide_slope)})
WaveOffOptions = settings_dataclass("WaveOffOptions", WAVE_OFF_SETTINGS,
                                    "When the supervisor abandons the approach (field practice).")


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

    def with_controller(self, kind: str) -> Scenario:
        if kind not in CONTROLLERS:
            raise ScenarioError(f"controller.kind: got {kind!r}; allowed: one of {', '.join(CONTROLLERS)}")
        return replace(self, controller=replace(self.controller, kind=kind))

    def to_dict(self) -> dict[str, Any]:
        """The scenario in its file form, so that `scenario_from_dict` gives it back exactly."""
        data = {"name": self.name, "uav": asdict(self.uav), "carrier": asdict(self.carrier),
                "simulation": asdict(self.simulation), "controller": asdict(self.controller),
                "wave_off": asdict(self.wave_off), "sea": self.sea.to_dict(),
                "deck_measurement": asdict(self.deck_measurement)}
        if self.faults:         # only when there are any: a scenario without faults keeps its file form
            data["faults"] = faults_to_dict(self.faults)
        if self.air is not None:    # likewise: a scenario in still air keeps its file form
            data["air"] = self.air.to_dict()
        return data


def scenario_from_dict(data: Any, source: str = "scenario") -> Scenario:
    """A validated Scenario; ScenarioError names the source, the field and the allowed range."""
    try:
        if not isinstance(data, Mapping):
            raise SpecError("<root>", f"expected a mapping of sections, got {type(data).__name__}")
        allowed_top = {"name", "faults", "air", *SECTIONS}
        for key in data:
            if key not in allowed_top:
                raise SpecError(str(key), "unknown section; allowed: " + ", ".join(sorted(allowed_top)))
        name = data.get("name", Path(source).stem)
        if not isinstance(name, str) or not name:
            raise SpecError("name", f"got {name!r}; allowed: a non-empty string")
        sea = check_sea(data.get("sea"))
        carrier_settings = CARRIER_SETTINGS
        if sea.is_spectrum:
            carrier_settings = tuple(replace(s, default=0.0) if s.name in SEA_MOVES_THE_DECK else s
                                     for s in CARRIER_SETTINGS)
        sections = {key: check_section(carrier_settings if key == "carrier" else settings, data.get(key),
                                       prefix=f"{key}.")
                    for key, settings in SECTIONS.items() if key not in ("sea", "deck_measurement")}
        for field_name in SEA_MOVES_THE_DECK if sea.is_spectrum else ():
            if sections["carrier"][field_name] != 0.0:
                value = sections["carrier"][field_name]
                raise SpecError(f"carrier.{field_name}", f"got {value!r}; allowed: 0 (or leave it "
                                                   "out) with sea.kind 'spectrum': the sea moves the deck")
        measurement = check_deck_measurement(data.get("deck_measurement"))
        if sections["controller"]["deck"] == "predicted" and not sea.is_spectrum:
            raise SpecError("controller.deck", "got 'predicted'; allowed: 'oracle' with sea.kind 'paper_heave' "
                                               "(the paper's heave has no measurement to predict from)")
        faults = check_faults(data.get("faults"))
        air = check_air(data.get("air"), sea)
        for i, fault in enumerate(faults):
            if fault.target == "deck_measurement" and sections["controller"]["deck"] != "predicted":
                raise SpecError(f"faults[{i}].target", "got 'deck_measurement'; allowed: with controller.deck "
                                                       "'predicted' only (nobody else reads the measurement)")
    except SpecError as error:
        raise ScenarioError(f"{source}: {error}") from None
    return Scenario(
        name=name,
        uav=UavInitial(**sections["uav"]),
        carrier=CarrierSpec(**sections["carrier"]),
        simulation=SimulationSpec(**sections["simulation"]),
        controller=ControllerOptions(**sections["controller"]),
        wave_off=WaveOffOptions(**sections["wave_off"]),
        sea=sea,
        deck_measurement=measurement,
        faults=faults,
        air=air,
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    return scenario_from_dict(load_yaml(path, ScenarioError, "scenario file"), source=str(path))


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
