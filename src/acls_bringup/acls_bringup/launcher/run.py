"""One landing through the node graph: plan it (scenario, nodes, checked params files, run directory), fly it, report.

`launch(LaunchOptions(...))` is the entry point; `run_landing(...)` takes the
options' fields as arguments (`run_landing("paper", "lqti", single_process=True)`).
Nothing is started, and no run directory made, before the scenario and every
params file have been read and checked. A launch without a domain (no
domain_id, ROS_DOMAIN_ID unset) flies on a free DDS domain leased for it
(`acls_graph.node.domain.DomainLease`); an explicit one is used as given, and
leased too when free, so that other launches keep off it.
"""
from __future__ import annotations

import datetime as _dt
import os
import secrets
import shutil
import sys
from dataclasses import replace
from pathlib import Path

from acls_graph.live.server import DEFAULT_HOST as LIVE_HOST
from acls_graph.node.domain import DomainBusy, DomainFlight, DomainLease
from acls_graph.preflight import directory_problem, ensure_ros_log_dir, port_problem
from acls_graph.spec import SpecError
from acls_sim.scenario import Scenario, resolve_scenario

from . import processes, single_process
from .graph import (
    LIVE_VIEW,
    GraphPlan,
    LaunchError,
    config_parameters,
    graph_nodes,
    kind_parameters,
    node_overrides,
)
from .options import BY_NAME, LandingRun, LaunchOptions


def new_run_dir(runs_dir: Path, scenario: Scenario, now: _dt.datetime | None = None) -> Path:
    """A directory that did not exist before: runs/<time>-<scenario>-<controller>[-n]."""
    runs_dir.mkdir(parents=True, exist_ok=True)
    now = _dt.datetime.now() if now is None else now
    stem = f"{now:%Y%m%d-%H%M%S}-{scenario.name}-{scenario.controller.kind.replace('+', '-')}"
    for n in range(1, 10000):
        path = runs_dir / (stem if n == 1 else f"{stem}-{n}")
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
    raise LaunchError(f"no free run directory under {runs_dir}")


def preflight(options: LaunchOptions) -> None:
    """What would fail half-way, refused before anything starts (SpecError naming the option)."""
    problem = directory_problem(options.runs_dir, "--runs-dir")
    if problem is not None:
        raise SpecError("runs_dir", problem)
    if options.live is not None:
        problem = port_problem(options.live, LIVE_HOST)
        if problem is not None:
            raise SpecError("live", problem)
    try:
        ensure_ros_log_dir()
    except OSError as error:
        raise LaunchError(error.strerror) from None


def discard_if_empty(run_dir: Path) -> bool:
    """Remove a run directory that holds no file (a run without its recorder, a failed start); whether it did."""
    try:
        if any(p.is_file() for p in run_dir.rglob("*")):
            return False
        shutil.rmtree(run_dir)
    except OSError:
        return False
    return True


def plan_graph(options: LaunchOptions) -> GraphPlan:
    """The run's graph, checked: ScenarioError or LaunchError before anything exists on a bad input."""
    scenario = resolve_scenario(options.scenario)
    if options.controller != "scenario":
        scenario = scenario.with_controller(options.controller)
    specs = tuple(graph_nodes(scenario, options.record, live=options.live is not None))
    unknown = sorted(set(options.kind_params) - {spec.kind for spec in specs})
    if unknown:
        raise LaunchError(f"kind_params: {', '.join(unknown)} does not fly {scenario.controller.kind}")
    parameters = {spec.name: {**config_parameters(spec, options.config_dir),
                              **kind_parameters(spec, options.kind_params)} for spec in specs}
    preflight(options)
    run_dir = new_run_dir(options.runs_dir, scenario)
    mcap = run_dir / "run.mcap" if options.record else None
    uav_subscribers = sum(spec.reads_uav_state for spec in specs)
    if LIVE_VIEW in specs and options.live_hold > 0:
        uav_subscribers += 1       # it holds the start by subscribing to the UAV state once a viewer has
    # --debug: unlimited, nothing is ever lost. One process is one DDS participant, inside which DDS asserts
    # liveliness only with each message: there is no other process to lose, so nothing is judged either.
    lease = 0.0 if options.debug or options.single_process else options.liveliness_lease
    run_id = secrets.token_hex(4)
    overrides = {spec.name: {**node_overrides(spec, options.scenario, scenario.controller.kind, options.lock_step,
                                              options.real_time_factor, uav_subscribers, mcap, lease,
                                              live_port=options.live, live_hold=options.live_hold),
                             "run_id": run_id}
                 for spec in specs}
    return GraphPlan(scenario, specs, parameters, overrides, run_dir, mcap, run_id)


def explicit_domain(options: LaunchOptions) -> int | None:
    """The domain the user chose (the option, else ROS_DOMAIN_ID), or None: lease one."""
    if options.domain_id is not None:
        return options.domain_id
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return None
    setting = BY_NAME["domain_id"]
    try:
        return setting.check(int(text))
    except (ValueError, SpecError):
        raise SpecError("ROS_DOMAIN_ID", f"got {text!r}; allowed: {setting.allowed()}") from None


def take_domain(options: LaunchOptions) -> tuple[int, DomainLease | None]:
    """The run's domain and its lease (None: an explicit domain another process holds, e.g. a test's lease)."""
    chosen = explicit_domain(options)
    if chosen is None:
        lease = DomainLease()
        return lease.domain_id, lease
    try:
        return chosen, DomainLease(chosen)
    except DomainBusy:
        return chosen, None


def _report(mcap: Path) -> Path | None:
    from acls_report import write_report
    try:
        return write_report([mcap])
    except Exception as error:      # the run and its recording stand; say why there is no report
        print(f"warning: no report ({error})", file=sys.stderr)
        return None


def launch(options: LaunchOptions) -> LandingRun:
    """Fly one landing through the node graph as the options say; the report too if asked and recorded."""
    plan = plan_graph(options)
    fly = single_process.fly if options.single_process else processes.fly
    domain_id, lease = take_domain(options)
    leased = options.domain_id is None and explicit_domain(options) is None
    print(f"domain: {domain_id} " + ("(free, leased for this run; --domain-id or ROS_DOMAIN_ID chooses one)" if leased
                                     else "(as given; another graph on it is refused before step 0)"), flush=True)
    try:
        flight = DomainFlight(domain_id)
    except DomainBusy:
        flight = None       # another acls graph of this machine flies there: refused, once discovery names it
    holds = tuple(h for h in (lease, flight) if h is not None)
    try:
        run = fly(plan, replace(options, domain_id=domain_id), holds, leased, another_here=flight is None)
    except BaseException:
        discard_if_empty(plan.run_dir)
        raise
    finally:
        for hold in holds:
            hold.release()
    run = replace(run, domain_id=domain_id, domain_leased=leased, run_id=plan.run_id)
    if discard_if_empty(run.run_dir):
        run = replace(run, run_dir=None)
    if options.report and run.mcap is not None:
        run = replace(run, report=_report(run.mcap))
    return run


def run_landing(scenario_ref: str | None = None, controller: str | None = None, **options) -> LandingRun:
    """`launch` with the options as arguments: the scenario and controller, then any LaunchOptions field by name."""
    if scenario_ref is not None:
        options["scenario"] = scenario_ref
    if controller is not None:
        options["controller"] = controller
    return launch(LaunchOptions(**options))
