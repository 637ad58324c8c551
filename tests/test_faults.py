"""Fault behaviour through the real graph: what the landing stack does when something goes wrong.

- The MPC never solves: the LQTI flies those steps, then the supervisor waves off, as the runner does
  (the runner's side: tests/test_supervisor.py).
- The vertical window is left: wave-off, as in the runner.
- Non-finite or out-of-range messages are rejected by the nodes (counted in `node.rejected`, never answered
  or flown).
- Lock-step waits for live nodes: every node process stopped for 2 s in turn in the final phase, on two cores
  loaded by busy loops, lands exactly as the runner and records what an unpaused run does; so does the
  recorder stopped alone while the flight goes on.
- A node is lost only when DDS says it is gone: the LQTI or the MPC killed in the final phase is seen lost
  (liveliness lapsed) within the lease plus 1 s, and the supervisor's logic takes over from that step (hold
  then wave-off; LQTI fallback then wave-off), naming the node and the step; the supervisor killed: the sim
  aborts the run, naming it; with --debug (unlimited lease) a dead node's exit is declared by the launcher.
  At the node: a controller's publisher leaving the graph is missing from that step and rejoins after; a
  rejected answer is not waited for; a supervisor gone before answering step 0 aborts the run (no hang).
- The recorder dies mid-run: the flight still lands, the launcher says how to recover the file, and
  `recover` gives a complete file with the early steps.
- SIGINT, SIGTERM or SIGHUP to the launcher: exit code 128 + the signal, no node left running, the recording
  finished and readable; the launcher killed outright (SIGKILL): every node gone within 3 s all the same; a
  node past its work (flushed, the file finished) ends within its bound even stuck in C.
- A bad params file or scenario is refused before anything starts, naming the file, the field and what is
  allowed.
- Two recorded runs of the paper scenario record the same messages.

Graphs, probes, launched runs and domains come from tests/harness.py; every wait is bounded.
"""
from __future__ import annotations

import contextlib
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from acls_msgs.msg import ControlCommand, MpcDiagnostics
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message

import acls_bringup.launcher as launcher
from acls_bringup.launcher.cli import VERDICT_STATUS
from acls_bringup.launcher.processes import LOSS_GRACE, STOP_GRACE
from acls_control.nodes.guidance_node import GuidanceNode
from acls_control.nodes.lqti_node import LqtiNode
from acls_control.supervisor import Mode
from acls_graph import controllers, topics
from acls_graph.node import signals
from acls_graph.node.domain import run_frame
from acls_graph.node.qos import message_class
from acls_graph.node.runtime import make_executor, spin_until, stamp, step_duration_ns
from acls_graph.recording import read_run, recover
from acls_sim.nodes.convert import scenario_msg
from acls_sim.nodes.sim_node import SimNode
from acls_sim.outcome import result_from_message
from acls_sim.plant import Plant
from acls_sim.scenario import scenarios_dir
from acls_sim.uav import UavModel
from harness import (
    QUIET,
    ROOT,
    Approach,
    DomainLease,
    Probe,
    acls_processes,
    alive,
    first_index,
    launched,
    ros_graph,
    wait_until,
)

pytestmark = pytest.mark.ros

LAUNCH_TIMEOUT = 60.0  # s, --timeout given to launched runs
SIM_TIME = Parameter("use_sim_time", value=True)


# ------------------------------------------------------------------------------------------------ helpers

def config_dir(tmp_path: Path, **edits: dict) -> Path:
    """A --config-dir: copies of the shipped params files (src/acls_bringup/config/*.yaml), with per-file parameter
    edits (config_dir(tmp, mpc={"max_iter": 1}) edits mpc.yaml's ros__parameters)."""
    directory = tmp_path / "config"
    directory.mkdir()
    shipped = sorted(ROOT.glob("src/acls_bringup/config/*.yaml"))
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
    probe.publish(topics.SCENARIO, scenario_msg(paper.with_controller("lqti")))   # it says which deck to read
    probe.wait_matched()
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


# ------------------------------------------------------------------------------------------------ 4: pauses and losses

LEASE = 5.0                 # s, the shipped liveliness_lease (sim.yaml, supervisor.yaml)
PAUSE = 2.0                 # s a node process is stopped (SIGSTOP ... SIGCONT): shorter than the lease
FINAL_STEP = 1100           # a final-phase step of the paper landing (its final phase starts at step 1087)
# each node's installed executable, as its process's command line shows it (lib/<package>/<executable>)
EXECUTABLES = {spec.name.removesuffix("_node"): f"lib/{spec.package}/{spec.executable}"
               for spec in (launcher.SIM, launcher.GUIDANCE, launcher.LQTI, launcher.MPC, launcher.SUPERVISOR,
                            launcher.RECORDER)}
