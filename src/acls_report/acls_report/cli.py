"""python -m acls_report RUN.mcap [RUN2.mcap ...] [--out DIR]: the landing report of recorded runs.

Prints the touchdown table (and an INCOMPLETE RUN line per truncated file) and
the page's path; a file that is not one of our runs is one line on stderr and
exit code 2.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from acls_graph.recording import RunFileError

from .build import build_report
from .table import text_table


def _refusal(error: Exception) -> str:
    if isinstance(error, RunFileError):
        return str(error)
    return f"{error.filename or ''}: {error.strerror}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m acls_report",
                                     description="Landing report (figures, touchdown table) of recorded runs.")
    parser.add_argument("runs", nargs="+", type=Path, help="run .mcap files (overlaid in the figures)")
    parser.add_argument("--out", type=Path, help="report folder (default: report/ beside the first run)")
    args = parser.parse_args(argv)
    try:
        report = build_report(args.runs, args.out)
    except (RunFileError, OSError) as error:
        print(f"error: {_refusal(error)}", file=sys.stderr)
        return 2
    for run in report.runs:
        if not run.complete:
            print(f"INCOMPLETE RUN: {run.path}: {run.problem}")
    print(text_table(report.rows))
    print(f"report: {report.index} ({len(report.figures)} figures, {report.seconds:.2f} s)")
    return 0
