"""The sea: wave spectra, the sea-state presets, the encounter frequency, and waves as a sum of harmonics.

Owns the one-sided wave spectra S(omega) (m^2 s, omega in rad/s) of a long-crested
sea from its significant height Hs and peak period Tp: the ITTC / modified
Pierson-Moskowitz spectrum and JONSWAP (peak enhancement gamma, by default the
DNV-RP-C205 rule); the table of sea-state presets; the limits within which a
(Hs, Tp) pair is a sea at all (the DNV steepness limit); the encounter frequency
of a ship under way; and the random-phase synthesis of a spectrum into a finite
sum of harmonics that can be evaluated in closed form at any time.
Sources: Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control (2021), ch. 10;
DNV-RP-C205 (2019) 3.5.5; the shared notes deck-motion.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

GRAVITY = 9.81            # m/s^2
SPECTRA = ("jonswap", "pierson_moskowitz")


@dataclass(frozen=True)
class SeaState:
    """A sea-state preset: typical significant height and peak period, and the Hs band of its code."""

    significant_height: float      # m
    peak_period: float             # s
    height_band: tuple[float, float]   # m, the sea-state code's Hs range (WMO / NATO)


# Open-ocean typical values (shared notes); bands of the WMO sea-state code.
SEA_STATES = {
    "SS3": SeaState(0.875, 7.5, (0.5, 1.25)),
    "SS4": SeaState(1.88, 8.8, (1.25, 2.5)),
    "SS5": SeaState(3.25, 9.7, (2.5, 4.0)),
    "SS6": SeaState(5.0, 12.4, (4.0, 6.0)),
}
MAX_PEAK_PERIOD = 25.0     # s: longer is swell the spectra do not describe


def dnv_gamma(significant_height: float, peak_period: float) -> float:
    """JONSWAP peak enhancement by DNV-RP-C205 3.5.5.5 (k = Tp / sqrt(Hs), Tp in s, Hs in m)."""
    k = peak_period / math.sqrt(significant_height)
    if k <= 3.6:
        return 5.0
    if k <= 5.0:
        return math.exp(5.75 - 1.15 * k)
    return 1.0


def steepness_limit(peak_period: float) -> float:
    """Largest average steepness 2 pi Hs / (g Tp^2) of a real sea (DNV-RP-C205 3.5.5.4): 1/15 to 1/25."""
    fraction = min(max((peak_period - 8.0) / 7.0, 0.0), 1.0)
    return 1.0 / 15.0 + fraction * (1.0 / 25.0 - 1.0 / 15.0)


def shortest_peak_period(significant_height: float) -> float:
    """s: the peak period below which a sea of this Hs would be steeper than waves can be."""
    def excess(tp):
        return 2.0 * math.pi * significant_height / (GRAVITY * tp * tp) - steepness_limit(tp)
    return brentq(excess, 0.1, 100.0, xtol=1e-6)


@dataclass(frozen=True)
class WaveSpectrum:
    """A one-sided, long-crested wave spectrum."""

    kind: str                      # "jonswap" or "pierson_moskowitz"
    significant_height: float      # m
    peak_period: float             # s
    gamma: float = 1.0             # JONSWAP peak enhancement (1 for Pierson-Moskowitz)

    def __post_init__(self) -> None:
        if self.kind not in SPECTRA:
            raise ValueError(f"spectrum kind {self.kind!r}; allowed: one of {', '.join(SPECTRA)}")
        if self.kind == "pierson_moskowitz" and self.gamma != 1.0:
            raise ValueError("a Pierson-Moskowitz spectrum has gamma 1")

    @property
    def peak_frequency(self) -> float:
        """rad/s."""
        return 2.0 * math.pi / self.peak_period

    def density(self, omega: np.ndarray) -> np.ndarray:
        """S(omega), m^2 s, at wave frequencies omega > 0 rad/s."""
        w = np.asarray(omega, dtype=float)
        wp = self.peak_frequency
        hs = self.significant_height
        pm = (5.0 / 16.0) * hs * hs * wp ** 4 * w ** -5.0 * np.exp(-1.25 * (wp / w) ** 4)
        if self.gamma == 1.0:
            return pm
        width = np.where(w <= wp, 0.07, 0.09)
        peak = np.exp(-((w - wp) ** 2) / (2.0 * width ** 2 * wp ** 2))
        return (1.0 - 0.287 * math.log(self.gamma)) * pm * self.gamma ** peak

    def band(self) -> tuple[float, float]:
        """rad/s: the synthesis band, 0.5 to 5 peak frequencies (holds all but ~0.2 % of Hs^2/16)."""
        return 0.5 * self.peak_frequency, 5.0 * self.peak_frequency


def encounter_frequency(omega: np.ndarray, ship_speed: float, heading: float) -> np.ndarray:
    """Signed encounter frequency omega - omega^2 U cos(beta) / g (rad/s); heading beta = pi is head seas.

    Negative where a fast ship overtakes following waves: the wave then passes the
    ship from bow to stern, and the phase runs backwards. Its magnitude is what a
    sensor on the ship sees.
    """
    w = np.asarray(omega, dtype=float)
    return w - w * w * ship_speed * math.cos(heading) / GRAVITY


class HarmonicSum:
    """Re sum_i c_i exp(j w_i t) for complex coefficients c (rows: signals) sharing the frequencies w.

    The closed form makes a signal's value at t independent of how t was reached.
    Values and rates come from one cos and one sin per component and two products.
    """

    def __init__(self, frequency: np.ndarray, coefficient: np.ndarray):
        self.frequency = np.asarray(frequency, dtype=float)             # rad/s, (n,)
        self.coefficient = np.atleast_2d(np.asarray(coefficient, dtype=complex))   # (signals, n)
        re, im, w = self.coefficient.real, self.coefficient.imag, self.frequency
        self.signals = len(self.coefficient)
        # Re(c e^{jwt}) = re cos - im sin;  d/dt = -w (re sin + im cos)
        self._on_cos = np.ascontiguousarray(np.concatenate([re, -im * w]).T)
        self._on_sin = np.ascontiguousarray(np.concatenate([-im, -re * w]).T)
        # d/dt c e^{jwt} = j w c e^{jwt}: values and rates as one complex (n, 2 signals) matrix
        self._with_rate = np.ascontiguousarray(np.concatenate([self.coefficient, 1j * w * self.coefficient]).T)
        self._grids: dict[tuple[float, int], np.ndarray] = {}      # (spacing, count) -> exp(j w k spacing)

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(values, time derivatives), each of shape (signals,) + shape(t)."""
        t = np.asarray(t, dtype=float)
        phase = np.multiply.outer(t, self.frequency)
        both = np.cos(phase) @ self._on_cos + np.sin(phase) @ self._on_sin
        both = np.moveaxis(both, -1, 0)
        return both[:self.signals], both[self.signals:]

    def evaluate_grid(self, start: float, spacing: float, count: int) -> tuple[np.ndarray, np.ndarray]:
        """`evaluate` at t = start + k * spacing, k = 0..count-1: each (signals, count).

        exp(j w (start + k spacing)) = exp(j w start) exp(j w k spacing): the second factor is the same for
        every grid of that spacing and count, so a grid costs one complex product instead of a cos and a
        sin per component and instant (an order of magnitude less; equal to about 1e-13 m).
        """
        key = (spacing, count)
        if key not in self._grids:
            # exp(j w k spacing) by doubling: rows k + m are rows k times exp(j w m spacing), one complex
            # exponential per component and doubling instead of one per component and instant
            powers = np.empty((count, len(self.frequency)), dtype=complex)
            powers[0] = 1.0
            filled = 1
            while filled < count:
                more = min(filled, count - filled)
                powers[filled:filled + more] = powers[:more] * np.exp(1j * spacing * filled * self.frequency)
                filled += more
            self._grids[key] = powers
        both = (self._grids[key] @ (self._with_rate * np.exp(1j * self.frequency * start)[:, np.newaxis])).real
        return both[:, :self.signals].T, both[:, self.signals:].T


def synthesise(spectrum: WaveSpectrum, components: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(wave frequencies rad/s, complex amplitudes a_i e^{j eps_i} m) of a random-phase realisation.

    Equal bins over the spectrum's band, one frequency drawn uniformly inside each
    bin (equal spacing would repeat the sea every 2 pi / d omega), amplitude
    sqrt(2 S(w_i) d omega), phase uniform in [0, 2 pi); all from the seed alone.
    """
    if components < 1:
        raise ValueError("at least one wave component")
    rng = np.random.default_rng(seed)
    low, high = spectrum.band()
    step = (high - low) / components
    omega = low + step * (np.arange(components) + rng.uniform(size=components))
    phase = rng.uniform(0.0, 2.0 * math.pi, size=components)
    amplitude = np.sqrt(2.0 * spectrum.density(omega) * step)
    return omega, amplitude * np.exp(1j * phase)
