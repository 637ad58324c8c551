"""Review tools on real recorded runs: replay (real rclpy graphs, private contexts and domains), report, recover.

Two landings are flown once (single process, recorded). The replay is checked by recording it
again with the RecorderNode and by flying a fresh MpcNode on the replayed states; the report by
its table and figures; truncated and foreign files through the three command lines.

Deliberate differences between a run and the recording of its replay: none. The original
recorder drops the controllers' answers after the touchdown step at finish (its `dropped`
counts); the replay republishes what was kept, TouchdownResult included, so the second
recorder applies the same end-of-run filter to messages it no longer has and drops nothing:
both files hold the same messages with the same log times, the same metadata records.
"""
from __future__ import annotations

import contextlib
import dataclasses
import html.parser
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from acls_control import report
from acls_control.launcher import run_landing
from acls_control.nodes.mpc_node import MpcNode
from acls_msgs.msg import ControlCommand, UavState
from acls_sim.nodes import graph
from acls_sim.nodes.recorder_node import CONTROLLER_TOPICS, RecorderNode
from acls_sim.nodes.replay_node import ReplayNode, read_raw
from acls_graph.recording import RunFileError, read_run, recover

# 6 ids per pid (200..223, below Fast DDS's limit of 232); test_recorder uses 20.., test_graph 100..,
# test_nodes 120..215 (sequential pytest runs share nothing; only concurrent runs could collide)
DOMAIN_FIRST = 200 + (os.getpid() % 4) * 6
DOMAIN = {"land_mpc": 0, "land_lqti": 1, "rerecord": 2, "mpc_same": 3, "mpc_other": 4, "replay_misc": 5}
TIMEOUT = 15.0          # s, bound on every wait
SIM_TIME = Parameter("use_sim_time", value=True)


def domain(name: str) -> int:
    value = DOMAIN_FIRST + DOMAIN[name]
    assert 200 <= value < 232
    return value


# --------------------------------------------------------------------------------------------- helpers

@contextlib.contextmanager
def ros_graph(name: str):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain(name))
    executor = SingleThreadedExecutor(context=ctx)
    env = SimpleNamespace(ctx=ctx, executor=executor, nodes=[])

    def add(node):
        env.nodes.append(node)
        executor.add_node(node)
        return node

    env.add = add
    try:
        yield env
    finally:
        for node in reversed(env.nodes):
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        ctx.try_shutdown()


def spin_until(executor, condition, what: str, timeout: float = TIMEOUT) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        executor.spin_once(timeout_sec=0.05)


def replay_node(env, path, **params) -> ReplayNode:
    values = {"input": str(path), "rate": 0.0, "min_subscribers": 1, **params}
    return env.add(ReplayNode(context=env.ctx, parameter_overrides=[Parameter(k, value=v)
                                                                     for k, v in values.items()]))


def plain(value):
    """A decoded (rosbags) message as plain Python values, comparable with == (NaN equal to NaN)."""
    if isinstance(value, float) and value != value:
        return "NaN"
    if dataclasses.is_dataclass(value):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def decoded(run, topic):
    return [(t, plain(m)) for t, m in run.messages[topic]]


# --------------------------------------------------------------------------------------------- runs

@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The paper scenario flown with LQTI+MPC and LQTI only, recorded (one process each)."""
    out = {}
    for kind, name in (("lqti+mpc", "land_mpc"), ("lqti", "land_lqti")):
        run = run_landing("paper", kind, single_process=True, runs_dir=tmp_path_factory.mktemp("runs"),
                          timeout=120, domain_id=domain(name))
        assert run.result["outcome"] == "touchdown" and run.mcap.is_file()
        out[kind] = run
    return out


@pytest.fixture(scope="module")
def mpc_run(runs):
    """The LQTI+MPC run read back (read once: decoding a run takes a few tenths of a second)."""
    return read_run(runs["lqti+mpc"].mcap)


@pytest.fixture(scope="module")
def truncated(runs, mpc_run, tmp_path_factory):
    """The LQTI+MPC run's file cut to 60 % of its bytes (as if the recorder had been killed)."""
    data = runs["lqti+mpc"].mcap.read_bytes()
    path = tmp_path_factory.mktemp("cut") / "cut.mcap"
    path.write_bytes(data[: int(len(data) * 0.6)])
    run = read_run(path)
    assert not run.complete and run.problem
    assert 0 < len(run.messages[graph.UAV_STATE.name]) < len(mpc_run.messages[graph.UAV_STATE.name])
    return path


