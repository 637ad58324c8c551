"""The ramp crossing of a run on a ship: the hook's and the ramp's heights through it, and the clearance the MPC
planned against the one flown (one figure per run that passed a ship's ramp).

The ship's deck (ramp distance d aft of the touchdown point, minimum clearance, the UAV's hook offset) is the
recorded scenario's (`Scenario.deck_geometry`); the ramp's height is the recorded deck's, z_TD - d theta (as
`acls_control.ramp_knowledge` forecasts it), the hook's the UAV's altitude less its offset. The crossing is the
instant the UAV's range to the touchdown point falls to d (interpolated between steps); the clearance there is
the run result's. The MPC's planned clearances are its diagnostics' (`ramp_clearance_planned`, each at the step
it was planned, with the clearance demanded), present when its ramp guard posed the constraint. The paper's
heaving deck has no ship and no ramp: no figure.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from acls_sim.scenario import ScenarioError, scenario_from_dict

from .figures import _annotate, _figure, _save
from .load import RunData

BEFORE = 3.0      # s drawn before the crossing


def deck_geometry(run: RunData):
    """The ship's deck of the run's scenario; None without a ship (or a scenario this version cannot read)."""
    try:
        scenario = scenario_from_dict(run.scenario)
    except (ScenarioError, TypeError, ValueError):
        return None
    return None if scenario.sea_deck() is None else scenario.deck_geometry()


def crossing_time(run: RunData, ramp_distance: float) -> float | None:
    """s, when the UAV's range to the touchdown point fell to the ramp distance; None if it never did."""
    u, d = run.uav, run.deck
    n = min(len(u["t"]), len(d["t"]))
    if n < 2:
        return None
    aft = (u["x"][:n] - d["x"][:n]) - ramp_distance
    past = np.flatnonzero((aft[:-1] > 0.0) & (aft[1:] <= 0.0))
    if past.size == 0:
        return None
    k = int(past[0])
    f = aft[k] / (aft[k] - aft[k + 1])
    return float(u["t"][k] + f * (u["t"][k + 1] - u["t"][k]))


def fig_ramp(run: RunData, index: int, out_dir: Path, geometry, crossing: float) -> str:
    fig, axes = _figure(2, height=3.0)
    u, d, g = run.uav, run.deck, run.diag
    end = run.result.time if run.landed else crossing + 1.0
    ut, dt = (u["t"] >= crossing - BEFORE) & (u["t"] <= end), (d["t"] >= crossing - BEFORE) & (d["t"] <= end)
    ramp = d["heave"][dt] - geometry.ramp_distance * d["pitch"][dt]
    axes[0].plot(u["t"][ut], u["altitude"][ut] - geometry.hook_offset, color="k", linewidth=1.6, label="hook")
    axes[0].plot(d["t"][dt], ramp, color="#d62728", linewidth=1.4, label=f"ramp ({geometry.ramp_distance:g} m aft)")
    axes[0].plot(d["t"][dt], d["heave"][dt], color="0.45", linewidth=1.2, linestyle="--", label="touchdown point")
    minimum = geometry.ramp_clearance_min
    axes[1].axhline(minimum, color="#d62728", linewidth=1.0, linestyle="--", label=f"minimum {minimum:g} m")
    planned = np.asarray(g.get("ramp_active", ()), dtype=float) > 0.5
    if planned.any():
        axes[1].plot(g["t"][planned], g["ramp_planned"][planned], "o", color="#1f77b4", markersize=3,
                     label="MPC: planned at the crossing")
        axes[1].plot(g["t"][planned], g["ramp_demanded"][planned], "-", color="#2ca02c", linewidth=1.0,
                     label="MPC: demanded (minimum + k std)")
    flown = None if run.result is None else run.result.ramp_clearance
    if flown is not None:
        axes[1].plot([crossing], [flown], "*", color="k", markersize=11, label=f"flown: {flown:.2f} m")
    for ax in axes:
        ax.axvline(crossing, color="k", linestyle=":", linewidth=0.9)
    _annotate(axes, ("height (m)", "hook clearance (m)"),
              (f"Ramp crossing ({run.label}): hook and ramp heights; dotted: the crossing",
               "Hook clearance over the ramp at the crossing: planned each step, and flown"))
    axes[1].legend(fontsize=8)
    return _save(fig, out_dir, f"ramp_{index}.png")


def ramp_figures(runs: list[RunData], out_dir: Path) -> list[tuple[str, str]]:
    """The ramp figures of the runs that passed a ship's ramp: [(file name, caption)]."""
    figures = []
    for i, run in enumerate(runs):
        geometry = deck_geometry(run)
        crossing = None if geometry is None else crossing_time(run, geometry.ramp_distance)
        if crossing is None:
            continue
        figures.append((fig_ramp(run, i + 1, out_dir, geometry, crossing),
                        f"Ramp crossing ({run.label}): the hook and the ramp {geometry.ramp_distance:g} m aft of the "
                        "touchdown point; below, the hook's clearance over the ramp the MPC planned at each step its "
                        "ramp guard was posed, the clearance it demanded, and the clearance flown."))
    return figures
