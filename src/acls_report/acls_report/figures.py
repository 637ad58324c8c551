"""The report's PNG figures, like the paper's Figs. 5-9, and the MPC's solver and prediction figures.

Each figure overlays every run (one colour a run) and is drawn from the
recorded series only; the only constants are the input limits drawn as
reference lines (acls_sim.uav.InputLimits) and the final-phase throttle floor
of the recorded scenario. Figures are drawn on matplotlib's `Figure` alone
(no pyplot, no display): PNG output uses the Agg canvas.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from acls_sim.uav import InputLimits

from .load import RunData

PREDICTION_INSTANTS = 4
DPI = 90
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#7f7f7f")


def run_colors(runs: list[RunData]) -> list[str]:
    """Each run's colour, the same in every figure."""
    return [COLORS[i % len(COLORS)] for i in range(len(runs))]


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


def _annotate(axes, ylabels, titles=(), xlabel: str = "time (s)") -> None:
    """Axis labels and titles, the x label on the bottom axes, the legend on the top one."""
    for ax, ylabel in zip(axes, ylabels, strict=True):
        ax.set_ylabel(ylabel)
    for ax, title in zip(axes, titles, strict=False):
        ax.set_title(title)
    axes[-1].set_xlabel(xlabel)
    axes[0].legend(fontsize=8)


def _save(fig: Figure, out_dir: Path, name: str) -> str:
    fig.savefig(out_dir / name, dpi=DPI)
    return name


def _switch_lines(ax, runs: list[RunData], colors) -> None:
    for run, color in zip(runs, colors, strict=True):
        if run.switch_time is not None:
            ax.axvline(run.switch_time, color=color, linestyle=":", linewidth=1.0)


def _touchdown_lines(ax, runs: list[RunData], colors) -> None:
    for run, color in zip(runs, colors, strict=True):
        if run.landed:
            ax.axvline(run.result.time, color=color, linestyle="--", linewidth=0.8, alpha=0.7)


def fig_trajectories(runs, colors, out_dir: Path, final: bool) -> str:
    """Paper Fig. 5 (whole approach) or Fig. 6 (final phase): UAV altitude and deck heave vs x and vs t."""
    fig, axes = _figure(3 if final else 2, sharex=False)
    starts = [r.switch_time for r in runs if r.switch_time is not None]
    start = (min(starts) - 0.5) if (final and starts) else -math.inf
    for run, color in zip(runs, colors, strict=True):
        u, d = run.uav, run.deck
        ut, dt = u["t"] >= start, d["t"] >= start
        for ax, axis in zip(axes[:2], ("x", "t"), strict=True):
            ax.plot(u[axis][ut], u["altitude"][ut], color=color, linewidth=1.4, label=f"UAV, {run.label}")
            ax.plot(d[axis][dt], d["heave"][dt], color=color, linewidth=1.0, linestyle="--",
                    label=f"deck, {run.label}")
        if final:
            g = run.guidance
            gt = g["t"] >= start
            axes[2].plot(g["t"][gt], g["height_above_deck"][gt], color=color, linewidth=1.4, label=run.label)
        if run.landed:
            axes[0].axvline(run.result.x, color=color, linestyle=":", linewidth=0.9)
            axes[1].axvline(run.result.time, color=color, linestyle=":", linewidth=0.9)
            if final:
                axes[2].plot([run.result.time], [run.result.vertical_error], "o", color=color,
                             label=f"touchdown error {run.result.vertical_error:+.3f} m, {run.label}")
    axes[0].invert_xaxis()
    axes[0].set_xlabel("x (m)  (both move toward -x)")
    axes[1].set_xlabel("time (s)")
    phase = "Final phase" if final else "Approach"
    for ax, against in zip(axes[:2], ("x", "time"), strict=True):
        ax.set_ylabel("altitude / heave (m)")
        ax.set_title(f"{phase}: UAV altitude and deck height vs {against}")
        ax.legend(fontsize=8, loc="best")
    if final:
        axes[2].axhline(0.0, color="k", linewidth=0.8)
        axes[2].set_xlabel("time (s)")
        axes[2].set_ylabel("height above deck (m)")
        axes[2].set_title("Final phase: UAV height above the deck (guidance)")
        axes[2].legend(fontsize=8, loc="upper right")
    return _save(fig, out_dir, "fig6_final_phase.png" if final else "fig5_trajectories.png")


