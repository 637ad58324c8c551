"""The field's automatic carrier landing controller (ACLS Mode I style), a baseline to compare LQTI and MPC with.

Owns the baseline's settings (`ACLS_SETTINGS`, `AclsConfig`) and its control law (`AclsController`), in
the structure the landing systems in service use (US Navy ACLS with the approach power compensator
engaged: NAVEDTRA 14030, Aviation Electronics Technician 1, ch. 9; the F/A-18A's design in Urnes and
Hess, J. Guidance 8(3), 1985, 289-295):

- ship side, every `command_period` (10 Hz) and reaching the aircraft `link_delay` later (radar,
  computer and data link), held in between: a glide-path PI on the height error to the inertially
  stabilised glide path gives the altitude-rate command about the glide path's own sink rate,
  hdot_c = -V_c tan(gamma_R) + K_h e + K_hi integral(e), its correction limited to `sink_rate_limit`;
- deck motion compensation (DMC) from `dmc_start_time_to_go` (12.5 s) to go: the measured motion of the
  touchdown point passed through a lead filter, the inverse of the closed height loop over the
  ship-motion band, is added to the height error with a weight ramped from 0 to 1 over `dmc_fade_time`,
  so that the reference takes no step. There is no predictor: the lead is all the anticipation;
- optionally the vertical command frozen from `freeze_time_to_go` (1.5 s) to go;
- aircraft side, every step: the flight-path loop (PI, the path command also fed forward one to one:
  with the APC holding angle of attack, pitch and path move together) commands the pitch attitude, and
  the pitch loop with rate damping moves the elevator;
- the approach power compensator (throttle holds the trim angle of attack with a PI, plus a washed-out
  elevator cross-feed T_w s / (T_w s + 1) that anticipates the speed change an elevator command causes:
  the F-14A autothrottle's structure, NASA TM-81833, Fig. 38), rate limited.

Filters are discretised exactly (zero-order hold): the DMC filter with scipy's cont2discrete at the
ship side's period, the washout's lag with its exponential at the step. The gains were tuned on the
linear model; `acls_baseline_tuning` says how and computes the closed-loop figures. Wave-off and
stale-data rules are the supervisor's, as for the other controllers.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy.signal import cont2discrete

from acls_graph.spec import DEFAULT, Setting, check_section, section
from acls_sim.uav import UavModel, UavState, absolute_speed, flight_path_angle, velocity

from .guidance import Guidance

ACLS_SETTINGS = (
    # ship side: glide path and altitude rate
    Setting("glide_path_gain", float, 0.45, 0.0, 5.0, unit="1/s", doc="K_h: altitude rate per m of height error"),
    Setting("glide_path_integral_gain", float, 0.03, 0.0, 1.0, unit="1/s^2", doc="K_hi, on the height error's "
                                                                                   "integral"),
    Setting("sink_rate_limit", float, 3.0, 0.1, 20.0, unit="m/s",
            doc="largest altitude-rate correction about the glide path's sink rate"),
    Setting("glide_path_capture_band", float, 2.0, 0.0, 100.0, unit="m",
            doc="the height error's integral runs only within this of the glide path (no wind-up in the capture)"),
    Setting("vertical_acceleration_limit", float, 2.5, 0.1, 20.0, unit="m/s^2",
            doc="largest change rate of the altitude-rate command (which starts from the UAV's own climb rate)"),
    Setting("command_period", float, 0.1, 0.001, 1.0, unit="s", doc="ship-side update, held in between (10 Hz)"),
    Setting("link_delay", float, 0.2, 0.0, 2.0, unit="s",
            doc="radar, computer and data link delay from the measurement to the aircraft"),
    # aircraft side: flight path and pitch attitude
    Setting("path_gain", float, 4.0, 0.0, 20.0, unit="rad/rad", doc="K_g: pitch command per rad of path error"),
    Setting("path_integral_gain", float, 1.0, 0.0, 10.0, unit="1/s", doc="K_gi, on the path error's integral"),
    Setting("pitch_command_limit_deg", float, 10.0, 0.5, 30.0, unit="deg",
            doc="largest pitch command away from the trim pitch"),
    Setting("pitch_gain", float, 4.0, 0.0, 50.0, unit="rad/rad", doc="K_theta: elevator per rad of pitch error"),
    Setting("pitch_rate_gain", float, 1.5, 0.0, 20.0, unit="s", doc="K_q: elevator per rad/s of pitch rate"),
    # approach power compensator
    Setting("apc_alpha_gain", float, 4.44, -100.0, 100.0, unit="1/rad", doc="throttle per rad of angle of attack "
                                                                            "above the trim"),
    Setting("apc_alpha_integral_gain", float, 0.317, -100.0, 100.0, unit="1/(rad s)", doc="on its integral"),
    Setting("apc_cross_feed_gain", float, -0.644, -20.0, 20.0, unit="1/rad",
            doc="throttle per rad of washed-out elevator (negative: this airframe's elevator adds speed)"),
    Setting("apc_washout_time", float, 10.0, 0.1, 100.0, unit="s", doc="T_w of the cross-feed's washout"),
    Setting("throttle_rate_limit", float, 0.2, 0.01, 10.0, unit="1/s", doc="throttle fraction per s"),
    # deck motion compensation and freeze
    Setting("dmc_enabled", bool, True, doc="add deck motion compensation near the deck"),
    Setting("dmc_start_time_to_go", float, 12.5, 0.0, 60.0, unit="s", doc="DMC fades in from this time to go"),
    Setting("dmc_fade_time", float, 2.5, 0.0, 10.0, unit="s", doc="ramp of the DMC's weight from 0 to 1"),
    Setting("dmc_natural_frequency", float, 0.647, 0.05, 10.0, unit="rad/s", doc="w_n of the DMC filter"),
    Setting("dmc_damping", float, 0.421, 0.01, 5.0, doc="z of the DMC filter"),
    Setting("dmc_roll_off", float, 0.3, 0.01, 5.0, unit="s", doc="tau_f of the DMC filter's double roll-off"),
    Setting("freeze_enabled", bool, False, doc="freeze the altitude-rate command near the deck"),
    Setting("freeze_time_to_go", float, 1.5, 0.0, 10.0, unit="s", doc="the command is frozen from this time to go"),
    # an option the field's systems do not have, for the comparison in the airwake
    Setting("burble_feed_forward", bool, False,
            doc="fly the aircraft side about the trim that holds speed and path in the steady burble at the UAV's "
                "range (MIL-F-8785C 3.7.4.2, from the measured wind over deck; nothing without air.burble on)"),
)


# Typed here for readers and type checkers; the defaults (`= DEFAULT`), ranges and units are in the table above,
# checked against these fields when the module is imported.
@section(ACLS_SETTINGS)
class AclsConfig:
    """The ACLS baseline's gains, times and switches."""

    glide_path_gain: float = DEFAULT
    glide_path_integral_gain: float = DEFAULT
    sink_rate_limit: float = DEFAULT
    glide_path_capture_band: float = DEFAULT
    vertical_acceleration_limit: float = DEFAULT
    command_period: float = DEFAULT
    link_delay: float = DEFAULT
    path_gain: float = DEFAULT
    path_integral_gain: float = DEFAULT
    pitch_command_limit_deg: float = DEFAULT
    pitch_gain: float = DEFAULT
    pitch_rate_gain: float = DEFAULT
    apc_alpha_gain: float = DEFAULT
    apc_alpha_integral_gain: float = DEFAULT
    apc_cross_feed_gain: float = DEFAULT
    apc_washout_time: float = DEFAULT
    throttle_rate_limit: float = DEFAULT
    dmc_enabled: bool = DEFAULT
    dmc_start_time_to_go: float = DEFAULT
    dmc_fade_time: float = DEFAULT
    dmc_natural_frequency: float = DEFAULT
    dmc_damping: float = DEFAULT
    dmc_roll_off: float = DEFAULT
    freeze_enabled: bool = DEFAULT
    freeze_time_to_go: float = DEFAULT
    burble_feed_forward: bool = DEFAULT

    @property
    def pitch_command_limit(self) -> float:
        """rad."""
        return math.radians(self.pitch_command_limit_deg)


