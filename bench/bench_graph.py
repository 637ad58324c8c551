"""Benchmark of the node graph: lock-step real-time factor of the paper landing, the recorder's and live view's cost.

    scripts/run.sh python bench/bench_graph.py [--repeats 3] [--only recorder|live] [--graph one|per-node]
                                               [--modes on scenario everything decoded]

Flies the paper landing (lqti+mpc) through the launcher: all nodes in one
process (EventsExecutor, and the single-threaded executor that older rclpy
falls back to), and one process per node; each with and without the MCAP
recorder. Prints the median real-time factor (sim seconds per wall second of
the flight, start-up excluded) side by side, and the start-up time.

The live view's table (no recorder, to show its cost alone) flies the same
landing without it, with it and nobody watching, with it held until a viewer
subscribed to the scenario alone (the hold's own wait, tens of milliseconds
once the viewer's process is up: in one process the flight's wall time
includes it), and with it held for a viewer subscribed to
every channel (tests/foxglove_client.py, in a process of its own as the
Foxglove app would be) that reads the bytes as they come, and for one that also
decodes every frame in Python (whose own work shares the machine's two cores).
The runs are interleaved, so that a drift of the machine's load falls on every
row alike; the ratios are real-time factors over the one without the live view.
"""
from __future__ import annotations

import argparse
import os
import resource
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from acls_bringup.launcher import run_landing
from acls_graph.topics import SCENARIO

VIEWER = Path(__file__).resolve().parent.parent / "tests" / "foxglove_client.py"
LIVE_CASES = (("one process, EventsExecutor", True), ("one process per node", False))
LIVE_MODES = ("off", "on", "scenario", "everything", "decoded")   # no live view; nobody watching; a viewer on ...
HOLD = 60.0              # s, longest the flight is held for the viewer

CASES = (
    ("one process, EventsExecutor", True, "events"),
    ("one process, SingleThreadedExecutor", True, "single"),
    ("one process per node", False, "events"),
)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cpu() -> float:
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def live_flight(mode: str, single: bool, runs_dir: Path, domain_id: int) -> tuple[float, float]:
    """One landing's real-time factor with the live view in this mode, and the CPU time of the graph's processes
    (this one and the node processes it started and waited for; not the viewer's)."""
    port = _free_port()
    viewer = None
    if mode != "off" and mode != "on":
        topics = {"scenario": ["--topics", SCENARIO.name], "everything": ["--drain"], "decoded": []}[mode]
        viewer = subprocess.Popen([sys.executable, str(VIEWER), f"ws://127.0.0.1:{port}", "--seconds", str(HOLD),
                                   *topics], stdout=subprocess.PIPE, text=True)
        viewer.stdout.readline()        # its imports done: it connects as soon as the server is up
    cpu = _cpu()
    try:
        run = run_landing("paper", "lqti+mpc", single_process=single, runs_dir=runs_dir, record=False, timeout=120,
                          domain_id=domain_id, live=None if mode == "off" else port,
                          live_hold=HOLD if viewer is not None else 0.0)
        cpu = _cpu() - cpu
    except Exception:
        for log in sorted(runs_dir.glob("*/logs/*.log"), key=lambda p: p.stat().st_mtime)[-8:]:
            print(f"--- {log}", *log.read_text(errors="replace").splitlines()[-5:], sep="\n", file=sys.stderr)
        raise
    finally:
        if viewer is not None:
            viewer.terminate()
            viewer.wait()
    assert run.result["outcome"] == "touchdown"
    return run.real_time_factor, cpu


LIVE_LABELS = {"off": "off", "on": "on, nobody watching", "scenario": "held for a viewer of the scenario alone",
               "everything": "held for a viewer of every channel, draining", "decoded": "... decoding every frame"}


def live_table(args, tmp: str) -> None:
    print(f"live view (no recorder), runs interleaved; median of {args.repeats} runs; ratio: over the live view off; "
          f"CPU: the graph's processes, start-up included")
    print(f"{'graph':<30}{'live view':<48}{'real-time factor':>17}{'ratio':>7}{'CPU s':>8}{'ratio':>7}")
    for label, single in LIVE_CASES:
        if args.graph and (args.graph == "one") != single:
            continue
        modes = [mode for mode in LIVE_MODES if mode == "off" or mode in args.modes]
        factors, cpus = {mode: [] for mode in modes}, {mode: [] for mode in modes}
        for _ in range(args.repeats):
            for mode in modes:
                factor, cpu = live_flight(mode, single, Path(tmp), args.domain_id)
                factors[mode].append(factor)
                cpus[mode].append(cpu)
        f = {mode: statistics.median(values) for mode, values in factors.items()}
        c = {mode: statistics.median(values) for mode, values in cpus.items()}
        for n, mode in enumerate(modes):
            print(f"{label if n == 0 else '':<30}{LIVE_LABELS[mode]:<48}{f[mode]:>16.1f}x{f[mode] / f['off']:>7.2f}"
                  f"{c[mode]:>8.2f}{c[mode] / c['off']:>7.2f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    parser.add_argument("--only", choices=("recorder", "live"), help="one table alone")
    parser.add_argument("--graph", choices=("one", "per-node"), help="the live view's table for one graph alone")
    parser.add_argument("--modes", nargs="+", choices=LIVE_MODES, default=LIVE_MODES,
                        help="the live view's rows (off is always flown: the ratios' reference)")
    args = parser.parse_args(argv)
    if args.only == "live":
        with tempfile.TemporaryDirectory() as tmp:
            live_table(args, tmp)
        return 0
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
        os.environ.pop("ACLS_EXECUTOR", None)
        if args.only != "recorder":
            live_table(args, tmp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
