"""A campaign's statistics per cell and controller: counted rates, Durand-Teper probabilities, percentiles.

- Counted rates (touchdown, wave-off by reason, bolter, ramp strike, hard landing, aborted,
  error, crashed) and the field's verdicts (acls_sim.verdict: trap, landed, bolter, ramp
  strike, hard landing, clearance below the minimum, wave-off, no landing) over every landing
  of the group, each with its Wilson score interval
  (scipy's binomtest): with no event in N landings the 95 % upper bound is about 3.8/N.
- Durand and Teper (STI TR-137-1, 1964): Gaussians fitted to the touchdowns' dispersions,
  turned into probabilities: ramp strike Phi(-mu_h / sigma_h) on the hook-to-ramp
  clearance h, clearance below the field minimum Phi((h_min - mu_h) / sigma_h), hard
  landing 1 - Phi((v_lim - mu_v) / sigma_v) on the sink rate relative to the deck, bolter
  1 - Phi((x_last - mu_x) / sigma_x) on the touchdown point along the deck. They reach
  below what the counts can show, as far as the Gaussian holds (the spread of a sigma
  estimated from N points is about 1 / sqrt(2N)). Each row brings the limits it was scored
  with (the ship's deck: a dispersed lever arm moves the ramp row by row), so the fit is of
  each landing's margin to its own limit; a ship without wires has no bolters (probability 0).
- Percentiles p50/p95/p99/max of the touchdowns' metrics (min and low percentiles for
  the ramp clearance, where the low tail is the danger).

Input: the result columns as a mapping of name -> numpy array (from store.read()).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields

import numpy as np
from scipy.stats import binomtest, norm

from acls_sim.deck_geometry import DeckGeometry
from acls_sim.verdict import SUCCESSES, VERDICTS

# the limits of rows stored before each row recorded its deck (the one layout every ship was scored on)
_OLD_LIMITS = DeckGeometry()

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


def _column(columns: Mapping[str, np.ndarray], name: str, mask: np.ndarray, old: float) -> np.ndarray:
    if name not in columns:
        return np.full(int(np.count_nonzero(mask)), old)
    return np.asarray(columns[name][mask], dtype=float)


def durand_teper(columns: Mapping[str, np.ndarray], touchdown: np.ndarray) -> dict[str, Fitted]:
    """The probabilities fitted to the touchdowns' margins, each to its row's own limit."""
    def values(name: str) -> np.ndarray:
        return np.asarray(columns[name][touchdown], dtype=float)

    clearance = values("hook_to_ramp")
    minimum = _column(columns, "ramp_clearance_min", touchdown, _OLD_LIMITS.ramp_clearance_min)
    limit = _column(columns, "sink_rate_limit", touchdown, _OLD_LIMITS.sink_rate_limit)
    last_wire = _column(columns, "last_wire", touchdown, _OLD_LIMITS.last_wire)
    wired = np.isfinite(last_wire)
    bolter = probability_above(values("touchdown_x_on_deck")[wired] - last_wire[wired], 0.0)
    if clearance.size and not wired.any():
        bolter = Fitted(0.0, math.nan, math.nan, 0)          # no wires, no bolters
    return {"ramp_strike": probability_below(clearance, 0.0),
            "ramp_clearance_below_min": probability_below(clearance - minimum, 0.0),
            "hard_landing": probability_above(values("sink_rate_relative") - limit, 0.0),
            "bolter": bolter}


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
    verdicts: dict[str, Rate]
    percentiles: dict[str, dict[str, float]]
    wires: dict[int, int] = field(default_factory=dict)


def _flag(columns: Mapping[str, np.ndarray], name: str, mask: np.ndarray) -> np.ndarray:
    values = columns[name][mask]
    return np.array([bool(v) for v in values if v is not None], dtype=bool)


def group(columns: Mapping[str, np.ndarray], mask: np.ndarray, cell: str, controller: str) -> Group:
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
    fitted = durand_teper(columns, touchdown)
    verdict = columns["verdict"][mask] if "verdict" in columns else np.array([None] * n)
    verdicts = {name: wilson(int(np.count_nonzero(verdict == name)), n) for name in VERDICTS}
    table = {}
    for name, _, _, tail, absolute in PERCENTILE_METRICS:
        values = np.asarray(columns[name][touchdown], dtype=float)
        table[name] = percentiles(np.abs(values) if absolute else values, tail)
    wires = {}
    for wire in columns["wire"][touchdown]:
        wires[int(wire)] = wires.get(int(wire), 0) + 1
    return Group(cell, controller, n, rates, reasons, fitted, verdicts, table, dict(sorted(wires.items())))


def summarise(columns: Mapping[str, np.ndarray]) -> list[Group]:
    """One Group per (cell, controller) present, in cell order then controller order."""
    keys = sorted({(int(c), str(cl), int(k), str(ctl)) for c, cl, k, ctl in zip(
        columns["cell_index"], columns["cell"], columns["controller_index"], columns["controller"], strict=True)})
    return [group(columns, (columns["cell_index"] == c) & (columns["controller_index"] == k), label, name)
            for c, label, k, name in keys]


def geometry_of(columns: Mapping[str, np.ndarray], mask: np.ndarray) -> DeckGeometry:
    """The deck the first scored row of `mask` was judged on (a cell's ship; its ramp may vary row by row)."""
    rows = np.flatnonzero(mask & np.isfinite(np.asarray(columns.get("ramp_distance", np.full(mask.size, np.nan)),
                                                       dtype=float)))
    if rows.size == 0:
        return _OLD_LIMITS
    i = int(rows[0])
    # field types are strings here (postponed annotations): "int" or "float"
    return DeckGeometry(**{f.name: (int if f.type == "int" else float)(columns[f.name][i])
                           for f in fields(DeckGeometry)})


FAILURE_OUTCOMES = ("wave_off", "aborted", "error", "crashed")


def failure_mask(columns: Mapping[str, np.ndarray]) -> np.ndarray:
    """Landings that did not end in a clean trap (or a clean landing on a spot): every other verdict, and every
    row without one (an error, a crash)."""
    if "verdict" in columns:
        return ~np.isin(columns["verdict"], SUCCESSES)
    bad = np.isin(columns["outcome"], FAILURE_OUTCOMES)
    for name in ("bolter", "ramp_strike", "hard_landing"):
        bad |= np.array([bool(v) for v in columns[name]], dtype=bool)
    return bad
