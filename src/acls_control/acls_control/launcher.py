"""launch_landing: start the whole node graph, fly a scenario to touchdown, stop every node, report.

    launch_landing [--scenario paper|FILE] [--controller lqti|lqti+mpc] [--single-process]
                   [--real-time [--real-time-factor F]] [--runs-dir DIR] [--no-record] [--timeout S]

Each node runs in its own process by default (its installed executable, so
`ros2 run` would start the same thing), or all in one process with one
executor (--single-process). The launcher waits for the result on
/acls/touchdown, lets the recorder finish the run's MCAP file, stops the
nodes with SIGINT, and prints the touchdown summary and the file's path.
Every run gets a directory of its own under --runs-dir; none is overwritten.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from acls_sim.scenario import resolve_scenario
from acls_sim.scenario import CONTROLLERS, Scenario, ScenarioError


@dataclass(frozen=True)
class NodeSpec:
    name: str
    package: str
    executable: str
    module: str
    class_name: str
    config: str


SIM = NodeSpec("sim_node", "acls_sim", "sim_node", "acls_sim.nodes.sim_node", "SimNode", "sim.yaml")
GUIDANCE = NodeSpec("guidance_node", "acls_control", "guidance_node", "acls_control.nodes.guidance_node",
                    "GuidanceNode", "guidance.yaml")
LQTI = NodeSpec("lqti_node", "acls_control", "lqti_node", "acls_control.nodes.lqti_node", "LqtiNode", "lqti.yaml")
MPC = NodeSpec("mpc_node", "acls_control", "mpc_node", "acls_control.nodes.mpc_node", "MpcNode", "mpc.yaml")
SUPERVISOR = NodeSpec("supervisor_node", "acls_control", "supervisor_node", "acls_control.nodes.supervisor_node",
                      "SupervisorNode", "supervisor.yaml")
RECORDER = NodeSpec("recorder", "acls_sim", "recorder", "acls_sim.nodes.recorder_node", "RecorderNode",
                    "recorder.yaml")


@dataclass
class LandingRun:
    """What a launched run gave: the result (as a dict of the TouchdownResult fields) and where it is."""

    scenario: Scenario
    result: dict | None
    run_dir: Path
    mcap: Path | None
    wall_time: float           # s, wall time of the flight: first step to result
    mode: str
    logs: dict[str, Path] = field(default_factory=dict)
    startup_time: float = 0.0  # s, wall time from launch to the first step

    @property
    def real_time_factor(self) -> float:
        if not self.result or not self.wall_time:
            return math.nan
        return self.result["time"] / self.wall_time


class LaunchError(RuntimeError):
    """The graph could not fly the run (a node failed to start or died, or the run timed out)."""


STARTUP_GRACE = 5.0   # s of wall time a node's death before the first step may precede the first /clock tick
CONFIG_DIR: Path | None = None     # --config-dir: the user's params files instead of the shipped ones


def config_path(spec: NodeSpec) -> Path:
    if CONFIG_DIR is not None:
        return CONFIG_DIR / spec.config
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(spec.package)) / "config" / spec.config


def config_parameters(spec: NodeSpec) -> dict:
    """The node's parameters from its params file, checked against its declarations before anything starts."""
    import importlib

    from acls_graph.spec import SpecError

    path = config_path(spec)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as error:
        raise LaunchError(f"{path}: cannot read params file ({error})") from None
    params = dict((data.get(spec.name) or {}).get("ros__parameters") or {})
    settings = {s.name: s for s in importlib.import_module(spec.module).SETTINGS}
    for key, value in params.items():
        if key == "use_sim_time":
            continue
        if key not in settings:
            raise LaunchError(f"{path}: {spec.name}.{key}: unknown parameter; allowed: "
                              + ", ".join(sorted([*settings, "use_sim_time"])))
        try:
            params[key] = settings[key].check(value, prefix=f"{spec.name}.")
        except SpecError as error:
            raise LaunchError(f"{path}: {error}") from None
    return params


