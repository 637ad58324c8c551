"""LQ tracker with integral action (LQTI) that flies the glide-slope approach (paper eqs. 19-26).

Design plant x_p = [V_e, alpha, theta, q, d] with inputs [delta_t, delta_e] and
tracked outputs y_p = [V_e, d] (speed error, glide-path deviation). The plant
is augmented with the integral of both outputs and an infinite-horizon LQR on
the augmented system (continuous Riccati equation, eq. 23) gives

    u = u_trim - G_p x_p - G_z integral(e),    e = y_p - r,  r = 0,

(eq. 26; with r = 0 the paper's G_y e term is C x_p and sits inside G_p). The
command is held inside the absolute input limits, and the integrators are
kept from winding up by back-calculation: while a command is saturated the
integral is pulled toward the value that would have produced the saturated
command, with time constant `anti_windup_time`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import solve_continuous_are

from acls_sim.uav import UavModel


def _default_q() -> tuple[float, ...]:
    # [V_e, alpha, theta, q, d, int V_e, int d]: speed and deviation matter,
    # the integrals remove the trim drift below the moving slope (about 0.9 m/s).
    return (1.0, 0.0, 0.0, 0.0, 0.1, 0.01, 0.002)


def _default_r() -> tuple[float, ...]:
    # [throttle fraction^2, elevator rad^2]
    return (10.0, 1000.0)


@dataclass(frozen=True)
class LqtiConfig:
    """LQTI weights (diagonals) and anti-windup time constant; SI units, radians."""

    q: tuple[float, ...] = field(default_factory=_default_q)
    r: tuple[float, ...] = field(default_factory=_default_r)
    anti_windup_time: float = 1.0   # s


@dataclass(frozen=True)
class LqtiGains:
    K: np.ndarray     # (2, 7) on [V_e, alpha, theta, q, d, int V_e, int d]
    A_aug: np.ndarray
    B_aug: np.ndarray

    @property
    def G_p(self) -> np.ndarray:
        """(2, 5) on [V_e, alpha, theta, q, d]."""
        return self.K[:, :5]

    @property
    def G_z(self) -> np.ndarray:
        """(2, 2) on the integrals of [V_e, d]."""
        return self.K[:, 5:]


def design_plant(model: UavModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_p, B_p, C_p) of the design plant: the UAV model plus d-dot = -V (delta theta - delta alpha).

    d is positive below the slope, so climbing (theta above alpha) reduces it;
    the constant sink of the trim relative to the moving slope is a disturbance
    that the integral action removes.
    """
    A_p = np.zeros((5, 5))
    A_p[:4, :4] = model.A
    A_p[4, 1] = model.trim.speed
    A_p[4, 2] = -model.trim.speed
    B_p = np.zeros((5, 2))
    B_p[:4, :] = model.B
    C_p = np.zeros((2, 5))
    C_p[0, 0] = 1.0
    C_p[1, 4] = 1.0
    return A_p, B_p, C_p


def lqti_gains(model: UavModel, config: LqtiConfig) -> LqtiGains:
    """Gains of eq. 26 from the continuous algebraic Riccati equation of the augmented plant (eqs. 23-25).

    Solved once per model and weights in a process (a campaign flies thousands of landings with the same
    ones); the gains' arrays are read-only, shared by every controller that asks.
    """
    key = (model.cache_key(), config.q, config.r)      # the anti-windup time is not in the design
    if key not in _GAINS:
        _GAINS[key] = _solve_gains(model, config)
    return _GAINS[key]


_GAINS: dict[tuple, LqtiGains] = {}


def _solve_gains(model: UavModel, config: LqtiConfig) -> LqtiGains:
    A_p, B_p, C_p = design_plant(model)
    A_aug = np.block([[A_p, np.zeros((5, 2))], [C_p, np.zeros((2, 2))]])
    B_aug = np.vstack([B_p, np.zeros((2, 2))])
    Q = np.diag(config.q)
    R = np.diag(config.r)
    P = solve_continuous_are(A_aug, B_aug, Q, R)
    K = np.linalg.solve(R, B_aug.T @ P)
    for array in (K, A_aug, B_aug):
        array.setflags(write=False)
    return LqtiGains(K=K, A_aug=A_aug, B_aug=B_aug)


class LqtiController:
    """The LQTI law with its integrator state; one `command` call per control step."""

    def __init__(self, model: UavModel, config: LqtiConfig = LqtiConfig(), dt: float = 0.02):
        self.model = model
        self.config = config
        self.dt = dt
        self.gains = lqti_gains(model, config)
        # Back-calculation: G_z (z* - z) = unsaturated - saturated is the integral change that would have
        # produced the saturated command; the integral is pulled toward z* with time constant T_aw.
        self._back_calculation = np.linalg.inv(self.gains.G_z) / config.anti_windup_time
        self.integral = np.zeros(2)          # of [V_e, d]

    def command(self, perturbation: np.ndarray, deviation: float, gust: np.ndarray | None = None) -> np.ndarray:
        """Absolute [throttle, elevator] inside the limits for this step; advances the integrators by dt.

        With a known steady `gust` [u_g m/s, alpha_g rad] (the burble at the UAV), the law is taken about the
        trim that flies the same speed and path in it (`UavModel.gust_trim`): u = u_g - K [x_p - x_g, d, z]."""
        inputs, state = self.model.trim.inputs, perturbation
        if gust is not None:
            shift = self.model.gust_trim @ gust            # [delta alpha = delta theta, delta throttle, delta elevator]
            inputs = inputs + shift[1:]
            state = perturbation - np.array((0.0, shift[0], shift[0], 0.0))
        # eq. 26, u = u_trim - G_p x_p - G_z z, as one product of K with [x_p, z]
        unsaturated = inputs - self.gains.K @ np.concatenate((state, (deviation,), self.integral))
        saturated = self.model.limits.clip(unsaturated)
        error = np.array((perturbation[0], deviation))          # e = [V_e, d]
        self.integral = self.integral + (error + self._back_calculation @ (unsaturated - saturated)) * self.dt
        return saturated

