"""The run recorder and its bag: real rclpy graphs (harness: leased domains), files read back by independent readers.

The recorder writes run.mcap and rosbag2's metadata.yaml into its directory. What it wrote is read
back by rosbags (as a rosbag2 bag directory and as a bare MCAP file), by mcap's own reader and by
mcap_ros2's decoder, none of which share code with the writer.
"""
from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml
from acls_msgs.msg import (
    AirState,
    ControlCommand,
    DeckMeasurement,
    DeckPrediction,
    DeckState,
    GlideSlopeGuidance,
    MpcDiagnostics,
    SupervisorStatus,
    TouchdownResult,
    UavState,
)
from builtin_interfaces.msg import Time
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosHistory, QosReliability
from rosbags.rosbag2 import Reader as BagReader
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from acls_bringup.launcher.graph import RECORDER
from acls_control.supervisor import Mode
from acls_graph import controllers, topics
from acls_graph.node.qos import message_class
from acls_graph.recording import (
    METADATA_FILE,
    RunFileError,
    RunWriter,
    is_stamped,
    offered_qos_profiles,
    parse_offered_qos,
    read_bag_metadata,
    read_run,
    schema_text,
    stamp_ns,
    typestore,
)
from acls_graph.recording.recorder_node import RecorderNode
from harness import ROOT, Probe, ros_graph

# what the recorder records: the topic table's run topics and every registered kind's answers (fed: RUN_TOPICS)
RECORDED = controllers.run_topics()

pytestmark = pytest.mark.ros

RECORDER_EXE = ROOT / "ros2_ws" / "install" / RECORDER.package / "lib" / RECORDER.package / RECORDER.executable
STEP_NS = 20_000_000
STEPS = 7                 # states 0..6
END_STEP = 4              # the touchdown result's step: controller answers to 5 and 6 are dropped
SCENARIO_YAML = yaml.safe_dump({"simulation": {"time_step": 0.02, "max_time": 120.0, "seed": 0},
                                "controller": {"kind": "lqti+mpc"}}, sort_keys=True)
PARAMS = {"/sim": {"rate": 50.0}, "/supervisor": {"switch": 6.0}}
CONTROLLER_TOPICS = {t.name for t in topics.CONTROLLER_TOPICS}


def stamp(step: int, extra_ns: int = 0) -> Time:
    ns = step * STEP_NS + extra_ns
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def run_messages() -> list[tuple[str, object]]:
    """One short run's messages, grouped by step (each step in publication order)."""
    msgs: list[tuple[str, object]] = [
        (topics.SCENARIO.name, String(data=SCENARIO_YAML)),
        *((topics.PARAMETERS.name, String(data=yaml.safe_dump({"node": n, "parameters": p}, sort_keys=True)))
          for n, p in PARAMS.items()),
    ]
    for k in range(STEPS):
        t = stamp(k)
        msgs.append((topics.CLOCK.name, Clock(clock=t)))
        uav = UavState(step=k, x=1000.0 - 60.0 * k, altitude=50.0 - 0.5 * k, speed=60.0, throttle=0.8)
        uav.header.stamp, uav.header.frame_id = t, "world"
        deck = DeckState(step=k, x=-10.0 * k, heave=0.1 * k, ship_speed=10.0)
        deck.header.stamp, deck.header.frame_id = t, "world"
        air = AirState(step=k, wind_over_deck=15.43, mean_wind=5.0, range=-400.0 + 60.0 * k, u=0.1 * k,
                       u_burble=0.1 * k)
        air.header.stamp, air.header.frame_id = t, "world"
        measured = DeckMeasurement(step=k, x=deck.x, ship_speed=10.0, sample_time=[0.02 * k - 0.05],
                                   height=[0.1 * k], vertical_rate=[0.1], pitch=[0.0])
        measured.header.stamp, measured.header.frame_id = t, "world"
        predicted = DeckPrediction(step=k, x=deck.x, ship_speed=10.0, converged=True, status="converged",
                                   time=[0.02 * k, 0.02 * k + 0.2], height=[0.1 * k, 0.1 * k + 0.02],
                                   vertical_rate=[0.1, 0.1], height_std=[0.01, 0.02])
        predicted.header.stamp = t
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
        status = SupervisorStatus(step=k, mode=int(Mode.FINAL), mode_name="final", active_controller="mpc")
        status.header.stamp = t
        msgs += [(topics.UAV_STATE.name, uav), (topics.DECK_STATE.name, deck), (topics.AIR.name, air),
                 (topics.DECK_MEASUREMENT.name, measured), (topics.DECK_PREDICTION.name, predicted),
                 (topics.GUIDANCE.name, guidance),
                 (topics.LQTI_COMMAND.name, lqti), (topics.MPC_COMMAND.name, mpc),
                 (topics.MPC_DIAGNOSTICS.name, diag), (topics.COMMAND.name, command),
                 (topics.SUPERVISOR_STATUS.name, status)]
        if k == END_STEP + 1:
            result = TouchdownResult(outcome=TouchdownResult.OUTCOME_TOUCHDOWN, outcome_name="touchdown",
                                     reason="reached the deck", controller="lqti+mpc", time=0.09,
                                     step=END_STEP, vertical_error=0.05, sink_rate_relative=1.5)
            result.header.stamp = stamp(END_STEP, 10_000_000)
            msgs.append((topics.TOUCHDOWN.name, result))
    return msgs


