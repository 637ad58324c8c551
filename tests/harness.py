"""The one test harness for everything that runs real ROS 2: DDS domains, graphs, probes, launched runs, waits.

- `DomainLease` / the `domain_id` fixture (conftest): a DDS domain id that no other test, pytest-xdist worker,
  concurrent test run or launch on this machine holds, for as long as the test runs: the product's own lease
  (`acls_graph.node.domain`, flock on one file per id, released by the kernel even when a run is killed). Each
  lease goes on from the last one in the process, so a test never gets the domain the test before it used.
- `RosGraph`: a private rclpy context on a leased domain with a single-threaded executor; `spin_until` is
  the bounded wait every test uses (nothing sleeps and hopes).
- `Probe`: plays the rest of the graph for a node under test, publishing and subscribing with the topic
  table's own QoS.
- `Approach`: the messages the sim and guidance nodes would publish for a plant's current step.
- `Launch`: `python -m acls_bringup.launcher --json` as a subprocess on a leased domain, with the clean-up of
  every node process it started.
"""
from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from acls_graph.node.domain import DOMAIN_IDS, DomainLease  # noqa: F401  (the tests' leases)

ROOT = Path(__file__).resolve().parent.parent
WAIT = 10.0             # s, bound on every wait for discovery or an answer in in-process graphs
QUIET = 0.25            # s, spin window for "nothing more is published" where no sentinel exists
PROCESS_WAIT = 120.0    # s, bound on a launched run ending by itself


def wait_until(predicate: Callable[[], bool], timeout: float, what: str | Callable[[], str],
               poll: float = 0.02) -> None:
    """Poll a condition that no executor drives (a process, a file) until it holds, within a bound.

    `what` names the awaited thing in the failure; a callable is asked only then (e.g. for a log's last lines).
    """
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() >= deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what() if callable(what) else what}")
        time.sleep(poll)


def first_index(mask) -> int:
    """The first index where a boolean series holds (fails the test if it never does)."""
    import numpy as np

    indices = np.flatnonzero(mask)
    assert indices.size, "never"
    return int(indices[0])


class RosGraph:
    """A private rclpy context on its own domain with a single-threaded executor."""

    def __init__(self, domain_id: int):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.domain_id = domain_id
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.nodes: list = []

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name: str):
        """A plain helper node in this graph's context."""
        from rclpy.node import Node

        return self.add(Node(name, context=self.ctx))

    def spin_until(self, predicate: Callable[[], bool], timeout: float = WAIT, what: str = "condition") -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            assert time.monotonic() < deadline, f"timed out after {timeout} s waiting for {what}"
            self.executor.spin_once(timeout_sec=0.01)

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        self.ctx.try_shutdown()


@contextlib.contextmanager
def ros_graph(domain_id: int | None = None):
    """A RosGraph on the given domain, or on one leased for the block."""
    with contextlib.ExitStack() as stack:
        if domain_id is None:
            domain_id = stack.enter_context(DomainLease())
        graph = RosGraph(domain_id)
        stack.callback(graph.close)
        yield graph


class Probe:
    """The rest of the graph: publishes some topics, records what arrives on others (per topic, in order)."""

    def __init__(self, g: RosGraph, publish=(), subscribe=(), name: str = "probe"):
        from acls_graph.node.qos import publisher

        self.g = g
        self.node = g.node(name)
        self.pubs = {t.name: publisher(self.node, t) for t in publish}
        self.received: dict[str, list] = {}
        self.subs: dict = {}
        for topic in subscribe:
            self.subscribe(topic)

    def subscribe(self, topic) -> None:
        """Start recording a topic (also later, e.g. to hold back a lock-step start that waits for subscribers)."""
        from acls_graph.node.qos import subscription

        self.received[topic.name] = []
        self.subs[topic.name] = subscription(self.node, topic, lambda m, n=topic.name: self.received[n].append(m))

    def wait_matched(self, publishers=None, subscriptions=None) -> None:
        """Discovery: every (named) publisher has a subscriber and every (named) subscription a publisher."""
        pubs = [self.pubs[t.name] for t in publishers] if publishers is not None else list(self.pubs.values())
        subs = [self.subs[t.name] for t in subscriptions] if subscriptions is not None else list(self.subs.values())
        self.g.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs)
                          and all(s.get_publisher_count() > 0 for s in subs), what="discovery")

    def publish(self, topic, msg) -> None:
        self.pubs[topic.name].publish(msg)

    def of(self, topic, step: int | None = None) -> list:
        msgs = self.received[topic.name]
        return msgs if step is None else [m for m in msgs if m.step == step]

    def steps(self, topic) -> list[int]:
        return [m.step for m in self.received[topic.name]]

    def wait_for(self, topic, step: int, what: str = ""):
        """The one message of that step on the topic (waits for it)."""
        self.g.spin_until(lambda: self.of(topic, step), what=what or f"{topic.name} step {step}")
        (msg,) = self.of(topic, step)
        return msg


