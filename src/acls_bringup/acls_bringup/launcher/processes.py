"""One process per node: start each node's installed executable, watch them until the result, stop them all.

The nodes are started as `ros2 run` would start them (their executables in
lib/<package>/, with --params-file and the launcher's -p overrides), each in
its own session with its log in the run directory. A monitor node waits for
the result on /acls/touchdown. A node that dies before the flight is under
way stops the launch, and so does the sim dying at any time. Under way, a node
process that exits is a loss: the graph's own guards take over (the supervisor
takes a lost controller's answers as missing, holds and waves off; the sim
aborts the run without a supervisor; the flight goes on without its recorder),
seeing it by DDS liveliness within the lease. Should the graph not go on
(the sim's clock still, or no result after the supervisor exited) for
`liveliness_lease` + LOSS_GRACE wall seconds after the exit (a process killed
before DDS saw it alive, or --debug's unlimited lease), the launcher declares
the run aborted itself, naming the node. At the end every node gets SIGINT
and leaves once its readers have what it sent; the recorder then finishes
its file by itself (or on SIGINT after RECORDER_GRACE).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from acls_graph.causes import lost, missing
from acls_graph.node.runtime import FLUSH_TIMEOUT, TEARDOWN_GRACE
from acls_graph.topics import (
    CLOCK,
    COMMAND,
    DECK_PREDICTION,
    DECK_STATE,
    GUIDANCE,
    LQTI_COMMAND,
    MPC_COMMAND,
    SCENARIO,
    UAV_STATE,
)
from acls_sim.outcome import result_from_message, run_result

from .graph import RECORDER, SIM, SUPERVISOR, GraphPlan, LaunchError, NodeSpec, config_path
from .options import LandingRun, LaunchOptions

MODE = "one process per node"
STARTUP_GRACE = 5.0       # s of wall time a node's death before the first step may precede the first /clock tick
RECORDER_GRACE = 15.0     # s the recorder gets to finish its file by itself once the result is in
# s every node gets to stop on SIGINT before it is killed: a node ends itself within its flush and teardown bound
STOP_GRACE = FLUSH_TIMEOUT + TEARDOWN_GRACE + 1.0
LOSS_GRACE = 2.0          # s beyond the liveliness lease the graph gets to go on after a node process exited
# one publisher each in a graph: a node of another graph on one of them is seen
GRAPH_TOPICS = (CLOCK, SCENARIO, UAV_STATE, DECK_STATE, GUIDANCE, LQTI_COMMAND, MPC_COMMAND, DECK_PREDICTION, COMMAND)
NOTE_AFTER = 5.0          # s a wait of the launcher's lasts before it says so on the console (then every NOTE_EVERY)
NOTE_EVERY = 10.0
DISCOVERY_WAIT = 1.5      # s an explicit domain is watched for another graph before any node is started
NAMING_WAIT = 10.0        # s at most to name another acls graph known (by its DomainFlight) to fly there


def executable(spec: NodeSpec) -> str:
    """The node's installed executable; LaunchError if the workspace is not built."""
    from ament_index_python.packages import get_package_prefix
    path = Path(get_package_prefix(spec.package)) / "lib" / spec.package / spec.executable
    if not path.is_file():
        raise LaunchError(f"{spec.package}/{spec.executable} is not installed at {path}; run scripts/setup.sh")
    return str(path)


def ros_args(spec: NodeSpec, params: dict, config_dir: Path | None = None) -> list[str]:
    """The node's --ros-args: its params file, sim time, and `params` on top."""
    path = config_path(spec, config_dir)
    args = ["--ros-args", *(() if path is None else ("--params-file", str(path))), "-p", "use_sim_time:=true"]
    if spec.hosted:         # the generic controller node: named for, and given, its kind
        args += ["-r", f"__node:={spec.name}", "-p", f"kind:={spec.kind}"]
    for key, value in params.items():
        # a string as a quoted YAML scalar: -p run_id:=90807506 would arrive as an integer
        text = json.dumps(value) if isinstance(value, (bool, str)) else str(value)
        args += ["-p", f"{key}:={text}"]
    return args


def tail(path: Path, lines: int = 20) -> str:
    try:
        return "\n".join(path.read_text().splitlines()[-lines:])
    except OSError:
        return ""


