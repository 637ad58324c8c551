"""One case of a stored campaign flown again alone, and compared with its stored row.

    python -m acls_tools.campaign rerun DIR --case K [--controller NAME] [--graph [--single-process]
                                                                          [--domain-id D]]

The case's scenario is rebuilt from campaign.json (the spec with its base scenario, the
root seed: nothing is resolved again), flown through the ROS-free runner, scored, and
compared with the stored row field by field, floats bit for bit; what was measured on the
machine (wall times, worker, MPC step times) is shown, not compared. With --graph, the
scenario is written to DIR/rerun/case-K-CONTROLLER/scenario.yaml and flown through the full
node graph (`acls_bringup.launcher.run_landing`) with its MCAP recording and run report;
its touchdown is compared with the stored row.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .cases import MEASURED_NAMES, fly_case
from .kind_params import kind_params
from .sampling import case_parameters, case_scenario, file_safe, write_scenario
from .spec import CampaignError, CampaignSpec
from .store import ResultStore, differences, rows_table

GRAPH_FIELDS = (("outcome", "outcome"), ("vertical_error", "vertical_error"),
                ("sink_rate_relative", "sink_rate_relative"), ("touchdown_time", "time"),
                ("verdict", "verdict"), ("hook_to_ramp", "ramp_clearance"))


@dataclass
class Rerun:
    case_id: int
    controller: str
    stored: dict[str, Any] | None
    fresh: dict[str, Any]
    differences: list[str] = field(default_factory=list)

    @property
    def matches(self) -> bool:
        return self.stored is not None and not self.differences


def stored_rows(store: ResultStore, case_id: int) -> dict[str, dict]:
    table = store.read()
    rows = [r for r in table.to_pylist() if r["case_id"] == case_id]
    return {r["controller"]: r for r in rows}


def _controllers(spec: CampaignSpec, controllers: Sequence[str] | None) -> list[str]:
    names = spec.controller_names
    for name in controllers or ():
        if name not in names:
            raise CampaignError(f"--controller: got {name!r}; allowed: one of {', '.join(names)}")
    return [n for n in names if not controllers or n in controllers]


def rerun_case(directory: str | Path, case_id: int, controllers: Sequence[str] | None = None) -> list[Rerun]:
    """The case flown again through the runner, each controller's row compared with the stored one."""
    store = ResultStore(directory)
    spec = store.spec()
    if not 0 <= case_id < spec.total_cases:
        raise CampaignError(f"--case: got {case_id}; allowed: an integer in [0, {spec.total_cases - 1}]")
    wanted = _controllers(spec, controllers)
    stored = stored_rows(store, case_id)
    fresh = rows_table(spec, fly_case(spec, case_id)).to_pylist()   # typed as stored
    out = []
    for row in fresh:
        if row["controller"] not in wanted:
            continue
        before = stored.get(row["controller"])
        diff = ["no stored row (the case was not run yet)"] if before is None else differences(before, row)
        out.append(Rerun(case_id, row["controller"], before, row, diff))
    return out


def case_scenario_file(directory: str | Path, case_id: int, controller: str) -> Path:
    """The case's scenario written as a scenario file (its validated file form) for the node graph."""
    spec = ResultStore(directory).spec()
    return write_scenario(case_scenario(spec, case_id, controller),
                          Path(directory) / "rerun" / f"case-{case_id}-{file_safe(controller)}" / "scenario.yaml",
                          f"# case {case_id} ({controller}) of campaign {spec.name}, rebuilt from campaign.json\n")


def rerun_graph(directory: str | Path, case_id: int, controller: str, single_process: bool = False,
                timeout: float = 300.0, domain_id: int | None = None):
    """Fly the case through the node graph; (LandingRun, report path or None, differences with the stored row)."""
    from acls_bringup.launcher import run_landing
    from acls_report import write_report

    path = case_scenario_file(directory, case_id, controller)
    run = run_landing(str(path), controller="scenario", single_process=single_process, runs_dir=path.parent,
                      record=True, timeout=timeout, domain_id=domain_id,
                      kind_params=kind_params(dict(ResultStore(directory).spec().controllers)[controller]))
    report = write_report([run.mcap]) if run.mcap is not None else None
    stored = stored_rows(ResultStore(directory), case_id).get(controller)
    diff = []
    if stored is None:
        diff.append("no stored row (the case was not run yet)")
    elif run.result is None:
        diff.append("the graph gave no result")
    else:
        for row_key, result_key in GRAPH_FIELDS:
            fresh, kept = run.result.get(result_key), stored[row_key]
            if isinstance(kept, float) and math.isnan(kept):     # a row's missing float; None in a result
                kept = None
            if kept != fresh and not (kept is None and fresh is None):
                diff.append(f"{row_key}: stored {stored[row_key]!r}, graph {fresh!r}")
    return run, report, diff


def describe(spec: CampaignSpec, case_id: int) -> str:
    cell = spec.cells[spec.cell_of(case_id)]
    drawn = {k: v for k, v in case_parameters(spec, case_id).items() if k not in dict(cell.values)}
    values = ", ".join(f"{k}={v!r}" for k, v in drawn.items()) or "(no dispersions)"
    return f"case {case_id}: cell {cell.label}, draw {spec.draw_of(case_id)}; drawn: {values}"


def summary_line(r: Rerun) -> str:
    row = r.fresh
    what = row["outcome"] + (f" vertical error {row['vertical_error']:+.6f} m, sink rate "
                             f"{row['sink_rate_relative']:.4f} m/s" if row["outcome"] == "touchdown" else
                             f": {row['reason']}")
    if r.matches:
        compared = len([k for k in row if k not in MEASURED_NAMES])
        return f"  {r.controller}: {what}; matches the stored row ({compared} fields, floats bit for bit)"
    return f"  {r.controller}: {what}; DIFFERS from the stored row:\n    " + "\n    ".join(r.differences)
