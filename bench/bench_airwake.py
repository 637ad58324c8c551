"""What the air costs: a landing's runner time with every air component on, in steady wind alone and in still air.

    scripts/run.sh python bench/bench_airwake.py [--spec campaigns/airwake.yaml] [--cases 6] [--controller lqti+mpc]
                                                 [--cell sea_state=SS5 ...] [--each-component] [--feed-forward]

Flies each selected case of the spec three ways, alternating (so that a machine's drift falls on all alike): as
the spec has it (the carrier airwake: free air, burble, periodic, random wake, Dryden), in the same mean wind with
every component off, and in still air (no `air:` section, as every scenario without one). Prints each case's
vertical error and hook clearance the three ways, the median runner time per landing of each and the ratios to
still air, then the same per control step: a headwind lengthens the flight itself (the UAV closes the ship
slower, so more steps fly the same approach), which the per-step figure leaves out. With --each-component, it
also flies each of the spec's components alone (the same mean wind, the others off) and prints the |vertical
error| p50 / p95 of each: which of them the landing pays for. With --feed-forward, each case is also flown in
the airwake by the MPC feeding the steady burble forward (controller.mpc_burble_feed_forward), and the |vertical
error| p50 / p95 is printed with it and without (and, with --each-component, the burble alone both ways).
"""
from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
WAYS = ("airwake", "steady wind", "still air")
FED_FORWARD = "airwake, burble fed forward"
COMPONENTS = ("free_air", "burble", "periodic", "random_wake", "dryden")


def steady(air):
    """The same air section with every component off: its mean wind alone."""
    return dataclasses.replace(air, free_air=False, burble=False, periodic=False, random_wake=False, dryden="off")


def variants(scenario) -> dict:
    """The case as the spec has it, in its mean wind alone, and in still air."""
    return {"airwake": scenario, "steady wind": dataclasses.replace(scenario, air=steady(scenario.air)),
            "still air": dataclasses.replace(scenario, air=None)}


def fed_forward(scenario):
    """The case with the MPC feeding the steady burble forward."""
    return dataclasses.replace(scenario, controller=dataclasses.replace(scenario.controller,
                                                                        mpc_burble_feed_forward=True))


def percentiles(errors: list[float]) -> str:
    """|vertical error| p50 / p95 over the touchdowns (NaN: no touchdown)."""
    landed = np.array(errors)[~np.isnan(errors)]
    shown = f"{np.median(landed):.3f} / {np.percentile(landed, 95):.3f} m" if landed.size else "-"
    return f"{shown} over {landed.size} of {len(errors)} touchdowns"


def alone(scenario) -> dict:
    """The case with each of its air components on alone (those the case has on)."""
    air = scenario.air
    return {name: dataclasses.replace(scenario, air=dataclasses.replace(steady(air), **{name: getattr(air, name)}))
            for name in COMPONENTS if getattr(air, name) not in (False, "off")}


