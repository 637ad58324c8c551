"""The landing report of recorded runs: figures like the paper's Figs. 5-9, MPC diagnostics, Table 2.

    python -m acls_control.report RUN.mcap [RUN2.mcap ...] [--out DIR]

Writes a self-contained folder (default: `report/` beside the first run's file): PNG figures
and an `index.html` that references them by relative path (no scripts, no external
resources: it reads offline), plus `touchdown.json` with the table's numbers. The touchdown
table is printed to stdout as well. Several runs are overlaid in the figures and side by side
in the table (e.g. LQTI only next to LQTI+MPC).

Every number shown is read from the MCAP file: the TouchdownResult the supervisor published,
the states, guidance, supervisor status and MPC diagnostics as recorded; nothing is recomputed
from a model (the only constants used are the input limits drawn as reference lines, from
acls_sim.uav.InputLimits, and the final-phase throttle floor from the recorded scenario).

A truncated file (recorder killed: no footer) is reported as far as it is readable, with an
"INCOMPLETE RUN" note in the HTML and on stdout; a file that is not one of our runs is an
error (exit code 2, one line on stderr). `write_report(paths, out_dir)` returns the
index.html path (the launcher's entry point).
"""
from __future__ import annotations

import argparse
import html
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")          # no display, set before anything draws

import numpy as np  # noqa: E402
import yaml  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from acls_graph.recording import RunFileError, read_run  # noqa: E402

UAV_STATE = "/acls/uav_state"
DECK_STATE = "/acls/deck_state"
GUIDANCE = "/acls/guidance"
STATUS = "/acls/supervisor/status"
DIAGNOSTICS = "/acls/mpc/diagnostics"
TOUCHDOWN = "/acls/touchdown"
SCENARIO = "/acls/scenario"
MODE_FINAL = 1
PREDICTION_INSTANTS = 4
DPI = 90
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#7f7f7f")
CONTROLLER_LABELS = {"lqti": "LQTI only", "lqti+mpc": "LQTI+MPC"}
_NS = 1e9


# --------------------------------------------------------------------------------------------- data

@dataclass
class RunData:
    """What the report shows of one run, as read from its file."""

    path: Path
    label: str = ""
    complete: bool = True
    problem: str = ""
    recovered: dict = field(default_factory=dict)
    controller: str = ""
    scenario: dict = field(default_factory=dict)
    scenario_yaml: str = ""
    parameters: dict = field(default_factory=dict)     # node -> YAML text
    result: dict | None = None                         # TouchdownResult fields
    switch_time: float = math.nan                      # s, start of the final phase
    fallback_count: int | None = None
    counts: dict = field(default_factory=dict)
    uav: dict = field(default_factory=dict)            # name -> np.ndarray
    deck: dict = field(default_factory=dict)
    guidance: dict = field(default_factory=dict)
    status: dict = field(default_factory=dict)
    diag: dict = field(default_factory=dict)
    predictions: list = field(default_factory=list)    # per diagnostics message: dict of arrays

    @property
    def has_mpc(self) -> bool:
        return len(self.diag.get("t", ())) > 0

    @property
    def end_time(self) -> float:
        t = self.uav.get("t")
        return float(t[-1]) if t is not None and len(t) else 0.0


def _columns(messages, fields: dict) -> dict:
    """{name: array} of message attributes (dotted paths allowed), plus 't' (log time, s)."""
    out = {"t": np.array([t / _NS for t, _ in messages], dtype=float)}
    for name, attr in fields.items():
        out[name] = np.array([getattr(m, attr) for _, m in messages], dtype=float)
    return out


def _result_dict(msg) -> dict:
    return {"outcome": msg.outcome_name, "reason": msg.reason, "controller": msg.controller,
            "time": float(msg.time), "step": int(msg.step), "x": float(msg.x),
            "vertical_error": float(msg.vertical_error), "horizontal_error": float(msg.horizontal_error),
            "sink_rate_relative": float(msg.sink_rate_relative), "mode_switch_time": float(msg.mode_switch_time),
            "mode_switch_step": int(msg.mode_switch_step)}


