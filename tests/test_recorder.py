"""The MCAP run recorder: real rclpy graphs (private contexts and domains), files read back by rosbags and mcap."""
from __future__ import annotations

import contextlib
import functools
import itertools
import os
import random
import signal
import subprocess
import time
from pathlib import Path
from types import SimpleNamespace

import pytest
import rclpy
import yaml
from builtin_interfaces.msg import Time
from mcap.reader import SeekingReader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosHistory, QosReliability
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from acls_msgs.msg import (ControlCommand, DeckState, GlideSlopeGuidance, MpcDiagnostics, SupervisorStatus,
                           TouchdownResult, UavState)
from acls_sim.nodes import graph
from acls_sim.nodes.recorder_node import CONTROLLER_TOPICS, RecorderNode, offered_qos_profiles, run_topic_specs
from acls_graph.recording import RunFileError, RunWriter, read_run, schema_text, stamp_ns

ROOT = Path(__file__).resolve().parent.parent
RECORDER_EXE = ROOT / "ros2_ws" / "install" / "acls_sim" / "lib" / "acls_sim" / "recorder"
STEP_NS = 20_000_000
STEPS = 7                 # states 0..6
END_STEP = 4              # the touchdown result's step: controller answers to 5 and 6 are dropped
SCENARIO_YAML = yaml.safe_dump({"simulation": {"time_step": 0.02, "max_time": 120.0, "seed": 0},
                                "controller": {"kind": "lqti+mpc"}}, sort_keys=True)
PARAMS = {"/sim": {"rate": 50.0}, "/supervisor": {"switch": 6.0}}
DOMAIN_FIRST = 20 + (os.getpid() % 25) * 8       # 8 ids per pid, all below Fast DDS's limit of 232
DOMAIN_IDS = itertools.count(DOMAIN_FIRST)
DOMAIN_END = DOMAIN_FIRST + 8


def stamp(step: int, extra_ns: int = 0) -> Time:
    ns = step * STEP_NS + extra_ns
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def run_messages() -> list[tuple[str, object]]:
    """One short run's messages, grouped by step (each step in publication order)."""
    msgs: list[tuple[str, object]] = [
        (graph.SCENARIO.name, String(data=SCENARIO_YAML)),
        *((graph.PARAMETERS.name, String(data=yaml.safe_dump({"node": n, "parameters": p}, sort_keys=True)))
          for n, p in PARAMS.items()),
    ]
    for k in range(STEPS):
        t = stamp(k)
        msgs.append((graph.CLOCK_TOPIC.name, Clock(clock=t)))
        uav = UavState(step=k, x=1000.0 - 60.0 * k, altitude=50.0 - 0.5 * k, speed=60.0, throttle=0.8)
        uav.header.stamp, uav.header.frame_id = t, "world"
        deck = DeckState(step=k, x=-10.0 * k, heave=0.1 * k, ship_speed=10.0)
        deck.header.stamp, deck.header.frame_id = t, "world"
        guidance = GlideSlopeGuidance(step=k, deviation=0.01 * k, range=1000.0 - 50.0 * k)
        guidance.header.stamp = t
        lqti = ControlCommand(step=k, state_stamp=t, throttle=0.8, elevator=-0.01 * k, controller="lqti")
        lqti.header.stamp = t
        mpc = ControlCommand(step=k, state_stamp=t, throttle=0.75, elevator=-0.02 * k, controller="mpc")
        mpc.header.stamp = t
        diag = MpcDiagnostics(step=k, solver_status=1, solver_status_text="solved", solved=True,
                              prediction_time=[0.0, 0.2, 0.4], planned_throttle=[0.7, 0.71, 0.72])
        diag.header.stamp = t
        command = ControlCommand(step=k, state_stamp=t, throttle=0.75, elevator=-0.02 * k, controller="mpc")
        command.header.stamp = t
        status = SupervisorStatus(step=k, mode=SupervisorStatus.MODE_FINAL, mode_name="final",
                                  active_controller="mpc")
        status.header.stamp = t
        msgs += [(graph.UAV_STATE.name, uav), (graph.DECK_STATE.name, deck), (graph.GUIDANCE.name, guidance),
                 (graph.LQTI_COMMAND.name, lqti), (graph.MPC_COMMAND.name, mpc),
                 (graph.MPC_DIAGNOSTICS.name, diag), (graph.COMMAND.name, command),
                 (graph.SUPERVISOR_STATUS.name, status)]
        if k == END_STEP + 1:
            result = TouchdownResult(outcome=TouchdownResult.OUTCOME_TOUCHDOWN, outcome_name="touchdown",
                                     reason="reached the deck", controller="lqti+mpc", time=0.09,
                                     step=END_STEP, vertical_error=0.05, sink_rate_relative=1.5)
            result.header.stamp = stamp(END_STEP, 10_000_000)
            msgs.append((graph.TOUCHDOWN.name, result))
    return msgs


