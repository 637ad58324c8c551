"""A campaign's figures (PNG): CDFs per cell and controller, touchdown dispersion on the deck, outcome rates.

Drawn from the touchdowns' rows only (a wave-off has no touchdown point); every figure has
one row of panels per cell and one colour per controller, the same colours throughout.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")          # no display, set before anything draws

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .statistics import RATES, Group, geometry_of  # noqa: E402

DPI = 90
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#7f7f7f")


def _panels(rows: int, cols: int, height: float = 2.6, width: float = 10.0):
    fig = Figure(figsize=(width, rows * height + 0.6), dpi=DPI)
    axes = fig.subplots(rows, cols, squeeze=False)
    inch = rows * height + 0.6
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.55 / inch, top=1 - 0.45 / inch, hspace=0.9 / height,
                        wspace=0.22)
    for ax in axes.flat:
        ax.grid(True, alpha=0.35)
    return fig, axes


def _save(fig: Figure, out: Path, name: str) -> str:
    fig.savefig(out / name, dpi=DPI)
    return name


def _touchdowns(columns: Mapping[str, np.ndarray], cell: int, controller: int) -> np.ndarray:
    return (columns["cell_index"] == cell) & (columns["controller_index"] == controller) & (
        columns["outcome"] == "touchdown")


def _ecdf(ax, values: np.ndarray, color: str, label: str) -> None:
    values = np.sort(values[np.isfinite(values)])
    if values.size:
        ax.step(values, np.arange(1, values.size + 1) / values.size, where="post", color=color, label=label)


def fig_cdfs(columns, cells: list[tuple[int, str]], controllers: list[tuple[int, str]], out: Path) -> str:
    fig, axes = _panels(len(cells), 2)
    for row, (cell, label) in enumerate(cells):
        ax_v, ax_s = axes[row]
        geometry = geometry_of(columns, columns["cell_index"] == cell)
        for k, name in controllers:
            mask = _touchdowns(columns, cell, k)
            color = COLORS[k % len(COLORS)]
            _ecdf(ax_v, np.abs(np.asarray(columns["vertical_error"][mask], float)), color, name)
            _ecdf(ax_s, np.asarray(columns["sink_rate_relative"][mask], float), color, name)
        if any(line.get_xdata().size and np.min(line.get_xdata()) > 0 for line in ax_v.get_lines()):
            ax_v.set_xscale("log")
        ax_s.axvline(geometry.sink_rate_limit, color="k", ls="--", lw=0.8, label="hard-landing limit")
        ax_v.set_title(f"{label}: |vertical error| at touchdown", fontsize=9)
        ax_s.set_title(f"{label}: sink rate relative to the deck", fontsize=9)
        ax_v.set_ylabel("fraction of touchdowns")
        ax_v.set_xlabel("m")
        ax_s.set_xlabel("m/s")
        if ax_v.get_legend_handles_labels()[0]:      # a cell without touchdowns draws no curve
            ax_v.legend(fontsize=7, loc="lower right")
    return _save(fig, out, "cdf.png")


def fig_deck(columns, cells: list[tuple[int, str]], controllers: list[tuple[int, str]], out: Path) -> str:
    """Touchdown point along the deck against sink rate, with the cell's ramp, wires and limits drawn."""
    fig, axes = _panels(len(cells), 1, height=2.8)
    for row, (cell, label) in enumerate(cells):
        ax = axes[row, 0]
        geometry = geometry_of(columns, columns["cell_index"] == cell)
        wires = geometry.wires
        left = -geometry.ramp_distance - 10.0
        right = (wires[-1] if wires.size else 0.0) + 2.0 * geometry.wire_spacing
        ax.axvspan(left, -geometry.ramp_distance, color="#bbbbbb", alpha=0.5, label="aft of the ramp")
        ax.axvline(-geometry.ramp_distance, color="k", lw=1.5)
        ax.text(-geometry.ramp_distance, 0.03, " ramp", transform=ax.get_xaxis_transform(), fontsize=7)
        for n, x in enumerate(wires, start=1):
            ax.axvline(x, color="#555", lw=0.8, ls=":")
            ax.text(x, 0.03, f" {n}", transform=ax.get_xaxis_transform(), fontsize=7,
                    weight="bold" if n == geometry.target_wire else "normal")
        ax.axhline(geometry.sink_rate_limit, color="k", ls="--", lw=0.8, label="hard-landing limit")
        for k, name in controllers:
            mask = _touchdowns(columns, cell, k)
            x = np.asarray(columns["touchdown_x_on_deck"][mask], float)
            v = np.asarray(columns["sink_rate_relative"][mask], float)
            beyond = x > right          # bolters far down the deck (or +inf) are drawn at the edge
            color = COLORS[k % len(COLORS)]
            ax.scatter(np.where(beyond, right, x), v, s=10, color=color, alpha=0.7, label=name, marker="o")
            if beyond.any():
                ax.scatter(np.full(beyond.sum(), right), v[beyond], s=30, color=color, marker=">")
        ax.set_xlim(left, right + 1.0)
        ax.set_title(f"{label}: touchdown point along the deck (0: aim point; wires dotted, target bold)",
                     fontsize=9)
        ax.set_xlabel("m along the deck, forward")
        ax.set_ylabel("sink rate m/s")
        ax.legend(fontsize=7, loc="upper left")
    return _save(fig, out, "deck.png")


def fig_rates(groups: list[Group], controllers: list[tuple[int, str]], out: Path) -> str:
    """Counted rates with their Wilson intervals, per cell and controller."""
    cells = list(dict.fromkeys(g.cell for g in groups))
    fig, axes = _panels(len(cells), 1, height=2.4)
    index = {name: k for k, name in controllers}
    width = 0.8 / max(1, len(controllers))
    for row, cell in enumerate(cells):
        ax = axes[row, 0]
        for j, g in enumerate([g for g in groups if g.cell == cell]):
            k = index.get(g.controller, j)
            x = np.arange(len(RATES)) + (j - (len(controllers) - 1) / 2) * width
            values = np.array([g.rates[r].value for r in RATES])
            low = np.array([g.rates[r].low for r in RATES])
            high = np.array([g.rates[r].high for r in RATES])
            ax.bar(x, values, width, color=COLORS[k % len(COLORS)], label=g.controller, alpha=0.8)
            ax.errorbar(x, values, yerr=[values - low, high - values], fmt="none", ecolor="k", lw=0.8, capsize=2)
        ax.set_xticks(np.arange(len(RATES)), [r.replace("_", " ") for r in RATES], fontsize=8)
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("rate")
        ax.set_title(f"{cell}: outcome rates, 95 % Wilson intervals", fontsize=9)
        ax.legend(fontsize=7)
    return _save(fig, out, "rates.png")
