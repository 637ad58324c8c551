"""The ship's response to waves: heave and pitch RAOs, and the vertical motion of the touchdown point.

Model: a second-order fit per mode multiplied by a wave-excitation factor (the
second option of the shared notes, deck-motion.md). For a regular wave of unit
amplitude, frequency omega and wave number k = omega^2 / g meeting the ship at
heading beta (pi = head seas), with k_x = k cos(beta) and s = |k_x| L / 2:

    heave  H_3 = E_3(s) R(omega_e; T_3, zeta_3)      E_3 = sin(s) / s
    pitch  H_5 = -j k_x E_5(s) R(omega_e; T_5, zeta_5)   E_5 = 3 (sin s - s cos s) / s^3
    R(omega_e; T, zeta) = w_n^2 / (w_n^2 - omega_e^2 + 2 j zeta w_n omega_e),  w_n = 2 pi / T

E_3 and E_5 are the heave force and pitch moment of the wave on a rectangular
waterplane of length L, normalised to 1 for long waves: the ship then rides the
wave (H_3 -> 1, H_5 -> the wave slope -j k_x), and the response cancels where
several waves fit on the hull. Phases are those of exp(j omega_e t) against the
wave at the centre of gravity; pitch is bow-up positive, so in head seas it leads
the heave by a quarter period (the bow meets the crest first).

Parameters of the reference hull (175 m, the notes' published RAOs, head seas:
heave 0.58 m/m at 12.5 s and 0 kn, 1.08 m/m at 11.5 s and 15 kn; pitch 1.21 and
1.82 deg/m): natural periods and damping ratios fitted by least squares to those
four magnitudes (residuals under 1 %). The notes' rough values (heave 7.5 s,
ratio 0.17) give 0.51 m/m at 15 kn with this excitation factor, half the
published heave there; the fit keeps the published RAOs. Other lengths are
Froude-scaled from it (periods as sqrt(L)), which is how the carrier preset is made.

Touchdown point at x_TD forward of the centre of gravity (negative aft), z up:
z_TD = z + x_TD theta, so H_TD = H_3 + x_TD H_5 (an aft point drops when the bow rises).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .deck_geometry import CARRIER_DECK, SPOT_DECK, DeckLayout
from .sea import GRAVITY, encounter_frequency


@dataclass(frozen=True)
class Ship:
    """Main dimension and per-mode second-order fit of the ship's heave and pitch response."""

    length: float            # m, the waterplane length the waves act on
    heave_period: float      # s, natural period in heave
    heave_damping: float     # damping ratio in heave
    pitch_period: float      # s
    pitch_damping: float

    def scaled(self, length: float) -> Ship:
        """A geometrically similar ship of another length (Froude scaling: periods as sqrt(L))."""
        factor = math.sqrt(length / self.length)
        return Ship(length, self.heave_period * factor, self.heave_damping,
                    self.pitch_period * factor, self.pitch_damping)

    def raos(self, omega: np.ndarray, ship_speed: float, heading: float) -> tuple[np.ndarray, np.ndarray]:
        """Complex (heave m/m, pitch rad/m) RAOs at wave frequencies omega (rad/s), speed U m/s, heading rad."""
        w = np.asarray(omega, dtype=float)
        k_x = w * w / GRAVITY * math.cos(heading)
        s = np.abs(k_x) * self.length / 2.0
        omega_e = encounter_frequency(w, ship_speed, heading)
        heave = _heave_excitation(s) * _resonance(omega_e, self.heave_period, self.heave_damping)
        pitch = -1j * k_x * _pitch_excitation(s) * _resonance(omega_e, self.pitch_period, self.pitch_damping)
        return heave, pitch

    def touchdown_rao(self, omega: np.ndarray, ship_speed: float, heading: float, lever_arm: float) -> np.ndarray:
        """Complex vertical RAO (m/m) of the point lever_arm m forward of the centre of gravity (negative aft)."""
        return touchdown_motion(*self.raos(omega, ship_speed, heading), lever_arm)


def touchdown_motion(heave, pitch, lever_arm: float):
    """Vertical motion of a point lever_arm m forward of the centre of gravity: z + x theta (small angles,
    pitch bow-up), for motions or complex RAOs alike."""
    return heave + lever_arm * pitch


def _resonance(omega_e: np.ndarray, period: float, damping: float) -> np.ndarray:
    wn = 2.0 * math.pi / period
    return wn * wn / (wn * wn - omega_e * omega_e + 2j * damping * wn * omega_e)


def _heave_excitation(s: np.ndarray) -> np.ndarray:
    return np.sinc(s / math.pi)          # numpy's sinc is sin(pi x) / (pi x)


def _pitch_excitation(s: np.ndarray) -> np.ndarray:
    """3 (sin s - s cos s) / s^3, by its series where the difference loses precision."""
    s = np.asarray(s, dtype=float)
    small = s < 1e-2
    safe = np.where(small, 1.0, s)
    exact = 3.0 * (np.sin(safe) - safe * np.cos(safe)) / safe ** 3
    return np.where(small, 1.0 - s * s / 10.0, exact)


# Fitted to the notes' published RAOs of a 175 m hull (see the module docstring).
REFERENCE_HULL = Ship(length=175.0, heave_period=8.06, heave_damping=0.080, pitch_period=7.35, pitch_damping=0.217)


@dataclass(frozen=True)
class ShipPreset:
    ship: Ship
    lever_arm: float         # m, touchdown point forward of the centre of gravity (negative aft)
    deck: DeckLayout         # its wires (if any) and landing limits; the ramp is its stern (acls_sim.deck_geometry)


# Lever arms: the notes' 70 m aft for the 175 m hull, a large carrier's touchdown area about 100 m aft.
SHIPS = {
    "frigate": ShipPreset(REFERENCE_HULL, -70.0, SPOT_DECK),
    "carrier": ShipPreset(REFERENCE_HULL.scaled(330.0), -100.0, CARRIER_DECK),
}
