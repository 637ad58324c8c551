"""The plant as one stepping object: UAV and carrier deck advanced together under the applied inputs.

Used by the ROS-free runner and by the sim node alike, so that both fly the
same plant: the command is held inside the absolute input limits (the
actuators saturate), then both vehicles take one forward-Euler step. On a sea
(scenario sea.kind "spectrum") the deck's height, rate and pitch are the sea
deck's closed form at t = step * time_step instead, so they do not depend on
the step size; the ship still sails at its speed. The sea deck does not depend on
the UAV, so it is evaluated for a block of steps at once (one vectorised sum
instead of one per step), which is the same closed form at the same instants.
"""
from __future__ import annotations

import numpy as np

from .deck import Carrier, DeckState
from .scenario import Scenario
from .sea_deck import SeaTrack
from .uav import UavModel, UavState, step_uav


class Plant:
    def __init__(self, scenario: Scenario, model: UavModel | None = None):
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

    def advance(self, command: np.ndarray) -> None:
        """Fly one step with the command (held inside the limits)."""
        self.applied = self.model.limits.clip(np.asarray(command, dtype=float))
        self.previous = (self.uav, self.deck)
        self.uav = step_uav(self.model, self.uav, self.applied, self.time_step)
        self.step += 1
        if self.sea is None:
            self.deck = self.carrier.step(self.deck, self.time_step)
        else:
            self.deck = self.sea.state(self.step, self.carrier.sailed(self.deck.x, self.time_step))
