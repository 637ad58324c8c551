"""The ACLS baseline's loops on the linear model: closed-loop modes, frequency responses and the DMC design.

Owns the continuous-time picture of `acls_baseline.AclsController` that its gains were tuned on, built
from the UAV's linear model (`UavModel.A`, `UavModel.B`, perturbations about the approach trim):

- aircraft side: the pitch-attitude loop with rate damping, the flight-path loop (PI, with the path
  command fed forward into the pitch command), the approach power compensator (PI on angle of attack
  plus the washed-out elevator cross-feed), all with the controller's gains;
- ship side: the glide-path PI closing the height loop through the altitude-rate command, with the
  data link's delay plus half the 10 Hz hold period (the hold's mean delay) between them. Modes use a
  third-order Pade approximant of that delay; frequency responses use the exact exp(-s tau).

The DMC filter G(s) = (s^2 / w_n^2 + 2 z s / w_n + 1) / (tau_f s + 1)^2 is roughly the inverse of the
closed height loop H(s) (deck height in the height reference to UAV height) over the ship-motion band
0.3-1 rad/s; `design_dmc` recomputes w_n and z for this loop, its hold and its delay, for a chosen
roll-off tau_f, by minimising the largest residual |1 - G H| over the band (Nelder-Mead).

How the defaults were tuned (each figure below is what `closed_loop_figures` returns for them; a test
checks it): the pitch loop first (K_theta, K_q) to about 5 rad/s with damping about 0.8; the path loop's
gains next, as high as keeps every mode damped 0.7 (the path follows the pitch through the lift lag,
about 1 rad/s on this airframe); then the APC gains by a numerical search (Nelder-Mead) for the fastest
slowest mode: this model's speed mode is unstable on its own (X_u = +0.04 1/s) and the throttle reaches
the angle of attack only weakly, so the APC's modes stay slow, about -0.05 1/s; its cross-feed comes out
negative because this airframe's elevator adds speed (X_delta_e = +5.4 m/s^2 per rad). Last the
glide-path gains for a height loop of about 0.9-1 rad/s with damping about 0.7 (K_h 0.45, K_hi 0.03
1/s^2, the field's starting design), and the DMC filter for that loop with `design_dmc` (tau_f 0.3 s).

With the defaults: pitch loop 4.9 rad/s, damping 0.79; path loop bandwidth 3.7 rad/s; height loop
bandwidth 1.07 rad/s with a peak of 1.14; every closed-loop mode faster than 0.2 rad/s damped 0.72 or
more, the slowest decaying at 0.053 1/s. Residual touchdown height as a fraction of deck motion,
|1 - G H|, at 0.3 / 0.6 / 1.0 rad/s: 1 without DMC; 0.66 / 1.13 / 1.49 with the deck motion fed in
without the filter (worse than none above about 0.5 rad/s); 0.37 / 0.33 / 0.40 with the DMC filter.
The nonlinear parts (the sink-rate and vertical-acceleration limits, the integrators' capture band and
anti-windup, the throttle rate limit) are inactive in these small-signal figures.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.signal import tf2ss

from acls_sim.uav import UavModel

from .acls_baseline import AclsConfig

BAND = (0.3, 0.6, 1.0)          # rad/s, where the figures quote the DMC residual
PADE_ORDER = 3
# aircraft-side states: [delta V, delta alpha, delta theta, q, integral path error, integral alpha error,
# washout lag of the elevator cross-feed]
AIRCRAFT_STATES = 7


def loop_delay(config: AclsConfig) -> float:
    """s, the ship side's delay as the loop sees it: the named link delay plus half the hold period."""
    return config.link_delay + 0.5 * config.command_period