def expected_counts(msgs) -> dict[str, int]:
    counts = {t.name: 0 for t in graph.RUN_TOPICS}
    for topic, _ in msgs:
        counts[topic] += 1
    return counts


def kept(topic: str, msg) -> bool:
    return topic not in CONTROLLER_TOPICS or msg.step <= END_STEP


def spin_until(executor, condition, timeout=10.0, what="condition"):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        executor.spin_once(timeout_sec=0.02)


@contextlib.contextmanager
def ros_graph():
    """A private rclpy context on its own domain, with a single-threaded executor; shut down after."""
    domain_id = next(DOMAIN_IDS)
    assert domain_id < DOMAIN_END, "more ROS tests than reserved domain ids"
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    executor = SingleThreadedExecutor(context=ctx)
    env = SimpleNamespace(ctx=ctx, executor=executor, domain_id=domain_id, nodes=[])
    try:
        yield env
    finally:
        for node in env.nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        ctx.try_shutdown()


@pytest.fixture
def ros():
    with ros_graph() as env:
        yield env


def publisher_node(env, name="feeder"):
    node = Node(name, context=env.ctx)
    env.nodes.append(node)
    env.executor.add_node(node)
    pubs = {t.name: node.create_publisher(t.msg_type, t.name, t.qos) for t in graph.RUN_TOPICS}
    return node, pubs


# --------------------------------------------------------------------------------------------- in process