def stop(processes: dict[str, subprocess.Popen], grace: float = STOP_GRACE) -> None:
    """SIGINT every node (the sim first: it then takes its supervisor leaving as the stop; the recorder last),
    then wait; kill what does not stop."""
    order = [name for name in sorted(processes, key=lambda name: (name == RECORDER.name, name != SIM.name))
             if processes[name].poll() is None]
    for name in order:
        processes[name].send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace
    for name in order:
        try:
            processes[name].wait(timeout=max(0.1, min(NOTE_AFTER, deadline - time.monotonic())))
        except subprocess.TimeoutExpired:
            left = [n for n in order if processes[n].poll() is None]
            print(f"waiting up to {max(0.0, deadline - time.monotonic()):.0f} s more for {', '.join(left)} to stop "
                  "(each flushes what its readers have not acknowledged), then killing it", file=sys.stderr)
            try:
                processes[name].wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                processes[name].kill()
                processes[name].wait()
    for name in order:
        if processes[name].returncode == -signal.SIGALRM:     # signals.end_within: its work was done
            print(f"note: {name}'s teardown outlasted its bound after its work was done; its alarm ended it",
                  file=sys.stderr)


class _Watch:
    """Which node processes have died, and whether that ends the launch."""

    def __init__(self, processes: dict[str, subprocess.Popen], logs: dict[str, Path], mcap: Path | None):
        self.processes, self.logs, self.mcap = processes, logs, mcap
        self.lost: set[str] = set()
        self.died_at: dict[str, float] = {}
        self.exits: dict[str, tuple[float, int, int]] = {}     # node -> (wall time, exit code, step) of a loss

    def check(self, under_way: bool, step: int = 0) -> None:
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
            if name != RECORDER.name:
                self.exits[name] = (self.died_at[name], process.returncode, step)
            hint = (f"; recover what it wrote with: python -m acls_graph.recover {self.mcap}"
                    if name == RECORDER.name else "; the graph takes it as lost")
            print(f"warning: {name} exited with code {process.returncode} during the run at step {step}{hint}\n"
                  + tail(self.logs[name], 5), file=sys.stderr)

    def stalled(self, last_tick: float, grace: float) -> str | None:
        """The reason to end the run, if a node exited and the graph has not gone on for `grace` since."""
        now = time.perf_counter()
        for name, (died, code, step) in self.exits.items():
            # without its supervisor a real-time sim ticks on: only a result tells that the graph went on
            since = died if name == SUPERVISOR.name else max(died, last_tick)
            if now - since >= grace:
                return missing(name, lost(step, f"process exited with code {code}"))
        return None


def loss_grace(plan: GraphPlan) -> float:
    """Wall time the graph gets to see a node's exit by itself: the longest lease judging it, plus LOSS_GRACE."""
    from acls_graph.node.parameters import LIVELINESS_LEASE

    leases = [plan.node_parameters(spec).get(LIVELINESS_LEASE.name, LIVELINESS_LEASE.default)
              for spec in plan.specs if spec in (SIM, SUPERVISOR)]
    return max(leases, default=LIVELINESS_LEASE.default) + LOSS_GRACE


class Waiting:
    """Says on the console that a wait goes on: once it has lasted `after` s, then every NOTE_EVERY s."""

    def __init__(self, after: float = NOTE_AFTER):
        self.after = after
        self.since: float | None = None
        self.said = 0.0

    def check(self, waiting: bool, say) -> None:
        """`waiting`: the awaited thing has not come yet (False starts the count again); `say(s)` the note."""
        now = time.perf_counter()
        if not waiting:
            self.since = None
            return
        if self.since is None:
            self.since, self.said = now, now - NOTE_EVERY + self.after
        if now - self.said >= NOTE_EVERY:
            self.said = now
            print(say(now - self.since), file=sys.stderr, flush=True)