def load_run(path: str | Path) -> RunData:
    """A run file's report data; RunFileError for what is not one of our runs."""
    run = read_run(path)
    data = RunData(path=Path(path), complete=run.complete, problem=run.problem,
                   recovered=dict(run.metadata.get("recovered", {})))
    msgs = run.messages
    data.counts = {topic: len(items) for topic, items in sorted(msgs.items())}
    scenario_text = run.metadata.get("scenario", {}).get("yaml", "")
    if not scenario_text and msgs.get(SCENARIO):
        scenario_text = msgs[SCENARIO][0][1].data        # a truncated file has no metadata records
    data.scenario_yaml = scenario_text
    try:
        data.scenario = yaml.safe_load(scenario_text) or {} if scenario_text else {}
    except yaml.YAMLError:
        data.scenario = {}
    if not isinstance(data.scenario, dict):
        data.scenario = {}
    data.parameters = {name.split(":", 1)[1]: record.get("yaml", "")
                       for name, record in sorted(run.metadata.items()) if name.startswith("parameters:")}
    if not data.parameters:
        for _, m in msgs.get("/acls/parameters", []):
            try:
                data.parameters[str(yaml.safe_load(m.data).get("node", "?"))] = m.data
            except (yaml.YAMLError, AttributeError):
                pass
    data.uav = _columns(msgs.get(UAV_STATE, []), {
        "x": "x", "altitude": "altitude", "speed": "speed", "alpha": "alpha", "theta": "theta",
        "q": "pitch_rate", "throttle": "throttle", "elevator": "elevator", "step": "step"})
    data.deck = _columns(msgs.get(DECK_STATE, []), {"x": "x", "heave": "heave"})
    data.guidance = _columns(msgs.get(GUIDANCE, []), {
        "deviation": "deviation", "horizontal_range": "horizontal_range", "time_to_go": "time_to_go",
        "height_above_deck": "height_above_deck"})
    data.status = _columns(msgs.get(STATUS, []), {"mode": "mode", "fallback_count": "fallback_count"})
    diagnostics = msgs.get(DIAGNOSTICS, [])
    data.diag = _columns(diagnostics, {"solve_time": "solve_time", "step_time": "step_time",
                                       "iterations": "iterations", "solved": "solved",
                                       "status": "solver_status", "horizon": "horizon"})
    data.predictions = [
        {"t0": t / _NS, "time": np.asarray(m.prediction_time, dtype=float),
         "altitude": np.asarray(m.predicted_altitude, dtype=float),
         "deck": np.asarray(m.predicted_deck_heave, dtype=float),
         "deviation": np.asarray(m.predicted_deviation, dtype=float),
         "range": np.asarray(m.predicted_horizontal_range, dtype=float),
         "touchdown_in_horizon": bool(m.touchdown_in_horizon)}
        for t, m in diagnostics]
    if msgs.get(TOUCHDOWN):
        data.result = _result_dict(msgs[TOUCHDOWN][-1][1])
    if data.result is not None and math.isfinite(data.result["mode_switch_time"]):
        data.switch_time = data.result["mode_switch_time"]
    else:                                   # no result (truncated): the first final-phase status
        final = np.flatnonzero(data.status["mode"] == MODE_FINAL)
        if len(final):
            data.switch_time = float(data.status["t"][final[0]])
    if len(data.status["t"]):
        data.fallback_count = int(data.status["fallback_count"][-1])
    controller = data.result["controller"] if data.result else ""
    if not controller:
        controller = str((data.scenario.get("controller") or {}).get("kind", ""))
    data.controller = controller
    return data


def _label_runs(runs: list[RunData]) -> None:
    base = [CONTROLLER_LABELS.get(r.controller, r.controller or f"run {i + 1}") for i, r in enumerate(runs)]
    for i, run in enumerate(runs):
        label = base[i]
        if base.count(label) > 1:
            label = f"{label} ({run.path.parent.name or run.path.stem})"
            if [f"{b} ({r.path.parent.name or r.path.stem})" for b, r in zip(base, runs)].count(label) > 1:
                label = f"{base[i]} #{i + 1}"
        run.label = label + ("" if run.complete else " [INCOMPLETE]")


# --------------------------------------------------------------------------------------------- table

