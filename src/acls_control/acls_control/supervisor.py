"""Supervisor logic: which controller flies, when the final phase starts, and when the UAV touches down.

The LQTI flies the approach; once the time to go is at or below the switch
value the final phase starts and the MPC flies to the deck (for the
"lqti+mpc" controller; "lqti" keeps the LQTI to the end). An MPC step that is
not solved is flown by the LQTI for that step. Touchdown is the instant the
UAV reaches the touchdown point's x, found inside the step by interpolation.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np


class Mode(enum.IntEnum):
    APPROACH = 0
    FINAL = 1
    WAVE_OFF = 2
    TOUCHDOWN = 3

    @property
    def label(self) -> str:
        return self.name.lower()


@dataclass(frozen=True)
class SupervisorConfig:
    controller: str = "lqti+mpc"           # "lqti" or "lqti+mpc"
    final_phase_time_to_go: float = 6.0    # s

    @property
    def uses_mpc(self) -> bool:
        return self.controller == "lqti+mpc"


@dataclass(frozen=True)
class Decision:
    mode: Mode
    command: np.ndarray        # absolute [throttle, elevator]
    controller: str            # who produced the command
    reason: str                # why the last transition happened
    transition_step: int       # step of the last transition
    fallback_count: int        # steps so far in which an unsolved MPC step was flown by LQTI


def in_final_phase(time_to_go: float, config: SupervisorConfig) -> bool:
    """The final phase starts at t_go <= the switch value (shared by the supervisor and the MPC)."""
    return time_to_go <= config.final_phase_time_to_go


class Supervisor:
    """Mode machine over the control steps; `decide` once per step."""

    def __init__(self, config: SupervisorConfig = SupervisorConfig()):
        self.config = config
        self.mode = Mode.APPROACH
        self.reason = "start of the approach"
        self.transition_step = 0
        self.fallback_count = 0

    def decide(self, step: int, time_to_go: float, lqti_command: np.ndarray,
               mpc_command: np.ndarray | None) -> Decision:
        """The command for this step from the controllers' commands (mpc_command None: not solved or not run)."""
        if self.mode is Mode.APPROACH and in_final_phase(time_to_go, self.config):
            self._transition(Mode.FINAL, step, f"time to go {time_to_go:.3f} s <= "
                                               f"{self.config.final_phase_time_to_go:g} s")
        command, controller = lqti_command, "lqti"
        if self.mode is Mode.FINAL and self.config.uses_mpc:
            if mpc_command is not None:
                command, controller = mpc_command, "mpc"
            else:
                self.fallback_count += 1
        return Decision(self.mode, command, controller, self.reason, self.transition_step, self.fallback_count)

    def touchdown(self, step: int) -> None:
        self._transition(Mode.TOUCHDOWN, step, "UAV reached the touchdown point")

    def _transition(self, mode: Mode, step: int, reason: str) -> None:
        self.mode, self.reason, self.transition_step = mode, reason, step


@dataclass(frozen=True)
class Touchdown:
    """The touchdown instant and the errors there."""

    time: float                 # s
    step: int                   # touchdown lies between this step and the next
    x: float                    # m, world x
    vertical_error: float       # m, UAV height minus deck height (positive above)
    horizontal_error: float     # m, 0 by construction (the instant the UAV reaches the point's x)
    sink_rate_relative: float   # m/s, descent rate relative to the deck, positive down


def detect_touchdown(step: int, dt: float,
                     uav_before: tuple[float, float], deck_before: tuple[float, float],
                     uav_after: tuple[float, float], deck_after: tuple[float, float]) -> Touchdown | None:
    """Touchdown inside the step from (x, altitude) of the UAV and (x, heave) of the deck before and after it.

    Within a forward-Euler step every position moves linearly, so the crossing
    of the touchdown point's x and the heights there are found exactly by
    linear interpolation.
    """
    range_before = uav_before[0] - deck_before[0]
    range_after = uav_after[0] - deck_after[0]
    if range_before <= 0.0 or range_after > 0.0:
        return None
    fraction = range_before / (range_before - range_after)
    altitude = uav_before[1] + fraction * (uav_after[1] - uav_before[1])
    heave = deck_before[1] + fraction * (deck_after[1] - deck_before[1])
    uav_x = uav_before[0] + fraction * (uav_after[0] - uav_before[0])
    relative_climb = ((uav_after[1] - uav_before[1]) - (deck_after[1] - deck_before[1])) / dt
    return Touchdown(
        time=(step + fraction) * dt,
        step=step,
        x=uav_x,
        vertical_error=altitude - heave,
        horizontal_error=uav_x - (deck_before[0] + fraction * (deck_after[0] - deck_before[0])),
        sink_rate_relative=-relative_climb,
    )
