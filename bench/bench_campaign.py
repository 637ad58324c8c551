"""Campaign throughput: landings per second on 1 and 2 workers (or any list), and the scaling efficiency.

    python bench/bench_campaign.py [--spec campaigns/sea_states.yaml] [--workers 1,2] [--cases N]
                                   [--cell SELECTOR ...] [--controller NAME ...] [--scheduler tcp://HOST:PORT]

Flies the same selection of a campaign once per worker count, each into a fresh directory,
through the embedded process pool (or a Dask cluster), and prints the wall time (engine
start-up included), the landings per second, the mean worker time per landing and the
scaling efficiency rate(W) / (W * rate(1)); it checks that every run gave the same rows.
The wall time of 1000 lqti+mpc landings in SS5 on the predicted deck, for example:

    python bench/bench_campaign.py --spec campaigns/sea_states.yaml --cell sea_state=SS5 \\
        --controller lqti+mpc --cases 500 --workers 2        # 2 headings x 500 cases

With --graph single-process (or per-node) every worker count also flies the same cases through the node
graph (`campaign run --graph`, no bags kept), printed beside the runner, with the ratio of their worker
seconds per landing; the rows must be identical there too.
"""
from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    from acls_tools.campaign.graph_cases import GraphFlying
    from acls_tools.campaign.run import run_campaign
    from acls_tools.campaign.spec import CampaignError, load_spec
    from acls_tools.campaign.store import ResultStore, table_differences

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, default=ROOT / "campaigns" / "sea_states.yaml")
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts (default 1,2)")
    parser.add_argument("--cases", type=int, help="cases per cell (default: the spec's)")
    parser.add_argument("--cell", action="append", help="cell selector (label or some of its items; repeatable)")
    parser.add_argument("--controller", action="append", help="controller (repeatable; default: all)")
    parser.add_argument("--scheduler", help="a Dask scheduler instead of the embedded pool (one run)")
    parser.add_argument("--batch-size", type=int, help="cases per batch (default: sized to about 3 s)")
    parser.add_argument("--graph", choices=("single-process", "per-node"),
                        help="also fly each worker count through the node graph")
    args = parser.parse_args(argv)
    try:
        spec = load_spec(args.spec)
        if args.cases:
            spec = spec.with_cases(args.cases)
    except CampaignError as error:
        print(f"error: {error}", file=sys.stderr)
        if "unknown section" in str(error):
            print("(the shipped sea-state spec needs the scenario's sea sections; try --spec "
                  "campaigns/paper_dispersion.yaml)", file=sys.stderr)
        return 2
    counts = [None] if args.scheduler else [int(w) for w in args.workers.split(",")]
    runs, tables, modes = [], [], []
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        for i, workers in enumerate(counts):
            for mode in ("runner",) + (() if args.graph is None else (f"graph {args.graph}",)):
                out = Path(tmp) / f"run{i}-{mode.replace(' ', '-')}"
                graph = (None if mode == "runner" else
                         GraphFlying(str(out / "graph"), args.graph == "single-process", keep_bags="none"))
                run = run_campaign(spec, out, workers=workers, scheduler=args.scheduler,
                                   batch_size=args.batch_size, cells=args.cell, controllers=args.controller,
                                   spec_file=str(args.spec), graph=graph)
                runs.append(run)
                tables.append(ResultStore(run.out).read())
                modes.append(mode)
    first = runs[0]
    print(f"campaign {first.spec.name} ({args.spec}): {first.cases} cases x {len(first.spec.controllers)} "
          f"controller(s) = {first.tally.landings} landings; outcomes {dict(sorted(first.tally.outcomes.items()))}")
    print(f"{'flown by':<26}{'engine':<14}{'workers':>8}{'wall s':>9}{'landings/s':>12}{'worker s/landing':>18}"
          f"{'efficiency':>12}")
    base = {mode: run.landings_per_second / run.engine["workers"]
            for mode, run in reversed(list(zip(modes, runs, strict=True)))}       # each mode's first run
    per_landing = {}
    for mode, run, table in zip(modes, runs, tables, strict=True):
        times = [t for t in table.column("wall_time").to_pylist() if t == t]
        per = sum(times) / len(times) if times else float("nan")
        per_landing.setdefault(mode, per)
        efficiency = run.landings_per_second / (run.engine["workers"] * base[mode])
        print(f"{mode:<26}{run.engine['engine']:<14}{run.engine['workers']:>8}{run.wall_time:>9.2f}"
              f"{run.landings_per_second:>12.2f}{per:>18.4f}{efficiency:>12.2f}")
    for mode in per_landing:
        if mode != "runner":
            print(f"{mode} / runner, worker s per landing: {per_landing[mode] / per_landing['runner']:.1f}x")
    same = all(table_differences(t, tables[0]) == [] for t in tables[1:])
    print(f"rows identical across the runs: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