@pytest.fixture(scope="module")
def foreign(tmp_path_factory):
    """A text file, and an MCAP file (ros2 profile) without our channels, written with the plain mcap Writer."""
    from mcap.writer import Writer
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from acls_graph.recording import schema_text

    folder = tmp_path_factory.mktemp("foreign")
    text = folder / "notes.mcap"
    text.write_text("not a recording\n")
    other = folder / "chatter.mcap"
    with open(other, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="someone else")
        schema = writer.register_schema("std_msgs/msg/String", "ros2msg", schema_text("std_msgs/msg/String").encode())
        channel = writer.register_channel("/chatter", "cdr", schema, metadata={"offered_qos_profiles": ""})
        for k in range(3):
            writer.add_message(channel, log_time=k, data=serialize_message(String(data=f"hi {k}")), publish_time=k)
        writer.finish()
    return {"text": text, "other": other}


# --------------------------------------------------------------------------------------------- replay

def test_replay_recorded_again_gives_the_same_run(runs, mpc_run, tmp_path):
    source = runs["lqti+mpc"].mcap
    target = tmp_path / "replayed.mcap"
    want = {topic: len(msgs) for topic, msgs in mpc_run.messages.items() if msgs}
    with ros_graph("rerecord") as env:
        recorder = env.add(RecorderNode(context=env.ctx, parameter_overrides=[
            Parameter("output", value=str(target)), SIM_TIME]))
        replay = replay_node(env, source)
        assert replay.complete and replay.total == sum(want.values())
        spin_until(env.executor, replay.finished.done, "the replay")
        assert replay.finished.result() == replay.total
        spin_until(env.executor, lambda: {t: n for t, n in recorder.counts.items() if n} == want,
                   f"every replayed message at the recorder {want}")
        assert recorder.completed.done() and recorder.completed.result() is True
        recorder.finish()
    assert sum(recorder.writer.dropped.values()) == 0          # nothing after the touchdown step left to drop

    a, b = mpc_run, read_run(target)
    assert a.complete and b.complete
    assert set(a.channels) == set(b.channels) == {t.name for t in graph.RUN_TOPICS}
    for topic in a.channels:
        assert a.channels[topic] == b.channels[topic], topic           # type and offered QoS
        assert [t for t, _ in a.messages[topic]] == [t for t, _ in b.messages[topic]], topic   # log times
        assert decoded(a, topic) == decoded(b, topic), topic           # payloads, stamps included
    assert a.metadata == b.metadata                                     # scenario, parameters:*, run
    raw_a, raw_b = read_raw(source)[0], read_raw(target)[0]
    assert raw_a == raw_b                                               # the very CDR bytes, in file order
    # the original run had controller answers after the touchdown step that its recorder dropped
    result = a.messages[graph.TOUCHDOWN.name][0][1]
    for topic in CONTROLLER_TOPICS:
        assert all(m.step <= result.step for _, m in b.messages[topic])