def expected_counts(msgs) -> dict[str, int]:
    counts = {t.name: 0 for t in RECORDED}
    for topic, _ in msgs:
        counts[topic] += 1
    return counts


def kept(topic: str, msg) -> bool:
    return topic not in CONTROLLER_TOPICS or msg.step <= END_STEP


def mcap_statistics(path: Path):
    """The file's summary, read with mcap's own reader."""
    with open(path, "rb") as stream:
        return make_reader(stream).get_summary()


def check_bag_against_mcap(run_dir: Path, mcap: Path) -> dict[str, int]:
    """rosbags opens the directory as a rosbag2 bag; its figures equal the MCAP's statistics. Per-topic counts."""
    summary = mcap_statistics(mcap)
    stats = summary.statistics
    mcap_counts = {c.topic: stats.channel_message_counts.get(i, 0) for i, c in summary.channels.items()}
    with BagReader(run_dir) as bag:
        counts = {c.topic: c.msgcount for c in bag.connections}
        assert counts == mcap_counts
        assert bag.message_count == stats.message_count == sum(mcap_counts.values())
        assert bag.start_time == stats.message_start_time
        # rosbags' duration and end time include the last nanosecond
        assert bag.duration == stats.message_end_time - stats.message_start_time + 1
        assert bag.end_time == stats.message_end_time + 1
        assert sum(1 for _ in bag.messages()) == stats.message_count
    return counts


# --------------------------------------------------------------------------------------------- in process

