"""Fault behaviour: what the landing stack does when something goes wrong, in the core and through the real graph.

- The MPC never solves: the LQTI flies those steps, then the supervisor waves off (runner and graph agree).
- The vertical window is left: wave-off (runner and graph agree); with the window off the paper run lands.
- Non-finite or out-of-range messages are rejected by the nodes (counted in `node.rejected`, never answered
  or flown).
- A controller node dies mid-run (processes mode): the supervisor holds trim, then waves off after
  stale_wave_off_time; the supervisor dies: the sim's command_timeout aborts the run. The launcher ends with
  the result in both cases (no hang).
- The recorder dies mid-run: the flight still lands, the launcher says how to recover the file, and
  `recover` gives a complete file with the early steps.
- SIGINT to the launcher: exit code 130, no node left running, the recording finished and readable.
- A bad params file or scenario is refused before anything starts, naming the file, the field and what is
  allowed.
- Two recorded runs of the paper scenario record the same messages.

ROS is isolated as in test_graph/test_nodes: private rclpy Contexts on domain ids of this test's own
(60 + (pid % 5) * 8 + k), and every wait spins (or polls a process) until the awaited thing happened, with a
bound; nothing sleeps and hopes.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

import acls_control.launcher as launcher
from acls_control.configuration import mpc_config
from acls_control.guidance import glide_slope_guidance
from acls_control.mpc import MpcController
from acls_control.nodes.convert import guidance_msg
from acls_control.nodes.guidance_node import GuidanceNode
from acls_control.nodes.lqti_node import LqtiNode
from acls_control.runner import fly
from acls_control.supervisor import Mode
from acls_msgs.msg import ControlCommand, MpcDiagnostics
from acls_sim.nodes import graph
from acls_sim.nodes.convert import deck_state_msg, uav_state_msg
from acls_sim.nodes.runtime import stamp, step_duration_ns
from acls_sim.nodes.sim_node import SimNode
from acls_sim.plant import Plant
from acls_graph.recording import read_run, recover
from acls_sim.scenario import scenarios_dir, shipped_scenario
from acls_sim.uav import UavModel

ROOT = Path(__file__).resolve().parent.parent
DOMAIN_FIRST = 60 + (os.getpid() % 5) * 8
WAIT = 10.0            # s, bound on every wait for discovery or an answer in the in-process graphs
QUIET = 0.25           # s, spin window for "nothing is answered" where the sentinel alone would not show it
LAUNCH_TIMEOUT = 60.0  # s, --timeout given to launched runs
PROCESS_WAIT = 90.0    # s, bound on a launched run ending by itself
SIM_TIME = Parameter("use_sim_time", value=True)


def domain(k: int) -> int:
    """This test's k-th domain id (k < 8)."""
    assert 0 <= k < 8
    return DOMAIN_FIRST + k


# ------------------------------------------------------------------------------------------------ helpers

def config_dir(tmp_path: Path, **edits: dict) -> Path:
    """A --config-dir: copies of the shipped params files (src/*/config/*.yaml), with per-file parameter edits
    (config_dir(tmp, mpc={"max_iter": 1}) edits mpc.yaml's ros__parameters)."""
    directory = tmp_path / "config"
    directory.mkdir()
    shipped = sorted(ROOT.glob("src/*/config/*.yaml"))
    assert {p.name for p in shipped} >= {"sim.yaml", "guidance.yaml", "lqti.yaml", "mpc.yaml", "supervisor.yaml",
                                         "recorder.yaml"}
    for path in shipped:
        shutil.copy(path, directory / path.name)
    for name, values in edits.items():
        path = directory / f"{name}.yaml"
        data = yaml.safe_load(path.read_text())
        (node,) = data
        data[node]["ros__parameters"].update(values)
        path.write_text(yaml.safe_dump(data, sort_keys=False))
    return directory