class Approach:
    """The approach of a scenario flown ROS-free, as the messages the sim and guidance nodes would publish."""

    def __init__(self, scenario):
        from acls_control.configuration import lqti_config
        from acls_control.lqti import LqtiController
        from acls_graph.node.runtime import step_duration_ns
        from acls_sim.plant import Plant

        self.scenario = scenario
        self.plant = Plant(scenario)
        self.step_ns = step_duration_ns(scenario.simulation.time_step)
        self.lqti = LqtiController(self.plant.model, lqti_config(scenario), scenario.simulation.time_step)

    def messages(self):
        """(UavState, DeckState, GlideSlopeGuidance) of the plant's current step."""
        from acls_control.guidance import glide_slope_guidance
        from acls_control.nodes.convert import guidance_msg
        from acls_graph.node.runtime import stamp
        from acls_sim.nodes.convert import deck_state_msg, uav_state_msg

        p, k = self.plant, self.plant.step
        t = stamp(k, self.step_ns)
        uav = uav_state_msg(k, t, p.model, p.uav, p.applied)
        deck = deck_state_msg(k, t, p.carrier, p.deck)
        g = glide_slope_guidance(uav.x, uav.altitude, uav.speed, deck.x, deck.heave, deck.ship_speed,
                                 self.scenario.controller.glide_slope)
        return uav, deck, guidance_msg(uav.header, k, g)

    def fly_lqti_until(self, final_time_to_go: float):
        """Advance under LQTI until the time to go is at or below the value; the messages of the last two steps."""
        previous = None
        while True:
            current = self.messages()
            if current[2].time_to_go <= final_time_to_go:
                return previous, current
            self.plant.advance(self.lqti.command(self.plant.uav.perturbation, current[2].deviation))
            previous = current


# --------------------------------------------------------------------------- launched runs (one process per node)