def aircraft_loops(model: UavModel, config: AclsConfig) -> tuple[np.ndarray, np.ndarray]:
    """(A, b): the aircraft-side closed loop with the path-angle command perturbation as its input."""
    c = config
    n = AIRCRAFT_STATES
    gamma = np.zeros(n)
    gamma[[1, 2]] = (-1.0, 1.0)                  # gamma - gamma_trim = delta theta - delta alpha
    # delta theta_c = dgamma_c + K_g (dgamma_c - dgamma) + K_gi z_g, as rows on the state plus a gain on dgamma_c
    theta_c, theta_c_in = -c.path_gain * gamma, 1.0 + c.path_gain
    theta_c[4] += c.path_integral_gain
    elevator = c.pitch_gain * theta_c
    elevator[2] -= c.pitch_gain
    elevator[3] -= c.pitch_rate_gain
    elevator_in = c.pitch_gain * theta_c_in
    throttle = c.apc_cross_feed_gain * elevator          # cross-feed of the washed-out elevator: de - lag
    throttle[6] -= c.apc_cross_feed_gain
    throttle[1] += c.apc_alpha_gain
    throttle[5] += c.apc_alpha_integral_gain
    throttle_in = c.apc_cross_feed_gain * elevator_in
    A = np.zeros((n, n))
    b = np.zeros(n)
    A[:4, :4] = model.A
    A[:4] += np.outer(model.B[:, 0], throttle) + np.outer(model.B[:, 1], elevator)
    b[:4] = model.B[:, 0] * throttle_in + model.B[:, 1] * elevator_in
    A[4], b[4] = -gamma, 1.0
    A[5, 1] = 1.0
    A[6], b[6] = elevator / c.apc_washout_time, elevator_in / c.apc_washout_time
    A[6, 6] -= 1.0 / c.apc_washout_time
    return A, b


def _sink_rate_row(model: UavModel) -> np.ndarray:
    """d(delta hdot) on the aircraft states: hdot = V sin(gamma) linearised about the trim."""
    row = np.zeros(AIRCRAFT_STATES)
    gamma_trim = model.trim.flight_path_angle
    row[0] = math.sin(gamma_trim)
    row[1], row[2] = -model.trim.speed * math.cos(gamma_trim), model.trim.speed * math.cos(gamma_trim)
    return row


def _pade(delay: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    n = PADE_ORDER
    coefficients = [math.factorial(2 * n - k) * math.factorial(n)
                    / (math.factorial(2 * n) * math.factorial(k) * math.factorial(n - k)) * delay ** k
                    for k in range(n + 1)]
    numerator = [(-1) ** k * a for k, a in enumerate(coefficients)]
    return tf2ss(numerator[::-1], coefficients[::-1])


def height_loop(model: UavModel, config: AclsConfig) -> tuple[np.ndarray, np.ndarray, int]:
    """(A, b, i): the whole closed loop with the height reference as input b and the height as state i.

    States: the aircraft side's, the height, the glide-path integral, then the delay's Pade states.
    """
    c = config
    inner, inner_in = aircraft_loops(model, c)
    Ad, Bd, Cd, Dd = _pade(loop_delay(c))
    n, nd = AIRCRAFT_STATES, Ad.shape[0]
    height, integral = n, n + 1
    size = n + 2 + nd
    rate_command = np.zeros(size)                     # K_h (r - h) + K_hi z_h, the r part in b
    rate_command[height], rate_command[integral] = -c.glide_path_gain, c.glide_path_integral_gain
    delayed = Dd[0, 0] * rate_command
    delayed[n + 2:] += Cd[0]
    A = np.zeros((size, size))
    b = np.zeros(size)
    A[:n, :n] = inner
    A[:n] += np.outer(inner_in, delayed / model.trim.speed)
    b[:n] = inner_in * Dd[0, 0] * c.glide_path_gain / model.trim.speed
    A[height, :n] = _sink_rate_row(model)
    A[integral, height], b[integral] = -1.0, 1.0
    A[n + 2:] += np.outer(Bd[:, 0], rate_command)
    A[n + 2:, n + 2:] += Ad
    b[n + 2:] = Bd[:, 0] * c.glide_path_gain
    return A, b, height


def path_response(model: UavModel, config: AclsConfig, omega: np.ndarray) -> np.ndarray:
    """gamma / gamma_c at the frequencies omega (rad/s)."""
    A, b = aircraft_loops(model, config)
    return np.array([np.linalg.solve(1j * w * np.eye(len(A)) - A, b)[[1, 2]] @ (-1.0, 1.0) for w in omega])


def height_response(model: UavModel, config: AclsConfig, omega: np.ndarray) -> np.ndarray:
    """H(j omega): UAV height per unit of height reference, with the exact delay."""
    A, b = aircraft_loops(model, config)
    sink = _sink_rate_row(model)
    delay = loop_delay(config)
    response = []
    for w in omega:
        s = 1j * w
        path_to_sink = sink @ np.linalg.solve(s * np.eye(len(A)) - A, b) / model.trim.speed   # hdot / hdot_c
        loop = (config.glide_path_gain + config.glide_path_integral_gain / s) * np.exp(-s * delay) \
            * path_to_sink / s
        response.append(loop / (1.0 + loop))
    return np.array(response)


def dmc_response(natural_frequency: float, damping: float, roll_off: float, omega: np.ndarray) -> np.ndarray:
    """G_DMC(j omega) = (s^2 / w_n^2 + 2 z s / w_n + 1) / (tau_f s + 1)^2."""
    s = 1j * np.asarray(omega)
    return (s ** 2 / natural_frequency ** 2 + 2.0 * damping * s / natural_frequency + 1.0) / (roll_off * s + 1.0) ** 2


def design_dmc(model: UavModel, config: AclsConfig, band: tuple[float, float] = (0.3, 1.0)) -> tuple[float, float]:
    """(w_n, z) of the DMC filter for the config's roll-off: the smallest largest |1 - G H| over the band."""
    omega = np.linspace(*band, 15)
    height = height_response(model, config, omega)

    def worst(parameters: np.ndarray) -> float:
        w_n, zeta = parameters
        if w_n <= 0.0 or zeta <= 0.0:
            return math.inf
        return float(np.max(np.abs(1.0 - dmc_response(w_n, zeta, config.dmc_roll_off, omega) * height)))

    start = (config.dmc_natural_frequency, config.dmc_damping)
    found = minimize(worst, start, method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-6})
    return float(found.x[0]), float(found.x[1])


