"""Review tools on real recorded runs: replay (real rclpy graphs, harness: leased domains), report, recover.

Two landings are flown once (single process, recorded: each run directory holds run.mcap and
rosbag2's metadata.yaml). The replay is checked by recording it again with the RecorderNode and
by flying a fresh MpcNode on the replayed states; the report by its table and figures; truncated
and foreign files through the three command lines. The tools are handed run directories and
files alike; rosbags opens every directory written as a rosbag2 bag.

Deliberate differences between a run and the recording of its replay: none. The original
recorder drops the controllers' answers after the touchdown step at finish (its `dropped`
counts); the replay republishes what was kept, TouchdownResult included, so the second
recorder applies the same end-of-run filter to messages it no longer has and drops nothing:
both files hold the same messages with the same log times, the same metadata records.
"""
from __future__ import annotations

import dataclasses
import html.parser
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from acls_msgs.msg import ControlCommand, UavState
from mcap.reader import make_reader
from rclpy.parameter import Parameter
from rosbags.rosbag2 import Reader as BagReader
from std_msgs.msg import String

import acls_report as report
from acls_bringup.launcher import run_landing
from acls_control.nodes.mpc_node import MpcNode
from acls_graph import controllers, topics
from acls_graph.node.qos import subscription
from acls_graph.recording import (
    METADATA_FILE,
    RunFileError,
    read_bag_metadata,
    read_run,
    recover,
    scan,
)
from acls_graph.recording.recorder_node import RecorderNode
from acls_graph.recording.replay_node import ReplayNode
from harness import DomainLease, ros_graph

pytestmark = pytest.mark.ros

TIMEOUT = 15.0          # s, bound on every wait
SIM_TIME = Parameter("use_sim_time", value=True)
CONTROLLER_TOPICS = {t.name for t in topics.CONTROLLER_TOPICS}


# --------------------------------------------------------------------------------------------- helpers

def replay_node(g, path, **params) -> ReplayNode:
    values = {"input": str(path), "rate": 0.0, "min_subscribers": 1, **params}
    return g.add(ReplayNode(context=g.ctx, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()]))


def raw(path) -> list[tuple[str, int, bytes]]:
    """(topic, log time, CDR bytes) of every readable message, in file order (the one scan, undecoded)."""
    found = scan(path)
    return [(found.topic(m), m.log_time, bytes(m.data)) for m in found.messages]


def check_bag(run_dir: Path) -> None:
    """rosbags opens the directory as a rosbag2 bag; its counts and times equal the MCAP file's statistics."""
    mcap = run_dir / read_bag_metadata(run_dir)["relative_file_paths"][0]
    with open(mcap, "rb") as stream:
        summary = make_reader(stream).get_summary()
    stats = summary.statistics
    with BagReader(run_dir) as bag:
        assert {c.topic: c.msgcount for c in bag.connections} == {
            c.topic: stats.channel_message_counts.get(i, 0) for i, c in summary.channels.items()}
        assert (bag.message_count, bag.start_time) == (stats.message_count, stats.message_start_time)
        assert bag.duration == stats.message_end_time - stats.message_start_time + 1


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
    """The paper scenario flown with LQTI+MPC and LQTI only, recorded (one process each): run directories."""
    out = {}
    for kind in ("lqti+mpc", "lqti"):
        with DomainLease() as domain_id:
            run = run_landing("paper", kind, single_process=True, runs_dir=tmp_path_factory.mktemp("runs"),
                              timeout=120, domain_id=domain_id)
        assert run.result["outcome"] == "touchdown" and run.mcap.is_file()
        assert (run.mcap.parent / METADATA_FILE).is_file()
        out[kind] = run
    return out


@pytest.fixture(scope="module")
def mpc_run(runs):
    """The LQTI+MPC run read back (read once: decoding a run takes a few tenths of a second)."""
    return read_run(runs["lqti+mpc"].mcap)


@pytest.fixture(scope="module")
def truncated(runs, mpc_run, tmp_path_factory):
    """The LQTI+MPC run's file cut to 60 % of its bytes (as if the recorder had been killed: its directory holds
    run.mcap and no metadata.yaml)."""
    data = runs["lqti+mpc"].mcap.read_bytes()
    path = tmp_path_factory.mktemp("cut") / "run.mcap"
    path.write_bytes(data[: int(len(data) * 0.6)])
    run = read_run(path)
    assert not run.complete and run.problem
    assert 0 < len(run.messages[topics.UAV_STATE.name]) < len(mpc_run.messages[topics.UAV_STATE.name])
    return path


@pytest.fixture(scope="module")
def foreign(tmp_path_factory):
    """A text file, an MCAP file (ros2 profile) without our channels, written with the plain mcap Writer, and
    a directory that holds neither a bag nor an MCAP file."""
    from mcap.writer import Writer
    from rclpy.serialization import serialize_message

    from acls_graph.recording import schema_text

    folder = tmp_path_factory.mktemp("foreign")
    empty = folder / "empty"
    empty.mkdir()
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
    return {"text": text, "other": other, "directory": empty}


# --------------------------------------------------------------------------------------------- replay