def scenario_file(tmp_path: Path, name: str, controller: str | None = None, uav: dict | None = None,
                  **wave_off) -> Path:
    """A copy of the shipped paper.yaml under another name, with its controller, uav and wave_off fields edited."""
    data = yaml.safe_load((scenarios_dir() / "paper.yaml").read_text())
    data["name"] = name
    if controller is not None:
        data["controller"]["kind"] = controller
    data["uav"].update(uav or {})
    for key, value in wave_off.items():
        assert key in data["wave_off"], key
        data["wave_off"][key] = value
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def first_index(mask) -> int:
    indices = np.flatnonzero(mask)
    assert indices.size, "never"
    return int(indices[0])


class RosGraph:
    """A private rclpy context on one of this test's domains, with a single-threaded executor."""

    def __init__(self, k: int):
        self.domain_id = domain(k)
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=self.domain_id)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.nodes: list[Node] = []

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate, timeout: float = WAIT, what: str = "condition") -> None:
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
def ros_graph(k: int):
    g = RosGraph(k)
    try:
        yield g
    finally:
        g.close()


class Probe:
    """Plays the rest of the graph: publishes some topics with the graph's QoS, records what arrives on others."""

    def __init__(self, g: RosGraph, publish=(), subscribe=()):
        self.g = g
        self.node = g.add(Node("fault_probe", context=g.ctx))
        self.pubs = {t.name: self.node.create_publisher(t.msg_type, t.name, t.qos) for t in publish}
        self.received: dict[str, list] = {t.name: [] for t in subscribe}
        self.subs = [self.node.create_subscription(t.msg_type, t.name,
                                                   lambda m, n=t.name: self.received[n].append(m), t.qos)
                     for t in subscribe]

    def wait_matched(self) -> None:
        self.g.spin_until(lambda: all(p.get_subscription_count() > 0 for p in self.pubs.values())
                          and all(s.get_publisher_count() > 0 for s in self.subs), what="discovery")

    def publish(self, topic: graph.Topic, msg) -> None:
        self.pubs[topic.name].publish(msg)

    def steps(self, topic: graph.Topic) -> list[int]:
        return [m.step for m in self.received[topic.name]]

    def wait_for(self, topic: graph.Topic, step: int):
        self.g.spin_until(lambda: step in self.steps(topic), what=f"{topic.name} step {step}")
        (msg,) = [m for m in self.received[topic.name] if m.step == step]
        return msg


def scenario_msg(scenario):
    return graph.SCENARIO.msg_type(data=yaml.safe_dump(scenario.to_dict(), sort_keys=False))


class Approach:
    """The messages the sim and guidance nodes would publish for a plant's current step."""

    def __init__(self, scenario):
        self.scenario = scenario
        self.plant = Plant(scenario)
        self.step_ns = step_duration_ns(scenario.simulation.time_step)

    def messages(self):
        p, k = self.plant, self.plant.step
        t = stamp(k, self.step_ns)
        uav = uav_state_msg(k, t, p.model, p.uav, p.applied)
        deck = deck_state_msg(k, t, p.carrier, p.deck)
        g = glide_slope_guidance(uav.x, uav.altitude, uav.speed, deck.x, deck.heave, deck.ship_speed,
                                 self.scenario.controller.glide_slope)
        return uav, deck, guidance_msg(uav.header, k, g)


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


