"""What the report shows of a run, read from its recording: `RunData`, `load_run`, `label_runs`.

Every number comes from the file: the TouchdownResult the supervisor published
(as a `RunResult`, None where the run has no such value), the states, guidance,
supervisor status and MPC diagnostics as recorded, the air at the UAV with an air section, and on a predicted deck the
deck measurement's samples and the predictor's forecasts (as the `DeckForecast`
the MPC read). A truncated file (the recorder was killed) gives what is
readable, `complete` False.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from acls_control.deck_forecast import DeckForecast
from acls_control.supervisor import Mode
from acls_graph.controllers import label as controller_label
from acls_graph.loader import LoadError, parse_yaml
from acls_graph.recording import read_run
from acls_graph.topics import (
    AIR,
    DECK_MEASUREMENT,
    DECK_PREDICTION,
    DECK_STATE,
    GUIDANCE,
    MPC_DIAGNOSTICS,
    PARAMETERS,
    SCENARIO,
    SUPERVISOR_STATUS,
    TOUCHDOWN,
    UAV_STATE,
)
from acls_sim.air import COMPONENTS as AIR_COMPONENTS
from acls_sim.outcome import RunResult, result_from_message

_NS = 1e9

# column name -> message field, per topic
UAV_FIELDS = {"x": "x", "altitude": "altitude", "speed": "speed", "alpha": "alpha", "theta": "theta",
              "q": "pitch_rate", "throttle": "throttle", "elevator": "elevator", "step": "step"}
DECK_FIELDS = {"x": "x", "heave": "heave", "pitch": "pitch"}
GUIDANCE_FIELDS = {"deviation": "deviation", "horizontal_range": "horizontal_range", "time_to_go": "time_to_go",
                   "height_above_deck": "height_above_deck"}
STATUS_FIELDS = {"mode": "mode", "fallback_count": "fallback_count"}
DIAGNOSTICS_FIELDS = {"solve_time": "solve_time", "step_time": "step_time", "iterations": "iterations",
                      "solved": "solved", "status": "solver_status", "horizon": "horizon",
                      # the ramp guard's plan (NaN in recordings made before it was flown)
                      "ramp_active": "ramp_guard_active", "ramp_planned": "ramp_clearance_planned",
                      "ramp_demanded": "ramp_clearance_demanded", "ramp_slack": "ramp_slack"}
AIR_FIELDS = {"range": "range", "u": "u", "w": "w", "mean_wind": "mean_wind",
              **{f"{axis}_{part}": f"{axis}_{part}" for part in AIR_COMPONENTS for axis in "uw"}}
DECK_PREDICTION_FIELDS = {"mean_height": "mean_height", "converged": "converged",
                          "rejected_samples": "rejected_samples"}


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
    result: RunResult | None = None                    # None: no result recorded (truncated file)
    switch_time: float | None = None                   # s, start of the final phase; None if it never started
    fallback_count: int | None = None
    counts: dict = field(default_factory=dict)
    uav: dict = field(default_factory=dict)            # column name -> np.ndarray, plus "t" (s)
    deck: dict = field(default_factory=dict)
    air: dict = field(default_factory=dict)            # the air at the UAV (an air section only)
    guidance: dict = field(default_factory=dict)
    status: dict = field(default_factory=dict)
    diag: dict = field(default_factory=dict)
    predictions: list = field(default_factory=list)    # per diagnostics message: dict of arrays
    deck_samples: dict = field(default_factory=dict)   # measured deck: "time" (when taken, s), "height" (m)
    deck_prediction: dict = field(default_factory=dict)   # per prediction message: mean height, converged, ...
    deck_forecasts: list = field(default_factory=list)    # DeckForecast per prediction message with a forecast

    @property
    def has_mpc(self) -> bool:
        return len(self.diag.get("t", ())) > 0

    @property
    def has_air(self) -> bool:
        return len(self.air.get("t", ())) > 0

    @property
    def has_deck_prediction(self) -> bool:
        return len(self.deck_forecasts) > 0

    @property
    def landed(self) -> bool:
        return self.result is not None and self.result.landed

    @property
    def end_time(self) -> float:
        t = self.uav.get("t")
        return float(t[-1]) if t is not None and len(t) else 0.0


def _columns(messages, fields: dict) -> dict:
    """{name: array} of message attributes, plus 't' (log time, s)."""
    out = {"t": np.array([t / _NS for t, _ in messages], dtype=float)}
    for name, attr in fields.items():
        out[name] = np.array([getattr(m, attr, np.nan) for _, m in messages], dtype=float)
    return out


def _scenario(run) -> tuple[str, dict]:
    """The recorded scenario's YAML text and its mapping ({} when missing or unreadable)."""
    text = run.metadata.get("scenario", {}).get("yaml", "")
    if not text and run.messages.get(SCENARIO.name):
        text = run.messages[SCENARIO.name][0][1].data        # a truncated file has no metadata records
    try:
        data = parse_yaml(text, "the recorded scenario") if text else {}
    except LoadError:
        data = {}
    return text, data if isinstance(data, dict) else {}


