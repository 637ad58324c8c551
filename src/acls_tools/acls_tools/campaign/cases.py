"""One case flown by each of the campaign's controllers: its result rows, and the worker entry point.

A row is one landing: the case's identity (case_id, cell, controller), how the flight
ended, the scoring metrics, the case's drawn parameters (a column per dotted path) and
what was measured on the machine (wall times, the worker), which no landing depends on
and which a rerun does not reproduce (`MEASURED_NAMES`). Anything a case raises (a drawn value
the scenario refuses, a failure inside the runner) becomes a row with outcome `error`
and the message in `reason`; the campaign goes on.

Fault injection: `ACLS_CAMPAIGN_CRASH_CASE=K[,K2...]` in a worker's environment makes the
worker entry point (`fly_batch`) end its process with os._exit(70) when it reaches case K,
the way a segfault or the kernel's OOM killer would; the engine then records the case as
`crashed`. Only `fly_batch` reads it: `fly_case` (what `rerun` calls) never crashes.
"""
from __future__ import annotations

import os
import re
import socket
import time
from collections.abc import Sequence
from typing import Any

from acls_sim.scenario import setting_at

from .kind_params import kind_params
from .sampling import case_parameters, case_scenario
from .scoring import BOOL, FLOAT, INT, METRICS, STR, Column, missing_metrics, score_flight
from .spec import CampaignSpec

CRASH_SWITCH = "ACLS_CAMPAIGN_CRASH_CASE"
CRASH_EXIT_CODE = 70
OUTCOMES = ("touchdown", "wave_off", "aborted", "error", "crashed")

IDENTITY = (
    Column("case_id", INT, "", "case number: draw case_id // n_cells of cell case_id % n_cells"),
    Column("cell", STR, "", "the cell's label"),
    Column("cell_index", INT, "", "the cell's number, in the order of the spec's cells"),
    Column("draw", INT, "", "index of the case in its cell"),
    Column("controller", STR, "", "the spec's controller name"),
    Column("controller_index", INT, "", "the controller's number, in the spec's order"),
    Column("outcome", STR, "", "touchdown, wave_off, aborted (max_time), error or crashed"),
    Column("reason", STR, "", "the supervisor's reason, or the error"),
    Column("reason_kind", STR, "", "the reason without its numbers, for counting"),
)
MEASURED = (
    Column("wall_time", FLOAT, "s", "wall time of the landing (build, fly, score)"),
    Column("worker", STR, "", "host:pid of the process that flew it"),
    Column("run_dir", STR, "", "graph campaigns: the run directory of the landing's kept recording (else null)"),
)
MEASURED_NAMES = ("wall_time", "worker", "run_dir", "mpc_step_time_p99", "mpc_step_time_max")


def parameter_kind(values: Sequence[Any]) -> str:
    if all(isinstance(v, bool) for v in values):
        return BOOL
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return INT
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return FLOAT
    return STR


def _parameter_column(path: str, kind: str, how: str) -> Column:
    setting = setting_at(path)
    if setting is None:
        return Column(path, kind, "", how)
    return Column(path, kind, setting.unit, f"{how}: {setting.doc}" if setting.doc else how)


def parameter_columns(spec: CampaignSpec) -> tuple[Column, ...]:
    """A column per cell path and dispersed path, typed from what it can hold, with the scenario field's unit."""
    columns = [_parameter_column(path, parameter_kind(values), "cell value") for path, values in spec.grid]
    for d in spec.dispersions:
        kind = {"normal": FLOAT, "uniform": FLOAT, "seed": INT}.get(d.dist) or parameter_kind(d.values)
        columns.append(_parameter_column(d.path, kind, f"drawn ({d.dist})"))
    return tuple(columns)


def row_columns(spec: CampaignSpec) -> tuple[Column, ...]:
    return IDENTITY + METRICS + parameter_columns(spec) + MEASURED


def reason_kind(reason: str) -> str:
    """'wave-off: outside the vertical window: |d| 5.31 m > 5 m ...' -> 'outside the vertical window'."""
    text = reason.removeprefix("wave-off: ").split(": ")[0]
    return re.sub(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "N", text).strip()


def _parameter_value(value: Any, kind: str) -> Any:
    return value if kind != STR or isinstance(value, str) else repr(value)


def case_identity(spec: CampaignSpec, case_id: int, index: int, params: dict[str, Any]) -> dict[str, Any]:
    cell = spec.cells[spec.cell_of(case_id)]
    row = {"case_id": case_id, "cell": cell.label, "cell_index": cell.index, "draw": spec.draw_of(case_id),
           "controller": spec.controllers[index][0], "controller_index": index}
    for column in parameter_columns(spec):
        row[column.name] = _parameter_value(params.get(column.name), column.kind)
    return row


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def fly_case(spec: CampaignSpec, case_id: int) -> list[dict[str, Any]]:
    """The case flown by every controller of the spec: one row each, in the spec's controller order."""
    from acls_control.runner import fly

    rows = []
    params = case_parameters(spec, case_id)
    for index, (controller, _) in enumerate(spec.controllers):
        start = time.perf_counter()
        row = case_identity(spec, case_id, index, params)
        try:
            flight = fly(case_scenario(spec, case_id, controller, params),
                         params=kind_params(dict(spec.controllers)[controller]))
            row.update(score_flight(flight), outcome=flight.outcome, reason=flight.reason,
                       reason_kind=reason_kind(flight.reason))
        except Exception as error:          # any failure of one case is that case's result
            row.update(missing_metrics(), outcome="error", reason=f"{type(error).__name__}: {error}",
                       reason_kind=type(error).__name__)
        row.update(wall_time=time.perf_counter() - start, worker=worker_name(), run_dir=None)
        rows.append(row)
    return rows


def crashed_rows(spec: CampaignSpec, case_id: int, message: str) -> list[dict[str, Any]]:
    """The rows of a case whose worker died while flying it (written by the driver)."""
    params = case_parameters(spec, case_id)
    return [{**case_identity(spec, case_id, index, params), **missing_metrics(), "outcome": "crashed",
             "reason": message, "reason_kind": "worker died", "wall_time": float("nan"), "worker": None,
             "run_dir": None}
            for index in range(len(spec.controllers))]


def _crash_cases() -> frozenset[int]:
    text = os.environ.get(CRASH_SWITCH, "").strip()
    return frozenset(int(part) for part in text.split(",") if part.strip()) if text else frozenset()


def fly_batch(spec: CampaignSpec, case_ids: Sequence[int]) -> list[dict[str, Any]]:
    """The worker entry point: the rows of every case in the batch (see the fault-injection switch above)."""
    crash = _crash_cases()
    rows = []
    for case_id in case_ids:
        if case_id in crash:
            os._exit(CRASH_EXIT_CODE)
        rows.extend(fly_case(spec, case_id))
    return rows