LOSS_LINE = re.compile(r"\[(\d+\.\d+)\] \[(\w+)\]: (\w+) lost \(([^)]*) at step (\d+)\)")


def pause(pid: int, seconds: float = PAUSE) -> None:
    os.kill(pid, signal.SIGSTOP)
    try:
        time.sleep(seconds)         # the pause itself is what is tested: nothing to wait for
    finally:
        os.kill(pid, signal.SIGCONT)


def comparable(path: Path) -> dict[str, list[tuple[int, str]]]:
    """A recording's messages per topic, as (log time, decoded message's repr) in log-time order, for comparing
    two runs field by field (not bytes: CDR's padding bytes are not defined), the MPC's wall-clock fields
    zeroed, the headers' run id dropped (each run has its own), the parameters only counted (the recorder's
    own differ between one process and several)."""
    found = {}
    types = {t.name: t.type_name for t in controllers.run_topics()}
    for name, msgs in raw_messages(path).items():
        cls = message_class(types[name])
        decoded = []
        for t, data in msgs:
            msg = deserialize_message(data, cls)
            for field in WALL_CLOCK_FIELDS if name == topics.MPC_DIAGNOSTICS.name else ():
                setattr(msg, field, 0.0)
            if hasattr(msg, "header"):
                msg.header.frame_id = msg.header.frame_id.split("_")[0]
            decoded.append((t, "" if name == topics.PARAMETERS.name else repr(msg)))
        found[name] = sorted(decoded)
    return found


@pytest.fixture(scope="module")
def unpaused(tmp_path_factory):
    """The paper landing recorded in one process: what every paused run must have recorded."""
    with DomainLease() as domain_id:
        run = launcher.run_landing("paper", single_process=True, runs_dir=tmp_path_factory.mktemp("unpaused"),
                                   record=True, timeout=LAUNCH_TIMEOUT, domain_id=domain_id)
    assert run.result["outcome"] == "touchdown"
    return comparable(run.mcap)


def assert_landed_as_unpaused(run, paper_flights, unpaused) -> dict:
    code = run.communicate()
    report = run.report()
    assert code == 0, report
    printed = run.printed
    assert printed["result"] == paper_flights["lqti+mpc"].result.to_dict(), report
    recorded = comparable(Path(printed["mcap"]))
    assert sorted(recorded) == sorted(unpaused)
    for name in sorted(unpaused):
        expected = unpaused[name]
        assert len(recorded[name]) == len(expected), name
        assert recorded[name] == expected, f"{name}: the recorded messages differ"
    return printed


@pytest.mark.slow
def test_the_recorder_paused_while_the_flight_goes_on_records_everything(tmp_path, paper_flights, unpaused):
    """The flight does not wait for the recorder: stopped for 2 s on its own, it misses nothing (the writers
    send it what it missed). The other nodes are paused in turn by the test below."""
    with launched(tmp_path / "runs", "--no-report", timeout=LAUNCH_TIMEOUT) as run:
        pid = run.node_pid(EXECUTABLES["recorder"])
        run.wait_for_step(FINAL_STEP)
        pause(pid)
        assert_landed_as_unpaused(run, paper_flights, unpaused)
        logs = run.report()
    assert " lost (" not in logs and "exited" not in logs, logs


@pytest.mark.slow
def test_every_node_paused_in_turn_on_two_loaded_cores_changes_nothing(tmp_path, paper_flights, unpaused):
    """Lock-step waits for live nodes: each node process stopped for 2 s in turn (a breakpoint, a swap storm),
    on two cores kept busy, is late, not lost; the landing and its recording are those of an unpaused run."""
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        with launched(tmp_path / "runs", "--no-report", timeout=LAUNCH_TIMEOUT) as run:
            pids = {node: run.node_pid(executable) for node, executable in EXECUTABLES.items()}
            run.wait_for_step(FINAL_STEP)
            # The recorder during the sim's pause (the flight does not wait for the recorder): the writers'
            # retransmissions to it come with their heartbeats, which the later pauses leave time for.
            os.kill(pids["recorder"], signal.SIGSTOP)
            try:
                pause(pids["sim"])
            finally:
                os.kill(pids["recorder"], signal.SIGCONT)
            for node in ("guidance", "lqti", "mpc", "supervisor"):
                pause(pids[node])
            printed = assert_landed_as_unpaused(run, paper_flights, unpaused)
            logs = run.report()
    finally:
        for process in busy:
            process.kill()
            process.wait()
    assert printed["wall_time"] > 5 * PAUSE          # the flight waited for each pause
    assert " lost (" not in logs and "exited" not in logs, logs