def test_replay_recorded_again_gives_the_same_run(runs, mpc_run, tmp_path):
    """The run directory replayed into a recorder: the new bag holds the same messages, bytes and log times."""
    source = runs["lqti+mpc"].run_dir
    target = tmp_path / "replayed" / "run.mcap"
    want = {topic: len(msgs) for topic, msgs in mpc_run.messages.items() if msgs}
    with ros_graph() as g:
        recorder = g.add(RecorderNode(context=g.ctx, parameter_overrides=[
            Parameter("output", value=str(target)), SIM_TIME]))
        replay = replay_node(g, source)
        assert replay.complete and replay.total == sum(want.values())
        g.spin_until(replay.finished.done, TIMEOUT, "the replay")
        assert replay.finished.result() == replay.total
        g.spin_until(lambda: {t: n for t, n in recorder.counts.items() if n} == want, TIMEOUT,
                     f"every replayed message at the recorder {want}")
        assert recorder.completed.done() and recorder.completed.result() is True
        recorder.finish()
    assert sum(recorder.writer.dropped.values()) == 0          # nothing after the touchdown step left to drop

    a, b = mpc_run, read_run(target.parent)
    assert a.complete and b.complete
    assert set(a.channels) == set(b.channels) == {t.name for t in controllers.run_topics()}
    for topic in a.channels:
        assert a.channels[topic] == b.channels[topic], topic           # type and offered QoS
        assert [t for t, _ in a.messages[topic]] == [t for t, _ in b.messages[topic]], topic   # log times
        assert decoded(a, topic) == decoded(b, topic), topic           # payloads, stamps included
    # scenario, parameters:*, run; but for the graph each was recorded in (the replay's own domain, no run id)
    assert without_graph(a.metadata) == without_graph(b.metadata)
    assert b.metadata["run"]["run_id"] == "" and a.metadata["run"]["run_id"] == runs["lqti+mpc"].run_id
    assert raw(source) == raw(target)                                   # the very CDR bytes, in file order
    for run_dir in (source, target.parent):
        check_bag(run_dir)
    # the original run had controller answers after the touchdown step that its recorder dropped
    result = a.messages[topics.TOUCHDOWN.name][0][1]
    for topic in CONTROLLER_TOPICS:
        assert all(m.step <= result.step for _, m in b.messages[topic])


def without_graph(metadata: dict) -> dict:
    """A recording's metadata without what names the graph that recorded it (its DDS domain and run id)."""
    return {name: {k: v for k, v in record.items() if name != "run" or k not in ("domain_id", "run_id")}
            for name, record in metadata.items()}


def fly_mpc_on_replay(source: Path, run, weights: dict) -> list[ControlCommand]:
    """A fresh MpcNode (the run's recorded parameters, then `weights`) fed the replayed scenario, states and
    guidance; its commands."""
    recorded_params = yaml.safe_load(run.metadata["parameters:/mpc_node"]["yaml"])["parameters"]
    params = {**recorded_params, **weights}
    expected = len(run.messages[topics.MPC_COMMAND.name])
    replayed = (topics.SCENARIO, topics.UAV_STATE, topics.DECK_STATE, topics.GUIDANCE)
    with ros_graph() as g:
        commands: list[ControlCommand] = []
        subscription(g.node("listener"), topics.MPC_COMMAND, commands.append)
        g.add(MpcNode(context=g.ctx, parameter_overrides=[SIM_TIME] + [Parameter(k, value=v)
                                                                       for k, v in params.items()]))
        replay = replay_node(g, source, topics=[t.name for t in replayed])
        assert set(replay.publishers_by_topic) == {t.name for t in (*replayed, topics.CLOCK)}
        g.spin_until(replay.finished.done, TIMEOUT, "the replay")
        g.spin_until(lambda: len(commands) >= expected, TIMEOUT, f"{expected} MPC commands")
        return commands


def test_replay_into_a_fresh_mpc_node(runs, mpc_run):
    source = runs["lqti+mpc"].mcap
    recorded = [m for _, m in mpc_run.messages[topics.MPC_COMMAND.name]]
    assert len(recorded) > 100
    same = fly_mpc_on_replay(source, mpc_run, {})
    assert [c.step for c in same] == [m.step for m in recorded]
    assert [(c.throttle, c.elevator) for c in same] == [(m.throttle, m.elevator) for m in recorded]

    other = fly_mpc_on_replay(source, mpc_run, {"elevator_increment_weight": 100.0})
    assert [c.step for c in other] == [m.step for m in recorded]
    differences = [abs(c.elevator - m.elevator) for c, m in zip(other, recorded, strict=True)]
    print(f"elevator differs by > 1e-3 rad in {sum(d > 1e-3 for d in differences)} of {len(recorded)} steps, "
          f"by up to {max(differences):.4f} rad")
    assert max(differences) > 0.01
    assert sum(d > 1e-3 for d in differences) > len(recorded) // 4      # saturated steps stay at the limit