class Launch:
    """`python -m acls_control.launcher --json --runs-dir ...` as a subprocess on one of this test's domains."""

    def __init__(self, tmp_path: Path, k: int, *args: str):
        self.domain_id = domain(k)
        self.runs = tmp_path / "runs"
        assert not acls_processes(self.domain_id), f"acls processes already running on domain {self.domain_id}"
        env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "acls_control.launcher", "--json", "--runs-dir", str(self.runs), "--timeout",
             str(LAUNCH_TIMEOUT), *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.nodes: set[int] = set()       # node pids seen (all started by this launcher), for the clean-up
        self.stdout = self.stderr = ""
        self.started = time.monotonic()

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

    def wait_for_step(self, step: int, timeout: float = 40.0) -> None:
        """Spin a probe on the run's domain until /clock has reached `step`: the run is under way."""
        step_ns = step_duration_ns(0.02)
        latest = [-1]
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=self.domain_id)
        executor = SingleThreadedExecutor(context=ctx)
        node = Node("fault_clock_probe", context=ctx)
        node.create_subscription(graph.CLOCK_TOPIC.msg_type, graph.CLOCK_TOPIC.name,
                                 lambda m: latest.__setitem__(0, max(latest[0], m.clock.sec * 10**9
                                                                     + m.clock.nanosec)), qos)
        executor.add_node(node)
        try:
            deadline = time.monotonic() + timeout
            while latest[0] < step * step_ns:
                self.check_running()
                assert time.monotonic() < deadline, f"the run did not reach step {step} within {timeout} s"
                executor.spin_once(timeout_sec=0.02)
        finally:
            executor.remove_node(node)
            node.destroy_node()
            executor.shutdown()
            ctx.try_shutdown()
        self.remember_nodes()

    def communicate(self, timeout: float = PROCESS_WAIT) -> int:
        try:
            out, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            out, err = self.proc.communicate()
            self.stdout, self.stderr = out, err
            pytest.fail(f"the launcher did not end by itself within {timeout} s (hang)\n{self.report()}")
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
def launched(tmp_path: Path, k: int, *args: str):
    run = Launch(tmp_path, k, *args)
    try:
        yield run
    finally:
        run.kill()


# ------------------------------------------------------------------------------------------------ 1: MPC never solved

@pytest.fixture(scope="module")
def unsolved(paper):
    """The paper run (lqti+mpc) with an MPC that never solves (OSQP stopped after one iteration)."""
    model = UavModel()
    mpc = MpcController(model, paper.carrier_model().heave, mpc_config(paper, max_iter=1))
    return fly(paper, model=model, mpc=mpc)


def test_core_mpc_never_solved_lqti_flies_then_waves_off_and_climbs(paper, unsolved):
    f, w, dt = unsolved, paper.wave_off, paper.simulation.time_step
    assert paper.controller.kind == "lqti+mpc"
    assert f.outcome == "wave_off", f.reason
    assert "MPC" in f.reason and "not solved" in f.reason, f.reason
    mode = f.series["mode"]
    switch = f.mode_switch_step
    assert switch is not None and mode[switch] == Mode.FINAL and (mode[:switch] == Mode.APPROACH).all()
    start = first_index(mode == Mode.WAVE_OFF)
    # The switch step is the first unsolved MPC step: the max_mpc_failures-th in a row is flown by the wave-off,
    # so the first wave-off state (start + 1) comes max_mpc_failures steps after the final phase starts.
    assert start == switch + w.max_mpc_failures - 1
    assert (mode[switch:start] == Mode.FINAL).all() and (mode[start:] == Mode.WAVE_OFF).all()
    # The MPC ran at each of those steps and did not solve (one OSQP iteration, status not "solved").
    assert (f.series["mpc_iterations"][switch:start + 1] == 1).all()
    assert (f.series["mpc_status"][switch:start + 1] != 1).all()
    # ... and the LQTI flew them: up to the wave-off the flight is the LQTI-only flight, bit for bit.
    lqti = fly(paper.with_controller("lqti"))
    for name in ("throttle", "elevator", "altitude", "x"):
        np.testing.assert_array_equal(f.series[name][:start], lqti.series[name][:start], err_msg=name)
    # Full throttle from the wave-off on, and the UAV climbs away.
    throttle = f.series["throttle"]
    assert throttle[start - 1] < 1.0 and (throttle[start:] == 1.0).all()
    one_second = int(round(1.0 / dt))
    altitude = f.series["altitude"]
    assert f.series["flight_path_angle"][-1] > 0.0 or altitude[-1] > altitude[-1 - one_second]
    assert f.touchdown is None       # no pass over the deck


