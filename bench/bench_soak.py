"""Soak benchmark: many landings back to back in one process; does memory, file descriptors or threads grow?

    scripts/run.sh python bench/bench_soak.py [--landings 100] [--every 10] [--domain-id D]
                                              [--max-rss-growth-mib 50] [--max-fd-growth 5]

Flies the paper landing (lqti+mpc, lock-step) through the launcher with all
nodes in one process and the MCAP recorder on
(`run_landing(single_process=True, record=True)`), N times in this process. Each
landing creates and tears down its own rclpy context, executor, nodes, OSQP
solver and MCAP writer, so anything one of them fails to release accumulates
here. Every `--every` landings it prints the resident memory (VmRSS), open file
descriptors, threads and the landing's touchdown error; at the end the growth
from landing 10 (warmed up: imports, type support, first allocations) to the
last, and a verdict against the bounds. Each run's directory is deleted once
its figures are read, so disk use stays flat. Figures are taken after
gc.collect(), so that they show what is kept alive, not garbage not yet collected.
"""
from __future__ import annotations

import argparse
import gc
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from acls_bringup.launcher import run_landing
from acls_control.runner import fly
from acls_sim.scenario import shipped_scenario

BASELINE_LANDING = 10


def proc_status() -> dict[str, int]:
    """VmRSS (KiB) and Threads of this process, from /proc/self/status."""
    values = {}
    with open("/proc/self/status") as status:
        for line in status:
            key, _, rest = line.partition(":")
            if key in ("VmRSS", "Threads"):
                values[key] = int(rest.split()[0])
    return values


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def sample() -> dict[str, float]:
    gc.collect()
    status = proc_status()
    return {"rss_mib": status["VmRSS"] / 1024.0, "fds": open_fds(), "threads": status["Threads"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--landings", type=int, default=100, help="landings to fly (default 100)")
    parser.add_argument("--every", type=int, default=10, help="print figures every N landings (default 10)")
    parser.add_argument("--domain-id", type=int, default=180 + os.getpid() % 40,
                        help="ROS domain of the landings' private context (default 180 + pid %% 40)")
    parser.add_argument("--max-rss-growth-mib", type=float, default=50.0)
    parser.add_argument("--max-fd-growth", type=int, default=5)
    parser.add_argument("--timeout", type=float, default=120.0, help="wall seconds a landing may take")
    args = parser.parse_args(argv)
    if args.landings < 1:
        parser.error("--landings must be at least 1")

    expected = fly(shipped_scenario("paper").with_controller("lqti+mpc")).touchdown.vertical_error
    start = sample()
    print(f"soak: {args.landings} paper landings (lqti+mpc, lock-step), one process, recorder on, "
          f"domain {args.domain_id}")
    print(f"before the first landing: RSS {start['rss_mib']:.1f} MiB, {start['fds']} fds, "
          f"{start['threads']} threads")
    print(f"{'landing':>7} {'RSS MiB':>9} {'fds':>5} {'threads':>8} {'vertical error m':>24} {'wall s':>7} "
          f"{'mcap KiB':>9}")
    figures: dict[int, dict[str, float]] = {}
    errors: set[float] = set()
    failures = 0
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="acls-soak-") as tmp:
        runs_dir = Path(tmp)
        for n in range(1, args.landings + 1):
            t0 = time.perf_counter()
            run = run_landing("paper", "lqti+mpc", single_process=True, record=True, runs_dir=runs_dir,
                              timeout=args.timeout, domain_id=args.domain_id)
            wall = time.perf_counter() - t0
            result = run.result or {}
            error = result.get("vertical_error", float("nan"))
            if result.get("outcome") != "touchdown" or error != expected:
                failures += 1
            errors.add(error)
            mcap_kib = run.mcap.stat().st_size / 1024 if run.mcap is not None and run.mcap.is_file() else 0.0
            shutil.rmtree(run.run_dir)
            del run
            if n == BASELINE_LANDING or n % args.every == 0 or n == args.landings or n == 1:
                figures[n] = sample()
                f = figures[n]
                print(f"{n:>7} {f['rss_mib']:>9.1f} {f['fds']:>5} {f['threads']:>8} {error:>+24.17g} "
                      f"{wall:>7.2f} {mcap_kib:>9.0f}", flush=True)
        left = sorted(p.name for p in runs_dir.iterdir())
    total = time.perf_counter() - started

    last = args.landings
    base = BASELINE_LANDING if BASELINE_LANDING in figures and BASELINE_LANDING < last else min(figures)
    rss_growth = figures[last]["rss_mib"] - figures[base]["rss_mib"]
    fd_growth = figures[last]["fds"] - figures[base]["fds"]
    thread_growth = figures[last]["threads"] - figures[base]["threads"]
    per_landing = rss_growth / (last - base) * 1024 if last > base else 0.0
    print(f"{last} landings in {total:.1f} s wall ({total / last:.2f} s a landing); "
          f"{failures} not a touchdown with the runner's vertical error ({expected!r}); "
          f"{len(errors)} distinct vertical error(s); run dirs left: {len(left)}")
    print(f"growth from landing {base} to {last}: RSS {rss_growth:+.1f} MiB ({per_landing:+.0f} KiB a landing), "
          f"fds {fd_growth:+d}, threads {thread_growth:+d}; "
          f"from before the first landing: RSS {figures[last]['rss_mib'] - start['rss_mib']:+.1f} MiB, "
          f"fds {figures[last]['fds'] - start['fds']:+d}")
    ok = (rss_growth < args.max_rss_growth_mib and fd_growth <= args.max_fd_growth and failures == 0
          and len(errors) == 1 and not left)
    print(f"verdict: {'PASS' if ok else 'FAIL'} (bounds: RSS growth < {args.max_rss_growth_mib:g} MiB, "
          f"fd growth <= {args.max_fd_growth}, every landing a touchdown with the runner's error, no run dir left)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
