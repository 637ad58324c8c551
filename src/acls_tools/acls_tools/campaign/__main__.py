"""The campaign command: run, report, rerun (see the package docstring).

Exit codes: 0 done (run: every selected case written and none an `error` or `crashed` row;
rerun: every row matches; check: nothing damaged, or all of it set aside with --repair),
1 a rerun that does not match, an engine failure, or damaged files found by check, 2 bad
input (the field or file named on stderr, nothing started), 3 run: every case written but
some are `error` or `crashed` rows (the first reasons on stderr), 130 interrupted (resume
with the same command).
"""
from __future__ import annotations

import os

# BLAS threads 1 before numpy is first imported, here and in every worker started from here.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

EPILOG = """fault injection: ACLS_CAMPAIGN_CRASH_CASE=K[,K2...] in a worker's environment makes the worker that
reaches case K end its process (os._exit(70)); the campaign records the case as crashed and goes on."""


def _parser() -> argparse.ArgumentParser:
    from .graph_cases import KEEP_BAGS

    parser = argparse.ArgumentParser(prog="python -m acls_tools.campaign", description=__doc__.splitlines()[0],
                                     epilog=EPILOG)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="fly a campaign's cases into DIR (resumes an existing DIR)", epilog=EPILOG)
    run.add_argument("spec", type=Path, help="campaign YAML file")
    run.add_argument("--out", type=Path, required=True, help="campaign directory (results/, campaign.json)")
    run.add_argument("--cases", type=int, help="cases per cell (default: the spec's)")
    run.add_argument("--workers", type=int, help="processes of the embedded pool (default: the cores)")
    run.add_argument("--scheduler", help="Dask scheduler address tcp://HOST:PORT (instead of the embedded pool)")
    run.add_argument("--batch-size", type=int, help="cases per batch (default: sized to about 3 s of work)")
    run.add_argument("--cell", action="append", help="only this cell (its label; repeatable)")
    run.add_argument("--controller", action="append", help="only this controller (repeatable)")
    run.add_argument("--resume", action="store_true", help="require DIR to hold the campaign already")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--report", action="store_true", help="write the report when done")
    run.add_argument("--graph", action="store_true",
                     help="fly every landing through the node graph, recorded (DIR/graph/), rows as the runner's")
    run.add_argument("--single-process", action="store_true", help="with --graph: each graph in one process")
    run.add_argument("--keep-bags", choices=KEEP_BAGS, default="failures",
                     help="with --graph: which recordings to keep (default failures: every landing that did not "
                          "trap or land; a crashed landing's always)")
    report = sub.add_parser("report", help="tables, figures and the HTML page of DIR")
    report.add_argument("dir", type=Path)
    report.add_argument("--out", type=Path, help="report folder (default DIR/report, rewritten each time)")
    report.add_argument("--force", action="store_true", help="write into an --out folder that is not empty")
    check = sub.add_parser("check", help="read campaign.json and every result part whole; name what is damaged")
    check.add_argument("dir", type=Path)
    check.add_argument("--repair", action="store_true",
                       help="move damaged parts to DIR/damaged/ so that the next run flies their cases again")
    rerun = sub.add_parser("rerun", help="fly one case alone and compare it with its stored row")
    rerun.add_argument("dir", type=Path)
    rerun.add_argument("--case", type=int, required=True)
    rerun.add_argument("--controller", action="append", help="only this controller (default: all; repeatable)")
    rerun.add_argument("--graph", action="store_true", help="through the node graph, recorded, with its run report")
    rerun.add_argument("--single-process", action="store_true", help="with --graph: all nodes in one process")
    rerun.add_argument("--domain-id", type=int, help="with --graph: the ROS domain (default: the environment's)")
    return parser


