"""Controller-side messages (guidance, commands, MPC diagnostics, supervisor status, result) from the cores' values."""
from __future__ import annotations

import math

import numpy as np
from acls_msgs.msg import ControlCommand, GlideSlopeGuidance, MpcDiagnostics, SupervisorStatus, TouchdownResult

from acls_control.guidance import Guidance
from acls_control.mpc import MpcResult
from acls_control.supervisor import Decision, Touchdown


def guidance_msg(header, step: int, g: Guidance) -> GlideSlopeGuidance:
    msg = GlideSlopeGuidance(header=header, step=step)
    msg.deviation, msg.range, msg.line_of_sight_angle = g.deviation, g.range, g.line_of_sight_angle
    msg.horizontal_range, msg.height_above_deck = g.horizontal_range, g.height_above_deck
    msg.time_to_go, msg.glide_slope_angle = g.time_to_go, g.glide_slope_angle
    return msg


def command_msg(header, step: int, command: np.ndarray, controller: str) -> ControlCommand:
    return ControlCommand(header=header, step=step, state_stamp=header.stamp, throttle=float(command[0]),
                          elevator=float(command[1]), controller=controller)


def command_from_msg(msg: ControlCommand) -> np.ndarray:
    return np.array([msg.throttle, msg.elevator])


def diagnostics_msg(header, step: int, r: MpcResult) -> MpcDiagnostics:
    msg = MpcDiagnostics(header=header, step=step, solver_status=r.status, solver_status_text=r.status_text,
                         solved=r.command is not None, iterations=r.iterations, solve_time=r.solve_time,
                         step_time=r.step_time, cost=r.cost, horizon=r.horizon,
                         touchdown_in_horizon=r.touchdown_in_horizon)
    p = r.prediction
    if p is not None:
        msg.prediction_time = p.time.tolist()
        msg.predicted_altitude = p.altitude.tolist()
        msg.predicted_horizontal_range = p.horizontal_range.tolist()
        msg.predicted_deck_heave = p.deck_heave.tolist()
        msg.predicted_deviation = p.deviation.tolist()
        msg.planned_throttle = p.throttle.tolist()
        msg.planned_elevator = p.elevator.tolist()
    return msg


def status_msg(header, step: int, decision: Decision, time_to_go: float) -> SupervisorStatus:
    return SupervisorStatus(header=header, step=step, mode=int(decision.mode), mode_name=decision.mode.label,
                            time_to_go=time_to_go, active_controller=decision.controller, reason=decision.reason,
                            transition_step=decision.transition_step, fallback_count=decision.fallback_count)


OUTCOMES = {"touchdown": TouchdownResult.OUTCOME_TOUCHDOWN, "wave_off": TouchdownResult.OUTCOME_WAVE_OFF,
            "aborted": TouchdownResult.OUTCOME_ABORTED}


def result_msg(header, outcome: str, reason: str, controller: str, touchdown: Touchdown | None,
               switch_step: int | None, time_step: float, step: int) -> TouchdownResult:
    msg = TouchdownResult(header=header, outcome=OUTCOMES[outcome], outcome_name=outcome, reason=reason,
                          controller=controller, step=step)
    nan = math.nan
    if touchdown is not None:
        msg.time, msg.step, msg.x = touchdown.time, touchdown.step, touchdown.x
        msg.vertical_error, msg.horizontal_error = touchdown.vertical_error, touchdown.horizontal_error
        msg.sink_rate_relative = touchdown.sink_rate_relative
    else:
        msg.time, msg.x = step * time_step, nan
        msg.vertical_error = msg.horizontal_error = msg.sink_rate_relative = nan
    msg.mode_switch_time = nan if switch_step is None else switch_step * time_step
    msg.mode_switch_step = 0 if switch_step is None else switch_step
    return msg
