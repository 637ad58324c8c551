"""The plant as one stepping object: UAV and carrier deck advanced together under the applied inputs.

Used by the ROS-free runner and by the sim node alike, so that both fly the
same plant: the command is held inside the absolute input limits (the
actuators saturate), then both vehicles take one forward-Euler step. On a sea
(scenario sea.kind "spectrum") the deck's height, rate and pitch are the sea
deck's closed form at t = step * time_step instead, so they do not depend on
the step size; the ship still sails at its speed. The sea deck does not depend on
the UAV, so it is evaluated for a block of steps at once (one vectorised sum
instead of one per step), which is the same closed form at the same instants.

Moving air comes in through one seam, a `Disturbance` (the scenario's `air:`
section gives `acls_sim.air.AirModel`; another model is another class with the
same two members): its gust at the step enters the UAV's aerodynamic terms and
its mean wind the kinematics (`acls_sim.uav.step_uav_in_air`). Without one the
UAV flies in still air by the paper's step, untouched.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from .air import CALM, Gust
from .deck import Carrier, DeckState
from .scenario import Scenario
from .sea_deck import PitchTrack, SeaTrack
from .uav import UavModel, UavState, step_uav, step_uav_in_air


class Disturbance(Protocol):
    """Moving air as the plant meets it."""

    mean_wind: float        # m/s, the air's mean velocity over the sea along +x (a headwind on the approach)

    def gust(self, step: int, uav: UavState, deck: DeckState) -> Gust:
        """The gust at the UAV at `step` (u along the path, positive a tailwind; w positive down; m/s); called
        once per step, in order."""


class Plant:
    def __init__(self, scenario: Scenario, model: UavModel | None = None, disturbance: Disturbance | None = None):
        self.model = model or UavModel()
        self.carrier: Carrier = scenario.carrier_model()
        self.time_step = scenario.simulation.time_step
        self.step = 0
        self.uav: UavState = scenario.initial_uav()
        sea = scenario.sea_deck()
        track = None if sea is None else SeaTrack(sea, self.time_step)
        self.sea: SeaTrack | None = track
        self.deck: DeckState = scenario.initial_deck() if track is None else track.state(0, scenario.carrier.x)
        self.applied = self.model.trim.inputs.copy()   # inputs that produced the current state (trim at start)
        self.previous: tuple[UavState, DeckState] | None = None
        if disturbance is None and scenario.air is not None:
            disturbance = scenario.air.model(scenario.carrier.ship_speed, scenario.sea, self.time_step,
                                             self.model.trim.speed, None if sea is None else PitchTrack(sea))
        self.disturbance = disturbance
        # the gust at the UAV now, which the next step flies through (what a sim publishes with the state)
        self.gust: Gust = CALM if disturbance is None else disturbance.gust(0, self.uav, self.deck)

    def advance(self, command: np.ndarray) -> None:
        """Fly one step with the command (held inside the limits)."""
        self.applied = self.model.limits.clip(np.asarray(command, dtype=float))
        self.previous = (self.uav, self.deck)
        if self.disturbance is None:
            self.uav = step_uav(self.model, self.uav, self.applied, self.time_step)
        else:
            self.uav = step_uav_in_air(self.model, self.uav, self.applied, self.time_step, self.gust.u, self.gust.w,
                                       self.disturbance.mean_wind)
        self.step += 1
        if self.sea is None:
            self.deck = self.carrier.step(self.deck, self.time_step)
        else:
            self.deck = self.sea.state(self.step, self.carrier.sailed(self.deck.x, self.time_step))
        if self.disturbance is not None:
            self.gust = self.disturbance.gust(self.step, self.uav, self.deck)
