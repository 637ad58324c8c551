"""A campaign's statistics per cell and controller: counted rates, Durand-Teper probabilities, percentiles.

- Counted rates (touchdown, wave-off by reason, bolter, ramp strike, hard landing, aborted,
  error, crashed) over every landing of the group, each with its Wilson score interval
  (scipy's binomtest): with no event in N landings the 95 % upper bound is about 3.8/N.
- Durand and Teper (STI TR-137-1, 1964): Gaussians fitted to the touchdowns' dispersions,
  turned into probabilities: ramp strike Phi(-mu_h / sigma_h) on the hook-to-ramp
  clearance h, clearance below the field minimum Phi((h_min - mu_h) / sigma_h), hard
  landing 1 - Phi((v_lim - mu_v) / sigma_v) on the sink rate relative to the deck, bolter
  1 - Phi((x_last - mu_x) / sigma_x) on the touchdown point along the deck. They reach
  below what the counts can show, as far as the Gaussian holds (the spread of a sigma
  estimated from N points is about 1 / sqrt(2N)).
- Percentiles p50/p95/p99/max of the touchdowns' metrics (min and low percentiles for
  the ramp clearance, where the low tail is the danger).

Input: the result columns as a mapping of name -> numpy array (from store.read()).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import binomtest, norm

from .scoring import DeckGeometry

CONFIDENCE = 0.95
RATES = ("touchdown", "wave_off", "bolter", "ramp_strike", "hard_landing", "aborted", "error", "crashed")
# (column, label, unit, worst tail, absolute value)
PERCENTILE_METRICS = (
    ("vertical_error", "|vertical error|", "m", "high", True),
    ("sink_rate_relative", "sink rate rel. deck", "m/s", "high", False),
    ("distance_to_target_wire", "|distance to target wire|", "m", "high", True),
    ("hook_to_ramp", "hook-to-ramp clearance", "m", "low", False),
    ("max_abs_elevator", "max |elevator|", "rad", "high", False),
    ("mpc_step_time_p99", "MPC step time p99", "s", "high", False),
)
HIGH_LEVELS = (("p50", 50.0), ("p95", 95.0), ("p99", 99.0), ("max", 100.0))
LOW_LEVELS = (("p50", 50.0), ("p5", 5.0), ("p1", 1.0), ("min", 0.0))


@dataclass(frozen=True)
class Rate:
    count: int
    total: int
    low: float
    high: float

    @property
    def value(self) -> float:
        return self.count / self.total if self.total else math.nan


def wilson(count: int, total: int, confidence: float = CONFIDENCE) -> Rate:
    if total == 0:
        return Rate(0, 0, math.nan, math.nan)
    interval = binomtest(count, total).proportion_ci(confidence_level=confidence, method="wilson")
    return Rate(count, total, float(interval.low), float(interval.high))


@dataclass(frozen=True)
class Fitted:
    """A probability from a Gaussian fitted to n finite samples (mean, sample sigma)."""

    probability: float
    mean: float
    sigma: float
    n: int


def _fit(values: np.ndarray) -> tuple[float, float, int]:
    values = values[np.isfinite(values)]
    if values.size < 2:
        return math.nan, math.nan, int(values.size)
    return float(np.mean(values)), float(np.std(values, ddof=1)), int(values.size)


def probability_below(values: np.ndarray, level: float) -> Fitted:
    mean, sigma, n = _fit(values)
    if not sigma > 0.0:      # nan, or every sample the same: the Gaussian degenerates to a step
        p = math.nan if math.isnan(mean) else float(mean < level)
        return Fitted(p, mean, sigma, n)
    return Fitted(float(norm.cdf((level - mean) / sigma)), mean, sigma, n)


def probability_above(values: np.ndarray, level: float) -> Fitted:
    mean, sigma, n = _fit(values)
    if not sigma > 0.0:
        p = math.nan if math.isnan(mean) else float(mean > level)
        return Fitted(p, mean, sigma, n)
    return Fitted(float(norm.sf((level - mean) / sigma)), mean, sigma, n)


def durand_teper(clearance: np.ndarray, sink_rate: np.ndarray, x_on_deck: np.ndarray,
                 geometry: DeckGeometry) -> dict[str, Fitted]:
    return {"ramp_strike": probability_below(clearance, 0.0),
            "ramp_clearance_below_min": probability_below(clearance, geometry.ramp_clearance_min),
            "hard_landing": probability_above(sink_rate, geometry.sink_rate_limit),
            "bolter": probability_above(x_on_deck, geometry.last_wire)}


def percentiles(values: np.ndarray, tail: str) -> dict[str, float]:
    values = values[np.isfinite(values)]
    levels = HIGH_LEVELS if tail == "high" else LOW_LEVELS
    if values.size == 0:
        return {name: math.nan for name, _ in levels}
    return {name: float(np.percentile(values, q)) for name, q in levels}


@dataclass
class Group:
    """The statistics of one cell and controller."""

    cell: str
    controller: str
    landings: int
    rates: dict[str, Rate]
    wave_off_reasons: dict[str, Rate]
    fitted: dict[str, Fitted]
    percentiles: dict[str, dict[str, float]]
    wires: dict[int, int] = field(default_factory=dict)


def _flag(columns: Mapping[str, np.ndarray], name: str, mask: np.ndarray) -> np.ndarray:
    values = columns[name][mask]
    return np.array([bool(v) for v in values if v is not None], dtype=bool)


def group(columns: Mapping[str, np.ndarray], mask: np.ndarray, cell: str, controller: str,
          geometry: DeckGeometry) -> Group:
    n = int(np.count_nonzero(mask))
    outcome = columns["outcome"][mask]
    touchdown = mask & (columns["outcome"] == "touchdown")
    rates = {name: wilson(int(np.count_nonzero(outcome == name)), n)
             for name in ("touchdown", "wave_off", "aborted", "error", "crashed")}
    for name in ("bolter", "ramp_strike", "hard_landing"):
        rates[name] = wilson(int(np.count_nonzero(_flag(columns, name, mask))), n)
    rates = {name: rates[name] for name in RATES}
    kinds = columns["reason_kind"][mask & (columns["outcome"] == "wave_off")]
    reasons = {kind: wilson(int(np.count_nonzero(kinds == kind)), n) for kind in sorted(set(kinds))}
    td = {name: np.asarray(columns[name][touchdown], dtype=float)
          for name in ("hook_to_ramp", "sink_rate_relative", "touchdown_x_on_deck")}
    fitted = durand_teper(td["hook_to_ramp"], td["sink_rate_relative"], td["touchdown_x_on_deck"], geometry)
    table = {}
    for name, _, _, tail, absolute in PERCENTILE_METRICS:
        values = np.asarray(columns[name][touchdown], dtype=float)
        table[name] = percentiles(np.abs(values) if absolute else values, tail)
    wires = {}
    for wire in columns["wire"][touchdown]:
        wires[int(wire)] = wires.get(int(wire), 0) + 1
    return Group(cell, controller, n, rates, reasons, fitted, table, dict(sorted(wires.items())))


def summarise(columns: Mapping[str, np.ndarray], geometry: DeckGeometry) -> list[Group]:
    """One Group per (cell, controller) present, in cell order then controller order."""
    keys = sorted({(int(c), str(cl), int(k), str(ctl)) for c, cl, k, ctl in zip(
        columns["cell_index"], columns["cell"], columns["controller_index"], columns["controller"], strict=True)})
    return [group(columns, (columns["cell_index"] == c) & (columns["controller_index"] == k), label, name, geometry)
            for c, label, k, name in keys]


FAILURE_OUTCOMES = ("wave_off", "aborted", "error", "crashed")


def failure_mask(columns: Mapping[str, np.ndarray]) -> np.ndarray:
    """Landings that did not end in a clean trap: not a touchdown, or a bolter, ramp strike or hard landing."""
    bad = np.isin(columns["outcome"], FAILURE_OUTCOMES)
    for name in ("bolter", "ramp_strike", "hard_landing"):
        bad |= np.array([bool(v) for v in columns[name]], dtype=bool)
    return bad