def fig_glide_slope(runs, colors, out_dir: Path) -> str:
    """Paper Fig. 7: glide-slope deviation and horizontal range over time."""
    fig, axes = _figure(2)
    for run, color in zip(runs, colors, strict=True):
        g = run.guidance
        axes[0].plot(g["t"], g["deviation"], color=color, linewidth=1.3, label=run.label)
        axes[1].plot(g["t"], g["horizontal_range"], color=color, linewidth=1.3, label=run.label)
    for ax in axes:
        _switch_lines(ax, runs, colors)
        _touchdown_lines(ax, runs, colors)
    axes[0].axhline(0.0, color="k", linewidth=0.8)
    _annotate(axes, ("deviation d (m, + below slope)", "horizontal range (m)"),
              ("Glide-slope deviation (dotted: switch to the final phase, dashed: touchdown)",
               "Horizontal range to the touchdown point"))
    return _save(fig, out_dir, "fig7_glide_slope.png")


def fig_inputs(runs, colors, out_dir: Path) -> str:
    """Paper Fig. 8: throttle and elevator (degrees) with their limits."""
    limits = InputLimits()
    fig, axes = _figure(2)
    for run, color in zip(runs, colors, strict=True):
        u = run.uav
        axes[0].step(u["t"], u["throttle"], where="post", color=color, linewidth=1.2, label=run.label)
        axes[1].step(u["t"], np.degrees(u["elevator"]), where="post", color=color, linewidth=1.2, label=run.label)
        floor = (run.scenario.get("controller") or {}).get("mpc_throttle_min")
        if run.has_mpc and floor is not None and run.switch_time is not None:
            axes[0].hlines(float(floor), run.switch_time, run.end_time, color=color, linestyle="-.",
                           linewidth=1.0, label=f"final-phase throttle floor {float(floor):g}, {run.label}")
    for value in (limits.throttle_min, limits.throttle_max):
        axes[0].axhline(value, color="k", linestyle="--", linewidth=0.9)
    for value in (limits.elevator_min, limits.elevator_max):
        axes[1].axhline(math.degrees(value), color="k", linestyle="--", linewidth=0.9)
    for ax in axes:
        _switch_lines(ax, runs, colors)
    _annotate(axes, ("throttle (fraction)", "elevator (deg)"),
              (f"Throttle applied (limits {limits.throttle_min:g}..{limits.throttle_max:g}, dashed)",
               f"Elevator applied (limits {math.degrees(limits.elevator_min):+.0f}.."
               f"{math.degrees(limits.elevator_max):+.0f} deg, dashed)"))
    return _save(fig, out_dir, "fig8_inputs.png")


def fig_states(runs, colors, out_dir: Path) -> str:
    """Paper Fig. 9: the UAV states V, alpha, theta, q (absolute)."""
    fig, axes = _figure(4, height=2.3)
    for run, color in zip(runs, colors, strict=True):
        u = run.uav
        axes[0].plot(u["t"], u["speed"], color=color, linewidth=1.2, label=run.label)
        for ax, name in zip(axes[1:], ("alpha", "theta", "q"), strict=True):
            ax.plot(u["t"], np.degrees(u[name]), color=color, linewidth=1.2)
    for ax in axes:
        _switch_lines(ax, runs, colors)
    _annotate(axes, ("V (m/s)", "alpha (deg)", "theta (deg)", "q (deg/s)"), ("UAV states",))
    return _save(fig, out_dir, "fig9_states.png")


def fig_mpc_solver(runs, colors, out_dir: Path) -> str:
    """OSQP solve time and iterations over the final phase (as reported in MpcDiagnostics)."""
    fig, axes = _figure(2, height=2.8)
    for run, color in zip(runs, colors, strict=True):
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
    axes[0].set_yscale("log")
    _annotate(axes, ("time (ms)", "iterations"),
              ("MPC: OSQP solve time per step (wall)", "MPC: OSQP iterations per step"))
    return _save(fig, out_dir, "mpc_solver.png")