@dataclass(frozen=True)
class LoopFigures:
    pitch_frequency: float          # rad/s, natural frequency of the pitch loop's fastest pair
    pitch_damping: float
    path_bandwidth: float           # rad/s, -3 dB of gamma / gamma_c
    height_bandwidth: float         # rad/s, -3 dB of H
    height_peak: float              # max |H|
    min_damping: float              # of every closed-loop mode faster than 0.2 rad/s
    slowest_decay: float            # 1/s, the largest real part of all closed-loop modes (negative: stable)
    residual_dmc: tuple[float, ...]         # |1 - G H| at BAND
    residual_without_filter: tuple[float, ...]   # |1 - H|: the deck motion fed in as it is


def _bandwidth(response: np.ndarray, omega: np.ndarray) -> float:
    magnitude = np.abs(response)
    below = np.nonzero(magnitude < magnitude[0] / math.sqrt(2.0))[0]
    return float(omega[below[0]]) if below.size else math.inf


def closed_loop_figures(model: UavModel, config: AclsConfig) -> LoopFigures:
    c = config
    pitch = model.A.copy()
    pitch[:, 2] -= model.B[:, 1] * c.pitch_gain
    pitch[:, 3] -= model.B[:, 1] * c.pitch_rate_gain
    fastest = max(np.linalg.eigvals(pitch), key=abs)
    omega = np.logspace(-2, 1.5, 600)
    modes = np.linalg.eigvals(height_loop(model, c)[0])
    fast = modes[np.abs(modes) > 0.2]
    band = np.array(BAND)
    height = height_response(model, c, band)
    dmc = dmc_response(c.dmc_natural_frequency, c.dmc_damping, c.dmc_roll_off, band)
    height_wide = height_response(model, c, omega)
    return LoopFigures(
        pitch_frequency=float(abs(fastest)), pitch_damping=float(-fastest.real / abs(fastest)),
        path_bandwidth=_bandwidth(path_response(model, c, omega), omega),
        height_bandwidth=_bandwidth(height_wide, omega), height_peak=float(np.abs(height_wide).max()),
        min_damping=float(np.min(-fast.real / np.abs(fast))), slowest_decay=float(modes.real.max()),
        residual_dmc=tuple(np.abs(1.0 - dmc * height).round(4).tolist()),
        residual_without_filter=tuple(np.abs(1.0 - height).round(4).tolist()),
    )