def new_run_dir(runs_dir: Path, scenario: Scenario) -> Path:
    """A directory that did not exist before: runs/<time>-<scenario>-<controller>[-n]."""
    runs_dir.mkdir(parents=True, exist_ok=True)
    stem = (f"{_dt.datetime.now():%Y%m%d-%H%M%S}-{scenario.name}-"
            f"{scenario.controller.kind.replace('+', '-')}")
    for n in range(1, 10000):
        path = runs_dir / (stem if n == 1 else f"{stem}-{n}")
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
    raise LaunchError(f"no free run directory under {runs_dir}")


def graph_nodes(scenario: Scenario, record: bool) -> list[NodeSpec]:
    nodes = [SIM, GUIDANCE, LQTI]
    if scenario.controller.kind == "lqti+mpc":
        nodes.append(MPC)
    nodes.append(SUPERVISOR)
    if record:
        nodes.append(RECORDER)
    return nodes


def node_overrides(spec: NodeSpec, scenario_ref: str, controller: str, lock_step: bool, real_time_factor: float,
                   uav_subscribers: int, mcap: Path | None) -> dict:
    """Parameters the launcher sets on top of the node's config file."""
    if spec is SIM:
        return {"scenario": scenario_ref, "controller": controller, "lock_step": lock_step,
                "real_time_factor": real_time_factor, "min_subscribers": uav_subscribers}
    if spec is RECORDER:
        return {"output": str(mcap), "exit_when_complete": True}
    return {}


def result_dict(msg) -> dict:
    return {"outcome": msg.outcome_name, "reason": msg.reason, "controller": msg.controller, "time": msg.time,
            "step": msg.step, "x": msg.x, "vertical_error": msg.vertical_error,
            "horizontal_error": msg.horizontal_error, "sink_rate_relative": msg.sink_rate_relative,
            "mode_switch_time": msg.mode_switch_time, "mode_switch_step": msg.mode_switch_step}


def summary(run: LandingRun) -> str:
    r = run.result
    lines = []
    if r is None:
        lines.append("no result")
    elif r["outcome"] == "touchdown":
        lines.append(f"touchdown ({r['controller']}): vertical error {r['vertical_error']:+.4f} m, horizontal error "
                     f"{r['horizontal_error']:.4f} m, sink rate {r['sink_rate_relative']:.3f} m/s relative to the "
                     f"deck, t {r['time']:.3f} s, x {r['x']:.2f} m, final phase from t "
                     f"{r['mode_switch_time']:.2f} s")
    else:
        lines.append(f"{r['outcome']} ({r['controller']}) at t {r['time']:.3f} s: {r['reason']}")
    lines.append(f"graph: {run.mode}, flight {run.wall_time:.2f} s wall, real-time factor "
                 f"{run.real_time_factor:.1f}x (start-up {run.startup_time:.1f} s)")
    if run.mcap is not None:
        lines.append(f"recording: {run.mcap}")
    return "\n".join(lines)


def run_landing(scenario_ref: str = "paper", controller: str = "scenario", single_process: bool = False,
                lock_step: bool = True, real_time_factor: float = 1.0, runs_dir: Path = Path("runs"),
                record: bool = True, timeout: float = 300.0, domain_id: int | None = None) -> LandingRun:
    """Fly one landing through the node graph. Raises ScenarioError before starting anything on a bad scenario."""
    scenario = resolve_scenario(scenario_ref)
    if controller != "scenario":
        scenario = scenario.with_controller(controller)
    if scenario_ref.endswith((".yaml", ".yml")) or "/" in scenario_ref:
        scenario_ref = str(Path(scenario_ref).resolve())
    specs = graph_nodes(scenario, record)
    # Read and checked once: a bad params file stops here, before anything is started.
    configs = {spec.name: config_parameters(spec) for spec in specs}
    run_dir = new_run_dir(Path(runs_dir), scenario)
    mcap = run_dir / "run.mcap" if record else None
    uav_subscribers = len(specs) - 1          # every node but the sim subscribes to the UAV state
    overrides = {spec.name: node_overrides(spec, scenario_ref, scenario.controller.kind, lock_step,
                                           real_time_factor, uav_subscribers, mcap) for spec in specs}
    if single_process:
        return _run_single_process(scenario, specs, configs, overrides, run_dir, mcap, timeout, domain_id)
    return _run_processes(scenario, specs, overrides, run_dir, mcap, timeout, domain_id)