def _prediction_picks(predictions: list[dict]) -> list[int]:
    """A few instants spread over the final phase, among predictions that still span a few nodes."""
    usable = [k for k, p in enumerate(predictions) if len(p["time"]) >= 3] or list(range(len(predictions)))
    count = len(usable)
    return sorted({usable[int(round(i))] for i in np.linspace(0, count - 1, min(PREDICTION_INSTANTS, count))})


def fig_mpc_prediction(run: RunData, index: int, out_dir: Path) -> str:
    """The MPC's predicted trajectory at a few instants against what happened."""
    fig, axes = _figure(2, height=3.2)
    start = run.predictions[0]["t0"] - 0.2
    u, d, g = run.uav, run.deck, run.guidance
    ut, dt, gt = u["t"] >= start, d["t"] >= start, g["t"] >= start
    axes[0].plot(u["t"][ut], u["altitude"][ut], color="k", linewidth=1.6, label="UAV altitude (flown)")
    axes[0].plot(d["t"][dt], d["heave"][dt], color="0.45", linewidth=1.6, linestyle="--", label="deck (flown)")
    axes[1].plot(g["t"][gt], g["deviation"][gt], color="k", linewidth=1.6, label="deviation (flown)")
    for color, k in zip(COLORS, _prediction_picks(run.predictions), strict=False):
        p = run.predictions[k]
        t = p["t0"] + p["time"]
        note = ", touchdown in horizon" if p["touchdown_in_horizon"] else ""
        axes[0].plot(t, p["altitude"], "o-", color=color, markersize=3, linewidth=1.1,
                     label=f"predicted at t={p['t0']:.2f} s{note}")
        axes[0].plot(t, p["deck"], "s--", color=color, markersize=2.5, linewidth=0.9)
        axes[1].plot(t, p["deviation"], "o-", color=color, markersize=3, linewidth=1.1,
                     label=f"predicted at t={p['t0']:.2f} s")
    if run.landed:
        for ax in axes:
            ax.axvline(run.result.time, color="k", linestyle=":", linewidth=0.9)
    axes[1].axhline(0.0, color="k", linewidth=0.6)
    _annotate(axes, ("altitude / heave (m)", "deviation (m)"),
              (f"MPC predictions ({run.label}): UAV altitude (circles) and deck (squares, dashed)",
               "MPC predictions: glide-slope deviation"))
    axes[1].legend(fontsize=8)
    return _save(fig, out_dir, f"mpc_prediction_{index}.png")


def draw_figures(runs: list[RunData], out_dir: Path) -> tuple[list[tuple[str, str]], list[str]]:
    """Every figure of the report written into out_dir: ([(file name, caption)], notes for the page)."""
    colors = run_colors(runs)
    figures = [
        (fig_trajectories(runs, colors, out_dir, final=False),
         "Fig. 5: approach trajectories of the UAV (solid) and the deck (dashed), vs x and vs time."),
        (fig_trajectories(runs, colors, out_dir, final=True),
         "Fig. 6: final phase (from the switch to the MPC phase): trajectories and height above the deck."),
        (fig_glide_slope(runs, colors, out_dir), "Fig. 7: glide-slope deviation and horizontal range."),
        (fig_inputs(runs, colors, out_dir), "Fig. 8: throttle and elevator applied, with their limits."),
        (fig_states(runs, colors, out_dir), "Fig. 9: UAV states V, alpha, theta, q."),
    ]
    mpc_runs = [(i, run) for i, run in enumerate(runs) if run.has_mpc]
    if not mpc_runs:
        return figures, ["No MPC diagnostics in these runs (LQTI only): no MPC figures."]
    figures.append((fig_mpc_solver(runs, colors, out_dir),
                    "MPC: OSQP solve time (and prediction build + solve) and iterations over the final phase."))
    for i, run in mpc_runs:
        figures.append((fig_mpc_prediction(run, i + 1, out_dir),
                        f"MPC predicted trajectories at a few instants against what happened ({run.label})."))
    return figures, []