def test_core_wave_off_is_flown_for_wave_off_duration(paper, unsolved):
    """The climb-out lasts wave_off_duration of sim time: that many steps carry the wave-off command, then the
    run ends (the graph's supervisor flies exactly this; see the graph comparison below)."""
    f, dt = unsolved, paper.simulation.time_step
    start = first_index(f.series["mode"] == Mode.WAVE_OFF)
    flown = len(f.series["time"]) - start
    assert flown == int(round(paper.wave_off.wave_off_duration / dt)), (
        f"runner flew {flown} wave-off steps ({flown * dt:.2f} s) for wave_off_duration "
        f"{paper.wave_off.wave_off_duration:g} s: the step at which Supervisor.ended is set is flown as well")


def compare_with_runner(result: dict, flight, scenario) -> None:
    dt = scenario.simulation.time_step
    last = len(flight.series["time"]) - 1          # the runner's last step given a command
    start = first_index(flight.series["mode"] == Mode.WAVE_OFF)
    duration = int(round(scenario.wave_off.wave_off_duration / dt))
    assert result["outcome"] == flight.outcome == "wave_off"
    assert result["reason"] == flight.reason
    assert result["controller"] == scenario.controller.kind
    assert result["mode_switch_step"] == (flight.mode_switch_step or 0)
    assert math.isnan(result["x"]) and flight.touchdown is None
    # The graph waved off at the runner's step: its result step is the last step of the climb-out it flew.
    assert result["step"] + 1 - duration == start, (result["step"], start, duration)
    assert (result["step"], result["time"]) == (last, flight.series["time"][last]), (
        f"graph result step {result['step']} (t {result['time']:.2f} s), runner's last step {last}: the runner "
        f"flies one step more than the graph (runner.fly flies the step at which the wave-off ends)")


def test_graph_mpc_never_solved_waves_off_like_the_runner(tmp_path, monkeypatch, paper, unsolved):
    monkeypatch.setattr(launcher, "CONFIG_DIR", config_dir(tmp_path, mpc={"max_iter": 1}))
    run = launcher.run_landing("paper", single_process=True, runs_dir=tmp_path / "runs", record=False,
                               timeout=LAUNCH_TIMEOUT, domain_id=domain(0))
    assert run.result is not None
    compare_with_runner(run.result, unsolved, paper)


# ------------------------------------------------------------------------------------------------ 2: window

@pytest.fixture(scope="module")
def window():
    scenario = shipped_scenario("wave_off_window")
    return scenario, fly(scenario)


def test_core_wave_off_outside_the_vertical_window(window, paper):
    scenario, f = window
    w = scenario.wave_off
    assert scenario.controller.kind == "lqti" and w.window_enabled
    assert f.outcome == "wave_off"
    assert "outside the vertical window" in f.reason, f.reason
    start = first_index(f.series["mode"] == Mode.WAVE_OFF)
    t_go, deviation = f.series["time_to_go"], f.series["deviation"]
    assert w.window_end_time_to_go <= t_go[start] <= w.window_start_time_to_go
    assert abs(deviation[start]) > w.vertical_window
    inside = (t_go[:start] >= w.window_end_time_to_go) & (t_go[:start] <= w.window_start_time_to_go)
    assert (np.abs(deviation[:start][inside]) <= w.vertical_window).all()
    assert (f.series["throttle"][start:] == 1.0).all()
    # The same flight without the window lands; so does the paper scenario (window off) with either controller.
    assert fly(replace(scenario, wave_off=replace(w, window_enabled=False))).outcome == "touchdown"
    assert not paper.wave_off.window_enabled
    for kind in ("lqti", "lqti+mpc"):
        assert fly(paper.with_controller(kind)).outcome == "touchdown", kind