def _run_single_process(scenario, specs, configs, overrides, run_dir, mcap, timeout, domain_id) -> LandingRun:
    import importlib

    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from acls_graph.node.runtime import make_executor, spin_until

    context = Context()
    rclpy.init(context=context, domain_id=domain_id) if domain_id is not None else rclpy.init(context=context)
    nodes = {}
    executor = None
    launched = time.perf_counter()
    try:
        for spec in specs:
            params = {**configs[spec.name], **overrides[spec.name], "use_sim_time": True}
            if spec is RECORDER:
                params["exit_when_complete"] = False    # it would shut down the context every node shares
            node_class = getattr(importlib.import_module(spec.module), spec.class_name)
            nodes[spec.name] = node_class(context=context,
                                          parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        executor = make_executor(context)
        for node in nodes.values():
            executor.add_node(node)
        supervisor, recorder = nodes[SUPERVISOR.name], nodes.get(RECORDER.name)
        start = time.perf_counter()
        if not spin_until(executor, supervisor.finished, timeout, context):
            raise LaunchError(f"no result within {timeout:g} s")
        wall = time.perf_counter() - start
        if recorder is not None:
            spin_until(executor, recorder.completed, 10.0, context)
            recorder.finish()
        return LandingRun(scenario, result_dict(supervisor.result), run_dir, mcap, wall, "one process",
                          startup_time=start - launched)
    finally:
        for node in nodes.values():
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=context)


def _ros_args(spec: NodeSpec, params: dict) -> list[str]:
    args = ["--ros-args", "--params-file", str(config_path(spec)), "-p", "use_sim_time:=true"]
    for key, value in params.items():
        text = json.dumps(value) if isinstance(value, bool) else str(value)
        args += ["-p", f"{key}:={text}"]
    return args


def _executable(spec: NodeSpec) -> str:
    from ament_index_python.packages import get_package_prefix
    path = Path(get_package_prefix(spec.package)) / "lib" / spec.package / spec.executable
    if not path.is_file():
        raise LaunchError(f"{spec.package}/{spec.executable} is not installed at {path}; run scripts/setup.sh")
    return str(path)


def _run_processes(scenario, specs, overrides, run_dir, mcap, timeout, domain_id) -> LandingRun:
    import rclpy
    from acls_msgs.msg import TouchdownResult
    from rclpy.context import Context
    from rosgraph_msgs.msg import Clock
    from rclpy.task import Future

    from acls_graph.node.qos import subscription
    from acls_graph.topics import CLOCK, TOUCHDOWN
    from acls_graph.node.runtime import make_executor, spin_until

    env = dict(os.environ)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    log_dir = run_dir / "logs"
    log_dir.mkdir()
    processes: dict[str, subprocess.Popen] = {}
    logs = {}
    context = Context()
    rclpy.init(context=context, domain_id=domain_id) if domain_id is not None else rclpy.init(context=context)
    monitor = rclpy.create_node("launch_landing", context=context)
    result_future: Future = Future()
    subscription(monitor, TOUCHDOWN, lambda m: result_future.done() or result_future.set_result(m))
    first_step: list[float] = []   # wall time the first /clock tick was seen: the flight starts
    subscription(monitor, CLOCK, lambda m: first_step or first_step.append(time.perf_counter()))
    executor = make_executor(context)
    executor.add_node(monitor)
    try:
        start = time.perf_counter()
        for spec in specs:
            logs[spec.name] = log_dir / f"{spec.name}.log"
            with open(logs[spec.name], "w") as log:
                processes[spec.name] = subprocess.Popen(
                    [_executable(spec), *_ros_args(spec, overrides[spec.name])], env=env, stdout=log,
                    stderr=subprocess.STDOUT, start_new_session=True)
        deadline = start + timeout
        lost: set[str] = set()
        died_at: dict[str, float] = {}
        while not result_future.done():
            spin_until(executor, result_future, 0.2, context)
            for name, process in processes.items():
                if process.poll() is None or result_future.done() or name in lost:
                    continue
                died_at.setdefault(name, time.perf_counter())
                # A node that dies before the flight is under way (a crash at start-up) would leave the sim
                # waiting for it forever; the first /clock tick may still be on its way, so give it a moment.
                starting = not first_step and time.perf_counter() - died_at[name] < STARTUP_GRACE
                if name == SIM.name or (not first_step and not starting and name != RECORDER.name):
                    raise LaunchError(f"{name} exited with code {process.returncode} before the run ended:\n"
                                      + _tail(logs[name]))
                if starting and name != RECORDER.name:
                    continue
                # Under way, the graph's own guards take over: the supervisor holds and waves off without
                # a controller, the sim aborts without a supervisor, the flight goes on without its
                # recording (what was written can be recovered).
                lost.add(name)
                hint = (f"; recover what it wrote with: python -m acls_sim.recover {mcap}"
                        if name == RECORDER.name else "")
                print(f"warning: {name} exited with code {process.returncode} during the run{hint}\n"
                      + _tail(logs[name], 5), file=sys.stderr)
            if time.perf_counter() > deadline:
                raise LaunchError(f"no result within {timeout:g} s")
        end = time.perf_counter()
        flight_start = first_step[0] if first_step else start
        if RECORDER.name in processes and RECORDER.name not in lost:
            try:
                processes[RECORDER.name].wait(timeout=15.0)
            except subprocess.TimeoutExpired:
                pass          # stopped with SIGINT below; it finishes its file on the way out
        return LandingRun(scenario, result_dict(result_future.result()), run_dir, mcap, end - flight_start,
                          "one process per node", logs, startup_time=flight_start - start)
    finally:
        _stop(processes)
        monitor.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)


