"""What a launch is asked to do (`LaunchOptions`, checked) and what it gives back (`LandingRun`).

The options the sim takes (scenario, controller, lock-step, real-time factor)
are declared once, by the sim node's own `SETTINGS`: their defaults and ranges
here are those. The launcher's own options are declared beside them. A bad
value is a SpecError naming the option and its allowed range, raised when
the options are made, before anything is started.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from acls_graph import controllers
from acls_graph.node.parameters import LIVELINESS_LEASE
from acls_graph.spec import Setting, SpecError
from acls_graph.topics import PUBLISHER_LEASE
from acls_sim.nodes.sim_node import SETTINGS as SIM_SETTINGS
from acls_sim.outcome import RunResult
from acls_sim.scenario import Scenario

_SIM = {s.name: s for s in SIM_SETTINGS}
SETTINGS = (
    _SIM["scenario"], _SIM["controller"], _SIM["lock_step"], _SIM["real_time_factor"],
    Setting("single_process", bool, False, doc="all nodes in one process, one executor"),
    Setting("record", bool, True, doc="record the run to run.mcap in its run directory"),
    Setting("report", bool, False, doc="write the run's report (report/ beside its recording)"),
    Setting("timeout", float, 300.0, 0.1, 86400.0, unit="s", doc="wall time to wait for the result"),
    Setting("domain_id", int, None, 0, 232,
            doc="DDS domain of the run (None: ROS_DOMAIN_ID if set, else a free domain leased for the run)"),
    Setting("live", int, None, 0, 65535, doc="serve the run to Foxglove on this WebSocket port (None: no live view)"),
    Setting("live_hold", float, 0.0, 0.0, 3600.0, unit="s",
            doc="with the live view, hold the lock-step start until a viewer subscribes, at most this long"),
    replace(LIVELINESS_LEASE, default=None, doc=LIVELINESS_LEASE.doc + " (None: the params files')"),
    Setting("debug", bool, False, doc="unlimited liveliness lease: no node is ever taken as lost, so that one "
                                      "can sit in a debugger's breakpoint (a node process that exits still is)"),
)
BY_NAME = {s.name: s for s in SETTINGS}


def allowed_controllers() -> str:
    """The controllers a launch may be given: the scenario's own, or a registered kind's name."""
    return ("one of 'scenario', " + ", ".join(repr(n) for n in controllers.names())
            + " (the kind of both phases, or 'approach+final')")


@dataclass(frozen=True)
class LaunchOptions:
    """How to fly one landing through the node graph; checked on construction (SpecError)."""

    scenario: str = BY_NAME["scenario"].default            # shipped scenario name or scenario file
    controller: str = BY_NAME["controller"].default        # "scenario": the scenario's own
    single_process: bool = BY_NAME["single_process"].default
    lock_step: bool = BY_NAME["lock_step"].default
    real_time_factor: float = BY_NAME["real_time_factor"].default
    runs_dir: Path = Path("runs")                     # every run gets a new directory below it
    record: bool = BY_NAME["record"].default
    report: bool = BY_NAME["report"].default
    timeout: float = BY_NAME["timeout"].default
    domain_id: int | None = BY_NAME["domain_id"].default
    live: int | None = BY_NAME["live"].default              # live view port (the acls_graph live_view node)
    live_hold: float = BY_NAME["live_hold"].default
    liveliness_lease: float | None = BY_NAME["liveliness_lease"].default    # s, for the sim and the supervisor
    debug: bool = BY_NAME["debug"].default
    config_dir: Path | None = None                    # the user's params files instead of the shipped ones
    # kind -> {setting: value} on top of its node's params file (the runner's `params`; a campaign arm's own)
    kind_params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def __post_init__(self):
        for setting in SETTINGS:
            value = getattr(self, setting.name)
            if value is not None or setting.default is not None:
                object.__setattr__(self, setting.name, setting.check(value))
        object.__setattr__(self, "runs_dir", Path(self.runs_dir))
        if self.controller != "scenario":
            try:
                controllers.phases(self.controller, "controller")
            except SpecError:
                raise SpecError("controller", f"got {self.controller!r}; allowed: {allowed_controllers()}") from None
        if self.liveliness_lease is not None and 0.0 < self.liveliness_lease < PUBLISHER_LEASE:
            raise SpecError("liveliness_lease", f"got {self.liveliness_lease!r}; allowed: 0 (unlimited) or at least "
                                                f"{PUBLISHER_LEASE:g} s, the publishers' own lease")
        if self.config_dir is not None:
            object.__setattr__(self, "config_dir", Path(self.config_dir))
            if not self.config_dir.is_dir():
                raise SpecError("config_dir", f"{self.config_dir} is not a directory")


@dataclass(frozen=True)
class LandingRun:
    """What a launched run gave: its result, where its files are, and how fast the graph flew it."""

    scenario: Scenario
    run_result: RunResult
    run_dir: Path | None            # None: nothing was written (no recorder, one process): no directory left
    mcap: Path | None               # the recording (None without the recorder)
    wall_time: float                # s, wall time of the flight: first step to result
    mode: str                       # how the graph ran ("one process", "one process per node")
    logs: dict[str, Path] = field(default_factory=dict)     # node name -> its log (one process per node)
    startup_time: float = 0.0       # s, wall time from launch to the first step
    report: Path | None = None      # the report's index.html, if one was written
    domain_id: int | None = None    # the DDS domain the graph ran on
    domain_leased: bool = False     # taken free for the run (no domain given); else the user's choice
    run_id: str = ""                # the run's id (its lock-step messages' frame: acls_graph.node.domain)
    foreign: dict[str, int] = field(default_factory=dict)   # topic -> messages of another graph ignored
    exited: dict[str, int] = field(default_factory=dict)    # node -> exit code of a node process that died in flight

    @property
    def result(self) -> dict:
        """The result's machine-readable form (RunResult.to_dict(): None where the run has no value)."""
        return self.run_result.to_dict()

    @property
    def real_time_factor(self) -> float | None:
        """Sim seconds flown per wall second."""
        return self.run_result.time / self.wall_time if self.wall_time > 0 else None

    def to_dict(self) -> dict:
        """The run as JSON values (what --json prints): None, never NaN, for what is missing."""
        def path(p: Path | None) -> str | None:
            return None if p is None else str(p)

        def number(x: float | None) -> float | None:
            return x if x is not None and math.isfinite(x) else None

        return {"result": self.result, "mcap": path(self.mcap), "run_dir": path(self.run_dir), "mode": self.mode,
                "wall_time": number(self.wall_time), "startup_time": number(self.startup_time),
                "real_time_factor": number(self.real_time_factor), "report": path(self.report),
                "domain_id": self.domain_id, "domain_leased": self.domain_leased, "run_id": self.run_id,
                "foreign_messages": dict(self.foreign)}
