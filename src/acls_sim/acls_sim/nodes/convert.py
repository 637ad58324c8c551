"""Plant states to and from their messages (acls_msgs UavState, DeckState): the only place that maps fields."""
from __future__ import annotations

import numpy as np
from acls_msgs.msg import DeckState as DeckStateMsg
from acls_msgs.msg import UavState as UavStateMsg

from acls_sim.deck import Carrier, DeckState
from acls_sim.uav import UavModel, UavState, absolute_speed, flight_path_angle


def uav_state_msg(step: int, stamp, model: UavModel, uav: UavState, applied: np.ndarray) -> UavStateMsg:
    p = uav.perturbation
    msg = UavStateMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = "world"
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


def uav_from_msg(msg: UavStateMsg) -> UavState:
    return UavState(perturbation=np.array([msg.delta_speed, msg.delta_alpha, msg.delta_theta, msg.pitch_rate]),
                    x=msg.x, altitude=msg.altitude)


def applied_from_msg(msg: UavStateMsg) -> np.ndarray:
    return np.array([msg.throttle, msg.elevator])


def deck_state_msg(step: int, stamp, carrier: Carrier, deck: DeckState) -> DeckStateMsg:
    msg = DeckStateMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = "world"
    msg.step = step
    msg.x = float(deck.x)
    msg.heave = float(deck.heave_state[0])
    msg.heave_state_w = float(deck.heave_state[1])
    msg.heave_rate = carrier.heave_rate(deck)
    msg.ship_speed = float(carrier.ship_speed)
    msg.heave_input = float(carrier.heave_input)
    return msg


def deck_from_msg(msg: DeckStateMsg) -> DeckState:
    return DeckState(x=msg.x, heave_state=np.array([msg.heave, msg.heave_state_w]))
