"""Glide-slope guidance: the UAV's deviation from a glide slope attached to the moving deck (paper eqs. 16-18, 32).

The reference glide slope of angle gamma_R starts at the touchdown point and
moves and heaves with it. Seen from the touchdown point the UAV is at range R
and line-of-sight elevation gamma; its deviation is d = R sin(gamma_R - gamma),
positive when the UAV is below the slope.
"""
from __future__ import annotations

import math

from acls_graph.record import record


@record
class Guidance:
    deviation: float            # m, d, positive below the glide slope
    range: float                # m, R
    line_of_sight_angle: float  # rad, gamma
    horizontal_range: float     # m, R cos(gamma)
    height_above_deck: float    # m, R sin(gamma)
    time_to_go: float           # s, eq. 32
    glide_slope_angle: float    # rad, gamma_R


def glide_slope_guidance(
    uav_x: float,
    uav_altitude: float,
    uav_speed: float,
    deck_x: float,
    deck_heave: float,
    ship_speed: float,
    glide_slope_angle: float,
    mean_wind: float = 0.0,
) -> Guidance:
    """Deviation, range, line of sight and time to go of the UAV relative to the deck's glide slope.

    Both vehicles fly toward -x, the UAV from +x, so the horizontal range is
    uav_x - deck_x. t_go = R cos(gamma) / (V_U - V_ship) (eq. 32) with V_U the
    UAV's airspeed; it is infinite when the UAV does not close on the ship. In moving air the UAV closes
    slower by the measured mean wind (m/s along +x, a headwind on the approach): V_U - V_ship - W, i.e. its
    airspeed less the wind over deck along the deck.
    """
    horizontal = uav_x - deck_x
    vertical = uav_altitude - deck_heave
    distance = math.hypot(horizontal, vertical)
    gamma = math.atan2(vertical, horizontal)
    closing = uav_speed - ship_speed - mean_wind
    time_to_go = horizontal / closing if closing > 0.0 else math.inf
    return Guidance(
        deviation=distance * math.sin(glide_slope_angle - gamma),
        range=distance,
        line_of_sight_angle=gamma,
        horizontal_range=horizontal,
        height_above_deck=vertical,
        time_to_go=time_to_go,
        glide_slope_angle=glide_slope_angle,
    )