def acls_processes(domain_id: int, pattern: str = "lib/acls_") -> list[int]:
    """Pids of acls node processes (matching `pattern` in their command line) running on that ROS domain."""
    found = subprocess.run(["pgrep", "-f", pattern], capture_output=True, text=True).stdout.split()
    pids = []
    for pid in map(int, found):
        try:
            environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
        except OSError:          # gone meanwhile, or not ours to read
            continue
        if f"ROS_DOMAIN_ID={domain_id}".encode() in environ:
            pids.append(pid)
    return pids


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def clock_reaches(domain_id: int, step: int, time_step: float = 0.02, timeout: float = 40.0,
                  check: Callable[[], None] = lambda: None) -> int:
    """Follow /clock on a domain until it reaches `step` or `timeout` passes (`check` called between spins, to
    fail early); the latest step seen (-1: none)."""
    from rclpy.qos import qos_profile_sensor_data  # best effort: never slows the run's /clock writer
    from rosgraph_msgs.msg import Clock

    from acls_graph.node.runtime import stamp_ns, step_duration_ns
    from acls_graph.topics import CLOCK

    step_ns = step_duration_ns(time_step)
    latest = [-1]
    with ros_graph(domain_id) as g:
        g.node("clock_probe").create_subscription(
            Clock, CLOCK.name, lambda m: latest.__setitem__(0, max(latest[0], stamp_ns(m.clock) // step_ns)),
            qos_profile_sensor_data)
        deadline = time.monotonic() + timeout
        while latest[0] < step and time.monotonic() < deadline:
            check()
            g.executor.spin_once(timeout_sec=0.02)
    return latest[0]


class Launch:
    """`python -m acls_bringup.launcher --json --runs-dir ...` as a subprocess on a domain of its own."""

    def __init__(self, runs: Path, domain_id: int | None, *args: str, timeout: float = 60.0,
                 sigint_ignored: bool = False, shared: bool = False):
        """domain_id None: ROS_DOMAIN_ID unset, the launcher leases a domain itself; `shared`: another graph may
        already be on the domain (the launcher is expected to refuse it)."""
        self.domain_id = domain_id
        self.runs = runs
        env = dict(os.environ)
        env.pop("ROS_DOMAIN_ID", None)
        if domain_id is not None:
            assert shared or not acls_processes(domain_id), f"acls processes already running on domain {domain_id}"
            env["ROS_DOMAIN_ID"] = str(domain_id)
        command = [sys.executable, "-m", "acls_bringup.launcher", "--json", "--runs-dir", str(runs), "--timeout",
                   str(timeout), *args]
        if sigint_ignored:
            # as a shell starts a background job: SIGINT ignored, which exec keeps (the pid stays the launcher's)
            command = [sys.executable, "-c", "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); "
                       "os.execv(sys.executable, sys.argv[1:])", *command]
        self.proc = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.nodes: set[int] = set()       # node pids seen (all started by this launcher), for the clean-up
        self.stdout = self.stderr = ""

    def node_pid(self, executable: str, timeout: float = 30.0) -> int:
        """The pid of one of this launcher's node processes (its own child, on this domain)."""
        deadline = time.monotonic() + timeout
        while True:
            self.check_running()
            children = subprocess.run(["pgrep", "-P", str(self.proc.pid), "-f", executable], capture_output=True,
                                      text=True).stdout.split()
            mine = [p for p in map(int, children) if p in acls_processes(self.domain_id, executable)]
            if mine:
                self.nodes.add(mine[0])
                return mine[0]
            assert time.monotonic() < deadline, f"no {executable} process after {timeout} s"
            time.sleep(0.05)

    def remember_nodes(self) -> None:
        children = subprocess.run(["pgrep", "-P", str(self.proc.pid)], capture_output=True, text=True).stdout
        self.nodes |= set(map(int, children.split()))

    def check_running(self) -> None:
        if self.proc.poll() is not None:
            self.communicate()
            pytest.fail(f"the launcher exited early with code {self.proc.returncode}\n{self.report()}")

    def wait_for_step(self, step: int, time_step: float = 0.02, timeout: float = 90.0) -> None:
        """Follow /clock on the run's domain until it has reached `step`: the run is under way."""
        seen = clock_reaches(self.domain_id, step, time_step, timeout, self.check_running)
        self.remember_nodes()
        if seen < step:
            self.fail_with_stacks(f"the run did not reach step {step} within {timeout} s (the probe saw /clock at "
                                  f"step {seen})")

    def fail_with_stacks(self, why: str) -> None:
        """Fail the test with the run's report, the launcher's threads' stacks (SIGUSR1) in its stderr."""
        with contextlib.suppress(ProcessLookupError):
            self.proc.send_signal(signal.SIGUSR1)
        time.sleep(1.0)
        self.kill()
        self.stdout, self.stderr = self.proc.communicate()
        pytest.fail(f"{why}\n{self.report()}")

    def communicate(self, timeout: float = PROCESS_WAIT) -> int:
        try:
            out, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.fail_with_stacks(f"the launcher did not end by itself within {timeout} s (hang)")
        self.stdout, self.stderr = out, err
        return self.proc.returncode

    @property
    def printed(self) -> dict:
        lines = [line for line in self.stdout.splitlines() if line.startswith("{")]
        assert lines, f"no JSON result printed\n{self.report()}"
        return json.loads(lines[-1])

    def run_dirs(self) -> list[Path]:
        return sorted(p for p in self.runs.iterdir() if p.is_dir()) if self.runs.exists() else []

    def report(self) -> str:
        text = [f"exit code {self.proc.returncode}", "stdout:", self.stdout[-3000:], "stderr:", self.stderr[-3000:]]
        for run_dir in self.run_dirs():
            for log in sorted((run_dir / "logs").glob("*.log")):
                lines = log.read_text(errors="replace").splitlines()
                text += [f"--- {log.name} (last lines)", *(line[:300] for line in lines[-8:])]
        return "\n".join(text)

    def kill(self) -> None:
        """Stop this launcher and the nodes it started (by pid), whatever state they are in."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        for pid in self.nodes:
            if alive(pid):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)


@contextlib.contextmanager
def launched(runs: Path, *args: str, timeout: float = 60.0, sigint_ignored: bool = False):
    """A Launch on a freshly leased domain, killed (with its nodes) at the end of the block."""
    with DomainLease() as domain_id:
        run = Launch(runs, domain_id, *args, timeout=timeout, sigint_ignored=sigint_ignored)
        try:
            yield run
        finally:
            run.kill()


# ------------------------------------------------------------------------------------ a real Dask cluster (CLI)

@contextlib.contextmanager
def dask_cluster(scratch: Path, workers: int = 2, scheduler_env: dict | None = None,
                 worker_env: dict | None = None):
    """A Dask scheduler and `workers` worker processes (one thread each) started with the `dask` CLI on this
    machine, as a user starts them; yields the scheduler's address once every worker has joined, and ends
    both process groups afterwards. Their output goes to scratch/cluster.log."""
    import shutil
    import socket

    from distributed import Client

    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    scratch.mkdir(parents=True, exist_ok=True)
    temp = {"DASK_TEMPORARY_DIRECTORY": str(scratch / "dask-scratch")}      # not the machine's /tmp
    logs = open(scratch / "cluster.log", "w")
    start = {"stdout": logs, "stderr": subprocess.STDOUT, "start_new_session": True}
    processes = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                   "--dashboard-address", ":0"],
                                  env={**(scheduler_env or os.environ), **temp}, **start)]
    try:
        processes.append(subprocess.Popen([dask, "worker", address, "--nworkers", str(workers), "--nthreads", "1",
                                           "--no-dashboard", "--host", "127.0.0.1"],
                                          env={**(worker_env or os.environ), **temp}, **start))
        with Client(address, timeout=30) as client:
            client.wait_for_workers(workers, timeout=60)
            yield address
            client.shutdown()
    finally:
        for p in processes:         # our own process groups: the CLI processes and the workers they started
            try:
                p.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        logs.close()