def test_replay_window_at_a_rate(runs):
    """rate 4, sim time 20..21 s: about 0.25 s of wall time; the scenario recorded at 0 s still comes first."""
    source = runs["lqti+mpc"].mcap
    with ros_graph() as g:
        got: dict[str, list] = {topics.SCENARIO.name: [], topics.UAV_STATE.name: []}
        listener = g.node("listener")
        for topic in (topics.SCENARIO, topics.UAV_STATE):
            subscription(listener, topic, lambda m, name=topic.name: got[name].append((time.monotonic(), m)))
        replay = replay_node(g, source, rate=4.0, start_time=20.0, end_time=21.0, clock=False,
                             topics=[topics.SCENARIO.name, topics.UAV_STATE.name])
        g.spin_until(replay.finished.done, TIMEOUT, "the replay")
        g.spin_until(lambda: len(got[topics.UAV_STATE.name]) == 51, TIMEOUT, "51 states")
    states = [m for _, m in got[topics.UAV_STATE.name]]
    assert [m.step for m in states] == list(range(1000, 1051))
    assert len(got[topics.SCENARIO.name]) == 1
    assert got[topics.SCENARIO.name][0][0] <= got[topics.UAV_STATE.name][0][0]
    wall = got[topics.UAV_STATE.name][-1][0] - got[topics.UAV_STATE.name][0][0]
    assert 0.2 < wall < 1.5, wall


def test_replay_of_a_truncated_run_publishes_what_is_readable(truncated):
    """A killed recorder's directory (no metadata.yaml): its one .mcap file, as far as readable."""
    readable = [m for _, m in read_run(truncated).messages[topics.UAV_STATE.name]]
    with ros_graph() as g:
        states: list[UavState] = []
        subscription(g.node("listener"), topics.UAV_STATE, states.append)
        replay = replay_node(g, truncated.parent, topics=[topics.UAV_STATE.name], clock=False)
        assert not replay.complete and replay.total == len(readable)
        g.spin_until(replay.finished.done, TIMEOUT, "the replay")
        g.spin_until(lambda: len(states) == len(readable), TIMEOUT, f"{len(readable)} states")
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


def test_report_of_a_truncated_run_says_incomplete(truncated, tmp_path, capsys):
    assert report.main([str(truncated.parent), "--out", str(tmp_path / "cut")]) == 0     # the run's directory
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
    assert raw(fixed) == raw(truncated)
    assert repaired.metadata["recovered"]["source_complete"] == "false"
    # its directory is a bag of the recovered file
    assert read_bag_metadata(tmp_path)["relative_file_paths"] == ["fixed.mcap"] and read_run(tmp_path).complete
    check_bag(tmp_path)
    assert repaired.metadata["recovered"]["messages"] == str(written)
    # the launcher's entry point on the recovered file: complete now, its source named
    index = report.write_report([fixed], tmp_path / "report")
    assert index == tmp_path / "report" / "index.html"
    assert "INCOMPLETE RUN" not in index.read_text() and "recovered from" in index.read_text()


def test_recover_cli_makes_a_killed_recorders_directory_a_bag(truncated, tmp_path):
    """Given the run directory, recover writes run.recovered.mcap and metadata.yaml naming it."""
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    shutil.copy(truncated, run_dir / "run.mcap")
    proc = subprocess.run([sys.executable, "-m", "acls_graph.recover", str(run_dir)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "INCOMPLETE" in proc.stdout and "recovered" in proc.stdout and topics.UAV_STATE.name in proc.stdout
    assert read_bag_metadata(run_dir)["relative_file_paths"] == ["run.recovered.mcap"]
    recovered = read_run(run_dir)
    assert recovered.complete and recovered.path == run_dir / "run.recovered.mcap"
    assert raw(run_dir) == raw(run_dir / "run.mcap")                   # the source is left as it was
    check_bag(run_dir)


# --------------------------------------------------------------------------------------------- foreign files

def test_foreign_files_are_refused_clearly_by_every_tool(foreign, tmp_path, domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    commands = {}
    for kind, path in foreign.items():
        commands[("report", kind)] = [sys.executable, "-m", "acls_report", str(path),
                                      "--out", str(tmp_path / f"report-{kind}")]
        commands[("replay", kind)] = [sys.executable, "-m", "acls_graph.replay", str(path), "--rate", "0"]
        commands[("recover", kind)] = [sys.executable, "-m", "acls_graph.recover", str(path),
                                       "-o", str(tmp_path / f"{kind}.mcap")]
    procs = {key: subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
             for key, cmd in commands.items()}
    for (tool, kind), proc in procs.items():
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 2, (tool, kind, out, err)
        assert "Traceback" not in err and "Traceback" not in out, (tool, kind, err)
        assert "error:" in err and str(foreign[kind]) in err, (tool, kind, err)
        expected = {"text": "not an MCAP file", "other": "not an acls run recording",
                    "directory": "no .mcap file"}[kind]
        assert expected in err, (tool, kind, err)
    assert not any((tmp_path / f"{kind}.mcap").exists() for kind in foreign)
    for path in foreign.values():
        with pytest.raises(RunFileError):
            report.write_report([path], tmp_path / "direct")
        with pytest.raises(RunFileError):
            recover(path, tmp_path / "direct.mcap")