class ForeignCheck:
    """Another graph on the run's domain: refused before step 0 (LaunchError naming what was seen), reported
    once if it appears later (its messages are never taken: acls_graph.node.domain)."""

    def __init__(self, monitor, domain_id: int | None):
        self.monitor, self.domain_id, self.reported = monitor, domain_id, False

    def before_start(self, another_here: bool = False) -> None:
        """Before any node of ours exists: whatever publishes on the graph's topics is another graph's.
        `another_here`: an acls graph of this machine holds the domain's DomainFlight, so the run is refused
        whatever discovery finds; it is watched for longer only to name that graph. Otherwise the watch is for
        graphs from elsewhere, whose discovery takes well under DISCOVERY_WAIT on one network."""
        from acls_graph.node.domain import foreign_publishers

        deadline = time.monotonic() + (NAMING_WAIT if another_here else DISCOVERY_WAIT)
        while time.monotonic() < deadline:
            seen = foreign_publishers(self.monitor, GRAPH_TOPICS)
            if seen:
                time.sleep(0.5)      # the rest of that graph's endpoints and its nodes' names, for the error
                self.refuse(foreign_publishers(self.monitor, GRAPH_TOPICS) or seen)
            time.sleep(0.05)
        if another_here:
            self.refuse(["an acls graph of this machine (not discovered yet)"])

    def during(self, under_way: bool) -> None:
        """Our graph has one publisher on each of GRAPH_TOPICS: a second one is another graph's."""
        doubled = [t.name for t in GRAPH_TOPICS if self.monitor.count_publishers(t.name) > 1]
        if not doubled:
            return
        from acls_graph.node.domain import foreign_publishers

        seen = [what for what in foreign_publishers(self.monitor, GRAPH_TOPICS) if what.split()[-1] in doubled]
        if not under_way:
            self.refuse(seen)
        if not self.reported:
            self.reported = True
            print(f"warning: another graph joined DDS domain {self.domain_id} during the run ({'; '.join(seen)}): "
                  "its messages are ignored and counted", file=sys.stderr)

    def refuse(self, seen: list[str]) -> None:
        raise LaunchError(f"another graph is on DDS domain {self.domain_id}: {'; '.join(seen)}; the run is refused "
                          "before step 0 (leave ROS_DOMAIN_ID unset and give no --domain-id for a free domain of "
                          "its own, or choose another)")


def foreign_counts(monitor, logs: dict[str, Path]) -> dict[str, int]:
    """Messages of another graph the nodes ignored, by topic (each node logs its counts when it leaves)."""
    import re

    counts = dict(monitor.__dict__.get("foreign", {}))
    for log in logs.values():
        try:
            text = log.read_text(errors="replace")
        except OSError:
            continue
        for n, topic in re.findall(r"ignored (\d+) messages? of another graph on (\S+)", text):
            counts[topic] = counts.get(topic, 0) + int(n)
    return counts


