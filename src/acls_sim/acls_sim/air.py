"""The air at the UAV behind a carrier: wind over deck, the MIL-F-8785C carrier airwake and Dryden turbulence.

Owns the gust velocities u_g, w_g the UAV meets, step by step, from its range X
to the ship's centre of pitch (m, positive forward, so negative on the approach)
and its height, as MIL-F-8785C section 3.7.4 (the carrier landing disturbance
model) and 3.7.3 (low-altitude turbulence) give them; the numbers are in
`acls_sim.airwake_data`. Signs are the specification's: u positive is a
tailwind increment along the flight path (less airspeed), w positive is down.

    u_g = u1 + c (u2 + u3 + u4) + u_D,    w_g = w1 + w2 + w3 + w4 + w_D

1 free-air turbulence (3.7.4.1), 2 the steady burble (3.7.4.2), 3 the periodic
component (3.7.4.3), 4 the random wake (3.7.4.4), D Dryden turbulence (3.7.3);
each is switched on or off alone. The wake components 2-4 are the ship's air,
carried along the wind over deck (WOD): their u is projected on the approach by
c = cos(direction of the WOD off the bow); free-air and Dryden turbulence are
stated along the flight path already. The mean wind over the sea along +x (a
headwind on the approach toward -x) is the WOD's component along the deck less
the ship's speed: the ship's own speed is part of the WOD.

Readings of the specification:
- The random wake's "Input" is written as white noise through a washout
  s / (s + 0.1) times sin(10 pi t); taken literally that gives about 0.707 of
  Fig. 13's sigma. Used here: zero-mean, unit-intensity white noise, the usual
  reading and the one that reproduces Fig. 13's sigma_u4 and sigma_w4.
- The periodic component's cos(w_p [...] + P) is the ship's pitch carried aft
  at 0.85 WOD: the air at X carries the ship's pitch of time t + X / (0.85 WOD).
  It is driven by the ship's own pitch (a function of time, the sea deck's), so
  the deck and the air move together; amplitudes use the current X.
- Free-air turbulence and w4 are the same everywhere (the specification gives
  them no range); the burble and u4 are zero outside their figures' span.
- Dryden's h is the UAV's altitude, held inside the formulas' 10-1000 ft.
- V in the scale lengths' time constants is the UAV's speed, trim plus its
  perturbation, recomputed every step.

Discretisation, exact at the sim step: a first-order process runs at unit
variance, z[k+1] = phi z[k] + sqrt(1 - phi^2) eta[k] with phi = exp(-dt / tau)
recomputed every step (tau changes with X, h or V), and is scaled by its sigma
of the step, so the RMS follows the range exactly. Dryden's w filter runs as a
unit-variance two-state process whose step matrices are Van Loan's (scipy's
expm of the block matrix), in closed form here and checked against it in the
tests. Each random component draws from its own child of the case's seed
sequence (SeedSequence(seed, spawn_key=(k,)), k fixed per
component), so a case reruns bit for bit and switching one component off leaves
the others' draws unchanged. Each process starts in its stationary state.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from . import airwake_data as spec

COMPONENTS = ("free_air", "burble", "periodic", "random_wake", "dryden")
STREAMS = {"free_air": 0, "random_wake": 1, "dryden": 2}      # child k of the seed sequence, never renumbered
SQRT3 = math.sqrt(3.0)
# Dryden w, H(s) = sqrt(T) (1 + sqrt(3) T s) / (1 + T s)^2 at unit variance, as a unit first-order process x1
# and its lag x2 = x1 / (1 + T s): w = (sqrt(3) x1 + (1 - sqrt(3)) x2) / sqrt(2). In time scaled by T the state
# matrix and noise input are fixed, so the step matrices depend on dt / T alone.
DRYDEN_W_A = np.array([[-1.0, 0.0], [1.0, -1.0]])
DRYDEN_W_NOISE = np.array([[2.0, 0.0], [0.0, 0.0]])           # B B' of x1' = -x1 + sqrt(2) n
DRYDEN_W_OUTPUT = (SQRT3 / math.sqrt(2.0), (1.0 - SQRT3) / math.sqrt(2.0))
DRYDEN_W_STATIONARY = np.array([[1.0, 0.5], [0.5, 0.5]])      # the two-state process's covariance


@dataclass(frozen=True)
class AirSettings:
    """What the air model flies, in SI units and radians (from the scenario's `air:` section)."""

    wind_over_deck: float          # m/s, the air's speed relative to the ship
    direction: float = 0.0         # rad, where the WOD comes from relative to the ship's heading (0: over the bow)
    ship_speed: float = 0.0        # m/s, toward -x
    lever_arm: float = 0.0         # m, the touchdown point forward of the ship's centre of pitch (negative aft)
    free_air: bool = False
    burble: bool = False
    periodic: bool = False
    random_wake: bool = False
    dryden_wind: float = 0.0       # m/s, Dryden's u20; 0: no Dryden turbulence
    seed: int = 0

    @property
    def mean_wind(self) -> float:
        """m/s, the air's mean velocity over the sea along +x: a headwind on the approach toward -x."""
        return self.wind_over_deck * math.cos(self.direction) - self.ship_speed


@dataclass(slots=True)   # made every step: not frozen (a frozen __init__ costs 3x)
class Gust:
    """The gust at the UAV at one step, and each component of it (in COMPONENTS order, m/s)."""

    u: float                       # m/s along the flight path, positive a tailwind increment (less airspeed)
    w: float                       # m/s, positive down
    range: float                   # m, X: from the ship's centre of pitch, negative aft
    u_parts: tuple[float, ...]
    w_parts: tuple[float, ...]


CALM = Gust(0.0, 0.0, math.nan, (0.0,) * len(COMPONENTS), (0.0,) * len(COMPONENTS))


class _Noise:
    """Unit normal draws of one component from its own child of the seed sequence, a fixed block at a time."""

    BLOCK = 1024

    def __init__(self, seed: int, component: str, width: int):
        self._rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(STREAMS[component],)))
        self._width = width
        self._rows: list[list[float]] = []
        self._next = 0

    def draw(self) -> list[float]:
        if self._next == len(self._rows):
            self._rows = self._rng.standard_normal((self.BLOCK, self._width)).tolist()
            self._next = 0
        self._next += 1
        return self._rows[self._next - 1]


