"""The UAV: linearised longitudinal dynamics about the approach trim (paper eqs. 1-9).

Owns the perturbation model x_U = [delta V, delta alpha, delta theta, q] with
inputs u_U = [delta throttle, delta elevator], the trim it is linearised about,
the absolute input limits, and the point-mass kinematics that move the UAV over
the sea. SI units and radians throughout.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from acls_graph.record import record

# Paper eq. 8: state matrix of the perturbation model, state [V, alpha, theta, q].
A_U = np.array([
    [0.04, 0.77, -8.992, -13.12],
    [-0.007, -1.046, 0.016, 0.956],
    [0.0, 0.0, 0.0, 1.0],
    [0.008, -8.838, -0.005, -2.542],
])
# Paper eq. 9: input matrix, inputs [throttle fraction, elevator rad].
B_U = np.array([
    [1.1079, 5.366],
    [0.0396, 0.0671],
    [0.0, 0.0],
    [-0.13, 3.096],
])


def _read_only(values) -> np.ndarray:
    """A vector computed once per (frozen) instance and shared by every caller: nobody may change it."""
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class Trim:
    """Approach trim at 100 kt (paper section 2.1)."""

    speed: float = 51.44                      # m/s
    alpha: float = math.radians(6.8754)       # rad
    theta: float = math.radians(3.7999)       # rad
    throttle: float = 0.4                     # fraction (the paper prints "0.4deg")
    elevator: float = math.radians(9.4)       # rad

    @property
    def flight_path_angle(self) -> float:
        """gamma_trim = theta - alpha: about -3.08 deg, a 3 deg descent."""
        return self.theta - self.alpha

    @cached_property
    def inputs(self) -> np.ndarray:
        return _read_only([self.throttle, self.elevator])


@dataclass(frozen=True)
class InputLimits:
    """Absolute input limits (paper eqs. 6-7)."""

    throttle_min: float = 0.0
    throttle_max: float = 1.0
    elevator_min: float = math.radians(-20.0)
    elevator_max: float = math.radians(20.0)

    @cached_property
    def lower(self) -> np.ndarray:
        return _read_only([self.throttle_min, self.elevator_min])

    @cached_property
    def upper(self) -> np.ndarray:
        return _read_only([self.throttle_max, self.elevator_max])

    def clip(self, inputs: np.ndarray) -> np.ndarray:
        """Absolute inputs held inside the limits."""
        return np.minimum(np.maximum(inputs, self.lower), self.upper)


@dataclass(frozen=True)
class UavModel:
    """Linear perturbation model with its trim and limits."""

    A: np.ndarray = field(default_factory=lambda: A_U.copy())
    B: np.ndarray = field(default_factory=lambda: B_U.copy())
    trim: Trim = field(default_factory=Trim)
    limits: InputLimits = field(default_factory=InputLimits)

    def cache_key(self) -> tuple:
        """What the model is, hashable: for designs made once per model (gains, prediction grids)."""
        return self.A.tobytes(), self.B.tobytes(), self.trim, self.limits

    def derivative(self, perturbation: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """dx_U/dt for absolute inputs (the model sees their perturbation from trim)."""
        return self.A @ perturbation + self.B @ (inputs - self.trim.inputs)

    def euler_step(self, dt: float) -> np.ndarray:
        """[I + A dt, B dt]: the forward-Euler step x_U + dx_U/dt dt as one product with [x_U, u - u_trim]
        (made once per step size, read-only: the plant takes one a step)."""
        if dt not in self._euler_steps:
            step = np.hstack([np.eye(4) + self.A * dt, self.B * dt])
            step.setflags(write=False)
            self._euler_steps[dt] = step
        return self._euler_steps[dt]

    @cached_property
    def _euler_steps(self) -> dict[float, np.ndarray]:
        return {}

    @cached_property
    def gust_input(self) -> np.ndarray:
        """B_g, how [u_g m/s, alpha_g rad] enter dx_U/dt: gusts act through the aerodynamic terms only
        (MIL-F-8785C 3.7.5), which see the velocity relative to the air, so B_g is minus A's V and alpha
        columns (eq. 8 does not separate a gravity part from them; they are taken whole)."""
        gust = -self.A[:, :2]
        gust.setflags(write=False)
        return gust

    @cached_property
    def gust_trim(self) -> np.ndarray:
        """(3, 2): the steady flight through a steady gust g = [u_g, alpha_g] at the trim's speed and flight path,
        as [delta alpha (= delta theta), delta throttle, delta elevator] = gust_trim @ g: what a controller that
        knows a gust (the burble) flies about. With delta V = 0, delta gamma = 0 and q = 0, the V, alpha and q
        rows of 0 = A x + B (u - u_trim) + B_g g leave three unknowns."""
        rows = [0, 1, 3]
        unknowns = np.column_stack((self.A[rows, 1] + self.A[rows, 2], self.B[rows, 0], self.B[rows, 1]))
        trim = np.linalg.solve(unknowns, -self.gust_input[rows])
        trim.setflags(write=False)
        return trim

    def euler_step_in_air(self, dt: float) -> np.ndarray:
        """[I + A dt, B dt, B_g dt]: `euler_step` with the gust [u_g, alpha_g] as two more inputs."""
        if dt not in self._euler_steps_in_air:
            step = np.hstack([self.euler_step(dt), self.gust_input * dt])
            step.setflags(write=False)
            self._euler_steps_in_air[dt] = step
        return self._euler_steps_in_air[dt]

    @cached_property
    def _euler_steps_in_air(self) -> dict[float, np.ndarray]:
        return {}


@record
class UavState:
    """Where the UAV is and how it flies: perturbation state and point-mass position."""

    perturbation: np.ndarray    # [delta V m/s, delta alpha rad, delta theta rad, q rad/s]
    x: float                    # m, horizontal position (the UAV flies toward -x)
    altitude: float             # m, height, positive up


def absolute_speed(model: UavModel, perturbation: np.ndarray) -> float:
    """True airspeed V = V_trim + delta V, m/s."""
    return model.trim.speed + float(perturbation[0])


def airspeed(model: UavModel, perturbation: np.ndarray, gust_u: float) -> float:
    """V relative to the air, m/s: the speed through the mean air less the gust along the path (u_g, positive a
    tailwind); in still air the absolute speed."""
    return absolute_speed(model, perturbation) - gust_u


def flight_path_angle(model: UavModel, perturbation: np.ndarray) -> float:
    """gamma = theta - alpha, rad, climbing positive."""
    return model.trim.flight_path_angle + float(perturbation[2]) - float(perturbation[1])


def velocity(model: UavModel, perturbation: np.ndarray) -> tuple[float, float]:
    """Point-mass kinematics (paper eqs. 4-5): (dx/dt, dh/dt) in m/s.

    The UAV flies toward -x, so dx/dt = -V cos(gamma); altitude is up-positive,
    so dh/dt = V sin(gamma) (the paper's sign is for a down-positive z).
    """
    speed = absolute_speed(model, perturbation)
    gamma = flight_path_angle(model, perturbation)
    return -speed * math.cos(gamma), speed * math.sin(gamma)


def step_uav_in_air(model: UavModel, state: UavState, inputs: np.ndarray, dt: float, gust_u: float, gust_w: float,
                    mean_wind: float) -> UavState:
    """`step_uav` in moving air. The state's V and alpha are the UAV's velocity relative to the mean air mass;
    the aerodynamic terms see it less the gust (u_g along the path, positive a tailwind; w_g positive down;
    alpha_g = w_g / V0). The position moves with that velocity plus the mean wind (m/s along +x): the inertial
    velocity, the air-relative one plus the gust and the mean wind.
    """
    x_dot, h_dot = velocity(model, state.perturbation)
    gust = (gust_u, gust_w / model.trim.speed)
    perturbation = model.euler_step_in_air(dt) @ np.concatenate((state.perturbation, inputs - model.trim.inputs, gust))
    return UavState(perturbation=perturbation, x=state.x + (x_dot + mean_wind) * dt,
                    altitude=state.altitude + h_dot * dt)


def step_uav(model: UavModel, state: UavState, inputs: np.ndarray, dt: float) -> UavState:
    """One forward-Euler step (paper's discretisation) with inputs already inside the limits."""
    x_dot, h_dot = velocity(model, state.perturbation)
    perturbation = model.euler_step(dt) @ np.concatenate((state.perturbation, inputs - model.trim.inputs))
    return UavState(perturbation=perturbation, x=state.x + x_dot * dt, altitude=state.altitude + h_dot * dt)
