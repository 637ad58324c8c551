"""Reproduce the paper's Table 2: touchdown errors of LQTI alone and of MPC after LQTI, paper against ours.

    python -m acls_tools.reproduce [--scenario FILE] [--sweep]

Flies the scenario with both controllers through the ROS-free runner and
prints the published figures beside ours, with the touchdown time and x.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from acls_control.runner import Flight, fly
from acls_sim.scenario import ScenarioError, load_scenario, shipped_scenario

PAPER_TABLE_2 = {"lqti": (0.0, 2.073), "lqti+mpc": (0.0, 0.03)}   # (horizontal, vertical) m
PAPER_TOUCHDOWN = "about 25 s, x near -390 m (Fig. 6)"


def touchdown_line(flight: Flight) -> str:
    td = flight.touchdown
    kind = flight.scenario.controller.kind
    if td is None:
        return f"{kind:<16} no touchdown ({flight.outcome})"
    return (f"{kind:<16} horizontal {td.horizontal_error:8.4f} m   vertical {td.vertical_error:+9.4f} m   "
            f"sink rate rel. deck {td.sink_rate_relative:6.3f} m/s   t {td.time:7.3f} s   x {td.x:9.2f} m   "
            f"final phase from t {flight.mode_switch_time:6.2f} s")


def table(flights: dict[str, Flight]) -> str:
    lines = ["Touchdown errors (paper Table 2 against this run)",
             f"{'controller':<16}{'paper horiz.':>13}{'paper vert.':>13}{'ours horiz.':>13}{'ours vert.':>13}"
             f"{'t (s)':>9}{'x (m)':>10}"]
    for kind, flight in flights.items():
        ph, pv = PAPER_TABLE_2[kind]
        td = flight.touchdown
        if td is None:
            lines.append(f"{kind:<16}{ph:>11.3f} m{pv:>11.3f} m   no touchdown ({flight.outcome})")
            continue
        lines.append(f"{kind:<16}{ph:>11.3f} m{pv:>11.3f} m{abs(td.horizontal_error):>11.4f} m"
                     f"{abs(td.vertical_error):>11.4f} m{td.time:>9.3f}{td.x:>10.2f}")
    lines.append(f"paper touchdown: {PAPER_TOUCHDOWN}")
    return "\n".join(lines)


def limits_held(flight: Flight) -> bool:
    from acls_sim.uav import InputLimits
    lim = InputLimits()
    s = flight.series
    return bool(np.all((s["throttle"] >= lim.throttle_min) & (s["throttle"] <= lim.throttle_max)
                       & (s["elevator"] >= lim.elevator_min) & (s["elevator"] <= lim.elevator_max)))


def sweep(scenario) -> str:
    """Both controllers over 8 heave phases x 3 ship speeds x 3 start heights (same heave amplitude)."""
    import dataclasses
    import math

    amplitude = math.hypot(scenario.carrier.heave, scenario.carrier.heave_rate / math.sqrt(
        scenario.carrier.heave_stiffness))
    omega = math.sqrt(scenario.carrier.heave_stiffness)
    mpc_errors: list[float] = []
    lqti_errors: list[float] = []
    for phase in np.linspace(0.0, 2.0 * math.pi, 8, endpoint=False):
        for ship_speed in (10.0, 15.43, 20.0):
            for altitude in (60.0, 80.0, 120.0):
                case = dataclasses.replace(
                    scenario,
                    carrier=dataclasses.replace(scenario.carrier, heave=amplitude * math.sin(phase),
                                                heave_rate=amplitude * omega * math.cos(phase),
                                                ship_speed=ship_speed),
                    uav=dataclasses.replace(scenario.uav, altitude=altitude))
                for kind, errors in (("lqti+mpc", mpc_errors), ("lqti", lqti_errors)):
                    flight = fly(case.with_controller(kind))
                    errors.append(abs(flight.touchdown.vertical_error) if flight.touchdown else math.inf)
    return (f"sweep of {len(mpc_errors)} cases (heave phase x ship speed 10-20 m/s x start height 60-120 m): "
            f"LQTI+MPC worst |vertical error| {max(mpc_errors) * 1e3:.1f} mm; LQTI median "
            f"{np.median(lqti_errors):.2f} m, worst {max(lqti_errors):.2f} m")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", help="scenario YAML file (default: the shipped paper scenario)")
    parser.add_argument("--sweep", action="store_true", help="also fly both controllers over varied heave phase, "
                                                              "ship speed and start height")
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario) if args.scenario else shipped_scenario("paper")
    except ScenarioError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    flights = {}
    for kind in ("lqti", "lqti+mpc"):
        start = time.perf_counter()
        flights[kind] = fly(scenario.with_controller(kind))
        print(touchdown_line(flights[kind]) + f"   ({time.perf_counter() - start:.2f} s wall)")
    print()
    print(table(flights))
    print("inputs inside their limits throughout:", all(limits_held(f) for f in flights.values()))
    if args.sweep:
        print(sweep(scenario))
    return 0


if __name__ == "__main__":
    sys.exit(main())