def losses(run_dir: Path) -> list[tuple[float, str, str, str, int]]:
    """(wall time, logging node, lost node, how, step) of every loss the nodes logged."""
    found = []
    for log in sorted((run_dir / "logs").glob("*.log")):
        for match in LOSS_LINE.finditer(log.read_text(errors="replace")):
            found.append((float(match[1]), match[2], match[3], match[4], int(match[5])))
    return found


def the_loss(run_dir: Path, report: str) -> tuple[float, str, str, str, int]:
    """The one loss the nodes logged; failing with the launch's report (its stderr says who ended the run)."""
    found = losses(run_dir)
    assert len(found) == 1, f"expected one loss logged by a node, found {found}\n{report}"
    return found[0]


def statuses(recording) -> list:
    return sorted((m for _, m in recording.messages[topics.SUPERVISOR_STATUS.name]), key=lambda m: m.step)


def assert_answered_until_killed(answered: list[int], first: int, lost_at: int) -> None:
    """The recorded answers: every step from `first`, in order, none at or after the step of the loss. How far
    they reach is not the node's doing: a SIGKILLed writer takes with it what its readers had not yet
    taken in order, and a recorder lagging the flight that waits for one re-send behind a dropped packet
    loses everything after it (seen: 250 steps short once, the last one or two under load). That the node
    answered every step until it was killed, the supervisor's statuses show (asserted by the caller)."""
    assert answered == list(range(first, first + len(answered)))
    assert not answered or answered[-1] <= lost_at - 1, (answered[-1], lost_at)


@pytest.mark.slow
@pytest.mark.parametrize("node", ["lqti", "mpc"])
def test_a_controller_killed_in_the_final_phase_is_lost_by_liveliness(tmp_path, node):
    duration, dt = 1.0, 0.02
    scenario = scenario_file(tmp_path, f"{node}_killed", "lqti+mpc", wave_off_duration=duration)
    with launched(tmp_path / "runs", "--no-report", "--scenario", str(scenario), timeout=LAUNCH_TIMEOUT) as run:
        pid = run.node_pid(EXECUTABLES[node])
        run.wait_for_step(FINAL_STEP)
        killed = time.time()
        os.kill(pid, signal.SIGKILL)
        code = run.communicate()
        report = run.report()
        assert code == 3, f"expected the wave-off result (exit code 3)\n{report}"
        printed = run.printed
    result = printed["result"]
    seen, judge, who, how, step = the_loss(Path(printed["run_dir"]), report)
    assert (judge, who, how) == ("supervisor_node", node, "liveliness lapsed"), report
    print(f"{who} lost ({how} at step {step}) seen by {judge} {seen - killed:.2f} s after the kill")
    assert 0.0 < seen - killed <= LEASE + 1.0, f"loss seen {seen - killed:.2f} s after the kill"
    assert step >= FINAL_STEP
    recording = read_run(printed["mcap"])
    assert recording.complete, recording.problem
    status = statuses(recording)
    assert [s.step for s in status] == list(range(len(status)))
    lost_as = f"{node} lost (liveliness lapsed at step {step})"
    if node == "lqti":
        # trim held from the step of the loss until stale_wave_off_time (2 s of sim time) has passed, then wave-off
        answered = [m.step for _, m in recording.messages[topics.LQTI_COMMAND.name]]
        assert_answered_until_killed(answered, 0, step)
        wave_off = step - 1 + int(round(2.0 / dt))
        assert {s.active_controller for s in status[step:wave_off]} == {"hold"}
        assert status[step].reason == f"holding trim for 0.02 s: {lost_as}"
        assert status[wave_off].reason == f"wave-off: no valid command for 2.00 s (limit 2 s): {lost_as}"
    else:
        # the LQTI flies the steps without the MPC; the 10th in a row waves off
        answered = [m.step for _, m in recording.messages[topics.MPC_DIAGNOSTICS.name]]
        assert_answered_until_killed(answered, result["mode_switch_step"], step)
        wave_off = step + 9
        assert {s.active_controller for s in status[step:wave_off]} == {"lqti"}
        assert {s.reason for s in status[step:wave_off]} == {f"lqti flies this step: {lost_as}"}
        assert status[wave_off].reason == f"wave-off: {lost_as} for 10 steps in a row"
    assert {s.active_controller for s in status[:step]} <= {"lqti", "mpc"}
    assert status[wave_off].mode == Mode.WAVE_OFF and status[wave_off - 1].mode == Mode.FINAL
    assert result["outcome"] == "wave_off" and result["reason"].startswith(status[wave_off].reason)
    assert result["step"] == wave_off + int(round(duration / dt)) - 1 or "passed over the deck" in result["reason"]
    commands = {m.step: m for _, m in recording.messages[topics.COMMAND.name]}
    assert sorted(commands) == list(range(result["step"] + 1))
    assert all(commands[k].throttle == 1.0 for k in range(wave_off, result["step"] + 1))


