"""One process per node: start each node's installed executable, watch them until the result, stop them all.

The nodes are started as `ros2 run` would start them (their executables in
lib/<package>/, with --params-file and the launcher's -p overrides), each in
its own session with its log in the run directory. A monitor node waits for
the result on /acls/touchdown. A node that dies before the flight is under
way stops the launch; under way, the graph's own guards take over (the
supervisor holds and waves off without a controller, the sim aborts without a
supervisor, the flight goes on without its recorder). At the end every node
gets SIGINT (the recorder last, so that it finishes its file) and is waited for.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from acls_sim.outcome import result_from_message

from .graph import RECORDER, SIM, GraphPlan, LaunchError, NodeSpec, config_path
from .options import LandingRun, LaunchOptions

MODE = "one process per node"
STARTUP_GRACE = 5.0       # s of wall time a node's death before the first step may precede the first /clock tick
RECORDER_GRACE = 15.0     # s the recorder gets to finish its file by itself once the result is in
STOP_GRACE = 10.0         # s every node gets to stop on SIGINT before it is killed


def executable(spec: NodeSpec) -> str:
    """The node's installed executable; LaunchError if the workspace is not built."""
    from ament_index_python.packages import get_package_prefix
    path = Path(get_package_prefix(spec.package)) / "lib" / spec.package / spec.executable
    if not path.is_file():
        raise LaunchError(f"{spec.package}/{spec.executable} is not installed at {path}; run scripts/setup.sh")
    return str(path)


def ros_args(spec: NodeSpec, params: dict, config_dir: Path | None = None) -> list[str]:
    """The node's --ros-args: its params file, sim time, and `params` on top."""
    args = ["--ros-args", "--params-file", str(config_path(spec, config_dir)), "-p", "use_sim_time:=true"]
    for key, value in params.items():
        text = json.dumps(value) if isinstance(value, bool) else str(value)
        args += ["-p", f"{key}:={text}"]
    return args


def tail(path: Path, lines: int = 20) -> str:
    try:
        return "\n".join(path.read_text().splitlines()[-lines:])
    except OSError:
        return ""


def stop(processes: dict[str, subprocess.Popen], grace: float = STOP_GRACE) -> None:
    """SIGINT every node (the recorder last), then wait; kill what does not stop."""
    order = sorted(processes, key=lambda name: name == RECORDER.name)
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


class _Watch:
    """Which node processes have died, and whether that ends the launch."""

    def __init__(self, processes: dict[str, subprocess.Popen], logs: dict[str, Path], mcap: Path | None):
        self.processes, self.logs, self.mcap = processes, logs, mcap
        self.lost: set[str] = set()
        self.died_at: dict[str, float] = {}

    def check(self, under_way: bool) -> None:
        for name, process in self.processes.items():
            if process.poll() is None or name in self.lost:
                continue
            self.died_at.setdefault(name, time.perf_counter())
            # A node that dies before the flight is under way (a crash at start-up) would leave the sim
            # waiting for it forever; the first /clock tick may still be on its way, so give it a moment.
            starting = not under_way and time.perf_counter() - self.died_at[name] < STARTUP_GRACE
            if name == SIM.name or (not under_way and not starting and name != RECORDER.name):
                raise LaunchError(f"{name} exited with code {process.returncode} before the run ended:\n"
                                  + tail(self.logs[name]))
            if starting and name != RECORDER.name:
                continue
            self.lost.add(name)
            hint = (f"; recover what it wrote with: python -m acls_sim.recover {self.mcap}"
                    if name == RECORDER.name else "")
            print(f"warning: {name} exited with code {process.returncode} during the run{hint}\n"
                  + tail(self.logs[name], 5), file=sys.stderr)


def fly(plan: GraphPlan, options: LaunchOptions) -> LandingRun:
    """Start every node of the plan as its own process, wait for the result, stop them all."""
    import rclpy
    from rclpy.context import Context
    from rclpy.task import Future

    from acls_graph.node.qos import subscription
    from acls_graph.node.runtime import make_executor, spin_until
    from acls_graph.topics import CLOCK, TOUCHDOWN

    env = dict(os.environ)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    if options.domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(options.domain_id)
    log_dir = plan.run_dir / "logs"
    log_dir.mkdir()
    processes: dict[str, subprocess.Popen] = {}
    logs = {spec.name: log_dir / f"{spec.name}.log" for spec in plan.specs}
    context = Context()
    rclpy.init(context=context, domain_id=options.domain_id)
    monitor = rclpy.create_node("launch_landing", context=context)
    result: Future = Future()
    subscription(monitor, TOUCHDOWN, lambda m: result.done() or result.set_result(m))
    first_step: list[float] = []   # wall time the first /clock tick was seen: the flight starts
    subscription(monitor, CLOCK, lambda m: first_step or first_step.append(time.perf_counter()))
    executor = make_executor(context)
    executor.add_node(monitor)
    try:
        start = time.perf_counter()
        for spec in plan.specs:
            with open(logs[spec.name], "w") as log:
                processes[spec.name] = subprocess.Popen(
                    [executable(spec), *ros_args(spec, plan.overrides[spec.name], options.config_dir)], env=env,
                    stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        watch = _Watch(processes, logs, plan.mcap)
        while not result.done():
            spin_until(executor, result, 0.2, context)
            if not result.done():
                watch.check(under_way=bool(first_step))
            if time.perf_counter() > start + options.timeout:
                raise LaunchError(f"no result within {options.timeout:g} s")
        end = time.perf_counter()
        flight_start = first_step[0] if first_step else start
        if RECORDER.name in processes and RECORDER.name not in watch.lost:
            try:
                processes[RECORDER.name].wait(timeout=RECORDER_GRACE)
            except subprocess.TimeoutExpired:
                pass          # stopped with SIGINT below; it finishes its file on the way out
        return LandingRun(plan.scenario, result_from_message(result.result()), plan.run_dir, plan.mcap,
                          end - flight_start, MODE, logs, startup_time=flight_start - start)
    finally:
        stop(processes)
        monitor.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