def fly_mpc_on_replay(name: str, source: Path, run, weights: dict) -> list[ControlCommand]:
    """A fresh MpcNode (the run's recorded parameters, then `weights`) fed the replayed scenario, states and
    guidance; its commands."""
    recorded_params = yaml.safe_load(run.metadata["parameters:/mpc_node"]["yaml"])["parameters"]
    params = {**recorded_params, **weights}
    expected = len(run.messages[graph.MPC_COMMAND.name])
    with ros_graph(name) as env:
        commands: list[ControlCommand] = []
        listener = env.add(Node("listener", context=env.ctx))
        listener.create_subscription(ControlCommand, graph.MPC_COMMAND.name, commands.append, graph.MPC_COMMAND.qos)
        env.add(MpcNode(context=env.ctx, parameter_overrides=[SIM_TIME] + [Parameter(k, value=v)
                                                                           for k, v in params.items()]))
        replay = replay_node(env, source, topics=[graph.SCENARIO.name, graph.UAV_STATE.name,
                                                  graph.DECK_STATE.name, graph.GUIDANCE.name])
        assert set(replay.publishers_by_topic) == {graph.SCENARIO.name, graph.UAV_STATE.name, graph.DECK_STATE.name,
                                                   graph.GUIDANCE.name, graph.CLOCK_TOPIC.name}
        spin_until(env.executor, replay.finished.done, "the replay")
        spin_until(env.executor, lambda: len(commands) >= expected, f"{expected} MPC commands")
        return commands


def test_replay_into_a_fresh_mpc_node(runs, mpc_run):
    source = runs["lqti+mpc"].mcap
    recorded = [m for _, m in mpc_run.messages[graph.MPC_COMMAND.name]]
    assert len(recorded) > 100
    same = fly_mpc_on_replay("mpc_same", source, mpc_run, {})
    assert [c.step for c in same] == [m.step for m in recorded]
    assert [(c.throttle, c.elevator) for c in same] == [(m.throttle, m.elevator) for m in recorded]

    other = fly_mpc_on_replay("mpc_other", source, mpc_run, {"elevator_increment_weight": 100.0})
    assert [c.step for c in other] == [m.step for m in recorded]
    differences = [abs(c.elevator - m.elevator) for c, m in zip(other, recorded)]
    print(f"elevator differs by > 1e-3 rad in {sum(d > 1e-3 for d in differences)} of {len(recorded)} steps, "
          f"by up to {max(differences):.4f} rad")
    assert max(differences) > 0.01
    assert sum(d > 1e-3 for d in differences) > len(recorded) // 4      # saturated steps stay at the limit


def test_replay_window_at_a_rate(runs):
    """rate 4, sim time 20..21 s: about 0.25 s of wall time; the scenario recorded at 0 s still comes first."""
    source = runs["lqti+mpc"].mcap
    with ros_graph("replay_misc") as env:
        got: dict[str, list] = {graph.SCENARIO.name: [], graph.UAV_STATE.name: []}
        listener = env.add(Node("listener", context=env.ctx))
        from std_msgs.msg import String
        listener.create_subscription(String, graph.SCENARIO.name, lambda m: got[graph.SCENARIO.name].append(
            (time.monotonic(), m)), graph.SCENARIO.qos)
        listener.create_subscription(UavState, graph.UAV_STATE.name, lambda m: got[graph.UAV_STATE.name].append(
            (time.monotonic(), m)), graph.UAV_STATE.qos)
        replay = replay_node(env, source, rate=4.0, start_time=20.0, end_time=21.0, clock=False,
                             topics=[graph.SCENARIO.name, graph.UAV_STATE.name])
        spin_until(env.executor, replay.finished.done, "the replay")
        spin_until(env.executor, lambda: len(got[graph.UAV_STATE.name]) == 51, "51 states")
    states = [m for _, m in got[graph.UAV_STATE.name]]
    assert [m.step for m in states] == list(range(1000, 1051))
    assert len(got[graph.SCENARIO.name]) == 1 and got[graph.SCENARIO.name][0][0] <= got[graph.UAV_STATE.name][0][0]
    wall = got[graph.UAV_STATE.name][-1][0] - got[graph.UAV_STATE.name][0][0]
    assert 0.2 < wall < 1.5, wall