@pytest.mark.slow
def test_supervisor_killed_mid_run_the_sim_aborts_the_run(tmp_path):
    scenario = scenario_file(tmp_path, "supervisor_killed", "lqti")
    with launched(tmp_path / "runs", "--no-report", "--scenario", str(scenario), timeout=LAUNCH_TIMEOUT) as run:
        supervisor = run.node_pid(EXECUTABLES["supervisor"])
        run.wait_for_step(100)
        # DDS reports a lapse only for a writer the judge has seen alive, and the flight starts at the match,
        # up to 2/3 of the publishers' lease before the supervisor's first assertion reaches the sim: killed
        # before that (seen: 1 run in 8 killed at step 1), it is the launcher's fallback that ends the run.
        time.sleep(topics.PUBLISHER_LEASE)
        killed = time.time()
        os.kill(supervisor, signal.SIGKILL)
        code = run.communicate()
        report = run.report()
        assert code == 3, f"expected the aborted result (exit code 3)\n{report}"
        printed = run.printed
    result = printed["result"]
    seen, judge, who, how, step = the_loss(Path(printed["run_dir"]), report)
    assert (judge, who, how) == ("sim_node", "supervisor", "liveliness lapsed"), report
    print(f"{who} lost ({how} at step {step}) seen by {judge} {seen - killed:.2f} s after the kill")
    assert 0.0 < seen - killed <= LEASE + 1.0, f"loss seen {seen - killed:.2f} s after the kill"
    assert result["outcome"] == "aborted", report
    assert result["reason"] == f"supervisor lost (liveliness lapsed at step {step})"
    assert result["step"] == step - 1 >= 99         # the last step that got a command
    assert f"aborted (lqti) at t {result['time']:.3f} s: {result['reason']}" in run.stdout
    recording = read_run(printed["mcap"])
    assert recording.complete, recording.problem
    assert [m.step for _, m in recording.messages[topics.UAV_STATE.name]] == list(range(step + 1))


@pytest.mark.slow
def test_with_debug_nothing_is_lost_by_liveliness_and_the_launcher_ends_a_run_a_dead_node_stalls(tmp_path):
    """--debug: an unlimited lease, so a node may sit in a breakpoint (stopped longer than the lease: waited
    for, the wait logged); a node process that exits is still a loss, which the launcher declares once the
    graph has not gone on for LOSS_GRACE."""
    scenario = scenario_file(tmp_path, "debug_killed", "lqti")
    with launched(tmp_path / "runs", "--no-report", "--debug", "--scenario", str(scenario),
                  timeout=LAUNCH_TIMEOUT) as run:
        lqti = run.node_pid(EXECUTABLES["lqti"])
        run.wait_for_step(100)
        pause(lqti, LEASE + 2.0)
        killed = time.monotonic()
        os.kill(lqti, signal.SIGKILL)
        code = run.communicate()
        ended = time.monotonic() - killed
        report = run.report()
        printed = run.printed
    assert code == 3, report
    result = printed["result"]
    assert result["outcome"] == "aborted", report
    match = re.fullmatch(r"lqti_node lost \(process exited with code -9 at step (\d+)\)", result["reason"])
    assert match, result["reason"]
    assert result["step"] == int(match[1]) - 1 >= 99
    # declared after the grace; then the nodes stop, each within its stop grace (flush and the recorder's
    # quiet rule included); LOSS_GRACE + 10 s, the bound before, was once passed on a loaded machine (12.2 s)
    assert LOSS_GRACE <= ended < LOSS_GRACE + STOP_GRACE + 2.0, f"{ended:.1f} s\n{report}"
    assert not losses(Path(printed["run_dir"])), "a loss by liveliness with an unlimited lease"
    log = (Path(printed["run_dir"]) / "logs" / "supervisor_node.log").read_text()
    assert re.search(r"step \d+: waiting \d+ s for lqti \(lock-step waits for live nodes.*lease unlimited\)", log), log
    recording = read_run(printed["mcap"])
    assert recording.complete, recording.problem
    assert result_from_message(recording.messages[topics.TOUCHDOWN.name][-1][1]).to_dict() == result


