"""Benchmark of the node graph: lock-step real-time factor of the paper landing, and the recorder's cost.

    scripts/run.sh python bench/bench_graph.py [--repeats 3]

Flies the paper landing (lqti+mpc) through the launcher: all nodes in one
process (EventsExecutor, and the single-threaded executor that older rclpy
falls back to), and one process per node; each with and without the MCAP
recorder. Prints the median real-time factor (sim seconds per wall second of
the flight, start-up excluded) side by side, and the start-up time.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

from acls_control.launcher import run_landing

CASES = (
    ("one process, EventsExecutor", True, "events"),
    ("one process, SingleThreadedExecutor", True, "single"),
    ("one process per node", False, "events"),
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    args = parser.parse_args(argv)
    print(f"paper landing, lqti+mpc, lock-step; median of {args.repeats} runs")
    print(f"{'graph':<38}{'no recorder':>14}{'recorder':>12}{'recorder cost':>15}{'start-up':>11}")
    with tempfile.TemporaryDirectory() as tmp:
        for label, single, executor in CASES:
            os.environ["ACLS_EXECUTOR"] = executor
            factors, startup = {}, []
            for record in (False, True):
                runs = [run_landing("paper", "lqti+mpc", single_process=single, runs_dir=Path(tmp), record=record,
                                    timeout=300, domain_id=args.domain_id) for _ in range(args.repeats)]
                assert all(r.result["outcome"] == "touchdown" for r in runs)
                factors[record] = statistics.median(r.real_time_factor for r in runs)
                startup += [r.startup_time for r in runs]
            cost = factors[False] / factors[True] - 1.0
            print(f"{label:<38}{factors[False]:>13.1f}x{factors[True]:>11.1f}x{cost:>14.0%}"
                  f"{statistics.median(startup):>10.1f}s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
