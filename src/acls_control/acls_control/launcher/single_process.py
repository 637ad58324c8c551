"""All nodes in this process, on one executor and a private rclpy context: the fast and deterministic way to fly.

The nodes are the same classes their executables run, given the same
parameters (params file, the launcher's overrides, sim time). The executor
spins until the supervisor declares the result, then until the recorder has
the run's end; every node is destroyed and the context shut down, so that
landings can follow one another in one process.

A node the table runs in a process of its own (`NodeSpec.own_process`: the
live view, whose readers and server cost a flight in this interpreter about
a tenth of its speed with a viewer on every channel, and nothing measurable
from its own process) is started as its executable, logged in the run
directory, and stopped at the end. Its death before the flight is under way
stops the launch when the sim waits for it (the live view's hold); otherwise
it is a warning and the flight goes on.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

from acls_sim.outcome import result_from_message

from .graph import RECORDER, SIM, SUPERVISOR, GraphPlan, LaunchError, NodeSpec
from .options import LandingRun, LaunchOptions
from .processes import executable, ros_args, stop, tail

MODE = "one process"
RECORDER_GRACE = 10.0     # s the recorder gets to receive the run's end once the result is in


def _own_process(plan: GraphPlan, spec: NodeSpec, options: LaunchOptions) -> subprocess.Popen:
    env = dict(os.environ)
    if options.domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(options.domain_id)
    log_dir = plan.run_dir / "logs"
    log_dir.mkdir(exist_ok=True)
    with open(log_dir / f"{spec.name}.log", "w") as log:
        return subprocess.Popen([executable(spec), *ros_args(spec, plan.overrides[spec.name], options.config_dir)],
                                env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def _check_own(own: dict[str, subprocess.Popen], plan: GraphPlan, under_way: bool) -> None:
    for name, process in list(own.items()):
        if process.poll() is None:
            continue
        log = tail(plan.run_dir / "logs" / f"{name}.log", 5)
        if not under_way and plan.overrides[name].get("hold", 0) > 0:
            raise LaunchError(f"{name} exited with code {process.returncode} before the run began:\n{log}")
        print(f"warning: {name} exited with code {process.returncode} during the run\n{log}", file=sys.stderr)
        del own[name]


def fly(plan: GraphPlan, options: LaunchOptions) -> LandingRun:
    """Construct every node of the plan in this process, spin them to the result, destroy them."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from acls_graph.node.runtime import make_executor, spin_until

    context = Context()
    rclpy.init(context=context, domain_id=options.domain_id)
    nodes = {}
    own: dict[str, subprocess.Popen] = {}
    executor = None
    launched = time.perf_counter()
    try:
        own = {spec.name: _own_process(plan, spec, options) for spec in plan.specs if spec.own_process}
        for spec in plan.specs:
            if spec.own_process:
                continue
            params = plan.node_parameters(spec)
            if spec is RECORDER:
                params["exit_when_complete"] = False    # it would shut down the context every node shares
            nodes[spec.name] = spec.node_class()(
                context=context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        executor = make_executor(context)
        for node in nodes.values():
            executor.add_node(node)
        supervisor, recorder = nodes[SUPERVISOR.name], nodes.get(RECORDER.name)
        start = time.perf_counter()
        while not spin_until(executor, supervisor.finished, 0.5, context):      # slices: own processes watched
            if time.perf_counter() - start > options.timeout or not rclpy.ok(context=context):
                raise LaunchError(f"no result within {options.timeout:g} s")
            _check_own(own, plan, nodes[SIM.name].plant.step > 0)
        wall = time.perf_counter() - start
        if recorder is not None:
            spin_until(executor, recorder.completed, RECORDER_GRACE, context)
            recorder.finish()
        return LandingRun(plan.scenario, result_from_message(supervisor.result), plan.run_dir, plan.mcap, wall,
                          MODE, startup_time=start - launched)
    finally:
        stop(own)
        for node in nodes.values():
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=context)