@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A recorder in its own graph, fed one short run; finished (shared by the tests reading it)."""
    path = tmp_path_factory.mktemp("recorded") / "out" / "run.mcap"
    with ros_graph() as g:
        recorder = g.add(RecorderNode(context=g.ctx, parameter_overrides=[
            Parameter("output", value=str(path)), Parameter("use_sim_time", value=True)]))
        probe = Probe(g, publish=topics.RUN_TOPICS, name="feeder")
        probe.wait_matched()
        msgs = run_messages()
        for topic, msg in msgs:
            probe.pubs[topic].publish(msg)
        want = expected_counts(msgs)
        g.spin_until(lambda: recorder.counts == want, what=f"all messages at the recorder {want}")
        assert recorder.completed.done() and recorder.completed.result() is True
        recorder.finish()
        recorder.finish()                       # idempotent
        # the graph's view of each topic: type hash and offered QoS (for the tests below)
        reported = {t.name: probe.node.get_publishers_info_by_topic(t.name)[0] for t in topics.RUN_TOPICS}
        hashes = {name: str(info.topic_type_hash) for name, info in reported.items()}
        by_type = {t.type_name: hashes[t.name] for t in topics.RUN_TOPICS}      # a type's hash on every topic
        for n, t in enumerate(RECORDED):
            if t.type_name not in by_type:      # a kind's own type, unpublished in this run: the graph's hash of it
                scratch = probe.node.create_publisher(message_class(t.type_name), f"/acls_test/type_hash_{n}", 1)
                info = probe.node.get_publishers_info_by_topic(scratch.topic_name)[0]
                by_type[t.type_name] = str(info.topic_type_hash)
        hashes.update({t.name: by_type[t.type_name] for t in RECORDED})
        yield SimpleNamespace(path=path, run_dir=path.parent, msgs=msgs, recorder=recorder, reported=reported,
                              hashes=hashes)


def test_recorder_counts_and_end_of_run(recorded):
    counts = recorded.recorder.counts
    expected = {topic: sum(1 for t, m in recorded.msgs if t == topic and kept(t, m)) for topic in counts}
    assert counts == expected
    for topic in CONTROLLER_TOPICS:
        assert counts[topic] == END_STEP + 1
    assert counts[topics.UAV_STATE.name] == STEPS


def test_rosbags_reads_every_topic_with_types_and_qos(recorded):
    with AnyReader([recorded.path]) as reader:        # registers the types from the connections' msgdef
        by_topic = {c.topic: c for c in reader.connections}
        assert set(by_topic) == {t.name for t in RECORDED}
        for topic in RECORDED:
            connection = by_topic[topic.name]
            assert connection.msgtype == topic.type_name
            (qos,) = connection.ext.offered_qos_profiles
            assert qos.reliability == QosReliability.RELIABLE
            assert qos.history == QosHistory.KEEP_LAST and qos.depth == topic.qos.depth
            assert qos.durability == (QosDurability.VOLATILE if topic is topics.CLOCK
                                      else QosDurability.TRANSIENT_LOCAL)
        decoded: dict[str, list] = {}
        for connection, timestamp, raw in reader.messages():
            decoded.setdefault(connection.topic, []).append((timestamp, reader.deserialize(raw, connection.msgtype)))
    assert set(decoded) == {t.name for t in topics.RUN_TOPICS}
    states = decoded[topics.UAV_STATE.name]
    assert [m.step for _, m in states] == list(range(STEPS))
    for timestamp, m in states:
        assert timestamp == m.step * STEP_NS == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        assert m.x == pytest.approx(1000.0 - 60.0 * m.step) and m.header.frame_id == "world"
    (result_time, result), = decoded[topics.TOUCHDOWN.name]
    assert (result.step, result.outcome_name, result.vertical_error) == (END_STEP, "touchdown", 0.05)
    assert result_time == END_STEP * STEP_NS + 10_000_000
    diag = decoded[topics.MPC_DIAGNOSTICS.name][-1][1]
    assert list(diag.planned_throttle) == [0.7, 0.71, 0.72] and diag.solver_status_text == "solved"
    for topic in CONTROLLER_TOPICS:
        assert [m.step for _, m in decoded[topic]] == list(range(END_STEP + 1))
    assert [m.step for _, m in decoded[topics.SUPERVISOR_STATUS.name]] == list(range(STEPS))   # not filtered
    clock = [t for t, _ in decoded[topics.CLOCK.name]]
    assert clock == [k * STEP_NS for k in range(STEPS)]


def test_run_directory_is_a_rosbag2_bag(recorded):
    """rosbags opens the recorder's directory as a rosbag2 bag: counts, start, duration equal the MCAP's."""
    counts = check_bag_against_mcap(recorded.run_dir, recorded.path)
    assert counts == recorded.recorder.counts
    info = read_bag_metadata(recorded.run_dir)
    assert (info["version"], info["storage_identifier"], info["relative_file_paths"]) == (9, "mcap", ["run.mcap"])
    (entry,) = info["files"]
    assert entry["path"] == "run.mcap" and entry["message_count"] == info["message_count"]
    by_topic = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert set(by_topic) == {t.name for t in RECORDED}
    for topic in RECORDED:
        meta = by_topic[topic.name]["topic_metadata"]
        assert (meta["type"], meta["serialization_format"]) == (topic.type_name, "cdr")
        assert parse_offered_qos(meta["offered_qos_profiles"]) == topic.qos      # the table's QoS, back
        assert meta["type_description_hash"] == recorded.hashes[topic.name]
    # the bag decodes to what read_run gives from the file
    run = read_run(recorded.run_dir)
    assert run.path == recorded.path and run.complete
    with AnyReader([recorded.run_dir]) as reader:
        steps = [reader.deserialize(raw, c.msgtype).step for c, _, raw in reader.messages()
                 if c.topic == topics.UAV_STATE.name]
    assert steps == [m.step for _, m in run.messages[topics.UAV_STATE.name]] == list(range(STEPS))


def test_mcap_schemas_metadata_and_log_times(recorded):
    with open(recorded.path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {t.type_name for t in RECORDED}
        uav = schemas["acls_msgs/msg/UavState"]
        assert uav.encoding == "ros2msg"
        text = uav.data.decode()
        assert text == schema_text("acls_msgs/msg/UavState")
        assert f"\n{'=' * 80}\nMSG: std_msgs/Header\n" in text
        assert f"\n{'=' * 80}\nMSG: builtin_interfaces/Time\n" in text
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        for channel in summary.channels.values():
            assert channel.metadata["topic_type_hash"] == recorded.hashes[channel.topic]
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        assert metadata["scenario"] == {"yaml": SCENARIO_YAML}
        for node, params in PARAMS.items():
            assert yaml.safe_load(metadata[f"parameters:{node}"]["yaml"]) == {"node": node, "parameters": params}
        run = metadata["run"]
        assert (run["recorder"], run["profile"], run["end_step"], run["outcome"]) == ("acls", "ros2", "4",
                                                                                     "touchdown")
        seen = []
        for _, channel, message, decoded in reader.iter_decoded_messages():
            assert message.publish_time == message.log_time
            stamped = getattr(decoded, "header", None)
            t = stamped.stamp if stamped is not None else getattr(decoded, "clock", None)
            if t is not None:
                assert message.log_time == t.sec * 10**9 + t.nanosec, channel.topic
            else:                                    # the table's stampless topics: logged at 0
                assert not topics.BY_NAME[channel.topic].stamped and message.log_time == 0
            if channel.topic in CONTROLLER_TOPICS:
                assert decoded.step <= END_STEP
            seen.append((message.log_time, channel.topic))
    assert seen == sorted(seen, key=lambda x: x[0])
    run = read_run(recorded.path)
    assert run.complete and run.problem == ""
    assert run.metadata["scenario"]["yaml"] == SCENARIO_YAML
    assert [m.step for _, m in run.messages[topics.UAV_STATE.name]] == list(range(STEPS))
    assert parse_offered_qos(run.channels[topics.UAV_STATE.name].offered_qos_profiles) == topics.UAV_STATE.qos


def test_schemas_decode_from_the_file_alone(recorded):
    """Without the ament index (so no installed .msg file can help), mcap_ros2 and read_run decode the file."""
    code = f"""
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from acls_graph.node.qos import message_class
from acls_graph.recording import read_run, schema_text
with pytest.raises(LookupError):
    schema_text("acls_msgs/msg/UavState")       # the writer's source of definitions is gone