def acls_config(values: Mapping[str, Any] | None = None, prefix: str = "") -> AclsConfig:
    """An AclsConfig from a mapping of settings (defaults for those left out); SpecError names a bad one."""
    return AclsConfig(**check_section(ACLS_SETTINGS, values, prefix))


def dmc_filter(config: AclsConfig, period: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) at `period`, exact for held inputs, of G_DMC = (s^2/w_n^2 + 2 z s/w_n + 1) / (tau_f s + 1)^2
    realised on the two measurements [height z, rate zdot]: G z = (z + (2 z/w_n) zdot + s zdot / w_n^2) /
    (tau_f s + 1)^2. The same filter as on z alone, but the height's noise is only low-passed and the rate's
    is never differentiated."""
    w_n, zeta, tau = config.dmc_natural_frequency, config.dmc_damping, config.dmc_roll_off
    # states [y, ydot] of the double lag y = u / (tau s + 1)^2, and the output y + ydot_part
    A = np.array([[0.0, 1.0], [-1.0 / tau ** 2, -2.0 / tau]])
    B = np.array([[0.0, 0.0], [1.0 / tau ** 2, 2.0 * zeta / (w_n * tau ** 2)]])
    # s zdot / (w_n^2 (tau s + 1)^2) is ydot of the lag driven by zdot / w_n^2: added through C on both inputs
    B_rate = np.array([[0.0], [1.0 / (w_n ** 2 * tau ** 2)]])
    A_full = np.block([[A, np.zeros((2, 2))], [np.zeros((2, 2)), A]])
    B_full = np.vstack([B, np.hstack([np.zeros((2, 1)), B_rate])])
    C_full = np.array([[1.0, 0.0, 0.0, 1.0]])
    D_full = np.zeros((1, 2))
    Ad, Bd, Cd, Dd, _ = cont2discrete((A_full, B_full, C_full, D_full), period, method="zoh")
    return Ad, Bd, Cd, Dd


class AclsController:
    """The ACLS baseline's law and state; one `command` call per control step of `dt`.

    Reads, each step, only what the node graph publishes anyway: the UAV state (its perturbation about
    the trim: speed, angle of attack, pitch attitude and rate), the glide-slope guidance (deviation d,
    horizontal range, height above the reference deck, time to go, glide-slope angle) and the deck's heave
    and heave rate at the touchdown point now, as the host knows them (`controllers.AclsCore`: on a
    predicted deck the deck predictor's estimate of the present, its newest measurements filtered and carried
    across their latency, never a look ahead; on an oracle deck the true deck), at the step's sim time. The guidance's
    glide slope is taken to be the inertially stabilised one (scenario glide_slope_reference
    'stabilised'): the DMC's input is the measured heave minus the height the guidance anchored the
    glide slope at, so that against a heaving glide slope it adds nothing.
    Returns the absolute [throttle, elevator] inside the model's input limits; `status` says what it flies.
    """

    def __init__(self, model: UavModel, config: AclsConfig, dt: float):
        self.model, self.config, self.dt = model, config, dt
        c = config
        self.hold_steps = max(1, round(c.command_period / dt))
        self.delay_steps = round(c.link_delay / dt)
        self.period = self.hold_steps * dt
        self._dmc = dmc_filter(c, self.period)
        self._dmc_state: np.ndarray | None = None      # set at the first sample, in steady state
        self._anchor: float | None = None               # m, the height the glide slope was anchored at, last sample
        self._washout_decay = math.exp(-dt / c.apc_washout_time)
        self._height_integral = 0.0
        self._path_integral = 0.0
        self._alpha_integral = 0.0
        self._washout_lag = 0.0                         # lag of the elevator perturbation, rad
        self._link: deque[tuple[int, float]] = deque()  # (step it reaches the aircraft, altitude-rate command)
        self._sent: float | None = None                 # m/s, the last altitude-rate command sent
        self._rate_command: float | None = None         # m/s, the one the aircraft flies now
        self._frozen = False
        self._throttle = model.trim.throttle
        self.dmc_weight = 0.0
        self.status = "approach"

    @property
    def rate_command(self) -> float | None:
        """m/s, the altitude-rate command the aircraft flies now (None before the first step)."""
        return self._rate_command

    def command(self, time: float, uav: UavState, guidance: Guidance, deck_heave: float,
                deck_heave_rate: float, gust: np.ndarray | None = None) -> np.ndarray:
        """Absolute [throttle, elevator] inside the input limits for this step; advances the state by dt. With a
        known steady `gust` [u_g, alpha_g] (the burble at the UAV), the aircraft side flies about the trim that
        holds speed and path in it (`UavModel.gust_trim`: pitch and angle of attack, throttle and elevator)."""
        k = round(time / self.dt)      # the hold's grid and the link's delay on sim time, whatever calls were missed
        if k % self.hold_steps == 0 and not self._frozen:
            self._sent = self._ship_side(uav, guidance, deck_heave, deck_heave_rate)
            self._link.append((k + self.delay_steps, self._sent))
        while self._link and self._link[0][0] <= k:
            self._rate_command = self._link.popleft()[1]
        if self._rate_command is None:                  # before the first command arrives: hold the first one
            self._rate_command = self._link[0][1]
        return self._aircraft_side(uav, self._rate_command, gust)

    def _ship_side(self, uav: UavState, guidance: Guidance, deck_heave: float, deck_heave_rate: float) -> float:
        """The altitude-rate command from this sample (m/s)."""
        c = self.config
        time_to_go = guidance.time_to_go
        if c.freeze_enabled and time_to_go <= c.freeze_time_to_go and self._sent is not None:
            self._frozen = True             # the last command sent is the one flown to the deck
            self.status = "vertical command frozen"
            return self._sent
        # the deck's motion about the height the glide slope is anchored at (and that height's rate, by
        # difference: the stabilised anchor, the deck's slowly varying mean, hardly moves)
        anchor = uav.altitude - guidance.height_above_deck
        anchor_rate = 0.0 if self._anchor is None else (anchor - self._anchor) / self.period
        self._anchor = anchor
        deck_motion = np.array((deck_heave - anchor, deck_heave_rate - anchor_rate))
        Ad, Bd, Cd, Dd = self._dmc
        if self._dmc_state is None:                     # filter started in steady state on the first sample
            self._dmc_state = np.linalg.solve(np.eye(len(Ad)) - Ad, Bd @ deck_motion)
        compensation = float((Cd @ self._dmc_state + Dd @ deck_motion)[0])
        self._dmc_state = Ad @ self._dmc_state + Bd @ deck_motion
        if c.dmc_enabled and time_to_go <= c.dmc_start_time_to_go:
            ramp = (c.dmc_start_time_to_go - time_to_go) / c.dmc_fade_time if c.dmc_fade_time > 0.0 else 1.0
            self.dmc_weight = min(1.0, ramp)
            self.status = f"deck motion compensation {self.dmc_weight:.0%}"
        # d = cos(gamma_R) (h_ref - h) exactly, for a glide slope through the anchored deck point
        height_error = guidance.deviation / math.cos(guidance.glide_slope_angle) + self.dmc_weight * compensation
        closing = guidance.horizontal_range / time_to_go if math.isfinite(time_to_go) and time_to_go > 0 else 0.0
        nominal = -closing * math.tan(guidance.glide_slope_angle)
        correction = c.glide_path_gain * height_error + c.glide_path_integral_gain * self._height_integral
        held = min(max(correction, -c.sink_rate_limit), c.sink_rate_limit)
        winding = held != correction and (correction > held) == (height_error > 0.0)
        if abs(height_error) <= c.glide_path_capture_band and not winding:
            self._height_integral += height_error * self.period
        previous = self._sent if self._sent is not None else velocity(self.model, uav.perturbation)[1]
        change = c.vertical_acceleration_limit * self.period
        return min(max(nominal + held, previous - change), previous + change)

    def _aircraft_side(self, uav: UavState, rate_command: float, gust: np.ndarray | None) -> np.ndarray:
        c, model, dt = self.config, self.model, self.dt
        trim, limits = model.trim, model.limits
        perturbation = uav.perturbation
        trim_throttle, trim_elevator = trim.throttle, trim.elevator
        if gust is not None:        # the loops about the gust's trim: its alpha (= its theta), throttle, elevator
            shift = model.gust_trim @ gust
            perturbation = perturbation - np.array((0.0, shift[0], shift[0], 0.0))
            trim_throttle, trim_elevator = trim_throttle + float(shift[1]), trim_elevator + float(shift[2])
        speed = absolute_speed(model, perturbation)
        path_command = math.asin(min(max(rate_command / speed, -1.0), 1.0))
        path_error = path_command - flight_path_angle(model, perturbation)
        pitch_offset = (path_command - trim.flight_path_angle) + c.path_gain * path_error \
            + c.path_integral_gain * self._path_integral
        pitch_held = min(max(pitch_offset, -c.pitch_command_limit), c.pitch_command_limit)
        elevator = trim_elevator + c.pitch_gain * (pitch_held - float(perturbation[2])) \
            - c.pitch_rate_gain * float(perturbation[3])
        elevator_held = min(max(elevator, limits.elevator_min), limits.elevator_max)
        # the path integral stops while the pitch command or the elevator is held in the direction it pushes
        pushing = (pitch_held != pitch_offset and (pitch_offset > pitch_held) == (path_error > 0.0)) or (
            elevator_held != elevator and (elevator > elevator_held) == (path_error > 0.0))
        if not pushing:
            self._path_integral += path_error * dt
        elevator_offset = elevator_held - trim_elevator
        alpha_error = float(perturbation[1])
        throttle = trim_throttle + c.apc_alpha_gain * alpha_error + c.apc_alpha_integral_gain * self._alpha_integral \
            + c.apc_cross_feed_gain * (elevator_offset - self._washout_lag)
        step = c.throttle_rate_limit * dt
        throttle_held = min(max(throttle, self._throttle - step, limits.throttle_min),
                            self._throttle + step, limits.throttle_max)
        rising = c.apc_alpha_integral_gain * alpha_error > 0.0          # the integral's push on the throttle
        if throttle_held == throttle or (throttle > throttle_held) != rising:
            self._alpha_integral += alpha_error * dt
        # the washout's lag, exact for the elevator held over the step
        self._washout_lag = elevator_offset + (self._washout_lag - elevator_offset) * self._washout_decay
        self._throttle = throttle_held
        return np.array((throttle_held, elevator_held))