def _stop(processes: dict[str, subprocess.Popen], grace: float = 10.0) -> None:
    """SIGINT every node (the recorder last), then wait; kill what does not stop."""
    order = [n for n in processes if n != RECORDER.name] + ([RECORDER.name] if RECORDER.name in processes else [])
    for name in order:
        if processes[name].poll() is None:
            processes[name].send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace
    for name in order:
        try:
            processes[name].wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            processes[name].kill()
            processes[name].wait()


def _tail(path: Path, lines: int = 20) -> str:
    try:
        return "\n".join(path.read_text().splitlines()[-lines:])
    except OSError:
        return ""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="launch_landing", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper", help="shipped scenario name or scenario file (default paper)")
    parser.add_argument("--controller", default="scenario", choices=("scenario", *CONTROLLERS),
                        help="controller to fly (default: the scenario's)")
    parser.add_argument("--single-process", action="store_true", help="all nodes in one process, one executor")
    parser.add_argument("--real-time", action="store_true", help="step on a wall timer instead of lock-step")
    parser.add_argument("--real-time-factor", type=float, default=1.0, help="speed of --real-time (default 1)")
    parser.add_argument("--runs-dir", type=Path, default=Path("runs"), help="where run directories go (runs/)")
    parser.add_argument("--no-record", action="store_true", help="do not record the run to MCAP")
    parser.add_argument("--timeout", type=float, default=300.0, help="wall seconds to wait for the result")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON line as well")
    parser.add_argument("--no-report", action="store_true", help="do not write the run's report (report/ beside "
                                                                  "its MCAP)")
    parser.add_argument("--config-dir", type=Path, help="directory of params files (sim.yaml, lqti.yaml, ...) to "
                                                        "use instead of the shipped ones")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    global CONFIG_DIR
    CONFIG_DIR = args.config_dir
    try:
        run = run_landing(args.scenario, args.controller, args.single_process, not args.real_time,
                          args.real_time_factor, args.runs_dir, not args.no_record, args.timeout)
    except ScenarioError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except LaunchError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        # Every node has been sent SIGINT and waited for; the recorder finished its file on the way out.
        print("interrupted: all nodes stopped, the recording is finished and readable", file=sys.stderr)
        return 130
    print(summary(run))
    if run.mcap is not None and not args.no_report:
        from .report import write_report
        try:
            print(f"report: {write_report([run.mcap])}")
        except Exception as error:      # the run and its recording stand; say why there is no report
            print(f"warning: no report ({error})", file=sys.stderr)
    if args.json:
        print(json.dumps({"result": run.result, "mcap": str(run.mcap) if run.mcap else None,
                          "wall_time": run.wall_time}))
    return 0 if run.result and run.result["outcome"] == "touchdown" else 3


if __name__ == "__main__":
    sys.exit(main())
