"""The plant as one stepping object: UAV and carrier deck advanced together under the applied inputs.

Used by the ROS-free runner and by the sim node alike, so that both fly the
same plant: the command is held inside the absolute input limits (the
actuators saturate), then both vehicles take one forward-Euler step. On a sea
(scenario sea.kind "spectrum") the deck's height, rate and pitch are the sea
deck's closed form at t = step * time_step instead, so they do not depend on
the step size; the ship still sails at its speed.
"""
from __future__ import annotations

import numpy as np

from .deck import Carrier, DeckState
from .scenario import Scenario
from .sea_deck import SeaDeck
from .uav import UavModel, UavState, step_uav


class Plant:
    def __init__(self, scenario: Scenario, model: UavModel | None = None):
        self.model = model or UavModel()
        self.carrier: Carrier = scenario.carrier_model()
        self.time_step = scenario.simulation.time_step
        self.step = 0
        self.uav: UavState = scenario.initial_uav()
        self.deck: DeckState = scenario.initial_deck()
        self.sea: SeaDeck | None = scenario.sea_deck()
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
            self.deck = self.sea.state(self.carrier.sailed(self.deck.x, self.time_step), self.step * self.time_step)
