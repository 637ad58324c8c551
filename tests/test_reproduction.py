"""The paper's result: LQTI alone misses the heaving deck by metres, MPC after LQTI lands within 1 cm."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from acls_control.runner import fly
from acls_control.supervisor import Mode
from acls_tools.reproduce import limits_held


def test_lqti_alone_misses_the_heaving_deck_by_metres(paper_flights):
    td = paper_flights["lqti"].touchdown
    assert td is not None
    assert abs(td.vertical_error) > 1.0          # the paper: 2.073 m
    assert abs(td.horizontal_error) < 1e-9


def test_mpc_after_lqti_lands_within_a_centimetre(paper_flights):
    td = paper_flights["lqti+mpc"].touchdown
    assert td is not None
    assert abs(td.vertical_error) < 0.01          # the paper: 0.03 m
    assert abs(td.horizontal_error) < 1e-9


def test_touchdown_time_place_and_phase_switch_are_the_papers(paper_flights):
    for flight in paper_flights.values():
        td = flight.touchdown
        assert 24.0 < td.time < 30.0               # the paper: about 25 s
        assert -450.0 < td.x < -370.0              # the paper: near -390 m
        assert td.time - flight.mode_switch_time == pytest.approx(6.0, abs=0.5)
        assert flight.mode_switch_step is not None


def test_inputs_never_leave_their_limits(paper_flights):
    for flight in paper_flights.values():
        assert limits_held(flight)
    s = paper_flights["lqti+mpc"].series
    final = s["mode"] == Mode.FINAL
    assert np.all(s["throttle"][final] >= 0.7)     # bolter margin in the final phase
    assert np.all(s["mpc_status"][final] == 1)


def test_speed_stays_in_the_papers_band(paper_flights):
    s = paper_flights["lqti+mpc"].series
    assert 45.0 < s["speed"].min() and s["speed"].max() < 65.0


@pytest.mark.parametrize("phase_deg", [0, 60, 120, 180, 240, 300])
def test_mpc_lands_within_centimetres_for_other_heave_phases(paper, phase_deg):
    phase, amplitude, omega = math.radians(phase_deg), 6.0, 0.6
    carrier = dataclasses.replace(paper.carrier, heave=amplitude * math.sin(phase),
                                  heave_rate=amplitude * omega * math.cos(phase))
    flight = fly(dataclasses.replace(paper, carrier=carrier))
    assert abs(flight.touchdown.vertical_error) < 0.02
    assert limits_held(flight)


@pytest.mark.parametrize("ship_speed, altitude", [(10.0, 80.0), (20.0, 80.0), (15.43, 60.0), (15.43, 120.0)])
def test_mpc_lands_within_centimetres_for_other_ship_speeds_and_heights(paper, ship_speed, altitude):
    scenario = dataclasses.replace(paper, carrier=dataclasses.replace(paper.carrier, ship_speed=ship_speed),
                                   uav=dataclasses.replace(paper.uav, altitude=altitude))
    mpc, lqti = fly(scenario), fly(scenario.with_controller("lqti"))
    assert abs(mpc.touchdown.vertical_error) < 0.02
    assert abs(mpc.touchdown.vertical_error) < abs(lqti.touchdown.vertical_error)
    assert limits_held(mpc) and limits_held(lqti)