steps = {{}}
with open({str(recorded.path)!r}, "rb") as stream:
    for _, channel, _, msg in make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
        steps.setdefault(channel.topic, []).append(getattr(msg, "step", None))
run = read_run({str(recorded.path)!r})
assert steps["/acls/uav_state"] == [m.step for _, m in run.messages["/acls/uav_state"]] == list(range({STEPS}))
assert run.messages["/acls/mpc/diagnostics"][-1][1].planned_throttle.tolist() == [0.7, 0.71, 0.72]
print(sum(len(v) for v in steps.values()))
"""
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH")}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert int(proc.stdout) == sum(recorded.recorder.counts.values())


def test_offered_qos_matches_what_the_graph_reports(recorded):
    """Our offered_qos_profiles text has the values the graph reports for the same publishers."""
    for topic in topics.RUN_TOPICS:
        (ours,) = yaml.safe_load(offered_qos_profiles(topic.qos))
        reported = recorded.reported[topic.name].qos_profile
        for key in ("reliability", "durability", "liveliness"):
            assert ours[key] == getattr(reported, key).name.lower(), (topic.name, key)
        for key in ("deadline", "lifespan", "liveliness_lease_duration"):
            assert ours[key]["sec"] * 10**9 + ours[key]["nsec"] == getattr(reported, key).nanoseconds, (topic.name,
                                                                                                       key)
        assert ours["avoid_ros_namespace_conventions"] is reported.avoid_ros_namespace_conventions
        assert ours["history"] == "keep_last" and ours["depth"] == topic.qos.depth     # declared (reported: unknown)


# --------------------------------------------------------------------------------------------- no graph

def test_stamping_comes_from_the_table_with_a_fallback_for_other_topics():
    store = typestore()
    schema_text("acls_msgs/msg/UavState")          # registers our types in the writer's store
    for topic in topics.RUN_TOPICS:
        assert is_stamped(topic.name, topic.type_name, store) is topic.stamped
    # a topic someone else recorded: stamped when its first field is a Header or a Time
    assert is_stamped("/other/state", "acls_msgs/msg/UavState", store)
    assert is_stamped("/other/clock", "rosgraph_msgs/msg/Clock", store)
    assert not is_stamped("/other/text", "std_msgs/msg/String", store)


def cdr(topic: str, msg) -> bytes:
    """The CDR bytes of msg, canonical: rosbags' serialisation of what serialize_message wrote.

    serialize_message leaves alignment padding (after the header's frame_id, before a sequence of float64)
    uninitialised and may return a longer buffer than the message (rmw's size estimate): re-serialised by
    rosbags, the padding is zero and the length exact, so equal messages give equal bytes.
    """
    type_name = topics.BY_NAME[topic].type_name
    schema_text(type_name)                       # registers the type (and what it nests) in the store
    store = typestore()
    raw = serialize_message(msg)
    msgdef = store.get_msgdef(type_name)
    _, size = msgdef.deserialize_cdr_le(memoryview(raw)[4:], 0, msgdef.cls, store)
    return bytes(store.serialize_cdr(store.deserialize_cdr(raw[:4 + size], type_name), type_name))


def write_run(path, arrivals, **kwargs):
    with RunWriter(path, topics.RUN_TOPICS, **kwargs) as writer:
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
        if topic == topics.CLOCK.name:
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
        params = [i for i, (t, _) in enumerate(out) if t == topics.PARAMETERS.name]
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
    assert len(raw) > len(cdr(topics.MPC_DIAGNOSTICS.name, diag))     # the rmw size estimate's tail
    uav = UavState(step=3)
    uav.header.stamp = stamp(3)
    path = tmp_path / "tails.mcap"
    write_run(path, [(topics.UAV_STATE.name, serialize_message(uav)), (topics.MPC_DIAGNOSTICS.name, raw)])
    (t, decoded), = read_run(path).messages[topics.MPC_DIAGNOSTICS.name]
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
        arrivals.append((topics.CLOCK.name, cdr(topics.CLOCK.name, Clock(clock=stamp(k)))))
        uav = UavState(step=k, x=float(k))
        uav.header.stamp = stamp(k)
        arrivals.append((topics.UAV_STATE.name, cdr(topics.UAV_STATE.name, uav)))
    return write_run(path, arrivals, **kwargs)


def test_truncated_file_reads_what_is_there(tmp_path):
    full = tmp_path / "full.mcap"
    writer = long_run(full, 3000, chunk_size=16 * 1024)
    assert writer.counts[topics.UAV_STATE.name] == 3000
    data = full.read_bytes()
    cut = tmp_path / "killed" / "run.mcap"           # a killed recorder's directory: no metadata.yaml
    cut.parent.mkdir()
    cut.write_bytes(data[: int(len(data) * 0.7)])
    for named in (cut, cut.parent):
        run = read_run(named)
        assert run.path == cut and not run.complete and run.problem
        states = run.messages[topics.UAV_STATE.name]
        assert 0 < len(states) < 3000
        assert [m.step for _, m in states] == list(range(len(states)))
        assert all(t == m.step * STEP_NS for t, m in states)
        assert run.metadata == {}                       # metadata records are written at finish
    assert read_run(full).complete


def test_not_a_run_is_refused_clearly(tmp_path):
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
    with RunWriter(other_ros2, [topics.CLOCK]) as writer:
        writer.add(topics.CLOCK.name, serialize_message(Clock(clock=stamp(1))))
    with pytest.raises(RunFileError, match="no /acls/uav_state channel"):
        read_run(other_ros2)
    # directories: several files and no metadata.yaml; none; a bag of another storage
    with pytest.raises(RunFileError, match=r"3 \.mcap files"):
        read_run(tmp_path)
    (tmp_path / "empty").mkdir()
    with pytest.raises(RunFileError, match=r"no \.mcap file"):
        read_run(tmp_path / "empty")
    sqlite_bag = tmp_path / "sqlite"
    sqlite_bag.mkdir()
    (sqlite_bag / METADATA_FILE).write_text(yaml.safe_dump({"rosbag2_bagfile_information": {
        "version": 9, "storage_identifier": "sqlite3", "relative_file_paths": ["x_0.db3"]}}))
    with pytest.raises(RunFileError, match="storage 'sqlite3'"):
        read_run(sqlite_bag)


# --------------------------------------------------------------------------------------------- subprocess

@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_recorder_process_leaves_a_complete_bag_on_signal(ros, tmp_path, signum):
    assert RECORDER_EXE.is_file(), "run scripts/setup.sh"
    path = tmp_path / "run.mcap"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id))
    proc = subprocess.Popen([str(RECORDER_EXE), "--ros-args", "-p", f"output:={path}", "-p", "use_sim_time:=true"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        used = [topics.SCENARIO, topics.CLOCK, topics.UAV_STATE, topics.COMMAND]
        probe = Probe(ros, publish=used, name="feeder")
        ros.spin_until(lambda: proc.poll() is not None or all(p.get_subscription_count() > 0
                                                              for p in probe.pubs.values()),
                       timeout=15, what="the recorder process's subscriptions")
        assert proc.poll() is None, proc.communicate()[0]
        msgs = [(t, m) for t, m in run_messages() if t in probe.pubs]
        for topic, msg in msgs:
            probe.pubs[topic].publish(msg)
        for topic, publisher in probe.pubs.items():     # reliable: acknowledged means the recorder has it
            assert publisher.wait_for_all_acked(Duration(seconds=5)), topic
        proc.send_signal(signum)
        output, _ = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, output
    assert "recording" in output and "wrote" in output, output
    assert (tmp_path / METADATA_FILE).is_file()       # written before the process exited
    run = read_run(tmp_path)
    assert run.complete, run.problem
    assert [m.step for _, m in run.messages[topics.UAV_STATE.name]] == list(range(STEPS))
    assert [m.step for _, m in run.messages[topics.COMMAND.name]] == list(range(STEPS))   # no result: all kept
    assert run.metadata["scenario"] == {"yaml": SCENARIO_YAML}
    assert run.metadata["run"]["result_received"] == "false"
    counts = check_bag_against_mcap(tmp_path, path)
    assert counts[topics.UAV_STATE.name] == STEPS and counts[topics.TOUCHDOWN.name] == 0
