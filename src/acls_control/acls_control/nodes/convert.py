"""Controller-side messages (deck prediction, guidance, commands, MPC diagnostics, supervisor status) from the
cores' values, and back (the supervisor's answers: `acls_control.step_answers`)."""
from __future__ import annotations

import math

import numpy as np
from acls_msgs.msg import (
    ControlCommand,
    ControllerStatus,
    DeckPrediction,
    GlideSlopeGuidance,
    MpcDiagnostics,
    SupervisorStatus,
)

from acls_control.deck_forecast import DeckForecast
from acls_control.deck_knowledge import DeckEstimate
from acls_control.guidance import Guidance
from acls_control.mpc import MpcResult
from acls_control.step_answers import DiagnosticsAnswer, PredictionAnswer, UavAnswer
from acls_control.supervisor import Decision
from acls_sim.nodes.convert import uav_from_msg


def guidance_msg(header, step: int, g: Guidance) -> GlideSlopeGuidance:
    msg = GlideSlopeGuidance(header=header, step=step)
    msg.deviation, msg.range, msg.line_of_sight_angle = g.deviation, g.range, g.line_of_sight_angle
    msg.horizontal_range, msg.height_above_deck = g.horizontal_range, g.height_above_deck
    msg.time_to_go, msg.glide_slope_angle = g.time_to_go, g.glide_slope_angle
    return msg


def guidance_from_msg(msg: GlideSlopeGuidance) -> Guidance:
    return Guidance(msg.deviation, msg.range, msg.line_of_sight_angle, msg.horizontal_range, msg.height_above_deck,
                    msg.time_to_go, msg.glide_slope_angle)


def command_msg(header, step: int, command: np.ndarray, controller: str) -> ControlCommand:
    return ControlCommand(header=header, step=step, state_stamp=header.stamp, throttle=float(command[0]),
                          elevator=float(command[1]), controller=controller)


def command_from_msg(msg: ControlCommand) -> np.ndarray:
    return np.array([msg.throttle, msg.elevator])


def controller_status_msg(header, step: int, solved: bool, status_text: str) -> ControllerStatus:
    return ControllerStatus(header=header, step=step, solved=solved, status_text=status_text)


def diagnostics_msg(header, step: int, r: MpcResult) -> MpcDiagnostics:
    msg = MpcDiagnostics(header=header, step=step, solver_status=r.status, solver_status_text=r.status_text,
                         solved=r.command is not None, iterations=r.iterations, solve_time=r.solve_time,
                         step_time=r.step_time, cost=r.cost, horizon=r.horizon,
                         touchdown_in_horizon=r.touchdown_in_horizon)
    ramp = r.ramp
    msg.ramp_guard_active = ramp is not None and ramp.active
    msg.ramp_crossing_time, msg.ramp_clearance_demanded, msg.ramp_clearance_planned, msg.ramp_slack = (
        (math.nan,) * 4 if ramp is None else (ramp.crossing_time, ramp.demanded, ramp.predicted_clearance, ramp.slack))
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


def uav_answer(msg) -> UavAnswer:
    """The UAV state as the supervisor waits for it, tagged with its header (the supervisor's answers carry it)."""
    return UavAnswer(uav_from_msg(msg), msg.header)


def deck_answer(msg) -> tuple[float, float, float]:
    return msg.x, msg.heave, msg.pitch


def diagnostics_answer(msg: MpcDiagnostics) -> DiagnosticsAnswer:
    return DiagnosticsAnswer(msg.solved, msg.solver_status_text,
                             msg.ramp_clearance_planned if msg.ramp_guard_active else math.nan)


def controller_status_answer(msg: ControllerStatus) -> DiagnosticsAnswer:
    return DiagnosticsAnswer(msg.solved, msg.status_text)


# a kind's status, by its topic's type, as the supervisor reads it
STATUS_ANSWERS = {"acls_msgs/msg/MpcDiagnostics": diagnostics_answer,
                  "acls_msgs/msg/ControllerStatus": controller_status_answer}


def prediction_answer(msg: DeckPrediction) -> PredictionAnswer:
    return PredictionAnswer(msg.converged, msg.status)


def status_msg(header, step: int, decision: Decision, time_to_go: float) -> SupervisorStatus:
    return SupervisorStatus(header=header, step=step, mode=int(decision.mode), mode_name=decision.mode.label,
                            time_to_go=time_to_go, active_controller=decision.controller, reason=decision.reason,
                            transition_step=decision.transition_step, fallback_count=decision.fallback_count)


def prediction_msg(header, step: int, estimate: DeckEstimate, rejected: int) -> DeckPrediction:
    f = estimate.forecast
    return DeckPrediction(header=header, step=step, x=float(estimate.x), ship_speed=float(estimate.ship_speed),
                          converged=estimate.converged, status=estimate.status or "converged",
                          rejected_samples=rejected, mean_height=float(estimate.mean_height), time=f.time.tolist(),
                          height=f.height.tolist(), vertical_rate=f.rate.tolist(), height_std=f.std.tolist())


def estimate_from_msg(msg: DeckPrediction) -> DeckEstimate:
    forecast = DeckForecast(np.array(msg.time), np.array(msg.height), np.array(msg.vertical_rate),
                            np.array(msg.height_std), msg.converged)
    return DeckEstimate(msg.x, msg.ship_speed, forecast, msg.mean_height, msg.converged,
                        "" if msg.converged else msg.status)
