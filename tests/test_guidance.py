"""Glide-slope guidance on hand-computed geometry and flown paths."""
from __future__ import annotations

import math

import pytest

from acls_control.guidance import glide_slope_guidance

GR = math.radians(3.0)


def test_on_the_glide_slope_the_deviation_is_zero():
    g = glide_slope_guidance(1000.0, 5.0 + 1000.0 * math.tan(GR), 51.44, 0.0, 5.0, 15.43, GR)
    assert g.deviation == pytest.approx(0.0, abs=1e-9)
    assert g.line_of_sight_angle == pytest.approx(GR)
    assert g.range == pytest.approx(1000.0 / math.cos(GR))


def test_below_the_slope_is_positive_and_above_is_negative():
    on_slope = 1000.0 * math.tan(GR)
    below = glide_slope_guidance(1000.0, on_slope - 10.0, 51.44, 0.0, 0.0, 15.43, GR)
    above = glide_slope_guidance(1000.0, on_slope + 10.0, 51.44, 0.0, 0.0, 15.43, GR)
    # The perpendicular distance to the slope of a point 10 m below it is 10 cos(gamma_R).
    assert below.deviation == pytest.approx(10.0 * math.cos(GR), rel=1e-9)
    assert above.deviation == pytest.approx(-10.0 * math.cos(GR), rel=1e-9)


def test_the_slope_heaves_with_the_deck():
    a = glide_slope_guidance(500.0, 30.0, 51.44, 100.0, 0.0, 15.43, GR)
    b = glide_slope_guidance(500.0, 36.0, 51.44, 100.0, 6.0, 15.43, GR)
    assert a.deviation == pytest.approx(b.deviation)
    assert b.height_above_deck == pytest.approx(30.0)
    assert b.horizontal_range == pytest.approx(400.0)


def test_time_to_go_is_when_uav_and_ship_meet_at_their_speeds():
    # 1000 m behind the touchdown point, closing at 51.44 - 15.43 m/s.
    g = glide_slope_guidance(1000.0, 80.0, 51.44, 0.0, 5.0, 15.43, GR)
    assert g.time_to_go == pytest.approx(1000.0 / 36.01)


def test_time_to_go_counts_down_one_second_per_second_flown():
    def after(t):
        return glide_slope_guidance(1000.0 - 51.44 * t, 80.0 - 2.0 * t, 51.44, -15.43 * t, 5.0 + 0.5 * t, 15.43, GR)

    for t in (1.0, 5.0, 20.0):
        assert after(0.0).time_to_go - after(t).time_to_go == pytest.approx(t)


def test_time_to_go_is_infinite_when_not_closing():
    assert glide_slope_guidance(1000.0, 80.0, 10.0, 0.0, 5.0, 15.43, GR).time_to_go == math.inf
