"""Benchmark of the ACLS baseline's deck motion compensation beside LQTI and LQTI+MPC, on the SS5 carrier deck.

    scripts/run.sh python bench/bench_acls_dmc.py [--seeds 100] [--workers 1] [--only acls-dmc-on,...]

The shipped ss5_carrier scenario (SS5 head seas, 15 kn, touchdown point 100 m aft, the deck predicted from
its measurement, heave-stabilised glide slope) flown by the ROS-free runner (`acls_control.runner.fly`) for
`seeds` sea and measurement seeds (sea seed s, measurement seed 100 + s), each case by every controller:

- lqti, lqti+mpc: the paper's two;
- acls-dmc-off, acls-dmc-on, acls-dmc-freeze: the field's baseline (kind "acls", its settings given to the
  runner as `params`) with deck motion compensation off, on, and on with the vertical command frozen from
  1.5 s to go.

Printed per controller: landings, |vertical error| p50 / p95, sink rate relative to the deck p95 and
hook-to-ramp clearance p5 (`acls_tools.campaign.scoring`, the field's deck geometry), over the cases that
touched down, and the wave-offs. The figures are what this machine gives at the commit; on a shared machine
the run time is indicative only.
"""
from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import yaml

from acls_control.runner import fly
from acls_sim.scenario import scenario_from_dict, scenarios_dir
from acls_tools.campaign.scoring import score_flight

# name -> (controller.kind, the acls settings changed from their defaults)
CONTROLLERS = {
    "lqti": ("lqti", None),
    "lqti+mpc": ("lqti+mpc", None),
    "acls-dmc-off": ("acls", {"dmc_enabled": False}),
    "acls-dmc-on": ("acls", {"dmc_enabled": True, "freeze_enabled": False}),
    "acls-dmc-freeze": ("acls", {"dmc_enabled": True, "freeze_enabled": True}),
}


def scenario_for(seed: int, kind: str):
    data = yaml.safe_load((scenarios_dir() / "ss5_carrier.yaml").read_text())
    data["sea"]["seed"] = seed
    data["deck_measurement"]["seed"] = 100 + seed
    data["controller"]["kind"] = kind
    return scenario_from_dict(data, source=f"ss5_carrier, seed {seed}, {kind}")


def case(job: tuple[str, int]) -> dict:
    name, seed = job
    kind, settings = CONTROLLERS[name]
    scenario = scenario_for(seed, kind)
    flight = fly(scenario) if settings is None else fly(scenario, params={"acls": settings})
    row = score_flight(flight)
    row.update(controller=name, seed=seed, outcome=flight.outcome, reason=flight.reason)
    return row


def summary(rows: list[dict]) -> str:
    landed = [r for r in rows if r["outcome"] == "touchdown"]
    if not landed:
        return f"{0:>4}/{len(rows):<4} landed"
    error = np.abs([r["vertical_error"] for r in landed])
    sink = np.array([r["sink_rate_relative"] for r in landed])
    ramp = np.array([r["hook_to_ramp"] for r in landed])
    return (f"{len(landed):>4}/{len(rows):<4} {np.percentile(error, 50):9.3f} {np.percentile(error, 95):9.3f} "
            f"{np.percentile(sink, 95):10.2f} {np.nanpercentile(ramp, 5):10.2f} "
            f"{sum(r['outcome'] == 'wave_off' for r in rows):8d}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--only", default=",".join(CONTROLLERS), help="comma-separated: " + ", ".join(CONTROLLERS))
    args = parser.parse_args(argv)
    names = args.only.split(",")
    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown:
        parser.error(f"--only: unknown {', '.join(unknown)}; allowed: {', '.join(CONTROLLERS)}")
    jobs = [(name, seed) for name in names for seed in range(args.seeds)]
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(case, jobs, chunksize=4))
    elapsed = time.perf_counter() - start
    print(f"ss5_carrier, {args.seeds} sea and measurement seeds, ROS-free runner")
    print(f"{'controller':<16} {'landed':>9} {'|dz| p50':>9} {'|dz| p95':>9} {'sink p95':>10} {'ramp p5':>10} "
          f"{'wave-off':>8}")
    print(f"{'':<16} {'':>9} {'m':>9} {'m':>9} {'m/s':>10} {'m':>10}")
    for name in names:
        print(f"{name:<16} {summary([r for r in rows if r['controller'] == name])}")
    print(f"{len(jobs)} landings in {elapsed:.1f} s on {args.workers} worker(s) (indicative on a shared machine)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