def test_graph_wave_off_outside_the_vertical_window_like_the_runner(tmp_path, window):
    scenario, f = window
    run = launcher.run_landing("wave_off_window", single_process=True, runs_dir=tmp_path / "runs", record=False,
                               timeout=LAUNCH_TIMEOUT, domain_id=domain(1))
    assert run.result is not None
    assert "outside the vertical window" in run.result["reason"]
    compare_with_runner(run.result, f, scenario)


# ------------------------------------------------------------------------------------------------ 3: rejected input

@pytest.mark.parametrize("node_class", [LqtiNode, GuidanceNode])
def test_a_state_with_nan_altitude_is_rejected_and_not_answered(paper, node_class):
    lqti = node_class is LqtiNode
    answer = graph.LQTI_COMMAND if lqti else graph.GUIDANCE
    inputs = (graph.SCENARIO, graph.UAV_STATE, graph.GUIDANCE if lqti else graph.DECK_STATE)
    with ros_graph(2) as g:
        node = g.add(node_class(context=g.ctx, parameter_overrides=[SIM_TIME]))
        probe = Probe(g, publish=inputs, subscribe=(answer,))
        probe.wait_matched()
        probe.publish(graph.SCENARIO, scenario_msg(paper.with_controller("lqti")))
        approach = Approach(paper)

        def publish(uav, deck, guidance):
            probe.publish(graph.UAV_STATE, uav)
            probe.publish(*((graph.GUIDANCE, guidance) if lqti else (graph.DECK_STATE, deck)))

        uav, deck, guidance = approach.messages()
        uav.altitude = math.nan
        publish(uav, deck, guidance)
        g.spin_until(lambda: node.rejected.get(graph.UAV_STATE.name) == 1, what="the NaN state rejected")
        g.spin_for(QUIET)
        assert probe.steps(answer) == []
        # A good state of the next step is answered (the node is alive and configured); being reliable and
        # ordered, the answers show that step 0 never was.
        approach.plant.advance(approach.plant.applied)
        publish(*approach.messages())
        probe.wait_for(answer, 1)
        g.spin_for(QUIET)
        assert probe.steps(answer) == [1]
        assert node.rejected == {graph.UAV_STATE.name: 1}


def test_the_sim_never_flies_a_command_out_of_range_or_not_finite(paper):
    step_ns = step_duration_ns(paper.simulation.time_step)

    def command(throttle, elevator):
        t = stamp(0, step_ns)
        msg = ControlCommand(step=0, state_stamp=t, throttle=throttle, elevator=elevator, controller="lqti")
        msg.header.stamp = t
        return msg

    with ros_graph(2) as g:
        sim = g.add(SimNode(context=g.ctx, parameter_overrides=[
            SIM_TIME, Parameter("scenario", value="paper"), Parameter("lock_step", value=True),
            Parameter("min_subscribers", value=1)]))
        probe = Probe(g, publish=(graph.COMMAND,), subscribe=(graph.UAV_STATE,))
        probe.wait_matched()
        first = probe.wait_for(graph.UAV_STATE, 0)
        assert (first.throttle, first.elevator) == tuple(UavModel().trim.inputs)
        bad = [(0.6, math.radians(30.0)), (math.nan, math.radians(2.0))]
        for throttle, elevator in bad:
            probe.publish(graph.COMMAND, command(throttle, elevator))
        g.spin_until(lambda: sim.rejected.get(graph.COMMAND.name) == 2, what="the sim rejecting both commands")
        g.spin_for(QUIET)
        assert sim.plant.step == 0 and probe.steps(graph.UAV_STATE) == [0]      # neither was flown
        good = (0.6, math.radians(5.0))
        probe.publish(graph.COMMAND, command(*good))
        state = probe.wait_for(graph.UAV_STATE, 1)
        assert (state.throttle, state.elevator) == good
        assert math.isfinite(state.throttle) and state.elevator != bad[0][1]
        reference = Plant(paper)
        reference.advance(np.array(good))
        assert (state.x, state.altitude) == (reference.uav.x, reference.uav.altitude)
        assert sim.rejected == {graph.COMMAND.name: 2}