def main(argv: list[str] | None = None) -> int:
    from acls_control.runner import fly
    from acls_tools.campaign.run import case_ids, select
    from acls_tools.campaign.sampling import case_scenario
    from acls_tools.campaign.spec import CampaignError, load_spec

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, default=ROOT / "campaigns" / "airwake.yaml")
    parser.add_argument("--cases", type=int, default=6, help="cases per selected cell (default 6)")
    parser.add_argument("--controller", default="lqti+mpc", help="the spec's controller to fly (default lqti+mpc)")
    parser.add_argument("--cell", action="append", default=None,
                        help="cell selector, e.g. sea_state=SS5 (repeatable; default every cell)")
    parser.add_argument("--each-component", action="store_true",
                        help="also fly each air component alone and print its vertical error")
    parser.add_argument("--feed-forward", action="store_true",
                        help="also fly the airwake (and, with --each-component, the burble alone) by the MPC "
                             "feeding the burble forward")
    args = parser.parse_args(argv)
    try:
        spec, chosen = select(load_spec(args.spec), args.cell, [args.controller])
    except CampaignError as error:
        print(f"bench_airwake: {error}", file=sys.stderr)
        return 2
    cells = range(spec.n_cells) if chosen is None else chosen
    cases = [k for c in cells for k in case_ids(spec, [c])[:args.cases]]
    if case_scenario(spec, cases[0], args.controller).air is None:
        print(f"bench_airwake: {spec.name}'s cases have no air section", file=sys.stderr)
        return 2
    if args.feed_forward and not case_scenario(spec, cases[0], args.controller).air.burble:
        print(f"bench_airwake: {spec.name}'s cases have no burble to feed forward", file=sys.stderr)
        return 2
    ways = (*WAYS, FED_FORWARD) if args.feed_forward else WAYS
    seconds: dict[str, list[float]] = {way: [] for way in ways}
    per_step: dict[str, list[float]] = {way: [] for way in ways}      # s of runner time per control step
    step_counts: dict[str, list[int]] = {way: [] for way in ways}
    each: dict[str, list[float]] = {}
    airwake_errors: dict[str, list[float]] = {"airwake": [], FED_FORWARD: []}
    print(f"{len(cases)} cases of {spec.name}, {args.controller}: {', '.join(WAYS)}")
    print(f"{'case':>5} {'cell':<38} {'|dz| m (' + ' / '.join(WAYS) + ')':>44} {'clearance m':>20}")
    for k in cases:
        results = {}
        flown = variants(case_scenario(spec, k, args.controller))
        if args.feed_forward:
            flown[FED_FORWARD] = fed_forward(flown["airwake"])
        for way, scenario in flown.items():
            start = time.perf_counter()
            flight = fly(scenario)
            seconds[way].append(time.perf_counter() - start)
            results[way] = flight.result
            step_counts[way].append(len(flight.series["time"]))
            per_step[way].append(seconds[way][-1] / step_counts[way][-1])
        if args.feed_forward:
            for way in airwake_errors:
                error = results[way].vertical_error
                airwake_errors[way].append(math.nan if error is None else abs(error))
        if args.each_component:
            singles = alone(case_scenario(spec, k, args.controller))
            if args.feed_forward and "burble" in singles:
                singles["burble (fed forward)"] = fed_forward(singles["burble"])
            for name, scenario in singles.items():
                error = fly(scenario).result.vertical_error
                each.setdefault(name, []).append(math.nan if error is None else abs(error))

        def shown(value, fmt):
            return "-" if value is None or value != value else fmt.format(value)

        errors = " / ".join(shown(results[w].vertical_error, "{:+.3f}") for w in WAYS)
        clearances = " / ".join(shown(results[w].ramp_clearance, "{:.2f}") for w in WAYS)
        print(f"{k:>5} {spec.cells[spec.cell_of(k)].label:<38} {errors:>44} {clearances:>20}")
    medians = {way: float(np.median(seconds[way])) for way in ways}
    still = medians["still air"]
    print("runner time per landing, median: " + ", ".join(f"{w} {medians[w]:.3f} s" for w in ways))
    print("ratio to still air: " + ", ".join(f"{w} {medians[w] / still:.2f}" for w in ways if w != "still air"))
    # a headwind lengthens the flight itself (the UAV closes the ship slower): the cost of the air per step
    print("control steps per landing, median: " + ", ".join(f"{w} {np.median(step_counts[w]):.0f}" for w in ways))
    steps = {way: float(np.median(per_step[way])) for way in ways}
    print("runner time per control step, median: " + ", ".join(f"{w} {1e6 * steps[w]:.0f} us" for w in ways))
    print("ratio to still air per step: " + ", ".join(f"{w} {steps[w] / steps['still air']:.2f}" for w in ways
                                                      if w != "still air"))
    # the same flight (the same mean wind, as many steps): what the disturbances themselves cost a landing
    print("ratio to steady wind per landing: " + ", ".join(f"{w} {medians[w] / medians['steady wind']:.2f}"
                                                           for w in ways if w not in ("still air", "steady wind")))
    if args.feed_forward:
        for way, errors in airwake_errors.items():
            print(f"{way}: |vertical error| p50 / p95 {percentiles(errors)}")
    for name, errors in each.items():
        print(f"{name} alone: |vertical error| p50 / p95 {percentiles(errors)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