# ------------------------------------------------------------------------------------------------ 4b: loss at the node

LEFT_AT = "lost (left the graph at step {})"


def leave(g, probe: Probe) -> None:
    """The probe's node leaves the graph (its publishers, their liveliness companions included, go with it)."""
    g.executor.remove_node(probe.node)
    g.nodes.remove(probe.node)
    probe.node.destroy_node()


@contextlib.contextmanager
def apart(domain_id: int, make_node):
    """A node in a context of its own, spun in a thread: its own DDS participant, as in a process of its own
    (inside one participant DDS asserts a writer's liveliness only with its messages)."""
    with ros_graph(domain_id) as g:
        node = g.add(make_node(g.ctx))
        thread = threading.Thread(target=g.executor.spin, daemon=True)
        thread.start()
        try:
            yield node
        finally:
            g.executor.shutdown()
            thread.join(timeout=5.0)


def test_supervisor_node_a_lost_controller_is_missing_from_that_step_and_rejoins_after(ros, paper):
    """The supervisor waits for a live LQTI however long; once its publisher has left the graph the step waited
    for is decided without it (hold, naming the loss), and once it is back it is waited for from the next step.
    A rejected answer is not waited for either."""
    from acls_control.nodes.supervisor_node import SupervisorNode

    scenario = paper.with_controller("lqti")
    with apart(ros.domain_id, lambda ctx: SupervisorNode(context=ctx, parameter_overrides=[SIM_TIME])) as node:
        supervisor_node_loses_and_regains_the_lqti(ros, scenario, node)


def supervisor_node_loses_and_regains_the_lqti(ros, scenario, node) -> None:
    feed = Probe(ros, publish=(topics.SCENARIO, topics.UAV_STATE, topics.DECK_STATE, topics.GUIDANCE),
                 subscribe=(topics.COMMAND, topics.SUPERVISOR_STATUS))
    probes = {"lqti": Probe(ros, publish=(topics.LQTI_COMMAND,), name="lqti_probe")}
    lqti = probes["lqti"]
    feed.wait_matched()
    lqti.wait_matched()
    feed.publish(topics.SCENARIO, scenario_msg(scenario))
    approach = Approach(scenario)

    def step(k, answer=True, command=(0.5, 0.1)):
        uav, deck, guidance = approach.messages()
        assert uav.step == k
        for topic, msg in ((topics.UAV_STATE, uav), (topics.DECK_STATE, deck), (topics.GUIDANCE, guidance)):
            feed.publish(topic, msg)
        if answer:
            msg = ControlCommand(header=uav.header, step=k, state_stamp=uav.header.stamp, throttle=command[0],
                                 elevator=command[1], controller="lqti")
            probes["lqti"].publish(topics.LQTI_COMMAND, msg)
        approach.plant.advance(approach.plant.applied)
        return uav

    step(0)
    assert feed.wait_for(topics.COMMAND, 0).controller == "lqti"
    step(1, answer=False)                          # a live LQTI that is late: waited for, not given up on
    ros.spin_for(1.0)
    assert feed.of(topics.COMMAND, 1) == [] and node.answers.next_step == 1
    leave(ros, lqti)                                # it leaves the graph
    status = feed.wait_for(topics.SUPERVISOR_STATUS, 1, what="step 1 decided without the lost LQTI")
    assert status.active_controller == "hold"
    assert status.reason == "holding trim for 0.02 s: lqti " + LEFT_AT.format(1)
    step(2, answer=False)                           # lost: not waited for
    assert feed.wait_for(topics.SUPERVISOR_STATUS, 2).reason == "holding trim for 0.04 s: lqti " + LEFT_AT.format(1)
    lqti = probes["lqti"] = Probe(ros, publish=(topics.LQTI_COMMAND,), name="lqti_probe")     # back
    ros.spin_until(lambda: node.answers.losses["lqti"].until is not None, what="the LQTI back at the supervisor")
    assert node.answers.losses["lqti"].until == 4          # back while step 3 was waited for: expected from step 4 on
    step(3, answer=False)
    assert feed.wait_for(topics.SUPERVISOR_STATUS, 3).active_controller == "hold"
    step(4, answer=False)                           # waited for again
    ros.spin_for(0.5)
    assert feed.of(topics.COMMAND, 4) == []
    lqti.wait_matched()
    bad = ControlCommand(step=4, throttle=math.nan, elevator=0.0, controller="lqti")
    lqti.publish(topics.LQTI_COMMAND, bad)          # rejected: counted, and the step is not waited on any longer
    status = feed.wait_for(topics.SUPERVISOR_STATUS, 4)
    assert status.active_controller == "hold" and "lqti rejected (" in status.reason, status.reason
    assert node.rejected == {topics.LQTI_COMMAND.name: 1}
    step(5)
    assert feed.wait_for(topics.COMMAND, 5).controller == "lqti"


