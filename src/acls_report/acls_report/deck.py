"""The deck of a predicted-deck run: truth, measurement and prediction over time, and the prediction's error
against its horizon (the touchdown table's deck rows and two figures).

The truth is the recorded `/acls/deck_state` height of the touchdown point, read at a forecast's instants by
linear interpolation between steps (the shipped grids fall on whole steps, so it is the recorded value); a
forecast point beyond the recorded truth (past the run's end) has no error. Only converged forecasts are
scored: the supervisor does not enter the final phase on an unconverged one. Between its grid points a
forecast is read as the MPC reads it (`DeckForecast.height_at`). Runs without deck predictions (the paper's
heave, an oracle deck) have no deck rows and no deck figures.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .figures import _figure, _save, run_colors
from .load import RunData

LEADS = (2.0, 4.0)       # s, the lead times whose errors the table shows
PICK_SPACING = 2.0       # s between the forecasts drawn over the final phase
BAND = 2.0               # the drawn band: this many predicted standard deviations either side
_TIME_EPS = 1e-6         # s, below a step: times equal to within rounding


@dataclass(frozen=True)
class PredictionErrors:
    """Every scored forecast's error at each lead time of its grid."""

    origin: np.ndarray       # s, (n,) the time each forecast was made
    lead: np.ndarray         # s, (m,) lead time of each grid point
    error: np.ndarray        # m, (n, m) predicted minus true height; NaN where no truth was recorded
    std: np.ndarray          # m, (n, m) the predicted height's standard deviation there
    deck_std: float          # m, standard deviation of the true height over the recorded run

    @property
    def count(self) -> np.ndarray:
        """(m,) forecasts scored at each lead."""
        return np.sum(np.isfinite(self.error), axis=0)

    def _mean(self, values: np.ndarray) -> np.ndarray:
        """(m,) mean over the scored forecasts at each lead (NaN where none)."""
        scored = np.isfinite(self.error)
        total = np.sum(np.where(scored, values, 0.0), axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.count > 0, total / self.count, np.nan)

    @property
    def rms(self) -> np.ndarray:
        """(m,) root-mean-square error at each lead."""
        return np.sqrt(self._mean(self.error ** 2))

    @property
    def bias(self) -> np.ndarray:
        return self._mean(self.error)

    @property
    def mean_std(self) -> np.ndarray:
        """(m,) mean predicted standard deviation over the same forecasts as the RMS."""
        return self._mean(self.std)

    def at(self, per_lead: np.ndarray, lead: float) -> float | None:
        """A per-lead figure at one lead time (between grid leads, linear); None outside the scored leads."""
        known = np.isfinite(per_lead)
        if not np.any(known) or not self.lead[known][0] - _TIME_EPS <= lead <= self.lead[known][-1] + _TIME_EPS:
            return None
        return float(np.interp(lead, self.lead[known], per_lead[known]))


def true_height(run: RunData, t: np.ndarray | float) -> np.ndarray:
    """The recorded deck height at sim time(s) t; NaN outside the recorded steps."""
    d = run.deck
    if len(d.get("t", ())) < 2:
        return np.full(np.shape(t), np.nan)
    return np.interp(t, d["t"], d["heave"], left=np.nan, right=np.nan)


def prediction_errors(run: RunData) -> PredictionErrors | None:
    """The converged forecasts' errors against the recorded truth; None when the run has none."""
    scored = [f for f in run.deck_forecasts if f.converged]
    if not scored:
        return None
    points = max(len(f.time) for f in scored)
    error = np.full((len(scored), points), np.nan)
    std = np.full((len(scored), points), np.nan)
    lead = np.full(points, np.nan)
    for i, f in enumerate(scored):
        n = len(f.time)
        error[i, :n] = f.height - true_height(run, f.time)
        std[i, :n] = f.std
        if n == points:
            lead = f.time - f.time[0]
    heave = run.deck.get("heave", np.array([]))
    deck_std = float(np.std(heave)) if len(heave) > 1 else float("nan")
    return PredictionErrors(np.array([f.time[0] for f in scored]), lead, error, std, deck_std)


