"""Fault behaviour through the real graph: what the landing stack does when something goes wrong.

- The MPC never solves: the LQTI flies those steps, then the supervisor waves off, as the runner does
  (the runner's side: tests/test_supervisor.py).
- The vertical window is left: wave-off, as in the runner.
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

Graphs, probes, launched runs and domains come from tests/harness.py; every wait is bounded.
"""
from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from acls_msgs.msg import ControlCommand, MpcDiagnostics
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message

import acls_control.launcher as launcher
from acls_control.nodes.guidance_node import GuidanceNode
from acls_control.nodes.lqti_node import LqtiNode
from acls_control.supervisor import Mode
from acls_graph import topics
from acls_graph.node.runtime import stamp, step_duration_ns
from acls_graph.recording import read_run, recover
from acls_sim.nodes.convert import scenario_msg
from acls_sim.nodes.sim_node import SimNode
from acls_sim.plant import Plant
from acls_sim.scenario import scenarios_dir
from acls_sim.uav import UavModel
from harness import QUIET, ROOT, Approach, Probe, acls_processes, alive, first_index, launched

pytestmark = pytest.mark.ros

LAUNCH_TIMEOUT = 60.0  # s, --timeout given to launched runs
SIM_TIME = Parameter("use_sim_time", value=True)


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



# ------------------------------------------------------------------------------------------------ 1: MPC never solved

def compare_with_runner(result: dict, flight, scenario) -> None:
    """A graph's printed result (RunResult.to_dict(): None where a value does not exist) against the runner's."""
    dt = scenario.simulation.time_step
    last = len(flight.series["time"]) - 1          # the runner's last step given a command
    start = first_index(flight.series["mode"] == Mode.WAVE_OFF)
    duration = int(round(scenario.wave_off.wave_off_duration / dt))
    assert result["outcome"] == flight.outcome == "wave_off"
    assert result["reason"] == flight.reason
    assert result["controller"] == scenario.controller.kind
    assert result["mode_switch_step"] == flight.mode_switch_step
    assert flight.touchdown is None
    assert result["x"] is None and result["vertical_error"] is None and result["sink_rate_relative"] is None
    # The graph waved off at the runner's step: its result step is the last step of the climb-out it flew.
    assert result["step"] + 1 - duration == start, (result["step"], start, duration)
    assert (result["step"], result["time"]) == (last, flight.series["time"][last]), (
        f"graph result step {result['step']} (t {result['time']:.2f} s), runner's last step {last}: the runner "
        f"flies one step more than the graph (runner.fly flies the step at which the wave-off ends)")


@pytest.mark.slow
def test_graph_mpc_never_solved_waves_off_like_the_runner(tmp_path, domain_id, paper, unsolved):
    run = launcher.run_landing("paper", single_process=True, runs_dir=tmp_path / "runs", record=False,
                               timeout=LAUNCH_TIMEOUT, domain_id=domain_id,
                               config_dir=config_dir(tmp_path, mpc={"max_iter": 1}))
    assert run.result is not None
    compare_with_runner(run.result, unsolved, paper)


# ------------------------------------------------------------------------------------------------ 2: window

@pytest.mark.slow
def test_graph_wave_off_outside_the_vertical_window_like_the_runner(tmp_path, domain_id, window):
    scenario, f = window
    run = launcher.run_landing("wave_off_window", single_process=True, runs_dir=tmp_path / "runs", record=False,
                               timeout=LAUNCH_TIMEOUT, domain_id=domain_id)
    assert run.result is not None
    assert "outside the vertical window" in run.result["reason"]
    compare_with_runner(run.result, f, scenario)


# ------------------------------------------------------------------------------------------------ 3: rejected input

@pytest.mark.parametrize("node_class", [LqtiNode, GuidanceNode])
def test_a_state_with_nan_altitude_is_rejected_and_not_answered(ros, paper, node_class):
    lqti = node_class is LqtiNode
    answer = topics.LQTI_COMMAND if lqti else topics.GUIDANCE
    inputs = (topics.SCENARIO, topics.UAV_STATE, topics.GUIDANCE if lqti else topics.DECK_STATE)
    g = ros
    node = g.add(node_class(context=g.ctx, parameter_overrides=[SIM_TIME]))
    probe = Probe(g, publish=inputs, subscribe=(answer,))
    probe.wait_matched()
    probe.publish(topics.SCENARIO, scenario_msg(paper.with_controller("lqti")))
    approach = Approach(paper)

    def publish(uav, deck, guidance):
        probe.publish(topics.UAV_STATE, uav)
        probe.publish(*((topics.GUIDANCE, guidance) if lqti else (topics.DECK_STATE, deck)))

    uav, deck, guidance = approach.messages()
    uav.altitude = math.nan
    publish(uav, deck, guidance)
    g.spin_until(lambda: node.rejected.get(topics.UAV_STATE.name) == 1, what="the NaN state rejected")
    g.spin_for(QUIET)
    assert probe.steps(answer) == []
    # A good state of the next step is answered (the node is alive and configured); being reliable and
    # ordered, the answers show that step 0 never was.
    approach.plant.advance(approach.plant.applied)
    publish(*approach.messages())
    probe.wait_for(answer, 1)
    g.spin_for(QUIET)
    assert probe.steps(answer) == [1]
    assert node.rejected == {topics.UAV_STATE.name: 1}