@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A recorder in its own graph, fed one short run; finished (shared by the tests reading it)."""
    path = tmp_path_factory.mktemp("recorded") / "out" / "run.mcap"
    with ros_graph() as ros:
        recorder = RecorderNode(context=ros.ctx, parameter_overrides=[
            Parameter("output", value=str(path)), Parameter("use_sim_time", value=True)])
        ros.nodes.append(recorder)
        ros.executor.add_node(recorder)
        _, pubs = publisher_node(ros)
        spin_until(ros.executor, lambda: all(p.get_subscription_count() > 0 for p in pubs.values()),
                   what="the recorder's subscriptions")
        msgs = run_messages()
        for topic, msg in msgs:
            pubs[topic].publish(msg)
        want = expected_counts(msgs)
        spin_until(ros.executor, lambda: recorder.counts == want, what=f"all messages at the recorder {want}")
        assert recorder.completed.done() and recorder.completed.result() is True
        recorder.finish()
        recorder.finish()                       # idempotent
        yield SimpleNamespace(path=path, msgs=msgs, recorder=recorder)


def test_recorder_counts_and_end_of_run(recorded):
    counts = recorded.recorder.counts
    expected = {topic: sum(1 for t, m in recorded.msgs if t == topic and kept(t, m)) for topic in counts}
    assert counts == expected
    for topic in CONTROLLER_TOPICS:
        assert counts[topic] == END_STEP + 1
    assert counts[graph.UAV_STATE.name] == STEPS


def test_rosbags_reads_every_topic_with_types_and_qos(recorded):
    with AnyReader([recorded.path]) as reader:        # registers the types from the connections' msgdef
        by_topic = {c.topic: c for c in reader.connections}
        assert set(by_topic) == {t.name for t in graph.RUN_TOPICS}
        for topic in graph.RUN_TOPICS:
            connection = by_topic[topic.name]
            assert connection.msgtype == topic.type_name
            (qos,) = connection.ext.offered_qos_profiles
            assert qos.reliability == QosReliability.RELIABLE
            assert qos.history == QosHistory.KEEP_LAST and qos.depth == topic.qos.depth
            assert qos.durability == (QosDurability.VOLATILE if topic is graph.CLOCK_TOPIC
                                      else QosDurability.TRANSIENT_LOCAL)
        decoded: dict[str, list] = {}
        for connection, timestamp, raw in reader.messages():
            decoded.setdefault(connection.topic, []).append((timestamp, reader.deserialize(raw, connection.msgtype)))
    assert set(decoded) == {t.name for t in graph.RUN_TOPICS}
    states = decoded[graph.UAV_STATE.name]
    assert [m.step for _, m in states] == list(range(STEPS))
    for timestamp, m in states:
        assert timestamp == m.step * STEP_NS == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        assert m.x == pytest.approx(1000.0 - 60.0 * m.step) and m.header.frame_id == "world"
    (result_time, result), = decoded[graph.TOUCHDOWN.name]
    assert (result.step, result.outcome_name, result.vertical_error) == (END_STEP, "touchdown", 0.05)
    assert result_time == END_STEP * STEP_NS + 10_000_000
    diag = decoded[graph.MPC_DIAGNOSTICS.name][-1][1]
    assert list(diag.planned_throttle) == [0.7, 0.71, 0.72] and diag.solver_status_text == "solved"
    for topic in CONTROLLER_TOPICS:
        assert [m.step for _, m in decoded[topic]] == list(range(END_STEP + 1))
    assert [m.step for _, m in decoded[graph.SUPERVISOR_STATUS.name]] == list(range(STEPS))   # not filtered
    clock = [t for t, _ in decoded[graph.CLOCK_TOPIC.name]]
    assert clock == [k * STEP_NS for k in range(STEPS)]


def test_mcap_schemas_metadata_and_log_times(recorded):
    with open(recorded.path, "rb") as stream:
        reader = SeekingReader(stream, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        uav = schemas["acls_msgs/msg/UavState"]
        assert uav.encoding == "ros2msg"
        text = uav.data.decode()
        assert text.startswith(schema_text("acls_msgs/msg/UavState")[:40])
        assert f"\n{'=' * 80}\nMSG: std_msgs/Header\n" in text
        assert f"\n{'=' * 80}\nMSG: builtin_interfaces/Time\n" in text
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert all("offered_qos_profiles" in c.metadata for c in summary.channels.values())
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        assert metadata["scenario"] == {"yaml": SCENARIO_YAML}
        for node, params in PARAMS.items():
            assert yaml.safe_load(metadata[f"parameters:{node}"]["yaml"]) == {"node": node, "parameters": params}
        run = metadata["run"]
        assert (run["recorder"], run["profile"], run["end_step"], run["outcome"]) == ("acls", "ros2", "4",
                                                                                     "touchdown")
        seen = []
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert message.publish_time == message.log_time
            stamped = getattr(decoded, "header", None)
            t = stamped.stamp if stamped is not None else getattr(decoded, "clock", None)
            if t is not None:                        # stampless String topics: sim time of the last /clock
                assert message.log_time == t.sec * 10**9 + t.nanosec, channel.topic
            if channel.topic in CONTROLLER_TOPICS:
                assert decoded.step <= END_STEP
            seen.append((message.log_time, channel.topic))
    assert seen == sorted(seen, key=lambda x: x[0])
    run = read_run(recorded.path)
    assert run.complete and run.problem == ""
    assert run.metadata["scenario"]["yaml"] == SCENARIO_YAML
    assert [m.step for _, m in run.messages[graph.UAV_STATE.name]] == list(range(STEPS))
    assert run.channels[graph.UAV_STATE.name].offered_qos_profiles == offered_qos_profiles(graph.LOCK_STEP)


def test_offered_qos_matches_what_the_graph_reports(ros):
    node, pubs = publisher_node(ros, "qos_probe")
    for topic in graph.RUN_TOPICS:
        (info,) = node.get_publishers_info_by_topic(topic.name)
        reported = yaml.safe_load(offered_qos_profiles(info.qos_profile))[0]
        ours = yaml.safe_load(offered_qos_profiles(topic.qos))[0]
        for key in ("reliability", "durability", "deadline", "lifespan", "liveliness",
                    "liveliness_lease_duration", "avoid_ros_namespace_conventions"):
            assert ours[key] == reported[key], (topic.name, key)
        assert ours["history"] == "keep_last" and ours["depth"] == topic.qos.depth


# --------------------------------------------------------------------------------------------- no graph

@functools.lru_cache(maxsize=None)
def typestore():
    store = get_typestore(Stores.EMPTY)
    for topic in graph.RUN_TOPICS:
        store.register(get_types_from_msg(schema_text(topic.type_name), topic.type_name))
    return store


def cdr(topic: str, msg) -> bytes:
    """The CDR bytes a subscriber receives for msg.

    serialize_message can return a longer buffer than the message for types
    with sequences (rmw's size estimate; the tail is uninitialised memory):
    cut it to the message, as the bytes received from DDS are.
    """
    raw = serialize_message(msg)
    msgdef = typestore().get_msgdef(next(t.type_name for t in graph.RUN_TOPICS if t.name == topic))
    _, size = msgdef.deserialize_cdr_le(memoryview(raw)[4:], 0, msgdef.cls, typestore())
    return raw[:4 + size]


def write_run(path, arrivals, **kwargs):
    with RunWriter(path, run_topic_specs(), **kwargs) as writer:
        for topic, data in arrivals:
            writer.add(topic, data)
        writer.add_metadata("scenario", {"yaml": SCENARIO_YAML})
        writer.add_metadata("run", {"recorder": "acls", "profile": "ros2"})
    return writer


def shuffled_arrivals(msgs, seed):
    """Messages serialised; each topic keeps its order, topics interleave differently (within a step)."""
    rng = random.Random(seed)
    head, steps, current = [], [], None
    for topic, msg in msgs:
        if topic == graph.CLOCK_TOPIC.name:
            current = []
            steps.append(current)
        (head if current is None else current).append((topic, cdr(topic, msg)))
    out = []
    for group in [head, *steps]:
        queues = {}
        for topic, data in group:
            queues.setdefault(topic, []).append(data)
        order = [t for t, q in queues.items() for _ in q]
        rng.shuffle(order)
        out += [(t, queues[t].pop(0)) for t in order]
    if seed % 2:       # several publishers on /acls/parameters: their arrival order varies too
        params = [i for i, (t, _) in enumerate(out) if t == graph.PARAMETERS.name]
        a, b = params[0], params[1]
        out[a], out[b] = out[b], out[a]
    return out


def test_same_messages_in_other_orders_give_identical_files(tmp_path):
    msgs = run_messages()
    files = []
    for seed in range(3):
        path = tmp_path / f"run{seed}.mcap"
        write_run(path, shuffled_arrivals(msgs, seed))
        files.append(path.read_bytes())
    assert files[0] == files[1] == files[2]
    assert read_run(tmp_path / "run0.mcap").complete


def test_read_run_tolerates_serialize_message_tails(tmp_path):
    diag = MpcDiagnostics(step=3, solver_status_text="solved", prediction_time=[0.0, 0.2])
    diag.header.stamp = stamp(3)
    raw = serialize_message(diag)
    assert len(raw) > len(cdr(graph.MPC_DIAGNOSTICS.name, diag))     # the rmw size estimate's tail
    uav = UavState(step=3)
    uav.header.stamp = stamp(3)
    path = tmp_path / "tails.mcap"
    write_run(path, [(graph.UAV_STATE.name, serialize_message(uav)), (graph.MPC_DIAGNOSTICS.name, raw)])
    (t, decoded), = read_run(path).messages[graph.MPC_DIAGNOSTICS.name]
    assert t == 3 * STEP_NS and decoded.step == 3 and list(decoded.prediction_time) == [0.0, 0.2]


def test_stamp_ns_reads_both_byte_orders():
    t = Time(sec=12, nanosec=345)
    le = serialize_message(Clock(clock=t))
    assert le[:2] == b"\x00\x01" and stamp_ns(le) == 12 * 10**9 + 345
    be = b"\x00\x00\x00\x00" + (12).to_bytes(4, "big") + (345).to_bytes(4, "big")
    assert stamp_ns(be) == 12 * 10**9 + 345
    assert stamp_ns(b"\x00\x01\x00\x00") is None


def long_run(path, steps, **kwargs):
    arrivals = []
    for k in range(steps):
        arrivals.append((graph.CLOCK_TOPIC.name, cdr(graph.CLOCK_TOPIC.name, Clock(clock=stamp(k)))))
        uav = UavState(step=k, x=float(k))
        uav.header.stamp = stamp(k)
        arrivals.append((graph.UAV_STATE.name, cdr(graph.UAV_STATE.name, uav)))
    return write_run(path, arrivals, **kwargs)


def test_truncated_file_reads_what_is_there(tmp_path):
    full = tmp_path / "full.mcap"
    writer = long_run(full, 3000, chunk_size=16 * 1024)
    assert writer.counts[graph.UAV_STATE.name] == 3000
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    run = read_run(cut)
    assert not run.complete and run.problem
    states = run.messages[graph.UAV_STATE.name]
    assert 0 < len(states) < 3000
    assert [m.step for _, m in states] == list(range(len(states)))
    assert all(t == m.step * STEP_NS for t, m in states)
    assert run.metadata == {}                       # metadata records are written at finish
    assert read_run(full).complete


def test_not_a_run_file_is_refused_clearly(tmp_path):
    text = tmp_path / "notes.mcap"
    text.write_text("just some text\n")
    with pytest.raises(RunFileError, match="not an MCAP file"):
        read_run(text)
    with pytest.raises(RunFileError, match="cannot read"):
        read_run(tmp_path / "missing.mcap")
    foreign = tmp_path / "foreign.mcap"
    with open(foreign, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="someone else")
        schema = writer.register_schema("Thing", "jsonschema", b"{}")
        channel = writer.register_channel("/things", "json", schema)
        writer.add_message(channel, log_time=1, data=b"{}", publish_time=1)
        writer.finish()
    with pytest.raises(RunFileError, match="profile ''"):
        read_run(foreign)
    other_ros2 = tmp_path / "other.mcap"
    with RunWriter(other_ros2, [(graph.CLOCK_TOPIC.name, graph.CLOCK_TOPIC.type_name, "")]) as writer:
        writer.add(graph.CLOCK_TOPIC.name, serialize_message(Clock(clock=stamp(1))))
    with pytest.raises(RunFileError, match="no /acls/uav_state channel"):
        read_run(other_ros2)


# --------------------------------------------------------------------------------------------- subprocess

@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_recorder_process_leaves_a_complete_file_on_signal(ros, tmp_path, signum):
    assert RECORDER_EXE.is_file(), "run scripts/setup.sh"
    path = tmp_path / "proc.mcap"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id))
    proc = subprocess.Popen([str(RECORDER_EXE), "--ros-args", "-p", f"output:={path}", "-p", "use_sim_time:=true"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        _, pubs = publisher_node(ros)
        used = [graph.SCENARIO.name, graph.CLOCK_TOPIC.name, graph.UAV_STATE.name, graph.COMMAND.name]
        deadline = time.monotonic() + 15
        while not all(pubs[t].get_subscription_count() > 0 for t in used):
            assert proc.poll() is None, proc.communicate()[0]
            assert time.monotonic() < deadline, "recorder process never subscribed"
            ros.executor.spin_once(timeout_sec=0.05)
        msgs = [(t, m) for t, m in run_messages() if t in used]
        for topic, msg in msgs:
            pubs[topic].publish(msg)
        for topic in used:                 # reliable: acknowledged means the recorder has it
            assert pubs[topic].wait_for_all_acked(Duration(seconds=5)), topic
        proc.send_signal(signum)
        output, _ = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, output
    assert "recording" in output and "wrote" in output, output
    run = read_run(path)
    assert run.complete, run.problem
    assert [m.step for _, m in run.messages[graph.UAV_STATE.name]] == list(range(STEPS))
    assert [m.step for _, m in run.messages[graph.COMMAND.name]] == list(range(STEPS))   # no result: all kept
    assert run.metadata["scenario"] == {"yaml": SCENARIO_YAML}
    assert run.metadata["run"]["result_received"] == "false"
