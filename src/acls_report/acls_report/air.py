"""The air a run flew through: the gust at the UAV and each of its components against the range to the ship's
centre of pitch (one figure per run recorded with an air section; still air has none).

The values are the sim's /acls/air messages (acls_msgs/AirState): MIL-F-8785C's signs, u positive a tailwind
increment along the flight path (less airspeed), w positive down. The total u carries the wake components
projected on the approach; the parts are drawn as the specification states them. A component that is zero all
along (switched off) is left out of the legend.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from acls_sim.air import COMPONENTS

from .figures import _annotate, _figure, _save
from .load import RunData

COLORS = {"free_air": "#1f77b4", "burble": "#d62728", "periodic": "#2ca02c", "random_wake": "#9467bd",
          "dryden": "#8c564b"}


def fig_air(run: RunData, index: int, out_dir: Path) -> str:
    fig, axes = _figure(2, height=3.0)
    a = run.air
    x = a["range"]
    for ax, axis in zip(axes, "uw", strict=True):
        for part in COMPONENTS:
            values = a[f"{axis}_{part}"]
            if np.any(values != 0.0):
                ax.plot(x, values, color=COLORS[part], linewidth=0.9, label=part.replace("_", " "))
        ax.plot(x, a[axis], color="k", linewidth=1.5, label=f"{axis}_g (the gust flown)")
        ax.axhline(0.0, color="k", linewidth=0.5)
        ax.axvline(0.0, color="0.5", linestyle=":", linewidth=0.9)
    mean_wind = float(a["mean_wind"][0]) if len(a["mean_wind"]) else float("nan")
    _annotate(axes, ("u (m/s, + tailwind)", "w (m/s, + down)"),
              (f"The air at the UAV ({run.label}): u along the path; mean wind over the sea {mean_wind:+.2f} m/s "
               "along +x", "w, vertical; dotted: the ship's centre of pitch"),
              xlabel="X, range from the ship's centre of pitch (m, negative aft)")
    axes[0].legend(fontsize=8, ncol=3)
    return _save(fig, out_dir, f"air_{index}.png")


def air_figures(runs: list[RunData], out_dir: Path) -> list[tuple[str, str]]:
    """The air figures of the runs recorded with an air section: [(file name, caption)]."""
    return [(fig_air(run, i + 1, out_dir),
             f"The air at the UAV ({run.label}): the gust u_g, w_g the sim flew and each MIL-F-8785C component "
             "(free air, burble, periodic, random wake; Dryden) against the range to the ship's centre of pitch.")
            for i, run in enumerate(runs) if run.has_air]