def test_the_sim_never_flies_a_command_out_of_range_or_not_finite(ros, paper):
    step_ns = step_duration_ns(paper.simulation.time_step)

    def command(throttle, elevator):
        t = stamp(0, step_ns)
        msg = ControlCommand(step=0, state_stamp=t, throttle=throttle, elevator=elevator, controller="lqti")
        msg.header.stamp = t
        return msg

    g = ros
    sim = g.add(SimNode(context=g.ctx, parameter_overrides=[
        SIM_TIME, Parameter("scenario", value="paper"), Parameter("lock_step", value=True),
        Parameter("min_subscribers", value=1)]))
    probe = Probe(g, publish=(topics.COMMAND,), subscribe=(topics.UAV_STATE,))
    probe.wait_matched()
    first = probe.wait_for(topics.UAV_STATE, 0)
    assert (first.throttle, first.elevator) == tuple(UavModel().trim.inputs)
    bad = [(0.6, math.radians(30.0)), (math.nan, math.radians(2.0))]
    for throttle, elevator in bad:
        probe.publish(topics.COMMAND, command(throttle, elevator))
    g.spin_until(lambda: sim.rejected.get(topics.COMMAND.name) == 2, what="the sim rejecting both commands")
    g.spin_for(QUIET)
    assert sim.plant.step == 0 and probe.steps(topics.UAV_STATE) == [0]      # neither was flown
    good = (0.6, math.radians(5.0))
    probe.publish(topics.COMMAND, command(*good))
    state = probe.wait_for(topics.UAV_STATE, 1)
    assert (state.throttle, state.elevator) == good
    assert math.isfinite(state.throttle) and state.elevator != bad[0][1]
    reference = Plant(paper)
    reference.advance(np.array(good))
    assert (state.x, state.altitude) == (reference.uav.x, reference.uav.altitude)
    assert sim.rejected == {topics.COMMAND.name: 2}


# ------------------------------------------------------------------------------------------------ 4: a node dies

@pytest.mark.slow
def test_lqti_node_killed_mid_run_supervisor_holds_then_waves_off(tmp_path):
    stale, duration = 0.5, 1.0
    scenario = scenario_file(tmp_path, "lqti_killed", "lqti", stale_wave_off_time=stale, wave_off_duration=duration)
    dt = 0.02
    with launched(tmp_path / "runs", "--scenario", str(scenario)) as run:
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
    statuses = sorted((m for _, m in recording.messages[topics.SUPERVISOR_STATUS.name]), key=lambda m: m.step)
    controllers = [m.active_controller for m in statuses]
    wave_off = next(i for i, m in enumerate(statuses) if m.mode == Mode.WAVE_OFF)
    hold = [i for i, c in enumerate(controllers) if c == "hold"]
    assert hold, f"no 'hold' status before the wave-off: {sorted(set(controllers))}"
    # Trim held from the first step without the LQTI's command until stale_wave_off_time has passed ...
    assert hold == list(range(hold[0], wave_off)), "the holds are the steps right before the wave-off"
    assert len(hold) == int(round(stale / dt)) - 1
    assert statuses[wave_off].step > 100 and "no valid command" in statuses[wave_off].reason
    assert set(controllers[:hold[0]]) == {"lqti"}
    lqti_steps = [m.step for _, m in recording.messages[topics.LQTI_COMMAND.name]]
    assert lqti_steps == list(range(statuses[hold[0]].step))        # the LQTI answered until it was killed
    # ... then the wave-off is flown (throttle 1) for wave_off_duration and the run ends.
    commands = {m.step: m for _, m in recording.messages[topics.COMMAND.name]}
    wave_off_steps = [s for s, m in commands.items() if m.controller == "wave_off"]
    assert wave_off_steps and all(commands[s].throttle == 1.0 for s in wave_off_steps)
    assert len(wave_off_steps) == int(round(duration / dt))
    assert result["step"] == max(commands)


