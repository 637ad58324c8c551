"""Plant states, the scenario and the run's result to and from their messages: the only place that maps fields.

(`acls_sim.outcome.result_from_message` reads a result back; it is ROS-free so that recordings decode without ROS.)
"""
from __future__ import annotations

import math

import numpy as np
import yaml
from acls_msgs.msg import AirState, DeckMeasurement, TouchdownResult
from acls_msgs.msg import DeckState as DeckStateMsg
from acls_msgs.msg import UavState as UavStateMsg
from std_msgs.msg import Header, String

from acls_graph.loader import LoadError, parse_yaml
from acls_graph.node.domain import WORLD
from acls_graph.topics import SCENARIO
from acls_sim.air import COMPONENTS, Gust
from acls_sim.deck import Carrier, DeckState
from acls_sim.outcome import OUTCOMES, RunResult
from acls_sim.scenario import Scenario, ScenarioError, scenario_from_dict
from acls_sim.sea_deck import DeckSample
from acls_sim.uav import UavModel, UavState, absolute_speed, flight_path_angle


def uav_state_msg(step: int, stamp, model: UavModel, uav: UavState, applied: np.ndarray,
                  frame: str = WORLD) -> UavStateMsg:
    p = uav.perturbation
    msg = UavStateMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.step = step
    msg.delta_speed, msg.delta_alpha, msg.delta_theta, msg.pitch_rate = (float(v) for v in p)
    msg.speed = absolute_speed(model, p)
    msg.alpha = model.trim.alpha + float(p[1])
    msg.theta = model.trim.theta + float(p[2])
    msg.flight_path_angle = flight_path_angle(model, p)
    msg.x = float(uav.x)
    msg.altitude = float(uav.altitude)
    msg.throttle, msg.elevator = float(applied[0]), float(applied[1])
    return msg


def air_state_msg(step: int, stamp, wind_over_deck: float, mean_wind: float, gust: Gust,
                  frame: str = WORLD) -> AirState:
    msg = AirState(step=step, wind_over_deck=float(wind_over_deck), mean_wind=float(mean_wind),
                   range=float(gust.range), u=float(gust.u), w=float(gust.w))
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    for name, u, w in zip(COMPONENTS, gust.u_parts, gust.w_parts, strict=True):
        setattr(msg, f"u_{name}", float(u))
        setattr(msg, f"w_{name}", float(w))
    return msg


def uav_from_msg(msg: UavStateMsg) -> UavState:
    return UavState(perturbation=np.array([msg.delta_speed, msg.delta_alpha, msg.delta_theta, msg.pitch_rate]),
                    x=msg.x, altitude=msg.altitude)


def applied_from_msg(msg: UavStateMsg) -> np.ndarray:
    return np.array([msg.throttle, msg.elevator])


def deck_state_msg(step: int, stamp, carrier: Carrier, deck: DeckState, frame: str = WORLD) -> DeckStateMsg:
    msg = DeckStateMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.step = step
    msg.x = float(deck.x)
    msg.heave = float(deck.heave_state[0])
    msg.heave_state_w = float(deck.heave_state[1])
    msg.heave_rate = carrier.heave_rate(deck)
    msg.ship_speed = float(carrier.ship_speed)
    msg.heave_input = float(carrier.heave_input)
    msg.pitch = float(deck.pitch)
    return msg


def deck_from_msg(msg: DeckStateMsg) -> DeckState:
    return DeckState(x=msg.x, heave_state=np.array([msg.heave, msg.heave_state_w]), pitch=msg.pitch)


def deck_measurement_msg(step: int, stamp, deck: DeckState, ship_speed: float, samples,
                         frame: str = WORLD) -> DeckMeasurement:
    """The measured deck samples (acls_sim.sea_deck.DeckSample) that arrived during a step."""
    return DeckMeasurement(
        header=Header(stamp=stamp, frame_id=frame), step=step, x=float(deck.x), ship_speed=float(ship_speed),
        sample_time=[s.time for s in samples], height=[s.height for s in samples],
        vertical_rate=[s.rate for s in samples], pitch=[s.pitch for s in samples])


def samples_from_msg(msg: DeckMeasurement) -> list[DeckSample]:
    return [DeckSample(-1, t, msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, h, r, p)
            for t, h, r, p in zip(msg.sample_time, msg.height, msg.vertical_rate, msg.pitch, strict=True)]


def scenario_msg(scenario: Scenario) -> String:
    """The scenario as YAML of its file form (what /acls/scenario carries and the recorder stores)."""
    return String(data=yaml.safe_dump(scenario.to_dict(), sort_keys=False))


def scenario_from_msg(msg) -> Scenario:
    try:
        data = parse_yaml(msg.data, SCENARIO.name, "scenario YAML")
    except LoadError as error:
        raise ScenarioError(str(error)) from None
    return scenario_from_dict(data, source=SCENARIO.name)


def result_msg(header, result: RunResult) -> TouchdownResult:
    """The result message; a value the run does not have (no touchdown, no final phase) is NaN there."""
    def value(v) -> float:
        return math.nan if v is None else float(v)

    return TouchdownResult(
        header=header, outcome=OUTCOMES.index(result.outcome), outcome_name=result.outcome, reason=result.reason,
        controller=result.controller, time=float(result.time), step=int(result.step), x=value(result.x),
        vertical_error=value(result.vertical_error), horizontal_error=value(result.horizontal_error),
        sink_rate_relative=value(result.sink_rate_relative), mode_switch_time=value(result.mode_switch_time),
        mode_switch_step=result.mode_switch_step or 0, verdict=result.verdict, wire=result.wire,
        ramp_clearance=value(result.ramp_clearance), x_on_deck=value(result.x_on_deck))