# ------------------------------------------------------------------------------------------------ 4: a node dies

def test_lqti_node_killed_mid_run_supervisor_holds_then_waves_off(tmp_path):
    stale, duration = 0.5, 1.0
    scenario = scenario_file(tmp_path, "lqti_killed", "lqti", stale_wave_off_time=stale, wave_off_duration=duration)
    dt = 0.02
    with launched(tmp_path, 3, "--scenario", str(scenario)) as run:
        lqti = run.node_pid("lib/acls_control/lqti_node")
        run.wait_for_step(100)                 # 2 s of the approach flown; touchdown would be at ~27.7 s
        os.kill(lqti, signal.SIGKILL)
        code = run.communicate()
        report = run.report()
        assert code == 3, f"expected the wave-off result (exit code 3)\n{report}"
        printed = run.printed
        result = printed["result"]
        assert result["outcome"] == "wave_off", report
        assert "no valid command" in result["reason"], report
        assert "wave_off" in run.stdout and "no valid command" in run.stdout
        recording = read_run(printed["mcap"])
    assert recording.complete, recording.problem
    statuses = sorted((m for _, m in recording.messages[graph.SUPERVISOR_STATUS.name]), key=lambda m: m.step)
    controllers = [m.active_controller for m in statuses]
    wave_off = next(i for i, m in enumerate(statuses) if m.mode == Mode.WAVE_OFF)
    hold = [i for i, c in enumerate(controllers) if c == "hold"]
    assert hold, f"no 'hold' status before the wave-off: {sorted(set(controllers))}"
    # Trim held from the first step without the LQTI's command until stale_wave_off_time has passed ...
    assert hold == list(range(hold[0], wave_off)), "the holds are the steps right before the wave-off"
    assert len(hold) == int(round(stale / dt)) - 1
    assert statuses[wave_off].step > 100 and "no valid command" in statuses[wave_off].reason
    assert set(controllers[:hold[0]]) == {"lqti"}
    lqti_steps = [m.step for _, m in recording.messages[graph.LQTI_COMMAND.name]]
    assert lqti_steps == list(range(statuses[hold[0]].step))        # the LQTI answered until it was killed
    # ... then the wave-off is flown (throttle 1) for wave_off_duration and the run ends.
    commands = {m.step: m for _, m in recording.messages[graph.COMMAND.name]}
    wave_off_steps = [s for s, m in commands.items() if m.controller == "wave_off"]
    assert wave_off_steps and all(commands[s].throttle == 1.0 for s in wave_off_steps)
    assert len(wave_off_steps) == int(round(duration / dt))
    assert result["step"] == max(commands)


def test_supervisor_killed_mid_run_the_sim_aborts_the_run(tmp_path):
    scenario = scenario_file(tmp_path, "supervisor_killed", "lqti")
    config = config_dir(tmp_path, sim={"command_timeout": 1.0})
    with launched(tmp_path, 4, "--scenario", str(scenario), "--config-dir", str(config)) as run:
        supervisor = run.node_pid("lib/acls_control/supervisor_node")
        run.wait_for_step(100)
        killed = time.monotonic()
        os.kill(supervisor, signal.SIGKILL)
        code = run.communicate()
        report = run.report()
        assert code == 3, f"expected the aborted result (exit code 3)\n{report}"
        assert time.monotonic() - killed < 30.0
        result = run.printed["result"]
        assert result["outcome"] == "aborted", report
        assert "supervisor" in result["reason"] and "1 s" in result["reason"], result["reason"]
        # the result's step is the last one that got a command: the state of step 100 was out when the
        # supervisor died, its answer may not have been
        assert result["step"] >= 99
        assert f"aborted (lqti) at t {result['time']:.3f} s: {result['reason']}" in run.stdout


# ------------------------------------------------------------------------------------------------ 5: recorder dies

