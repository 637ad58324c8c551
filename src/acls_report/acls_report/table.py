"""The touchdown table (the paper's Table 2 and the MPC's figures): one row of numbers per run, as text and JSON.

A row is the run's `RunResult.to_dict()` (None where the run has no such
value: the errors of a run that never touched down) plus the file's status and
the MPC solver's figures, and on a predicted deck the deck prediction's errors
(`deck.deck_row`; a run without deck predictions has no such keys, and the
tables show the deck rows only when some run has them). `touchdown_json` is the
machine-readable form: None is JSON null, and a NaN can never be written (jq
and JSON.parse reject it).
"""
from __future__ import annotations

import json
import math
from dataclasses import fields

import numpy as np

from acls_graph.topics import TOUCHDOWN
from acls_sim.outcome import RunResult

from .deck import DECK_ROWS, deck_row
from .load import RunData

TABLE_ROWS = (
    # key, heading, format
    ("controller", "controller", "{}"),
    ("outcome", "outcome", "{}"),
    ("verdict", "verdict (the field's)", "{}"),
    ("wire", "wire caught (0: none)", "{}"),
    ("ramp_clearance", "hook-to-ramp clearance (m)", "{:.3f}"),
    ("vertical_error", "vertical error (m, UAV above deck +)", "{:+.4f}"),
    ("horizontal_error", "horizontal error (m)", "{:.4f}"),
    ("sink_rate_relative", "sink rate relative to the deck (m/s)", "{:.3f}"),
    ("time", "touchdown time (s)", "{:.3f}"),
    ("x", "touchdown x (m)", "{:.2f}"),
    ("mode_switch_time", "switch to final phase (s)", "{:.2f}"),
    ("mpc_steps", "MPC solves (steps)", "{}"),
    ("mpc_unsolved", "MPC steps not solved", "{}"),
    ("fallback_count", "LQTI fallbacks in final phase", "{}"),
    ("solve_time_median_ms", "MPC solve time median (ms)", "{:.3f}"),
    ("solve_time_max_ms", "MPC solve time max (ms)", "{:.3f}"),
    ("iterations_max", "MPC iterations max", "{}"),
    ("file", "file", "{}"),
    ("status", "file status", "{}"),
)
FILE_ROWS = ("file", "status")        # in the HTML table and the JSON, not in the text table


def table_rows(rows: list[dict]) -> tuple:
    """The table's (key, heading, format) rows for these runs: the deck's too when some run has them."""
    if any(key in row for row in rows for key, _, _ in DECK_ROWS):
        return TABLE_ROWS[:-len(FILE_ROWS)] + DECK_ROWS + TABLE_ROWS[-len(FILE_ROWS):]
    return TABLE_ROWS


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _mpc_figures(diag: dict) -> dict:
    n = len(diag.get("t", ()))
    if not n:
        return {"mpc_steps": 0, "mpc_unsolved": 0, "solve_time_median_ms": None, "solve_time_max_ms": None,
                "iterations_max": None}
    return {"mpc_steps": n, "mpc_unsolved": int(np.sum(diag["solved"] == 0)),
            "solve_time_median_ms": _finite(np.median(diag["solve_time"]) * 1e3),
            "solve_time_max_ms": _finite(np.max(diag["solve_time"]) * 1e3),
            "iterations_max": int(np.max(diag["iterations"]))}


def table_row(run: RunData) -> dict:
    """One run's column of the touchdown table: the recorded result (None where missing) and the MPC's figures."""
    if run.result is not None:
        result = run.result.to_dict()
    else:                         # no result recorded: what the recorded statuses tell
        result = dict.fromkeys(f.name for f in fields(RunResult))
        result["mode_switch_time"] = run.switch_time
    status = "complete" if run.complete else f"INCOMPLETE RUN: {run.problem}"
    if run.recovered:
        status += f" (recovered from {run.recovered.get('source', '?')})"
    return {"label": run.label, **result, "controller": result["controller"] or run.controller or None,
            **_mpc_figures(run.diag), "fallback_count": run.fallback_count, **deck_row(run), "file": str(run.path),
            "complete": run.complete, "status": status}


def cell(value, fmt: str) -> str:
    """A table cell: the value formatted, '-' where there is none."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return fmt.format(value)


def text_table(rows: list[dict]) -> str:
    """The table as printed: one column per run, side by side in the given order."""
    shown = [(key, heading, fmt) for key, heading, fmt in table_rows(rows) if key not in FILE_ROWS]
    width = max(len(heading) for _, heading, _ in shown)
    cols = [[cell(row.get(key), fmt) for key, _, fmt in shown] for row in rows]
    labels = [row["label"] for row in rows]
    col_width = [max(len(label), *(len(c) for c in col)) for label, col in zip(labels, cols, strict=True)]

    def line(first: str, cells) -> str:
        return first.ljust(width) + "  " + "  ".join(c.rjust(w) for c, w in zip(cells, col_width, strict=True))

    lines = [f"touchdown (as recorded by the supervisor, {TOUCHDOWN.name}):", line("", labels)]
    lines += [line(heading, [col[i] for col in cols]) for i, (_, heading, _) in enumerate(shown)]
    return "\n".join(lines)


def touchdown_json(rows: list[dict]) -> str:
    """The rows as JSON (touchdown.json): null for a missing value; ValueError rather than a NaN written."""
    return json.dumps(rows, indent=2, allow_nan=False) + "\n"
