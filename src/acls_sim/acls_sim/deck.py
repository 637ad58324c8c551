"""The carrier deck: constant-speed ship motion and the second-order heave model (paper eqs. 10-15).

Heave z_C follows G_s(s) = g s / (s^2 + a s + d) driven by a scalar u_s,
realised in observer-canonical form with state [z_C, w]:

    d/dt [z_C, w] = [[0, 1], [-d, -a]] [z_C, w] + [g, -g a] u_s

With u_s = 0, w is the heave rate. The touchdown point sits at the deck's x and
heaves with z_C; the ship moves toward -x at a constant speed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from acls_graph.record import record


@dataclass(frozen=True)
class HeaveModel:
    """Coefficients of G_s(s) = g s / (s^2 + a s + d); the paper's: omega_0 = 0.6 rad/s, damping 0.05."""

    gain: float = 0.6        # g, m/s per unit u_s
    damping: float = 0.06    # a, 1/s
    stiffness: float = 0.36  # d, 1/s^2

    @property
    def A(self) -> np.ndarray:
        return np.array([[0.0, 1.0], [-self.stiffness, -self.damping]])

    @property
    def B(self) -> np.ndarray:
        return np.array([self.gain, -self.gain * self.damping])

    @property
    def natural_frequency(self) -> float:
        return math.sqrt(self.stiffness)

    def heave_rate(self, heave_state: np.ndarray, heave_input: float) -> float:
        """dz_C/dt = w + g u_s, m/s."""
        return float(heave_state[1]) + self.gain * heave_input


@record
class DeckState:
    """Touchdown point of the carrier: horizontal position, heave state [z_C, w] and the ship's pitch.

    On a sea (scenario sea.kind "spectrum") z_C is the touchdown point's height and w its rate
    (the heave input is 0 there), so code reading [z_C, w] sees the deck the same way.
    """

    x: float                  # m
    heave_state: np.ndarray   # [z_C m, w m/s]
    pitch: float = 0.0        # rad, bow up (0 with the paper's heave model)

    @property
    def heave(self) -> float:
        return float(self.heave_state[0])


@dataclass(frozen=True)
class Carrier:
    """The ship: heave model, speed toward -x (m/s) and the constant heave input u_s."""

    heave: HeaveModel = HeaveModel()
    ship_speed: float = 15.43
    heave_input: float = 0.0

    def initial_heave_state(self, heave: float, heave_rate: float) -> np.ndarray:
        """[z_C, w] for a given heave and heave rate (w = rate - g u_s)."""
        return np.array([heave, heave_rate - self.heave.gain * self.heave_input])

    def heave_rate(self, deck: DeckState) -> float:
        return self.heave.heave_rate(deck.heave_state, self.heave_input)

    def sailed(self, x: float, dt: float) -> float:
        """x of the touchdown point dt later: the ship moves toward -x at constant speed."""
        return x - self.ship_speed * dt

    def step(self, deck: DeckState, dt: float) -> DeckState:
        """One forward-Euler step of ship motion and heave."""
        heave_dot = self.heave.A @ deck.heave_state + self.heave.B * self.heave_input
        return DeckState(x=self.sailed(deck.x, dt), heave_state=deck.heave_state + heave_dot * dt)
