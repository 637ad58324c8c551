"""One case flown through the node graph by each of the campaign's controllers: the same rows as the runner's.

    python -m acls_tools.campaign run SPEC --out DIR --graph [--single-process] [--keep-bags failures|all|none]

Each landing is the case's scenario (`sampling.case_scenario`, written as a scenario file
beside its recording) launched as a user would launch it (`acls_bringup.launcher.run_landing`:
one process per node, or one process with --single-process; a free DDS domain leased for the
run, so the workers' graphs never see each other), recorded, and scored from its recording by
the runner's own `scoring.score_flight`: the recording is read back into the runner's series
(the states of steps 0..k, the inputs each step applied, the MPC's status per step), so a
graph campaign's rows equal a runner campaign's on the same cases, floats bit for bit, as
long as the graph lands like the runner. What the worker measured (wall time, MPC step
times, the kept run directory) is not compared.

A launch that fails, or a node process that exits during the run (whatever the graph's guards
made of its loss), is a `crashed` row whose recording is always kept;
other bags are kept as --keep-bags says (failures: every landing that did not trap or land).
"""
from __future__ import annotations

import contextlib
import os
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from acls_sim.outcome import Touchdown

from .cases import case_identity, reason_kind, worker_name
from .kind_params import kind_params
from .sampling import case_parameters, case_scenario, file_safe, write_scenario
from .scoring import missing_metrics, score_flight
from .spec import CampaignSpec

KEEP_BAGS = ("failures", "all", "none")
GOOD_VERDICTS = ("trap", "landed")


@dataclass(frozen=True)
class GraphFlying:
    """How a graph campaign flies its landings; `runs_dir` holds each landing's run directory while it flies."""

    runs_dir: str
    single_process: bool = False
    keep_bags: str = "failures"
    timeout: float = 600.0          # s of wall time for one landing's result (the launcher's --timeout)

    def __post_init__(self) -> None:
        if self.keep_bags not in KEEP_BAGS:
            raise ValueError(f"--keep-bags: got {self.keep_bags!r}; allowed: one of {', '.join(KEEP_BAGS)}")

    def to_dict(self) -> dict[str, Any]:
        return {"single_process": self.single_process, "keep_bags": self.keep_bags}


def flight_from_recording(path: Path, scenario):
    """The runner's Flight of a recorded run: the series `score_flight` reads, rebuilt from the messages.

    The runner's row k holds the states at step k and the inputs step k's command applied, which the graph
    sends with the states of step k + 1 (the recording ends with those of the last step)."""
    from acls_control.runner import Flight
    from acls_control.supervisor import Mode
    from acls_graph import topics
    from acls_graph.recording import read_run
    from acls_sim.outcome import result_from_message

    recording = read_run(path)
    messages = recording.messages
    results = messages.get(topics.TOUCHDOWN.name, [])
    if not results:
        raise ValueError(f"{path}: no result recorded ({recording.problem or 'the run did not end'})")
    result = result_from_message(results[-1][1])
    n = result.step + 1
    uav = {m.step: m for _, m in messages.get(topics.UAV_STATE.name, [])}
    deck = {m.step: m for _, m in messages.get(topics.DECK_STATE.name, [])}
    missing = [k for k in range(n + 1) if k not in uav or k not in deck]
    if missing:
        raise ValueError(f"{path}: the states of {len(missing)} steps are not recorded (first: step {missing[0]})")
    steps = range(n)
    status = np.zeros(n, dtype=int)
    step_time = np.full(n, np.nan)
    # The MPC counts where the runner runs it (RunSupervisor.expects_final): not once the supervisor has waved
    # off, on a climb-out nobody flies it on, though the node still answers there.
    modes = {m.step: m.mode for _, m in messages.get(topics.SUPERVISOR_STATUS.name, [])}
    for _, m in messages.get(topics.MPC_DIAGNOSTICS.name, []):
        if m.step < n and modes.get(m.step - 1) != Mode.WAVE_OFF:
            status[m.step], step_time[m.step] = m.solver_status, m.step_time
    dt = scenario.simulation.time_step
    series = {
        "time": np.array([k * dt for k in steps]),
        **{name: np.array([getattr(uav[k], name) for k in steps])
           for name in ("speed", "flight_path_angle", "x", "altitude")},
        **{f"deck_{name}": np.array([getattr(deck[k], name) for k in steps]) for name in ("x", "heave", "pitch")},
        **{name: np.array([getattr(uav[k + 1], name) for k in steps]) for name in ("throttle", "elevator")},
        "mpc_status": status, "mpc_step_time": step_time,
    }
    touchdown = (None if result.vertical_error is None else
                 Touchdown(result.time, result.step, result.x, result.vertical_error, result.horizontal_error,
                           result.sink_rate_relative))
    return Flight(scenario, series, result, touchdown)