def test_replay_of_a_truncated_file_publishes_what_is_readable(truncated):
    readable = [m for _, m in read_run(truncated).messages[graph.UAV_STATE.name]]
    with ros_graph("replay_misc") as env:
        states: list[UavState] = []
        listener = env.add(Node("listener", context=env.ctx))
        listener.create_subscription(UavState, graph.UAV_STATE.name, states.append, graph.UAV_STATE.qos)
        replay = replay_node(env, truncated, topics=[graph.UAV_STATE.name], clock=False)
        assert not replay.complete and replay.total == len(readable)
        spin_until(env.executor, replay.finished.done, "the replay")
        spin_until(env.executor, lambda: len(states) == len(readable), f"{len(readable)} states")
    assert [m.step for m in states] == [m.step for m in readable]
    assert [m.altitude for m in states] == [m.altitude for m in readable]


# --------------------------------------------------------------------------------------------- report

class _TableParser(html.parser.HTMLParser):
    """{data-key: [cell text per run]} of the touchdown table."""

    def __init__(self):
        super().__init__()
        self.cells: dict[str, list[str]] = {}
        self._key = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "td" and "data-key" in attrs:
            self._key = attrs["data-key"]
            self.cells.setdefault(self._key, []).append("")

    def handle_endtag(self, tag):
        if tag == "td":
            self._key = None

    def handle_data(self, data):
        if self._key is not None:
            self.cells[self._key][-1] += data


def check_figures(folder: Path, names) -> None:
    from matplotlib.image import imread
    assert names
    for name in names:
        path = folder / name
        assert path.is_file() and path.stat().st_size > 10_000, name
        pixels = imread(path)
        assert pixels.std() > 0.01, f"{name} is one colour"


def test_report_of_two_runs_carries_the_touchdown_errors(runs, capsys):
    """The CLI on both runs (LQTI only first): default folder beside the first file, table on stdout."""
    paths = [runs["lqti"].mcap, runs["lqti+mpc"].mcap]
    start = time.perf_counter()
    assert report.main([str(p) for p in paths]) == 0
    seconds = time.perf_counter() - start
    out = capsys.readouterr().out
    print(f"report of two runs: {seconds:.2f} s")
    assert seconds < 15.0
    index = paths[0].parent / "report" / "index.html"
    assert index.is_file() and f"report: {index}" in out
    page = index.read_text()
    assert "INCOMPLETE" not in page and "INCOMPLETE" not in out
    assert "<script" not in page.lower() and "http" not in page       # offline: nothing fetched
    parser = _TableParser()
    parser.feed(page)
    rows = json.loads((index.parent / "touchdown.json").read_text())
    header = next(line for line in out.splitlines() if "LQTI only" in line)
    assert header.index("LQTI only") < header.index("LQTI+MPC")        # side by side, in the given order
    for column, kind in enumerate(("lqti", "lqti+mpc")):
        result = runs[kind].result
        assert f"{result['vertical_error']:+.4f}" in next(line for line in out.splitlines()
                                                          if line.startswith("vertical error"))
        assert parser.cells["controller"][column] == kind
        assert parser.cells["vertical_error"][column] == f"{result['vertical_error']:+.4f}"
        assert parser.cells["horizontal_error"][column] == f"{result['horizontal_error']:.4f}"
        assert parser.cells["sink_rate_relative"][column] == f"{result['sink_rate_relative']:.3f}"
        assert parser.cells["time"][column] == f"{result['time']:.3f}"
        assert parser.cells["mode_switch_time"][column] == f"{result['mode_switch_time']:.2f}"
        for key in ("vertical_error", "horizontal_error", "sink_rate_relative", "time", "x", "mode_switch_time"):
            assert rows[column][key] == result[key], key          # exactly the number run_landing returned
    assert rows[0]["mpc_steps"] == 0 and rows[1]["mpc_steps"] > 100
    images = [line.split('src="', 1)[1].split('"', 1)[0] for line in page.splitlines() if "<img " in line]
    assert {"fig5_trajectories.png", "fig6_final_phase.png", "fig7_glide_slope.png", "fig8_inputs.png",
            "fig9_states.png", "mpc_solver.png", "mpc_prediction_2.png"} <= set(images)
    assert all("/" not in name for name in images)                 # relative, inside the folder
    check_figures(index.parent, images)