@pytest.mark.slow
def test_supervisor_killed_mid_run_the_sim_aborts_the_run(tmp_path):
    scenario = scenario_file(tmp_path, "supervisor_killed", "lqti")
    config = config_dir(tmp_path, sim={"command_timeout": 1.0})
    with launched(tmp_path / "runs", "--scenario", str(scenario), "--config-dir", str(config)) as run:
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

@pytest.mark.slow
def test_recorder_killed_mid_run_the_flight_lands_and_the_file_is_recoverable(tmp_path):
    # A longer approach (2.5 km, ~69 s of sim time, ~3 s wall): the recorder's first chunk (what a killed
    # recorder leaves) is written well before touchdown, so the kill lands mid-run.
    scenario = scenario_file(tmp_path, "long_approach", "lqti", uav={"x": 2500.0, "altitude": 160.0})
    with launched(tmp_path / "runs", "--scenario", str(scenario)) as run:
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
    steps = [m.step for _, m in recovered.messages[topics.UAV_STATE.name]]
    assert steps and steps == list(range(len(steps))), "steps 0..k in order, no gaps"
    assert len(steps) - 1 < result["step"]            # only the early part: the recorder died mid-run
    times = [t for t, _ in recovered.messages[topics.UAV_STATE.name]]
    assert times == [s * step_duration_ns(0.02) for s in steps]      # log time = the step's sim-time stamp
    for topic in (topics.DECK_STATE, topics.COMMAND):
        topic_steps = [m.step for _, m in recovered.messages[topic.name]]
        assert topic_steps == list(range(len(topic_steps))), topic.name


# ------------------------------------------------------------------------------------------------ 6: SIGINT

@pytest.mark.slow
def test_sigint_to_the_launcher_stops_every_node_and_finishes_the_recording(tmp_path):
    with launched(tmp_path / "runs", "--controller", "lqti") as run:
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
    steps = [m.step for _, m in recording.messages[topics.UAV_STATE.name]]
    # What the recorder had received when it was stopped (the nodes stop at once; messages still in flight
    # to it are not waited for): the first steps, in order, no gaps, and no result (interrupted mid-run).
    assert steps and steps == list(range(len(steps))), steps[:5]
    assert recording.messages[topics.TOUCHDOWN.name] == []


# ------------------------------------------------------------------------------------------------ 7: bad input files

LQTI_ALLOWED = "a float in [1e-06, 1e+06]"


@pytest.mark.parametrize("edit, expected", [
    ({"q_sped": 1.0}, ["lqti_node.q_sped", "unknown parameter", "allowed:", "q_speed", "r_elevator"]),
    ({"r_elevator": -1.0}, ["lqti_node.r_elevator", "got -1.0", f"allowed: {LQTI_ALLOWED}"]),
    ({"r_throttle": "ten"}, ["lqti_node.r_throttle", "got 'ten'", f"allowed: {LQTI_ALLOWED}"]),
], ids=["unknown", "out-of-range", "wrong-type"])
def test_an_invalid_params_file_is_refused_before_anything_starts(tmp_path, domain_id, edit, expected):
    config = config_dir(tmp_path, lqti=edit)
    runs = tmp_path / "runs"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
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


@pytest.mark.slow
def test_two_recorded_runs_record_the_same_messages(tmp_path, domain_id):
    """Two single-process recorded runs of the paper scenario record, topic by topic, the same list of
    (log_time, payload bytes), read raw with mcap's reader. The one legitimate difference: the wall-clock
    fields solve_time and step_time of /acls/mpc/diagnostics (how long OSQP and the step took on this machine);
    those messages are decoded and compared in every other field (re-serialised with those two zeroed)."""
    runs = [launcher.run_landing("paper", single_process=True, runs_dir=tmp_path / name, record=True,
                                 timeout=LAUNCH_TIMEOUT, domain_id=domain_id) for name in ("a", "b")]
    assert all(r.result["outcome"] == "touchdown" for r in runs)
    assert runs[0].result == runs[1].result
    first, second = (raw_messages(r.mcap) for r in runs)
    assert sorted(first) == sorted(second) == sorted(t.name for t in topics.RUN_TOPICS)
    for topic in sorted(first):
        a, b = first[topic], second[topic]
        assert a, topic
        assert len(a) == len(b), topic
        if topic == topics.MPC_DIAGNOSTICS.name:
            assert [t for t, _ in a] == [t for t, _ in b], topic
            assert [without_wall_clock(d) for _, d in a] == [without_wall_clock(d) for _, d in b], topic
        else:
            for i, (x, y) in enumerate(zip(a, b, strict=True)):
                assert x == y, f"{topic}: message {i} differs (log times {x[0]}, {y[0]})"