@contextlib.contextmanager
def _output_to(path: Path):
    """The process's stdout and stderr (file descriptors 1 and 2: the nodes' logging too) into `path` for the
    block: a worker's landings log beside their recordings, not on the campaign's console."""
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    saved = [os.dup(1), os.dup(2)]
    with open(path, "a") as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        try:
            yield
        finally:
            for stream in (sys.stdout, sys.stderr):
                stream.flush()
            for fd, copy in zip((1, 2), saved, strict=True):
                os.dup2(copy, fd)
                os.close(copy)


def _kept(how: GraphFlying, row: dict[str, Any]) -> bool:
    return (how.keep_bags == "all" or row["outcome"] == "crashed"
            or (how.keep_bags == "failures" and row.get("verdict") not in GOOD_VERDICTS))


def fly_case_graph(spec: CampaignSpec, case_id: int, how: GraphFlying) -> list[dict[str, Any]]:
    """The case flown through the node graph by every controller of the spec: one row each, as `fly_case`."""
    from acls_bringup.launcher import LaunchError, run_landing

    rows = []
    params = case_parameters(spec, case_id)
    for index, (controller, _) in enumerate(spec.controllers):
        start = time.perf_counter()
        row = case_identity(spec, case_id, index, params)
        folder = Path(how.runs_dir) / f"case-{case_id}-{file_safe(controller)}"
        run_dir = None
        try:
            scenario = case_scenario(spec, case_id, controller, params)
            shutil.rmtree(folder, ignore_errors=True)       # a case flown again after a resume starts afresh
            path = write_scenario(scenario, folder / "scenario.yaml")
            with _output_to(folder / "launch.log"):
                run = run_landing(str(path), controller="scenario", single_process=how.single_process,
                                  runs_dir=folder, record=True, report=False, timeout=how.timeout,
                                  kind_params=kind_params(dict(spec.controllers)[controller]))
            run_dir = run.run_dir
            reason = run.run_result.reason
            if run.exited:          # the graph's guards may have flown on without it: still a crash
                raise LaunchError(", ".join(f"{node} exited with code {code} during the run"
                                            for node, code in sorted(run.exited.items())) + f" ({reason})")
            flight = flight_from_recording(run.mcap, scenario)
            row.update(score_flight(flight), outcome=flight.outcome, reason=reason, reason_kind=reason_kind(reason))
        except LaunchError as error:
            row.update(missing_metrics(), outcome="crashed", reason=str(error).splitlines()[0],
                       reason_kind="node crashed")
        except Exception as error:          # any other failure of one case is that case's result
            row.update(missing_metrics(), outcome="error", reason=f"{type(error).__name__}: {error}",
                       reason_kind=type(error).__name__)
        kept = _kept(how, row)
        if not kept:
            shutil.rmtree(folder, ignore_errors=True)
        row.update(wall_time=time.perf_counter() - start, worker=worker_name(),
                   run_dir=str(run_dir or folder) if kept else None)
        rows.append(row)
    return rows


def fly_batch_graph(how: GraphFlying, spec: CampaignSpec, case_ids) -> list[dict[str, Any]]:
    """The worker entry point of a graph campaign (`cases.fly_batch`'s counterpart)."""
    rows = []
    for case_id in case_ids:
        rows.extend(fly_case_graph(spec, case_id, how))
    return rows