def _forecast_from(run: RunData, t: float, latest: bool):
    """The converged forecast made at t (`latest`: the last one made at or before t; else the first at or after)."""
    scored = [f for f in run.deck_forecasts if f.converged]
    if latest:
        before = [f for f in scored if f.time[0] <= t + _TIME_EPS]
        return before[-1] if before else None
    return next((f for f in scored if f.time[0] >= t - _TIME_EPS), None)


def _at_touchdown(run: RunData, forecast) -> float | None:
    """The forecast's height at the touchdown instant; None without a touchdown or a forecast reaching it."""
    if forecast is None or not run.landed or forecast.time[-1] < run.result.time - _TIME_EPS:
        return None
    return float(forecast.height_at(run.result.time))


def _difference(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None else a - b


def deck_row(run: RunData) -> dict:
    """The run's deck entries of the touchdown table (None where the run has no such value); {} on no prediction."""
    errors = prediction_errors(run)
    if errors is None:
        return {}
    row = {"deck_predictions": int(len(errors.origin)),
           "deck_height_std": errors.deck_std if np.isfinite(errors.deck_std) else None}
    for lead in LEADS:
        row[f"deck_rms_error_{lead:g}s"] = errors.at(errors.rms, lead)
        row[f"deck_predicted_std_{lead:g}s"] = errors.at(errors.mean_std, lead)
    true = float(true_height(run, run.result.time)) if run.landed else float("nan")
    true = true if np.isfinite(true) else None
    last = _forecast_from(run, run.result.time, latest=True) if run.landed else None
    first = None if run.switch_time is None else _forecast_from(run, run.switch_time, latest=False)
    predicted = _at_touchdown(run, last)
    row.update(deck_touchdown_true=true, deck_touchdown_predicted=predicted,
               deck_touchdown_error=_difference(predicted, true),
               deck_touchdown_lead=None if predicted is None else float(run.result.time - last.time[0]),
               deck_touchdown_error_final_start=_difference(_at_touchdown(run, first), true))
    return row


DECK_ROWS = (
    ("deck_height_std", "deck height std over the run (m)", "{:.3f}"),
    *((f"deck_rms_error_{lead:g}s", f"deck prediction RMS error at {lead:g} s (m)", "{:.3f}") for lead in LEADS),
    *((f"deck_predicted_std_{lead:g}s", f"deck predicted std at {lead:g} s, mean (m)", "{:.3f}") for lead in LEADS),
    ("deck_touchdown_true", "deck at touchdown, true (m)", "{:+.3f}"),
    ("deck_touchdown_predicted", "deck at touchdown, last prediction (m)", "{:+.3f}"),
    ("deck_touchdown_error", "deck at touchdown, last prediction - true (m)", "{:+.4f}"),
    ("deck_touchdown_error_final_start", "deck at touchdown, predicted at final phase start - true (m)", "{:+.3f}"),
)


# --------------------------------------------------------------------------------------------- figures

def forecast_picks(run: RunData) -> list:
    """The forecasts drawn: every PICK_SPACING s from the final phase's start, and the last one before the end."""
    scored = [f for f in run.deck_forecasts if f.converged] or run.deck_forecasts
    origins = np.array([f.time[0] for f in scored])
    end = run.result.time if run.landed else float(origins[-1])
    start = run.switch_time if run.switch_time is not None else max(float(origins[0]), end - 3 * PICK_SPACING)
    picks = {int(np.searchsorted(origins, t - _TIME_EPS)) for t in np.arange(start, end - _TIME_EPS, PICK_SPACING)}
    picks.add(int(np.searchsorted(origins, end + _TIME_EPS)) - 1)
    return [scored[k] for k in sorted(p for p in picks if 0 <= p < len(scored))]


def _headroom(ax, fraction: float = 0.5) -> None:
    """Room above the curves for the legend."""
    low, high = ax.get_ylim()
    ax.set_ylim(low, high + fraction * (high - low))


def _events(ax, run: RunData) -> None:
    if run.switch_time is not None:
        ax.axvline(run.switch_time, color="k", linestyle=":", linewidth=1.0,
                   label=f"final phase from {run.switch_time:.2f} s")
    if run.landed:
        ax.axvline(run.result.time, color="k", linestyle="--", linewidth=0.9,
                   label=f"touchdown {run.result.time:.2f} s")


def _deck_over_time(ax, run: RunData, start: float, end: float) -> None:
    """Truth, measured samples and mean height between start and end."""
    d, s, p = run.deck, run.deck_samples, run.deck_prediction
    dt, st, pt = ((d["t"] >= start) & (d["t"] <= end), (s["time"] >= start) & (s["time"] <= end),
                  (p["t"] >= start) & (p["t"] <= end))
    ax.plot(d["t"][dt], d["heave"][dt], color="k", linewidth=1.5, label="true touchdown-point height")
    ax.plot(s["time"][st], s["height"][st], ".", color="#ff7f0e", markersize=3, alpha=0.8,
            label="measured samples (at the time taken)")
    ax.step(p["t"][pt], p["mean_height"][pt], where="post", color="#2ca02c", linewidth=1.2,
            label="predictor's mean height (heave-stabilised reference)")


def fig_deck(run: RunData, index: int, out_dir: Path) -> str:
    """Deck truth, measurement and prediction: the whole run, then the final phase with forecasts and bands."""
    fig, axes = _figure(2, height=3.4, sharex=False)
    t_end = float(run.deck["t"][-1]) if len(run.deck["t"]) else run.end_time
    _deck_over_time(axes[0], run, float(run.deck["t"][0]) if len(run.deck["t"]) else 0.0, t_end)
    picks = forecast_picks(run)
    zoom = (run.switch_time if run.switch_time is not None else float(picks[0].time[0])) - 1.0
    _deck_over_time(axes[1], run, zoom, t_end)
    for color, f in zip(("#1f77b4", "#9467bd", "#d62728", "#17becf", "#8c564b", "#e377c2"), picks, strict=False):
        axes[1].fill_between(f.time, f.height - BAND * f.std, f.height + BAND * f.std, color=color, alpha=0.15,
                             linewidth=0)
        axes[1].plot(f.time, f.height, "o-", color=color, markersize=2.5, linewidth=1.1,
                     label=f"predicted at t={f.time[0]:.2f} s (band: +-{BAND:g} std)")
    if run.landed:
        true = true_height(run, run.result.time)
        axes[1].plot([run.result.time], [true], "k*", markersize=11, zorder=5,
                     label=f"true deck at touchdown {true:+.3f} m")
    for ax in axes:
        _events(ax, run)
        _headroom(ax)
        ax.set_ylabel("height (m, up +)")
        ax.set_xlabel("time (s)")
    axes[0].set_title(f"Deck ({run.label}): true height, measurement and mean height over the run")
    axes[1].set_title("Final phase: forecasts drawn over their horizon")
    axes[0].legend(fontsize=7, loc="upper left", ncol=2)
    axes[1].legend(fontsize=7, loc="upper left", ncol=2)
    return _save(fig, out_dir, f"deck_prediction_{index}.png")


def _ratio_axis(fig, ax, deck_std: float) -> None:
    """A right-hand axis in units of the deck's height std."""
    fig.subplots_adjust(right=0.93)
    ax.secondary_yaxis("right", functions=(lambda y: y / deck_std, lambda y: y * deck_std)).set_ylabel(
        "/ deck height std")


def fig_deck_error(runs: list[RunData], out_dir: Path) -> str:
    """Prediction error against the horizon (RMS, mean predicted std, bias) and the error over time at LEADS,
    of every run with deck predictions (in its colour among all the report's runs)."""
    fig, axes = _figure(2, height=3.4, sharex=False)
    scored = []
    for run, color in zip(runs, run_colors(runs), strict=True):
        errors = prediction_errors(run)
        if errors is None:
            continue
        scored.append(errors)
        axes[0].plot(errors.lead, errors.rms, "o-", color=color, markersize=3, linewidth=1.4,
                     label=f"RMS error, {run.label}")
        axes[0].plot(errors.lead, errors.mean_std, "--", color=color, linewidth=1.2,
                     label=f"mean predicted std, {run.label}")
        axes[0].plot(errors.lead, errors.bias, ":", color=color, linewidth=1.0, label=f"mean error, {run.label}")
        axes[0].axhline(errors.deck_std, color=color, linestyle="-.", linewidth=0.9,
                        label=f"deck height std {errors.deck_std:.3f} m, {run.label}")
        for lead, style in zip(LEADS, ("-", "--"), strict=False):
            j = int(np.argmin(np.abs(errors.lead - lead)))
            target = errors.origin + errors.lead[j]
            axes[1].plot(target, errors.error[:, j], style, color=color, linewidth=1.0,
                         label=f"error at {errors.lead[j]:.1f} s lead, {run.label}")
            if lead == LEADS[0]:
                band = np.where(np.isfinite(errors.error[:, j]), BAND * errors.std[:, j], np.nan)
                axes[1].fill_between(target, -band, band, color=color,
                                     alpha=0.12, linewidth=0, label=f"+-{BAND:g} predicted std at "
                                     f"{errors.lead[j]:.1f} s, {run.label}")
    if len(scored) == 1 and np.isfinite(scored[0].deck_std) and scored[0].deck_std > 0:
        _ratio_axis(fig, axes[0], scored[0].deck_std)
    axes[0].axhline(0.0, color="k", linewidth=0.6)
    axes[1].axhline(0.0, color="k", linewidth=0.6)
    deck_runs = [run for run in runs if run.has_deck_prediction]
    if len(deck_runs) == 1:
        _events(axes[1], deck_runs[0])
    for ax in axes:
        _headroom(ax, 0.3)
    axes[0].set_xlabel("lead time (s)")
    axes[0].set_ylabel("height error (m)")
    axes[0].set_title("Deck prediction error (predicted - true) against the lead time, converged forecasts")
    axes[1].set_xlabel("time predicted for (s)")
    axes[1].set_ylabel("predicted - true (m)")
    axes[1].set_title("Deck prediction error over the run")
    axes[0].legend(fontsize=7, loc="upper left")
    axes[1].legend(fontsize=7, loc="upper left", ncol=2)
    return _save(fig, out_dir, "deck_prediction_error.png")


def deck_figures(runs: list[RunData], out_dir: Path) -> list[tuple[str, str]]:
    """The deck figures of the runs with deck predictions: [(file name, caption)]; [] when none has any."""
    deck_runs = [(i, run) for i, run in enumerate(runs) if run.has_deck_prediction]
    if not deck_runs:
        return []
    scored = any(f.converged for _, run in deck_runs for f in run.deck_forecasts)
    figures = [(fig_deck(run, i + 1, out_dir),
                f"Deck ({run.label}): true touchdown-point height, measured samples, the predictor's mean height, "
                f"and forecasts every {PICK_SPACING:g} s of the final phase and the last before touchdown, "
                f"with +-{BAND:g} predicted std; dotted: final phase start, dashed: touchdown.")
               for i, run in deck_runs]
    if not scored:           # no converged forecast: nothing to score
        return figures
    figures.append((fig_deck_error(runs, out_dir),
                    "Deck prediction error against the horizon: RMS of predicted - true height over every converged "
                    "forecast, the mean predicted std and the mean error per lead time, the deck's height std for "
                    "scale; below, the error at " + " and ".join(f"{lead:g} s" for lead in LEADS)
                    + " lead over the run."))
    return figures
