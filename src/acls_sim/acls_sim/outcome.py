"""How a run ends: the touchdown instant found inside a step, and the run's result.

`RunResult` is the one form of a run's end, built by `run_result` for the
runner, the supervisor node, the sim (an aborted run) and read back from the
TouchdownResult message by the launcher and the report. `to_dict` is its
machine-readable form: a value that does not exist (the errors of a run that
never touched down) is None, which JSON writes as null, never NaN. Beside the
outcome (what the flight did) it carries the field's verdict on the landing
(`acls_sim.verdict`), the wire caught and the hook's clearance over the ramp.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

OUTCOMES = ("touchdown", "wave_off", "aborted")     # index = TouchdownResult.OUTCOME_* value
# A UAV that reaches the touchdown point's range more than this above or below the deck has not touched down:
# 15 m above, on the 3 deg glide slope it would meet the deck some 290 m further on, past any flight deck;
# 15 m below, it is into the hull (a carrier's flight deck stands about 20 m above the water, a frigate's
# some 6 m). A gross bound, for a run whose approach failed outright: the landing's own verdict (hook,
# ramp, wires) is the deck scoring's. No paper or sea run reaches it (LQTI's worst is about 6.4 m).
TOUCHDOWN_HEIGHT_BOUND = 15.0       # m


def no_landing(touchdown: Touchdown) -> str | None:
    """Why the UAV's pass over the touchdown point is no touchdown (too far above or below the deck), or None."""
    error = touchdown.vertical_error
    if abs(error) <= TOUCHDOWN_HEIGHT_BOUND:
        return None
    where = "above" if error > 0 else "below"
    return (f"no landing: reached the touchdown point {abs(error):.1f} m {where} the deck (a touchdown is within "
            f"{TOUCHDOWN_HEIGHT_BOUND:g} m of it)")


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
                     uav_before: tuple[float, ...], deck_before: tuple[float, ...],
                     uav_after: tuple[float, ...], deck_after: tuple[float, ...]) -> Touchdown | None:
    """Touchdown inside the step from (x, altitude) of the UAV and (x, height) of the deck before and after it.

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


@dataclass(frozen=True)
class RunResult:
    outcome: str                        # one of OUTCOMES
    reason: str
    controller: str                     # "lqti" or "lqti+mpc"
    time: float                         # s, the touchdown instant, else the end step's time
    step: int                           # the touchdown's step, else the last step given a command
    x: float | None                     # m; None without a pass over the deck
    vertical_error: float | None        # m
    horizontal_error: float | None      # m
    sink_rate_relative: float | None    # m/s
    mode_switch_time: float | None      # s; None if the final phase never started
    mode_switch_step: int | None
    verdict: str = "no_landing"         # acls_sim.verdict.VERDICTS
    wire: int = 0                       # the wire caught (a trap), else 0
    ramp_clearance: float | None = None     # m, hook above the ramp as the UAV passed it; None: never passed
    x_on_deck: float | None = None      # m forward of the aim point where the hook met the deck; None: never

    @property
    def landed(self) -> bool:
        return self.outcome == "touchdown"

    def to_dict(self) -> dict:
        return asdict(self)


def run_result(outcome: str, reason: str, controller: str, touchdown: Touchdown | None, switch_step: int | None,
               time_step: float, step: int, verdict: str = "no_landing", wire: int = 0,
               ramp_clearance: float | None = None, x_on_deck: float | None = None) -> RunResult:
    """The run's result; `step` is the last step given a command (used when there is no touchdown)."""
    if outcome not in OUTCOMES:
        raise ValueError(f"outcome {outcome!r}: one of {', '.join(OUTCOMES)}")
    t = touchdown
    return RunResult(
        outcome=outcome, reason=reason, controller=controller,
        time=t.time if t else step * time_step, step=t.step if t else step,
        x=t.x if t else None, vertical_error=t.vertical_error if t else None,
        horizontal_error=t.horizontal_error if t else None, sink_rate_relative=t.sink_rate_relative if t else None,
        mode_switch_time=None if switch_step is None else switch_step * time_step, mode_switch_step=switch_step,
        verdict=verdict, wire=wire, ramp_clearance=_present(ramp_clearance), x_on_deck=_present(x_on_deck))


def _present(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def result_from_message(msg) -> RunResult:
    """A RunResult from a TouchdownResult message (rclpy's or a decoded one from a recording)."""
    has_switch = math.isfinite(msg.mode_switch_time)
    return RunResult(
        outcome=msg.outcome_name, reason=msg.reason, controller=msg.controller, time=float(msg.time),
        step=int(msg.step), x=_present(msg.x), vertical_error=_present(msg.vertical_error),
        horizontal_error=_present(msg.horizontal_error), sink_rate_relative=_present(msg.sink_rate_relative),
        mode_switch_time=_present(msg.mode_switch_time),
        mode_switch_step=int(msg.mode_switch_step) if has_switch else None,
        # a recording made before the verdict was sent has none of its fields
        verdict=getattr(msg, "verdict", "") or "no_landing", wire=int(getattr(msg, "wire", 0)),
        ramp_clearance=_present(getattr(msg, "ramp_clearance", None)),
        x_on_deck=_present(getattr(msg, "x_on_deck", None)))