def fly(plan: GraphPlan, options: LaunchOptions, holds=(), leased: bool = False,
        another_here: bool = False) -> LandingRun:
    """Start every node of the plan as its own process, wait for the result, stop them all. `holds` (the
    domain's DomainLease and DomainFlight) are held by every node process too, until it exits; a domain not
    `leased` free for the run is first watched for another graph (`another_here`: its DomainFlight is held)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.task import Future
    from std_msgs.msg import Header

    from acls_graph.node import signals
    from acls_graph.node.domain import run_frame
    from acls_graph.node.qos import publisher, subscription
    from acls_graph.node.runtime import make_executor, spin_until, stamp, stamp_ns, step_duration_ns
    from acls_graph.topics import TOUCHDOWN
    from acls_sim.nodes.convert import result_msg

    env = dict(os.environ)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env[signals.LAUNCHER_PID] = str(os.getpid())     # each node goes with this process (signals.die_with_launcher)
    if options.domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(options.domain_id)
    log_dir = plan.run_dir / "logs"
    log_dir.mkdir()
    processes: dict[str, subprocess.Popen] = {}
    logs = {spec.name: log_dir / f"{spec.name}.log" for spec in plan.specs}
    context = Context()
    rclpy.init(context=context, domain_id=options.domain_id)
    monitor = rclpy.create_node("launch_landing", context=context)
    monitor.__dict__["run_frame"] = run_frame(plan.run_id)      # a result of another graph is not ours
    check = ForeignCheck(monitor, options.domain_id)
    if not leased or another_here:
        check.before_start(another_here)
    result: Future = Future()
    subscription(monitor, TOUCHDOWN, lambda m: result.done() or result.set_result(m))
    result_pub = publisher(monitor, TOUCHDOWN)      # only for a run the graph cannot end by itself
    time_step = plan.scenario.simulation.time_step
    step_ns = step_duration_ns(time_step)
    first_step: list[float] = []   # wall time the first /clock tick was seen: the flight starts
    clock = {"step": 0, "tick": 0.0}           # the latest /clock tick: its step and wall time

    def on_clock(msg) -> None:
        clock["tick"] = time.perf_counter()
        clock["step"] = stamp_ns(msg.clock) // step_ns
        if not first_step:
            first_step.append(clock["tick"])

    subscription(monitor, CLOCK, on_clock)
    executor = make_executor(context)
    executor.add_node(monitor)
    try:
        start = time.perf_counter()
        for spec in plan.specs:
            with open(logs[spec.name], "w") as log:
                processes[spec.name] = subprocess.Popen(
                    [executable(spec), *ros_args(spec, plan.overrides[spec.name], options.config_dir)], env=env,
                    stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                    pass_fds=tuple(hold.fileno() for hold in holds))
        watch = _Watch(processes, logs, plan.mcap)
        grace = loss_grace(plan)
        starting, stepping = Waiting(), Waiting(after=0.0)    # stepping: once no step came for NOTE_AFTER
        # A stop signal is taken between spins (never inside the monitor's callbacks) and raised as
        # signals.Stopped at the block's end: the finally below stops every node.
        with signals.deferred():
            while not result.done() and not signals.noted():
                spin_until(executor, result, 0.2, context)
                if not result.done():
                    starting.check(not first_step, lambda s: (
                        f"waiting for the graph's first step: {s:.0f} s since the nodes were started (their logs: "
                        f"{log_dir}; the launch gives up after --timeout {options.timeout:g} s)"))
                    stepping.check(bool(first_step) and time.perf_counter() - clock["tick"] >= NOTE_AFTER, lambda s: (
                        f"the graph has been at step {clock['step']} for {s + NOTE_AFTER:.0f} s: lock-step waits for "
                        "live nodes (a node is lost only when its liveliness lapses)"))
                    check.during(under_way=bool(first_step))
                    watch.check(under_way=bool(first_step), step=clock["step"])
                    reason = watch.stalled(clock["tick"], grace)
                    if reason is not None:
                        print(f"warning: {reason}, and the graph did not go on for {grace:g} s: the launcher ends "
                              "the run", file=sys.stderr)
                        aborted = run_result("aborted", reason, plan.scenario.controller.kind, None, None, time_step,
                                             max(clock["step"] - 1, 0))
                        msg = result_msg(Header(stamp=stamp(clock["step"], step_ns),
                                                frame_id=run_frame(plan.run_id)), aborted)
                        result_pub.publish(msg)          # the sim stops, the recorder records the end
                        result.set_result(msg)
                if time.perf_counter() > start + options.timeout:
                    raise LaunchError(f"no result within {options.timeout:g} s")
        end = time.perf_counter()
        flight_start = first_step[0] if first_step else start
        # The nodes leave first, each once its readers have acknowledged what it sent (a recorder that was
        # stopped for a while gets the re-sends); then the recorder has every topic at its end or left.
        stop({name: process for name, process in processes.items() if name != RECORDER.name})
        if RECORDER.name in processes and RECORDER.name not in watch.lost:
            try:
                processes[RECORDER.name].wait(timeout=NOTE_AFTER)
            except subprocess.TimeoutExpired:
                print(f"waiting up to {RECORDER_GRACE - NOTE_AFTER:g} s more for the recorder to receive the run's "
                      "end and finish its file", file=sys.stderr, flush=True)
                try:
                    processes[RECORDER.name].wait(timeout=RECORDER_GRACE - NOTE_AFTER)
                except subprocess.TimeoutExpired:
                    pass          # stopped with SIGINT below; it finishes its file on the way out
        return LandingRun(plan.scenario, result_from_message(result.result()), plan.run_dir, plan.mcap,
                          end - flight_start, MODE, logs, startup_time=flight_start - start,
                          foreign=foreign_counts(monitor, logs),
                          exited={name: code for name, (_, code, _) in watch.exits.items()})
    finally:
        stop(processes)
        monitor.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