def test_sim_node_aborts_the_run_when_its_supervisor_leaves_before_answering_step_0(ros, paper):
    """Found in review: a supervisor gone after the first state but before its answer left the launch hanging."""
    with apart(ros.domain_id, lambda ctx: SimNode(context=ctx, parameter_overrides=[
            SIM_TIME, Parameter("scenario", value="paper"), Parameter("min_subscribers", value=1)])) as sim:
        sim_node_loses_its_supervisor_at_step_0(ros, sim)


def sim_node_loses_its_supervisor_at_step_0(ros, sim) -> None:
    supervisor = Probe(ros, publish=(topics.COMMAND,), subscribe=(topics.UAV_STATE,), name="supervisor_probe")
    watcher = Probe(ros, subscribe=(topics.TOUCHDOWN,), name="watcher")
    supervisor.wait_matched()
    watcher.wait_matched()
    supervisor.wait_for(topics.UAV_STATE, 0)       # the run has started
    leave(ros, supervisor)
    result = watcher.wait_for(topics.TOUCHDOWN, 0, what="the aborted result")
    assert (result.outcome_name, result.reason) == ("aborted", "supervisor " + LEFT_AT.format(0))
    ros.spin_until(lambda: sim.finished, what="the sim finished")        # it runs in a thread of its own
    assert sim.plant.step == 0


# ------------------------------------------------------------------------------------------------ 5: recorder dies

@pytest.mark.slow
def test_recorder_killed_mid_run_the_flight_lands_and_the_file_is_recoverable(tmp_path):
    # A longer approach (2.5 km, ~69 s of sim time, ~3 s wall): the recorder's first chunk (what a killed
    # recorder leaves) is written well before touchdown, so the kill lands mid-run.
    scenario = scenario_file(tmp_path, "long_approach", "lqti", uav={"x": 2500.0, "altitude": 160.0})
    with launched(tmp_path / "runs", "--scenario", str(scenario)) as run:
        recorder = run.node_pid(EXECUTABLES["recorder"])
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
        result = run.printed["result"]
        assert result["outcome"] == "touchdown", report
        assert code == VERDICT_STATUS[result["verdict"]], report      # the LQTI's long approach: a bolter
        assert "warning: recorder exited" in run.stderr
        assert f"python -m acls_graph.recover {mcap}" in run.stderr, run.stderr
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

@pytest.mark.parametrize("kind", ["events", "single"])
def test_a_sigint_inside_a_callback_lets_it_finish_ends_the_spin_and_is_raised_at_the_block_end(kind, monkeypatch):
    """signals.deferred: the default handler would raise KeyboardInterrupt inside the callback (a recorder half
    way through a chunk); deferred, the callback runs to its end, spin_until returns, the block raises."""
    monkeypatch.setenv("ACLS_EXECUTOR", kind)
    finished = []

    def callback() -> None:
        os.kill(os.getpid(), signal.SIGINT)
        finished.append(sum(range(100_000)))      # thousands of bytecodes after the signal: it is pending here

    with ros_graph() as graph:
        graph.node("signalled").create_timer(0.01, callback)
        executor = make_executor(graph.ctx)
        executor.add_node(graph.nodes[0])
        begun = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            with signals.deferred():
                done = spin_until(executor, None, 5.0, graph.ctx)
                spun = time.monotonic() - begun
        executor.shutdown()
    assert not done and spun < 2.0, spun        # ended by the signal, with its slice, not by the 5 s timeout
    assert finished and all(total == sum(range(100_000)) for total in finished)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler     # the previous handler is back