TABLE_ROWS = (
    # key, heading, format
    ("controller", "controller", "{}"),
    ("outcome", "outcome", "{}"),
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


def table_row(run: RunData) -> dict:
    """One run's column of the touchdown table (numbers as recorded; None where missing)."""
    r = run.result or {}
    diag = run.diag
    n = len(diag.get("t", ()))
    row = {
        "label": run.label,
        "controller": r.get("controller") or run.controller or None,
        "outcome": r.get("outcome"),
        "reason": r.get("reason"),
        "vertical_error": r.get("vertical_error"),
        "horizontal_error": r.get("horizontal_error"),
        "sink_rate_relative": r.get("sink_rate_relative"),
        "time": r.get("time"),
        "x": r.get("x"),
        "step": r.get("step"),
        "mode_switch_time": r.get("mode_switch_time", run.switch_time if math.isfinite(run.switch_time) else None),
        "mpc_steps": n,
        "mpc_unsolved": int(np.sum(diag["solved"] == 0)) if n else 0,
        "fallback_count": run.fallback_count,
        "solve_time_median_ms": float(np.median(diag["solve_time"]) * 1e3) if n else None,
        "solve_time_max_ms": float(np.max(diag["solve_time"]) * 1e3) if n else None,
        "iterations_max": int(np.max(diag["iterations"])) if n else None,
        "file": str(run.path),
        "complete": run.complete,
        "status": "complete" if run.complete else f"INCOMPLETE RUN: {run.problem}",
    }
    for key, value in row.items():          # NaN/inf (e.g. no switch, an aborted run): "missing" in JSON
        if isinstance(value, float) and not math.isfinite(value):
            row[key] = None
    if run.recovered:
        row["status"] += f" (recovered from {run.recovered.get('source', '?')})"
    return row


def _cell(value, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return fmt.format(value)


def text_table(rows: list[dict]) -> str:
    width = max(len(h) for _, h, _ in TABLE_ROWS)
    cols = [[_cell(row.get(key), fmt) for key, _, fmt in TABLE_ROWS] for row in rows]
    col_width = [max(len(row["label"]), *(len(c) for c in col[:-2])) for row, col in zip(rows, cols)]
    lines = ["touchdown (as recorded by the supervisor, /acls/touchdown):",
             " " * width + "  " + "  ".join(row["label"].rjust(w) for row, w in zip(rows, col_width))]
    for i, (key, heading, _) in enumerate(TABLE_ROWS):
        if key in ("file", "status"):
            continue
        lines.append(heading.ljust(width) + "  " + "  ".join(col[i].rjust(w) for col, w in zip(cols, col_width)))
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------- figures

def _figure(rows: int, height: float = 3.0, width: float = 10.0, sharex: bool = True):
    fig = Figure(figsize=(width, rows * height), dpi=DPI)
    axes = fig.subplots(rows, 1, sharex=sharex, squeeze=False)[:, 0]
    # fixed margins: a layout engine (constrained/tight) would lay each figure out again, twice the cost
    inch = rows * height
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.55 / inch, top=1 - 0.35 / inch,
                        hspace=(0.75 if sharex else 1.35) / height)
    for ax in axes:
        ax.grid(True, alpha=0.35)
    return fig, axes


def _save(fig: Figure, out_dir: Path, name: str) -> str:
    fig.savefig(out_dir / name, dpi=DPI)
    return name


def _switch_lines(ax, runs: list[RunData], colors) -> None:
    for run, color in zip(runs, colors):
        if math.isfinite(run.switch_time):
            ax.axvline(run.switch_time, color=color, linestyle=":", linewidth=1.0)


def _touchdown_marks(ax, runs, colors, axis: str) -> None:
    for run, color in zip(runs, colors):
        if run.result is not None and run.result["outcome"] == "touchdown":
            ax.axvline(run.result["time" if axis == "t" else "x"], color=color, linestyle="--", linewidth=0.8,
                       alpha=0.7)


def _window(values: np.ndarray, t: np.ndarray, start: float) -> np.ndarray:
    return values[t >= start] if len(t) else values


def fig_trajectories(runs, colors, out_dir: Path, final: bool) -> str:
    """Paper Fig. 5 (whole approach) or Fig. 6 (final phase): UAV altitude and deck heave vs x and vs t."""
    fig, axes = _figure(3 if final else 2, sharex=False)
    starts = [r.switch_time for r in runs if math.isfinite(r.switch_time)]
    start = (min(starts) - 0.5) if (final and starts) else -math.inf
    for run, color in zip(runs, colors):
        u, d = run.uav, run.deck
        ut, dt = u["t"] >= start, d["t"] >= start
        axes[0].plot(u["x"][ut], u["altitude"][ut], color=color, linewidth=1.4, label=f"UAV, {run.label}")
        axes[0].plot(d["x"][dt], d["heave"][dt], color=color, linewidth=1.0, linestyle="--",
                     label=f"deck, {run.label}")
        axes[1].plot(u["t"][ut], u["altitude"][ut], color=color, linewidth=1.4, label=f"UAV, {run.label}")
        axes[1].plot(d["t"][dt], d["heave"][dt], color=color, linewidth=1.0, linestyle="--",
                     label=f"deck, {run.label}")
        if final:
            g = run.guidance
            gt = g["t"] >= start
            axes[2].plot(g["t"][gt], g["height_above_deck"][gt], color=color, linewidth=1.4, label=run.label)
        if run.result is not None and run.result["outcome"] == "touchdown":
            axes[0].axvline(run.result["x"], color=color, linestyle=":", linewidth=0.9)
            axes[1].axvline(run.result["time"], color=color, linestyle=":", linewidth=0.9)
            if final:
                axes[2].plot([run.result["time"]], [run.result["vertical_error"]], "o", color=color,
                             label=f"touchdown error {run.result['vertical_error']:+.3f} m, {run.label}")
    axes[0].invert_xaxis()
    axes[0].set_xlabel("x (m)  (both move toward -x)")
    axes[0].set_ylabel("altitude / heave (m)")
    axes[1].set_xlabel("time (s)")
    axes[1].set_ylabel("altitude / heave (m)")
    axes[0].set_title(("Final phase" if final else "Approach") + ": UAV altitude and deck height vs x")
    axes[1].set_title(("Final phase" if final else "Approach") + ": UAV altitude and deck height vs time")
    if final:
        axes[2].axhline(0.0, color="k", linewidth=0.8)
        axes[2].set_xlabel("time (s)")
        axes[2].set_ylabel("height above deck (m)")
        axes[2].set_title("Final phase: UAV height above the deck (guidance)")
        axes[2].legend(fontsize=8, loc="upper right")
    for ax in axes[:2]:
        ax.legend(fontsize=8, loc="best")
    return _save(fig, out_dir, "fig6_final_phase.png" if final else "fig5_trajectories.png")


def fig_glide_slope(runs, colors, out_dir: Path) -> str:
    """Paper Fig. 7: glide-slope deviation and horizontal range over time."""
    fig, axes = _figure(2)
    for run, color in zip(runs, colors):
        g = run.guidance
        axes[0].plot(g["t"], g["deviation"], color=color, linewidth=1.3, label=run.label)
        axes[1].plot(g["t"], g["horizontal_range"], color=color, linewidth=1.3, label=run.label)
    for ax in axes:
        _switch_lines(ax, runs, colors)
        _touchdown_marks(ax, runs, colors, "t")
    axes[0].axhline(0.0, color="k", linewidth=0.8)
    axes[0].set_ylabel("deviation d (m, + below slope)")
    axes[0].set_title("Glide-slope deviation (dotted: switch to the final phase, dashed: touchdown)")
    axes[1].set_ylabel("horizontal range (m)")
    axes[1].set_xlabel("time (s)")
    axes[1].set_title("Horizontal range to the touchdown point")
    axes[0].legend(fontsize=8)
    return _save(fig, out_dir, "fig7_glide_slope.png")


def fig_inputs(runs, colors, out_dir: Path) -> str:
    """Paper Fig. 8: throttle and elevator (degrees) with their limits."""
    from acls_sim.uav import InputLimits
    limits = InputLimits()
    fig, axes = _figure(2)
    for run, color in zip(runs, colors):
        u = run.uav
        axes[0].step(u["t"], u["throttle"], where="post", color=color, linewidth=1.2, label=run.label)
        axes[1].step(u["t"], np.degrees(u["elevator"]), where="post", color=color, linewidth=1.2, label=run.label)
        floor = (run.scenario.get("controller") or {}).get("mpc_throttle_min")
        if run.has_mpc and floor is not None and math.isfinite(run.switch_time):
            axes[0].hlines(float(floor), run.switch_time, run.end_time, color=color, linestyle="-.",
                           linewidth=1.0, label=f"final-phase throttle floor {float(floor):g}, {run.label}")
    for value in (limits.throttle_min, limits.throttle_max):
        axes[0].axhline(value, color="k", linestyle="--", linewidth=0.9)
    for value in (limits.elevator_min, limits.elevator_max):
        axes[1].axhline(math.degrees(value), color="k", linestyle="--", linewidth=0.9)
    for ax in axes:
        _switch_lines(ax, runs, colors)
    axes[0].set_ylabel("throttle (fraction)")
    axes[0].set_title(f"Throttle applied (limits {limits.throttle_min:g}..{limits.throttle_max:g}, dashed)")
    axes[1].set_ylabel("elevator (deg)")
    axes[1].set_xlabel("time (s)")
    axes[1].set_title(f"Elevator applied (limits {math.degrees(limits.elevator_min):+.0f}.."
                      f"{math.degrees(limits.elevator_max):+.0f} deg, dashed)")
    axes[0].legend(fontsize=8)
    return _save(fig, out_dir, "fig8_inputs.png")


def fig_states(runs, colors, out_dir: Path) -> str:
    """Paper Fig. 9: the UAV states V, alpha, theta, q (absolute)."""
    fig, axes = _figure(4, height=2.3)
    for run, color in zip(runs, colors):
        u = run.uav
        axes[0].plot(u["t"], u["speed"], color=color, linewidth=1.2, label=run.label)
        axes[1].plot(u["t"], np.degrees(u["alpha"]), color=color, linewidth=1.2)
        axes[2].plot(u["t"], np.degrees(u["theta"]), color=color, linewidth=1.2)
        axes[3].plot(u["t"], np.degrees(u["q"]), color=color, linewidth=1.2)
    for ax, ylabel in zip(axes, ("V (m/s)", "alpha (deg)", "theta (deg)", "q (deg/s)")):
        ax.set_ylabel(ylabel)
        _switch_lines(ax, runs, colors)
    axes[0].set_title("UAV states")
    axes[-1].set_xlabel("time (s)")
    axes[0].legend(fontsize=8)
    return _save(fig, out_dir, "fig9_states.png")


def fig_mpc_solver(runs, colors, out_dir: Path) -> str:
    """OSQP solve time and iterations over the final phase (as reported in MpcDiagnostics)."""
    fig, axes = _figure(2, height=2.8)
    for run, color in zip(runs, colors):
        if not run.has_mpc:
            continue
        d = run.diag
        axes[0].plot(d["t"], d["solve_time"] * 1e3, color=color, linewidth=1.0, label=f"solve, {run.label}")
        axes[0].plot(d["t"], d["step_time"] * 1e3, color=color, linewidth=0.8, alpha=0.45, linestyle="--",
                     label=f"prediction build + solve, {run.label}")
        axes[1].plot(d["t"], d["iterations"], color=color, linewidth=1.0, label=run.label)
        unsolved = d["solved"] == 0
        if np.any(unsolved):
            axes[1].plot(d["t"][unsolved], d["iterations"][unsolved], "x", color=color,
                         label=f"not solved, {run.label}")
    axes[0].set_ylabel("time (ms)")
    axes[0].set_yscale("log")
    axes[0].set_title("MPC: OSQP solve time per step (wall)")
    axes[1].set_ylabel("iterations")
    axes[1].set_xlabel("time (s)")
    axes[1].set_title("MPC: OSQP iterations per step")
    axes[0].legend(fontsize=8)
    return _save(fig, out_dir, "mpc_solver.png")


def fig_mpc_prediction(run: RunData, index: int, out_dir: Path) -> str:
    """The MPC's predicted trajectory at a few instants against what happened."""
    fig, axes = _figure(2, height=3.2)
    start = run.predictions[0]["t0"] - 0.2
    u, d, g = run.uav, run.deck, run.guidance
    ut, dt, gt = u["t"] >= start, d["t"] >= start, g["t"] >= start
    axes[0].plot(u["t"][ut], u["altitude"][ut], color="k", linewidth=1.6, label="UAV altitude (flown)")
    axes[0].plot(d["t"][dt], d["heave"][dt], color="0.45", linewidth=1.6, linestyle="--", label="deck (flown)")
    axes[1].plot(g["t"][gt], g["deviation"][gt], color="k", linewidth=1.6, label="deviation (flown)")
    # instants spread over the final phase, among predictions that still span a few nodes
    usable = [k for k, p in enumerate(run.predictions) if len(p["time"]) >= 3] or list(range(len(run.predictions)))
    count = len(usable)
    picks = sorted(set(usable[int(round(i))] for i in np.linspace(0, count - 1, min(PREDICTION_INSTANTS, count))))
    for color, k in zip(COLORS, picks):
        p = run.predictions[k]
        t = p["t0"] + p["time"]
        note = ", touchdown in horizon" if p["touchdown_in_horizon"] else ""
        axes[0].plot(t, p["altitude"], "o-", color=color, markersize=3, linewidth=1.1,
                     label=f"predicted at t={p['t0']:.2f} s{note}")
        axes[0].plot(t, p["deck"], "s--", color=color, markersize=2.5, linewidth=0.9)
        axes[1].plot(t, p["deviation"], "o-", color=color, markersize=3, linewidth=1.1,
                     label=f"predicted at t={p['t0']:.2f} s")
    if run.result is not None and run.result["outcome"] == "touchdown":
        for ax in axes:
            ax.axvline(run.result["time"], color="k", linestyle=":", linewidth=0.9)
    axes[0].set_ylabel("altitude / heave (m)")
    axes[0].set_title(f"MPC predictions ({run.label}): UAV altitude (circles) and deck (squares, dashed)")
    axes[1].axhline(0.0, color="k", linewidth=0.6)
    axes[1].set_ylabel("deviation (m)")
    axes[1].set_xlabel("time (s)")
    axes[1].set_title("MPC predictions: glide-slope deviation")
    axes[0].legend(fontsize=8)
    axes[1].legend(fontsize=8)
    return _save(fig, out_dir, f"mpc_prediction_{index}.png")


# --------------------------------------------------------------------------------------------- HTML

_CSS = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1000px; color: #222; }
table { border-collapse: collapse; margin: 1em 0; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
thead th { background: #eee; }
.incomplete { background: #fde2e1; border: 2px solid #c0392b; padding: 0.6em 1em; font-weight: bold; }
.note { color: #555; font-size: 0.9em; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
pre { background: #f6f6f6; padding: 0.5em; overflow-x: auto; font-size: 0.85em; }
"""


def _html_table(rows: list[dict]) -> str:
    e = html.escape
    head = "".join(f"<th>{e(row['label'])}</th>" for row in rows)
    body = []
    for key, heading, fmt in TABLE_ROWS:
        cells = "".join(f'<td data-key="{key}">{e(_cell(row.get(key), fmt))}</td>' for row in rows)
        body.append(f"<tr><th>{e(heading)}</th>{cells}</tr>")
    return (f'<table id="touchdown"><thead><tr><th>quantity</th>{head}</tr></thead>\n<tbody>\n'
            + "\n".join(body) + "\n</tbody></table>")


def _html(runs: list[RunData], rows: list[dict], figures: list[tuple[str, str]], notes: list[str],
          elapsed_read: float) -> str:
    e = html.escape
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             "<title>acls landing report</title>", f"<style>{_CSS}</style></head><body>",
             "<h1>Landing report</h1>",
             f'<p class="note">{len(runs)} run(s); every number and curve is read from the recorded MCAP '
             f"files (TouchdownResult, states, guidance, supervisor status, MPC diagnostics).</p>"]
    for run in runs:
        if not run.complete:
            parts.append(f'<p class="incomplete">INCOMPLETE RUN: {e(str(run.path))}: {e(run.problem)}. '
                         f"Shown as far as it is readable.</p>")
    for note in notes:
        parts.append(f'<p class="note">{e(note)}</p>')
    parts.append("<h2>Runs</h2><ul>")
    for run in runs:
        state = "complete" if run.complete else "INCOMPLETE"
        extra = f", recovered from {e(run.recovered.get('source', '?'))}" if run.recovered else ""
        parts.append(f"<li><b>{e(run.label)}</b>: <code>{e(str(run.path))}</code> ({state}{extra}; "
                     f"{sum(run.counts.values())} messages)</li>")
    parts.append("</ul>")
    parts.append("<h2>Touchdown (Table 2)</h2>")
    parts.append(_html_table(rows))
    parts.append('<p class="note">Vertical error: UAV altitude minus deck height at the touchdown instant '
                 "(interpolated inside the step by the supervisor); horizontal error is 0 by construction; "
                 "sink rate is relative to the deck, positive down.</p>")
    parts.append("<h2>Figures</h2>")
    for name, caption in figures:
        parts.append(f'<figure><img src="{e(name)}" alt="{e(caption)}"><figcaption>{e(caption)}'
                     f"</figcaption></figure>")
    parts.append("<h2>Configuration as recorded</h2>")
    for run in runs:
        parts.append(f"<details><summary>{e(run.label)}: scenario and node parameters</summary>")
        parts.append(f"<pre>{e(run.scenario_yaml or '(no scenario recorded)')}</pre>")
        for node, text in run.parameters.items():
            parts.append(f"<p><code>{e(node)}</code></p><pre>{e(text)}</pre>")
        parts.append("<p>Messages per topic:</p><pre>"
                     + e("\n".join(f"{t:28s} {n}" for t, n in run.counts.items())) + "</pre></details>")
    parts.append(f'<p class="note">Generated by acls_control.report in {elapsed_read:.2f} s.</p>')
    parts.append("</body></html>")
    return "\n".join(parts)


# --------------------------------------------------------------------------------------------- entry points

@dataclass
class Report:
    index: Path
    rows: list[dict]
    runs: list[RunData]
    figures: list[str]
    seconds: float


def build_report(paths: Sequence[str | Path], out_dir: str | Path | None = None) -> Report:
    """Read the runs, write figures, index.html and touchdown.json; RunFileError for a foreign file."""
    start = time.perf_counter()
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("no run file given")
    runs = [load_run(p) for p in paths]
    _label_runs(runs)
    out = Path(out_dir) if out_dir is not None else paths[0].resolve().parent / "report"
    out.mkdir(parents=True, exist_ok=True)
    colors = [COLORS[i % len(COLORS)] for i in range(len(runs))]
    notes = []
    figures = [
        (fig_trajectories(runs, colors, out, final=False),
         "Fig. 5: approach trajectories of the UAV (solid) and the deck (dashed), vs x and vs time."),
        (fig_trajectories(runs, colors, out, final=True),
         "Fig. 6: final phase (from the switch to the MPC phase): trajectories and height above the deck."),
        (fig_glide_slope(runs, colors, out), "Fig. 7: glide-slope deviation and horizontal range."),
        (fig_inputs(runs, colors, out), "Fig. 8: throttle and elevator applied, with their limits."),
        (fig_states(runs, colors, out), "Fig. 9: UAV states V, alpha, theta, q."),
    ]
    mpc_runs = [(i, run) for i, run in enumerate(runs) if run.has_mpc]
    if mpc_runs:
        figures.append((fig_mpc_solver(runs, colors, out),
                        "MPC: OSQP solve time (and prediction build + solve) and iterations over the final phase."))
        for i, run in mpc_runs:
            figures.append((fig_mpc_prediction(run, i + 1, out),
                            f"MPC predicted trajectories at a few instants against what happened ({run.label})."))
    else:
        notes.append("No MPC diagnostics in these runs (LQTI only): no MPC figures.")
    rows = [table_row(run) for run in runs]
    (out / "touchdown.json").write_text(json.dumps(rows, indent=2, allow_nan=False, default=str) + "\n")
    elapsed = time.perf_counter() - start
    index = out / "index.html"
    index.write_text(_html(runs, rows, figures, notes, elapsed))
    return Report(index, rows, runs, [name for name, _ in figures], time.perf_counter() - start)


def write_report(paths: Sequence[str | Path], out_dir: str | Path | None = None) -> Path:
    """Write the report folder of one or more run files; returns its index.html path.

    `out_dir` defaults to `report/` beside the first run's file. RunFileError when a file is
    not one of our runs; truncated runs are reported as far as readable, marked INCOMPLETE.
    """
    return build_report(paths, out_dir).index


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m acls_control.report",
                                     description="Landing report (figures, touchdown table) of recorded runs.")
    parser.add_argument("runs", nargs="+", type=Path, help="run .mcap files (overlaid in the figures)")
    parser.add_argument("--out", type=Path, help="report folder (default: report/ beside the first run)")
    args = parser.parse_args(argv)
    try:
        report = build_report(args.runs, args.out)
    except RunFileError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"error: {error.filename or ''}: {error.strerror}", file=sys.stderr)
        return 2
    for run in report.runs:
        if not run.complete:
            print(f"INCOMPLETE RUN: {run.path}: {run.problem}")
    print(text_table(report.rows))
    print(f"report: {report.index} ({len(report.figures)} figures, {report.seconds:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