def _parameters(run) -> dict:
    """node -> its parameters' YAML, from the metadata records or else from the parameters messages."""
    found = {name.split(":", 1)[1]: record.get("yaml", "")
             for name, record in sorted(run.metadata.items()) if name.startswith("parameters:")}
    if not found:
        for _, m in run.messages.get(PARAMETERS.name, []):
            try:
                found[str(parse_yaml(m.data, PARAMETERS.name).get("node", "?"))] = m.data
            except (LoadError, AttributeError):
                pass
    return found


def _predictions(diagnostics) -> list[dict]:
    return [{"t0": t / _NS, "time": np.asarray(m.prediction_time, dtype=float),
             "altitude": np.asarray(m.predicted_altitude, dtype=float),
             "deck": np.asarray(m.predicted_deck_heave, dtype=float),
             "deviation": np.asarray(m.predicted_deviation, dtype=float),
             "range": np.asarray(m.predicted_horizontal_range, dtype=float),
             "touchdown_in_horizon": bool(m.touchdown_in_horizon)}
            for t, m in diagnostics]


def _deck_samples(measurements) -> dict:
    """Every measured sample, in arrival order: the time it was taken and its height."""
    def joined(attr: str) -> np.ndarray:
        return np.concatenate([np.asarray(getattr(m, attr), dtype=float) for _, m in measurements] or [[]])

    return {"time": joined("sample_time"), "height": joined("height")}


def _deck_forecasts(predictions) -> list[DeckForecast]:
    """The forecast of each prediction message; one that is not a forecast (too short, unordered) is left out."""
    found = []
    for _, m in predictions:
        try:
            found.append(DeckForecast(np.asarray(m.time, dtype=float), np.asarray(m.height, dtype=float),
                                      np.asarray(m.vertical_rate, dtype=float),
                                      np.asarray(m.height_std, dtype=float), bool(m.converged)))
        except ValueError:
            continue
    return found


def load_run(path: str | Path) -> RunData:
    """A run's report data, from its MCAP file or its run (bag) directory; RunFileError for what is not one of ours."""
    run = read_run(path)
    msgs = run.messages
    data = RunData(path=Path(run.path), complete=run.complete, problem=run.problem,
                   recovered=dict(run.metadata.get("recovered", {})))
    data.counts = {topic: len(items) for topic, items in sorted(msgs.items())}
    data.scenario_yaml, data.scenario = _scenario(run)
    data.parameters = _parameters(run)
    data.uav = _columns(msgs.get(UAV_STATE.name, []), UAV_FIELDS)
    data.deck = _columns(msgs.get(DECK_STATE.name, []), DECK_FIELDS)
    data.air = _columns(msgs.get(AIR.name, []), AIR_FIELDS)
    data.guidance = _columns(msgs.get(GUIDANCE.name, []), GUIDANCE_FIELDS)
    data.status = _columns(msgs.get(SUPERVISOR_STATUS.name, []), STATUS_FIELDS)
    diagnostics = msgs.get(MPC_DIAGNOSTICS.name, [])
    data.diag = _columns(diagnostics, DIAGNOSTICS_FIELDS)
    data.predictions = _predictions(diagnostics)
    data.deck_samples = _deck_samples(msgs.get(DECK_MEASUREMENT.name, []))
    deck_predictions = msgs.get(DECK_PREDICTION.name, [])
    data.deck_prediction = _columns(deck_predictions, DECK_PREDICTION_FIELDS)
    data.deck_forecasts = _deck_forecasts(deck_predictions)
    if msgs.get(TOUCHDOWN.name):
        data.result = result_from_message(msgs[TOUCHDOWN.name][-1][1])
    if data.result is not None:
        data.switch_time = data.result.mode_switch_time
    else:                                   # no result (truncated): the first final-phase status
        final = np.flatnonzero(data.status["mode"] == Mode.FINAL)
        if len(final):
            data.switch_time = float(data.status["t"][final[0]])
    if len(data.status["t"]):
        data.fallback_count = int(data.status["fallback_count"][-1])
    data.controller = (data.result.controller if data.result else "") or str(
        (data.scenario.get("controller") or {}).get("kind", ""))
    return data


def label_runs(runs: list[RunData]) -> None:
    """Give each run its label for the table and legends: the controller, told apart when repeated."""
    base = [controller_label(r.controller) if r.controller else f"run {i + 1}" for i, r in enumerate(runs)]
    named = [f"{b} ({r.path.parent.name or r.path.stem})" for b, r in zip(base, runs, strict=True)]
    for i, run in enumerate(runs):
        label = base[i]
        if base.count(label) > 1:
            label = named[i] if named.count(named[i]) == 1 else f"{base[i]} #{i + 1}"
        run.label = label + ("" if run.complete else " [INCOMPLETE]")