def test_recorder_killed_mid_run_the_flight_lands_and_the_file_is_recoverable(tmp_path):
    # A longer approach (2.5 km, ~69 s of sim time, ~3 s wall): the recorder's first chunk (what a killed
    # recorder leaves) is written well before touchdown, so the kill lands mid-run.
    scenario = scenario_file(tmp_path, "long_approach", "lqti", uav={"x": 2500.0, "altitude": 160.0})
    with launched(tmp_path, 5, "--scenario", str(scenario)) as run:
        recorder = run.node_pid("lib/acls_sim/recorder")
        deadline = time.monotonic() + 40.0
        mcap = None
        while True:                 # until the recorder has written its first chunk (the file grows past the header)
            run.check_running()
            files = [d / "run.mcap" for d in run.run_dirs() if (d / "run.mcap").exists()]
            if files and files[0].stat().st_size > 1000:
                mcap = files[0]
                break
            assert time.monotonic() < deadline, "the recording never grew"
            time.sleep(0.01)
        run.remember_nodes()
        os.kill(recorder, signal.SIGKILL)
        code = run.communicate()
        report = run.report()
        assert code == 0, report
        result = run.printed["result"]
        assert result["outcome"] == "touchdown", report
        assert "warning: recorder exited" in run.stderr
        assert f"python -m acls_sim.recover {mcap}" in run.stderr, run.stderr
    broken = read_run(mcap)
    assert not broken.complete
    fixed = tmp_path / "fixed.mcap"
    written = recover(mcap, fixed)
    recovered = read_run(fixed)
    assert recovered.complete, recovered.problem
    assert written == sum(len(v) for v in recovered.messages.values()) > 0
    steps = [m.step for _, m in recovered.messages[graph.UAV_STATE.name]]
    assert steps and steps == list(range(len(steps))), "steps 0..k in order, no gaps"
    assert len(steps) - 1 < result["step"]            # only the early part: the recorder died mid-run
    times = [t for t, _ in recovered.messages[graph.UAV_STATE.name]]
    assert times == [s * step_duration_ns(0.02) for s in steps]      # log time = the step's sim-time stamp
    for topic in (graph.DECK_STATE, graph.COMMAND):
        topic_steps = [m.step for _, m in recovered.messages[topic.name]]
        assert topic_steps == list(range(len(topic_steps))), topic.name


# ------------------------------------------------------------------------------------------------ 6: SIGINT

def test_sigint_to_the_launcher_stops_every_node_and_finishes_the_recording(tmp_path):
    with launched(tmp_path, 6, "--controller", "lqti") as run:
        run.node_pid("lib/acls_sim/sim_node")
        run.wait_for_step(100)
        run.proc.send_signal(signal.SIGINT)
        code = run.communicate(timeout=40.0)
        report = run.report()
        assert code == 130, report
        assert "interrupted" in run.stderr and "Traceback" not in run.stderr, report
        left = acls_processes(run.domain_id)
        assert not left, f"acls processes still running on domain {run.domain_id}: {left}"
        assert not [p for p in run.nodes if alive(p)]
        (run_dir,) = run.run_dirs()
    mcap = run_dir / "run.mcap"
    assert mcap.is_file()
    recording = read_run(mcap)
    assert recording.complete, recording.problem
    steps = [m.step for _, m in recording.messages[graph.UAV_STATE.name]]
    # What the recorder had received when it was stopped (the nodes stop at once; messages still in flight
    # to it are not waited for): the first steps, in order, no gaps, and no result (interrupted mid-run).
    assert steps and steps == list(range(len(steps))), steps[:5]
    assert recording.messages[graph.TOUCHDOWN.name] == []


# ------------------------------------------------------------------------------------------------ 7: bad input files

LQTI_ALLOWED = "a float in [1e-06, 1e+06]"