def test_a_node_past_its_work_ends_within_its_bound_even_stuck_in_c_holding_the_gil():
    """signals.end_within: what a leaving node's process arms once its work is done or bounded (the flush, the
    recorder's file). A catastrophic regular expression keeps the main thread in C with the GIL held, where no
    Python-level timer or handler could run: the kernel's alarm ends the process all the same."""
    code = ("from acls_graph.node import signals; import re; signals.end_within(1.0); "
            "re.match(r'(a*)*b', 'a' * 64)")
    begun = time.monotonic()
    process = subprocess.run([sys.executable, "-c", code], env=dict(os.environ), timeout=30)
    assert process.returncode == -signal.SIGALRM
    assert 0.9 <= time.monotonic() - begun < 10.0


@pytest.mark.slow
@pytest.mark.parametrize("signum, sigint_ignored", [(signal.SIGINT, False), (signal.SIGINT, True),
                                                    (signal.SIGTERM, False), (signal.SIGHUP, False)],
                         ids=["SIGINT", "SIGINT-started-with-sigint-ignored", "SIGTERM", "SIGHUP"])
def test_a_stop_signal_to_the_launcher_stops_every_node_and_finishes_the_recording(tmp_path, signum, sigint_ignored):
    """SIGINT (also when the launcher inherited it ignored, as a shell's background job does: `launch ... &`),
    SIGTERM (timeout, systemd, a CI cancel, docker stop) and SIGHUP (a closed terminal) alike: exit code
    128 + the signal, every node gone within the stop grace, the recording finished and readable."""
    with launched(tmp_path / "runs", "--controller", "lqti", sigint_ignored=sigint_ignored) as run:
        run.node_pid(EXECUTABLES["sim"])
        run.wait_for_step(100)
        signalled = time.monotonic()
        run.proc.send_signal(signum)
        code = run.communicate(timeout=40.0)
        took = time.monotonic() - signalled
        report = run.report()
        assert code == 128 + signum, report
        assert f"interrupted ({signal.Signals(signum).name})" in run.stderr and "Traceback" not in run.stderr, report
        assert took < STOP_GRACE + 2.0, (took, report)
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


@pytest.mark.slow
def test_a_launcher_killed_outright_takes_every_node_with_it(tmp_path):
    """SIGKILL (or the OOM killer): no clean-up runs in the launcher, yet every node process is gone within 3 s
    (their parent-death signal: SIGKILL, SIGTERM for the recorder), and the recorder still finishes its file."""
    with launched(tmp_path / "runs", "--controller", "lqti") as run:
        run.node_pid(EXECUTABLES["sim"])
        run.wait_for_step(100)
        nodes = set(run.nodes)
        assert len(nodes) >= 5, nodes
        run.proc.send_signal(signal.SIGKILL)
        run.proc.wait()
        wait_until(lambda: not [p for p in nodes if alive(p)], 3.0,
                   lambda: f"node processes still alive 3 s after the launcher's SIGKILL: "
                           f"{[p for p in nodes if alive(p)]}")
        assert not acls_processes(run.domain_id)
        (run_dir,) = run.run_dirs()
    recording = read_run(run_dir / "run.mcap")
    assert recording.complete, recording.problem
    steps = [m.step for _, m in recording.messages[topics.UAV_STATE.name]]
    assert len(steps) > 100 and steps == list(range(len(steps)))


# ------------------------------------------------------------------------------------------------ 7: bad input files

LQTI_ALLOWED = "a number in [1e-06, 1e+06]"