def _run(args) -> int:
    from .graph_cases import GraphFlying
    from .report import build_report
    from .run import run_campaign
    from .spec import CampaignError, load_spec
    from .store import ResultStore

    if args.workers is not None and args.workers < 1:
        raise CampaignError(f"--workers: got {args.workers}; allowed: an integer >= 1")
    if args.batch_size is not None and args.batch_size < 1:
        raise CampaignError(f"--batch-size: got {args.batch_size}; allowed: an integer >= 1")
    if args.workers is not None and args.scheduler:
        raise CampaignError("--workers: the Dask cluster's workers are used with --scheduler; give one of the two")
    spec = load_spec(args.spec)
    if args.cases is not None:
        spec = spec.with_cases(args.cases)
    if (args.single_process or args.keep_bags != "failures") and not args.graph:
        raise CampaignError("--single-process and --keep-bags: allowed only with --graph")
    graph = (GraphFlying(str(Path(args.out).resolve() / "graph"), args.single_process, args.keep_bags)
             if args.graph else None)
    result = run_campaign(spec, args.out, workers=args.workers, scheduler=args.scheduler, batch_size=args.batch_size,
                          cells=args.cell, controllers=args.controller, progress=not args.no_progress,
                          spec_file=str(args.spec), require_existing=args.resume, graph=graph)
    t = result.tally
    head = (f"{result.spec.name}: {result.cases} cases x {len(result.spec.controllers)} controllers into {args.out}; "
            f"{result.skipped} cases already there; ")
    if not t.landings:
        print(head + "nothing left to fly")
    else:
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(t.outcomes.items()))
        print(head + f"flew {t.landings} landings in {result.wall_time:.1f} s ({result.landings_per_second:.1f} "
              f"landings/s on {result.engine['engine']} with {result.engine['workers']} workers): {outcomes}")
    if args.report:
        print(f"report: {build_report(args.out).index}")
    failed, first = ResultStore(args.out).failed_rows()
    if failed:
        print(f"error: {failed} landings are error or crashed rows; the first: " + "; ".join(first),
              file=sys.stderr)
        return 3
    return 0


def _report(args) -> int:
    from .report import build_report
    from .spec import CampaignError
    from .store import ResultStore

    ResultStore(args.dir).read_meta()         # a directory that is no campaign is named before any --out check
    if args.out is not None and not args.force and args.out.exists() and (
            not args.out.is_dir() or any(args.out.iterdir())):
        raise CampaignError(f"--out: {args.out} exists and is not empty; give --force to write into it, or "
                            "another --out")
    report = build_report(args.dir, args.out)
    print(report.text)
    print(f"report: {report.index}")
    return 0


def _rerun(args) -> int:
    from .rerun import describe, rerun_case, rerun_graph, summary_line
    from .store import ResultStore

    spec = ResultStore(args.dir).spec()
    results = rerun_case(args.dir, args.case, args.controller)
    print(describe(spec, args.case))
    for r in results:
        print(summary_line(r))
    ok = all(r.matches for r in results)
    if args.graph:
        for r in results:
            run, report, diff = rerun_graph(args.dir, args.case, r.controller, args.single_process,
                                            domain_id=args.domain_id)
            print(f"  {r.controller} through the node graph: {run.result}")
            print(f"    recording: {run.mcap}\n    report: {report}")
            print("    touchdown matches the stored row" if not diff else
                  "    touchdown DIFFERS from the stored row:\n      " + "\n      ".join(diff))
            ok = ok and not diff
    return 0 if ok else 1


def _check(args) -> int:
    from .store import ResultStore

    store = ResultStore(args.dir)
    if not store.exists():
        from .spec import CampaignError
        raise CampaignError(f"{args.dir}: holds no campaign (no campaign.json)")
    problems, aside = store.check(repair=args.repair)
    for problem in problems:
        print(f"damaged: {problem}")
    for path in aside:
        print(f"set aside: {path} (its cases are flown again by the next run)")
    if not problems:
        print(f"{args.dir}: campaign.json and {len(store.parts())} result parts read whole: ok")
        return 0
    if aside and len(aside) == len(problems):
        print(f"{args.dir}: repaired; run the campaign again to fly the cases set aside")
        return 0
    if not args.repair and any("damaged result part" in p for p in problems):
        print(f"run: python -m acls_tools.campaign check {args.dir} --repair", file=sys.stderr)
    return 1


def main(argv: list[str] | None = None) -> int:
    from acls_sim.scenario import ScenarioError

    from .engine import EngineError
    from .spec import CampaignError

    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return {"run": _run, "report": _report, "rerun": _rerun, "check": _check}[args.command](args)
    except (CampaignError, ScenarioError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"error: {error.filename or ''}: {error.strerror or error}", file=sys.stderr)
        return 2
    except EngineError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted: the batches written are kept; run the same command again to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