@pytest.mark.parametrize("edit, expected", [
    ({"q_sped": 1.0}, ["lqti_node.q_sped", "unknown parameter", "allowed:", "q_speed", "r_elevator"]),
    ({"r_elevator": -1.0}, ["lqti_node.r_elevator", "got -1.0", f"allowed: {LQTI_ALLOWED}"]),
    ({"r_throttle": "ten"}, ["lqti_node.r_throttle", "got 'ten'", f"allowed: {LQTI_ALLOWED}"]),
], ids=["unknown", "out-of-range", "wrong-type"])
def test_an_invalid_params_file_is_refused_before_anything_starts(tmp_path, edit, expected):
    config = config_dir(tmp_path, lqti=edit)
    runs = tmp_path / "runs"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain(7)))
    proc = subprocess.run([sys.executable, "-m", "acls_control.launcher", "--config-dir", str(config), "--runs-dir",
                           str(runs), "--timeout", "20"], capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode != 0 and proc.returncode in (1, 2), proc.stderr
    assert str(config / "lqti.yaml") in proc.stderr, proc.stderr
    for text in expected:
        assert text in proc.stderr, (text, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    assert not runs.exists(), "a run directory was created"
    assert proc.stdout == ""


def test_a_scenario_with_an_unknown_key_is_refused_with_exit_code_2(tmp_path):
    path = scenario_file(tmp_path, "typo")
    path.write_text(path.read_text().replace("stale_wave_off_time:", "stale_wave_of_time:"))
    runs = tmp_path / "runs"
    proc = subprocess.run([sys.executable, "-m", "acls_control.launcher", "--scenario", str(path), "--runs-dir",
                           str(runs)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert "wave_off.stale_wave_of_time: unknown key" in proc.stderr and "stale_wave_off_time" in proc.stderr
    assert str(path) in proc.stderr
    assert "Traceback" not in proc.stderr and not runs.exists()


# ------------------------------------------------------------------------------------------------ 8: determinism

WALL_CLOCK_FIELDS = ("solve_time", "step_time")


def raw_messages(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    from mcap.reader import make_reader
    topics: dict[str, list[tuple[int, bytes]]] = {}
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        for channel in reader.get_summary().channels.values():
            topics.setdefault(channel.topic, [])
        for _, channel, message in reader.iter_messages(log_time_order=False):
            topics[channel.topic].append((message.log_time, bytes(message.data)))
    return topics


def without_wall_clock(data: bytes) -> bytes:
    msg = deserialize_message(data, MpcDiagnostics)
    for name in WALL_CLOCK_FIELDS:
        setattr(msg, name, 0.0)
    return serialize_message(msg)


def test_two_recorded_runs_record_the_same_messages(tmp_path):
    """Two single-process recorded runs of the paper scenario record, topic by topic, the same list of
    (log_time, payload bytes), read raw with mcap's reader. The one legitimate difference: the wall-clock
    fields solve_time and step_time of /acls/mpc/diagnostics (how long OSQP and the step took on this machine);
    those messages are decoded and compared in every other field (re-serialised with those two zeroed)."""
    runs = [launcher.run_landing("paper", single_process=True, runs_dir=tmp_path / name, record=True,
                                 timeout=LAUNCH_TIMEOUT, domain_id=domain(7)) for name in ("a", "b")]
    assert all(r.result["outcome"] == "touchdown" for r in runs)
    assert runs[0].result == runs[1].result
    first, second = (raw_messages(r.mcap) for r in runs)
    assert sorted(first) == sorted(second) == sorted(t.name for t in graph.RUN_TOPICS)
    for topic in sorted(first):
        a, b = first[topic], second[topic]
        assert a, topic
        assert len(a) == len(b), topic
        if topic == graph.MPC_DIAGNOSTICS.name:
            assert [t for t, _ in a] == [t for t, _ in b], topic
            assert [without_wall_clock(d) for _, d in a] == [without_wall_clock(d) for _, d in b], topic
        else:
            for i, (x, y) in enumerate(zip(a, b)):
                assert x == y, f"{topic}: message {i} differs (log times {x[0]}, {y[0]})"