@pytest.mark.parametrize("edit, expected", [
    ({"q_sped": 1.0}, ["lqti_node.q_sped", "unknown parameter", "allowed:", "q_speed", "r_elevator"]),
    ({"r_elevator": -1.0}, ["lqti_node.r_elevator", "got -1.0", f"allowed: {LQTI_ALLOWED}"]),
    ({"r_throttle": "ten"}, ["lqti_node.r_throttle", "got 'ten'", f"allowed: {LQTI_ALLOWED}"]),
], ids=["unknown", "out-of-range", "wrong-type"])
def test_an_invalid_params_file_is_refused_before_anything_starts(tmp_path, domain_id, edit, expected):
    config = config_dir(tmp_path, lqti=edit)
    runs = tmp_path / "runs"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    proc = subprocess.run([sys.executable, "-m", "acls_bringup.launcher", "--config-dir", str(config), "--runs-dir",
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
    proc = subprocess.run([sys.executable, "-m", "acls_bringup.launcher", "--scenario", str(path), "--runs-dir",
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
    those messages are decoded and compared in every other field (re-serialised with those two zeroed). And each
    run's own frame on its messages (header.frame_id 'world_<run id>', of equal length): the second run's is
    read as the first's."""
    runs = [launcher.run_landing("paper", single_process=True, runs_dir=tmp_path / name, record=True,
                                 timeout=LAUNCH_TIMEOUT, domain_id=domain_id) for name in ("a", "b")]
    assert all(r.result["outcome"] == "touchdown" for r in runs)
    assert runs[0].result == runs[1].result
    frames = [run_frame(r.run_id).encode() for r in runs]
    assert frames[0] != frames[1] and len(frames[0]) == len(frames[1])
    first, second = (raw_messages(r.mcap) for r in runs)
    second = {topic: [(t, data.replace(frames[1], frames[0])) for t, data in messages]
              for topic, messages in second.items()}
    assert any(frames[0] in data for _, data in first[topics.UAV_STATE.name])
    assert sorted(first) == sorted(second) == sorted(t.name for t in controllers.run_topics())
    # the kinds that do not fly lqti+mpc have their channels, and nothing on them
    idle = {t.name for k in controllers.kinds().values() if k.name not in ("lqti", "mpc") for t in k.topics}
    for topic in sorted(first):
        a, b = first[topic], second[topic]
        # an oracle deck (the paper's) is neither measured nor predicted, and its air is still
        assert bool(a) != (topic in idle | {topics.DECK_MEASUREMENT.name, topics.DECK_PREDICTION.name,
                                            topics.AIR.name}), topic
        assert len(a) == len(b), topic
        if topic == topics.MPC_DIAGNOSTICS.name:
            assert [t for t, _ in a] == [t for t, _ in b], topic
            assert [without_wall_clock(d) for _, d in a] == [without_wall_clock(d) for _, d in b], topic
        else:
            for i, (x, y) in enumerate(zip(a, b, strict=True)):
                assert x == y, f"{topic}: message {i} differs (log times {x[0]}, {y[0]})"


@pytest.mark.slow
def test_nodes_whose_graph_never_comes_say_what_their_first_step_lacks(tmp_path):
    """Alone on their domain (no sim, no scenario), the guidance and LQTI nodes never get a step, and every 5 s of
    waiting each logs what it lacks and which of its subscriptions have publishers: a stalled start names the
    node and its missing input."""
    logs = {name: tmp_path / f"{name}.log" for name in ("guidance_node", "lqti_node")}
    with DomainLease() as domain_id, contextlib.ExitStack() as stack:
        procs = [subprocess.Popen([sys.executable, "-m", f"acls_control.nodes.{name}"],
                                  stdout=stack.enter_context(log.open("w")), stderr=subprocess.STDOUT,
                                  env={**os.environ, "ROS_DOMAIN_ID": str(domain_id)})
                 for name, log in logs.items()]
        try:
            wait_until(lambda: all("waiting 10 s for a first step" in log.read_text() for log in logs.values()),
                       40.0, lambda: f"no second note: {[log.read_text() for log in logs.values()]}")
        finally:
            for proc in procs:
                proc.send_signal(signal.SIGINT)
            for proc in procs:
                proc.wait(timeout=30)
    for name, log in logs.items():
        notes = [line for line in log.read_text().splitlines() if "for a first step" in line]
        assert [re.search(r"waiting (\d+) s", line).group(1) for line in notes][:2] == ["5", "10"], notes
        assert all(f"[{name}]" in line and "scenario not received; no step's input received; publishers "
                   "matched: " in line and "/acls/uav_state 0" in line and "/acls/scenario 0" in line
                   for line in notes), notes


def test_a_sim_whose_graph_never_comes_says_what_it_waits_for(tmp_path):
    """Alone on its domain (no supervisor, nobody reading its state) the sim never starts, and every 5 s of
    waiting it logs which of its start conditions is missing: a graph that never starts names why."""
    log = tmp_path / "sim.log"
    with DomainLease() as domain_id, log.open("w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "acls_sim.nodes.sim_node"], stdout=out,
                                stderr=subprocess.STDOUT, env={**os.environ, "ROS_DOMAIN_ID": str(domain_id)})
        try:
            wait_until(lambda: "waiting 10 s to start" in log.read_text(), 40.0,
                       lambda: f"no second waiting note from the sim: {log.read_text()}")
        finally:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)
    notes = [line for line in log.read_text().splitlines() if "to start:" in line]
    assert [re.search(r"waiting (\d+) s", line).group(1) for line in notes][:2] == ["5", "10"], notes
    assert all("[sim_node]" in line and "command publishers 0 of 1, supervisor liveliness not matched, "
               "UAV-state subscribers 0 of 1" in line for line in notes), notes
