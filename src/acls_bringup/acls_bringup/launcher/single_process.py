"""All nodes in this process, on one executor and a private rclpy context: the fast and deterministic way to fly.

The nodes are the same classes their executables run, given the same
parameters (params file, the launcher's overrides, sim time). The executor
spins until the supervisor declares the result; the other nodes leave, and it
spins until the recorder has the run's end; every node is destroyed and the context shut down, so that
landings can follow one another in one process.
"""
from __future__ import annotations

import time

from acls_sim.outcome import result_from_message

from .graph import RECORDER, SUPERVISOR, GraphPlan, LaunchError
from .options import LandingRun, LaunchOptions
from .processes import ForeignCheck

MODE = "one process"
RECORDER_GRACE = 10.0     # s the recorder gets to receive the run's end once the result is in


def fly(plan: GraphPlan, options: LaunchOptions, holds=(), leased: bool = False,
        another_here: bool = False) -> LandingRun:
    """Construct every node of the plan in this process, spin them to the result, destroy them (`holds`: the
    domain's locks, held by the caller; a domain not `leased` free for the run is first watched for another
    graph, `another_here` one known by its DomainFlight)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from acls_graph.node import signals
    from acls_graph.node.runtime import leave, make_executor, spin_until

    context = Context()
    rclpy.init(context=context, domain_id=options.domain_id)
    nodes = {}
    executor = None
    launched = time.perf_counter()
    try:
        if not leased or another_here:
            look = rclpy.create_node("launch_landing", context=context)
            try:
                ForeignCheck(look, options.domain_id).before_start(another_here)
            finally:
                look.destroy_node()
        for spec in plan.specs:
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
        # a stop signal between callbacks (the recorder's file stays consistent), raised at the block's end
        with signals.deferred():
            finished = spin_until(executor, supervisor.finished, options.timeout, context)
        if not finished:
            raise LaunchError(f"no result within {options.timeout:g} s")
        wall = time.perf_counter() - start
        if recorder is not None:
            # The other nodes leave (their messages acknowledged, the recorder sees their publishers go), off
            # any executor: an executor would still run callbacks it had queued for them.
            executor.shutdown()
            for name in [name for name in nodes if name != RECORDER.name]:
                leave(nodes.pop(name))
            # a wait-set executor takes what the recorder was sent before, signalled to the old one or not
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(recorder)
            with signals.deferred():
                spin_until(executor, recorder.completed, RECORDER_GRACE, context)
            recorder.finish()
        foreign: dict[str, int] = {}
        for node in [*nodes.values(), supervisor]:
            for topic, n in node.__dict__.get("foreign", {}).items():
                foreign[topic] = foreign.get(topic, 0) + n
        return LandingRun(plan.scenario, result_from_message(supervisor.result), plan.run_dir, plan.mcap, wall,
                          MODE, startup_time=start - launched, foreign=foreign)
    finally:
        for node in nodes.values():
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=context)