def test_report_of_a_truncated_file_says_incomplete(truncated, tmp_path, capsys):
    assert report.main([str(truncated), "--out", str(tmp_path / "cut")]) == 0
    out = capsys.readouterr().out
    assert "INCOMPLETE RUN" in out
    index = tmp_path / "cut" / "index.html"
    page = index.read_text()
    assert "INCOMPLETE RUN" in page
    images = [line.split('src="', 1)[1].split('"', 1)[0] for line in page.splitlines() if "<img " in line]
    assert "fig5_trajectories.png" in images
    check_figures(index.parent, images)
    rows = json.loads((index.parent / "touchdown.json").read_text())
    assert rows[0]["complete"] is False and rows[0]["vertical_error"] is None    # the result was not recorded


# --------------------------------------------------------------------------------------------- recover

def test_recover_writes_a_complete_file_with_the_early_messages(truncated, tmp_path):
    fixed = tmp_path / "fixed.mcap"
    written = recover(truncated, fixed)
    broken, repaired = read_run(truncated), read_run(fixed)
    assert repaired.complete and repaired.problem == ""
    assert written == sum(len(m) for m in broken.messages.values()) > 1000
    assert set(repaired.channels) == set(broken.channels)
    for topic in broken.channels:
        assert repaired.channels[topic] == broken.channels[topic]
        assert decoded(repaired, topic) == decoded(broken, topic), topic
    assert read_raw(fixed)[0] == read_raw(truncated)[0]
    assert repaired.metadata["recovered"]["source_complete"] == "false"
    assert repaired.metadata["recovered"]["messages"] == str(written)
    # the launcher's entry point on the recovered file: complete now, its source named
    index = report.write_report([fixed], tmp_path / "report")
    assert index == tmp_path / "report" / "index.html"
    assert "INCOMPLETE RUN" not in index.read_text() and "recovered from" in index.read_text()


def test_recover_cli_prints_what_it_recovered(truncated, tmp_path):
    out = tmp_path / "out.mcap"
    proc = subprocess.run([sys.executable, "-m", "acls_sim.recover", str(truncated), "-o", str(out)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "INCOMPLETE" in proc.stdout and "recovered" in proc.stdout and graph.UAV_STATE.name in proc.stdout
    assert read_run(out).complete


# --------------------------------------------------------------------------------------------- foreign files

def test_foreign_files_are_refused_clearly_by_every_tool(foreign, tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain("replay_misc")))
    commands = {}
    for kind, path in foreign.items():
        commands[("report", kind)] = [sys.executable, "-m", "acls_control.report", str(path),
                                      "--out", str(tmp_path / f"report-{kind}")]
        commands[("replay", kind)] = [sys.executable, "-m", "acls_sim.replay", str(path), "--rate", "0"]
        commands[("recover", kind)] = [sys.executable, "-m", "acls_sim.recover", str(path),
                                       "-o", str(tmp_path / f"{kind}.mcap")]
    procs = {key: subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
             for key, cmd in commands.items()}
    for (tool, kind), proc in procs.items():
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 2, (tool, kind, out, err)
        assert "Traceback" not in err and "Traceback" not in out, (tool, kind, err)
        assert "error:" in err and str(foreign[kind]) in err, (tool, kind, err)
        expected = "not an MCAP file" if kind == "text" else "not an acls run recording"
        assert expected in err, (tool, kind, err)
    assert not (tmp_path / "other.mcap").exists() and not (tmp_path / "text.mcap").exists()
    for path in foreign.values():
        with pytest.raises(RunFileError):
            report.write_report([path], tmp_path / "direct")
        with pytest.raises(RunFileError):
            recover(path, tmp_path / "direct.mcap")
