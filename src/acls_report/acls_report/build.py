"""The report folder of one or more runs: figures, touchdown.json and index.html, from the run files alone.

`build_report(paths, out_dir)` reads the runs (MCAP files or run directories),
labels them, and writes the folder (default: `report/` beside the first run's
file, inside its run directory); `write_report` is the launcher's entry point
and returns the page's path.
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from .air import air_figures
from .deck import deck_figures
from .figures import draw_figures
from .load import RunData, label_runs, load_run
from .page import page_html
from .ramp import ramp_figures
from .table import table_row, touchdown_json


@dataclass
class Report:
    index: Path               # the folder's index.html
    rows: list[dict]          # the touchdown table, one row a run (as in touchdown.json)
    runs: list[RunData]
    figures: list[str]        # file names inside the folder
    seconds: float            # wall time the report took


def build_report(paths: Sequence[str | Path], out_dir: str | Path | None = None) -> Report:
    """Read the runs, write figures, index.html and touchdown.json; RunFileError for a foreign file."""
    start = time.perf_counter()
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("no run file given")
    runs = [load_run(p) for p in paths]
    label_runs(runs)
    out = Path(out_dir) if out_dir is not None else runs[0].path.resolve().parent / "report"
    out.mkdir(parents=True, exist_ok=True)
    figures, notes = draw_figures(runs, out)
    figures += deck_figures(runs, out)
    figures += ramp_figures(runs, out)
    figures += air_figures(runs, out)
    rows = [table_row(run) for run in runs]
    (out / "touchdown.json").write_text(touchdown_json(rows))
    index = out / "index.html"
    index.write_text(page_html(runs, rows, figures, notes, time.perf_counter() - start))
    return Report(index, rows, runs, [name for name, _ in figures], time.perf_counter() - start)


def write_report(paths: Sequence[str | Path], out_dir: str | Path | None = None) -> Path:
    """Write the report folder of one or more run files; returns its index.html path.

    `out_dir` defaults to `report/` beside the first run's file. RunFileError when a file is
    not one of our runs; truncated runs are reported as far as readable, marked INCOMPLETE.
    """
    return build_report(paths, out_dir).index
