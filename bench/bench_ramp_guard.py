"""What the MPC's ramp guard costs: a landing's runner time with and without it, on the same cases, side by side.

    scripts/run.sh python bench/bench_ramp_guard.py [--spec campaigns/sea_states.yaml] [--cases 12]
                                                    [--cell sea_state=SS5 ...]

Flies each selected case of the spec's `lqti+mpc` twice, with controller.ramp_guard on and off, alternating (so
that a machine's drift falls on both alike), and prints the median runner time per landing of each and their
ratio, the guarded MPC steps' OSQP iterations and step times against the plain steps', and each case's hook
clearance over the ramp and vertical error both ways.
"""
from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    from acls_control.runner import fly
    from acls_tools.campaign.sampling import case_scenario
    from acls_tools.campaign.spec import CampaignError, load_spec

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, default=ROOT / "campaigns" / "sea_states.yaml")
    parser.add_argument("--cases", type=int, default=12, help="cases per selected cell (default 12)")
    parser.add_argument("--cell", action="append", default=None,
                        help="cell selector, e.g. sea_state=SS5 (repeatable; default SS5 and SS6)")
    args = parser.parse_args(argv)
    try:
        spec = load_spec(args.spec)
    except CampaignError as error:
        print(f"bench_ramp_guard: {error}", file=sys.stderr)
        return 2
    wanted = args.cell or ["sea_state=SS5", "sea_state=SS6"]
    chosen = [c.index for c in spec.cells if any(all(p in c.label for p in w.split(",")) for w in wanted)]
    if not chosen:
        print(f"bench_ramp_guard: no cell of {spec.name} matches {', '.join(wanted)}", file=sys.stderr)
        return 2
    cases = [k for k in range(spec.total_cases) if spec.cell_of(k) in chosen][:args.cases * len(chosen)]
    seconds = {True: [], False: []}
    steps = {True: [], False: []}
    print(f"{len(cases)} cases of {spec.name} ({', '.join(wanted)}), lqti+mpc with and without the ramp guard")
    print(f"{'case':>5} {'cell':<34} {'clearance on / off m':>21} {'|dz| on / off m':>17} {'s on / off':>13}")
    for k in cases:
        base = case_scenario(spec, k, "lqti+mpc")
        row = {}
        for guard in (True, False):
            scenario = dataclasses.replace(base, controller=dataclasses.replace(base.controller, ramp_guard=guard))
            start = time.perf_counter()
            flight = fly(scenario, keep_mpc_results=True)
            seconds[guard].append(time.perf_counter() - start)
            steps[guard] += [(r.ramp is not None and r.ramp.active, r.iterations, r.step_time)
                             for r in flight.mpc_results]
            row[guard] = flight.result
        on, off = row[True], row[False]

        def shown(value, fmt):
            return "-" if value is None else fmt.format(value)

        print(f"{k:>5} {spec.cells[spec.cell_of(k)].label:<34} {shown(on.ramp_clearance, '{:6.2f}'):>9} / "
              f"{shown(off.ramp_clearance, '{:6.2f}'):<9} {shown(on.vertical_error, '{:+.3f}'):>7} / "
              f"{shown(off.vertical_error, '{:+.3f}'):<7} {seconds[True][-1]:5.2f} / {seconds[False][-1]:<5.2f}")
    on, off = np.median(seconds[True]), np.median(seconds[False])
    print(f"runner time per landing, median: guarded {on:.3f} s, unguarded {off:.3f} s, ratio {on / off:.2f}")
    guarded = np.array([(i, t) for active, i, t in steps[True] if active])
    plain = np.array([(i, t) for active, i, t in steps[False]])
    if len(guarded):
        print(f"MPC steps with the ramp constraint posed: {len(guarded)}; OSQP iterations median "
              f"{np.median(guarded[:, 0]):.0f} (max {guarded[:, 0].max():.0f}), step time median "
              f"{1e6 * np.median(guarded[:, 1]):.0f} us; unguarded steps: iterations median "
              f"{np.median(plain[:, 0]):.0f}, step time median {1e6 * np.median(plain[:, 1]):.0f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