def unit_step(z: float, dt: float, tau: float, eta: float) -> float:
    """One exact step of a unit-variance first-order (Ornstein-Uhlenbeck) process of time constant tau."""
    phi = math.exp(-dt / tau)
    return phi * z + math.sqrt(1.0 - phi * phi) * eta


def van_loan(a: np.ndarray, noise: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(Ad, Qd) of x' = A x + white noise of intensity `noise` (B B') held over dt: Van Loan's method, one expm."""
    n = len(a)
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n], m[:n, n:], m[n:, n:] = -a, noise, a.T
    e = expm(m * dt)
    ad = e[n:, n:].T
    qd = ad @ e[:n, n:]
    return ad, (qd + qd.T) / 2.0


def dryden_w_step(ratio: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Ad (a11, a21, a22; a12 = 0) and the lower Cholesky factor of Qd (l11, l21, l22) of the unit Dryden w
    process over a step of `ratio` = dt / T, in closed form.

    What Van Loan's expm gives for DRYDEN_W_A and DRYDEN_W_NOISE (tests/test_air.py checks them against
    `van_loan` to 1e-12): the state matrix is a Jordan block, so Ad = e^-r [[1, 0], [r, 1]] and Qd's entries
    are integrals of s^k e^-2s. T = h / V changes every step near the sea, and one expm per step would cost
    more than the rest of the UAV's step; this costs a few exponentials.
    """
    r = ratio
    e = math.exp(-r)
    e2 = e * e
    q11 = -math.expm1(-2.0 * r)
    q21 = (q11 - 2.0 * r * e2) / 2.0
    q22 = (q11 - 2.0 * r * e2 * (1.0 + r)) / 2.0
    l11 = math.sqrt(q11)
    l21 = q21 / l11
    return (e, r * e, e), (l11, l21, math.sqrt(max(q22 - l21 * l21, 0.0)))


class AirModel:
    """The air the UAV meets, advanced one sim step per call of `gust` (the plant's disturbance).

    `pitch(t)` is the ship's pitch (rad, bow up) at sim time t; the periodic component needs it.
    """

    def __init__(self, settings: AirSettings, time_step: float, trim_speed: float,
                 pitch: Callable[[float], float] | None = None):
        s = settings
        if s.periodic and pitch is None:
            raise ValueError("air model: the periodic component needs the ship's pitch")
        if s.periodic and s.wind_over_deck <= 0.0:
            raise ValueError("air model: the periodic component needs a wind over deck > 0")
        self.settings, self.time_step, self.trim_speed, self.pitch = s, time_step, trim_speed, pitch
        self.mean_wind = s.mean_wind
        self._along = math.cos(s.direction)
        self._transport = spec.TRANSPORT_FRACTION * s.wind_over_deck
        self._wake_w_phi = math.exp(-time_step / spec.WAKE_TAU_W)
        self._step = 0
        self._free_air = _Noise(s.seed, "free_air", 2) if s.free_air else None
        self._wake = _Noise(s.seed, "random_wake", 2) if s.random_wake else None
        self._dryden = _Noise(s.seed, "dryden", 3) if s.dryden_wind > 0.0 else None
        # unit processes, each started in its stationary state from its component's first draw
        self._z_free = self._free_air.draw() if self._free_air else None
        self._z_wake = self._wake.draw() if self._wake else None
        if self._dryden:
            u, n1, n2 = self._dryden.draw()
            # DRYDEN_W_STATIONARY = L L', L = [[1, 0], [0.5, 0.5]]
            self._z_dryden = [u, n1, 0.5 * n1 + 0.5 * n2]
            self._dryden_ratio = math.nan

    def gust(self, step: int, uav, deck) -> Gust:
        """The gust at step `step` for the UAV and deck there (UavState, DeckState); then every process steps
        on to the next step. Steps come one at a time, in order: the processes are the air's memory."""
        if step != self._step:
            raise ValueError(f"air model: asked for step {step}, next is {self._step} (one call per step, in order)")
        self._step += 1
        s, dt = self.settings, self.time_step
        speed = self.trim_speed + float(uav.perturbation[0])
        x = deck.x + s.lever_arm - uav.x
        wod = s.wind_over_deck
        u1 = w1 = u2 = w2 = u3 = w3 = u4 = w4 = u5 = w5 = 0.0
        if self._free_air:
            z = self._z_free
            assert z is not None, "drawn with its process"
            u1, w1 = spec.FREE_AIR_SIGMA_U * z[0], spec.FREE_AIR_SIGMA_W * z[1]
            phi = math.exp(-dt * speed / spec.FREE_AIR_SCALE)
            gain = math.sqrt(1.0 - phi * phi)
            eta = self._free_air.draw()
            self._z_free = [phi * z[0] + gain * eta[0], phi * z[1] + gain * eta[1]]
        if s.burble:
            u2, w2 = wod * spec.BURBLE_U(x), wod * spec.BURBLE_W(x)
        if s.periodic and x >= spec.PERIODIC_W_AFT_LIMIT:
            assert self.pitch is not None, "the constructor refuses a periodic component without it"
            theta = self.pitch(step * dt + x / self._transport)
            if x >= spec.PERIODIC_U_AFT_LIMIT:
                u3 = theta * wod * (spec.PERIODIC_U[0] + spec.PERIODIC_U[1] * x)
            w3 = theta * wod * (spec.PERIODIC_W[0] + spec.PERIODIC_W[1] * x)
        if self._wake:
            z = self._z_wake
            assert z is not None, "drawn with its process"
            u4, w4 = wod * spec.WAKE_SIGMA_U(x) * z[0], wod * spec.WAKE_SIGMA_W * z[1]
            eta = self._wake.draw()
            phi = self._wake_w_phi
            self._z_wake = [unit_step(z[0], dt, spec.WAKE_TAU_U(x), eta[0]),
                            phi * z[1] + math.sqrt(1.0 - phi * phi) * eta[1]]
        if self._dryden:
            z = self._z_dryden
            assert z is not None, "drawn with its process"
            sigma_u, sigma_w, scale_u, scale_w = spec.dryden_scales(uav.altitude, s.dryden_wind)
            u5 = sigma_u * z[0]
            w5 = sigma_w * (DRYDEN_W_OUTPUT[0] * z[1] + DRYDEN_W_OUTPUT[1] * z[2])
            eta = self._dryden.draw()
            ratio = dt * speed / scale_w
            if ratio != self._dryden_ratio:         # a new height or speed: the step's matrices anew
                self._dryden_ratio, self._dryden_matrices = ratio, dryden_w_step(ratio)
            (a11, a21, a22), (l11, l21, l22) = self._dryden_matrices
            self._z_dryden = [unit_step(z[0], dt, scale_u / speed, eta[0]), a11 * z[1] + l11 * eta[1],
                              a21 * z[1] + a22 * z[2] + l21 * eta[1] + l22 * eta[2]]
        return Gust(u1 + self._along * (u2 + u3 + u4) + u5, w1 + w2 + w3 + w4 + w5, x,
                    (u1, u2, u3, u4, u5), (w1, w2, w3, w4, w5))
