"""The live view: the graph on Foxglove's WebSocket protocol, seen by viewers that share no code with the server.

A viewer (tests/foxglove_client.py, `websockets`) must get every run topic with the ros2msg schema the
recording carries, the bytes and sim-time stamps the recorder wrote, the latched one-shot messages when
it subscribes late, and the forecasts as points on sim time. A viewer that never reads must not change
the landing or stop it; a replayed run feeds the live view like a flight.
"""
from __future__ import annotations

import json
import math
import socket
import time
from pathlib import Path

import numpy as np
import pytest
from foxglove_client import SUBPROTOCOLS, StalledViewer, Viewer

from acls_graph import topics as graph
from acls_graph.live import DECK_FORECAST, MPC_PREDICTION, LiveServer, SeriesDecoder, deck_forecast, served_topics
from acls_graph.live.bridge import translate_request
from acls_graph.recording import schema_text
from harness import ROOT, launched, ros_graph, wait_until

SDK, WEBSOCKET = SUBPROTOCOLS          # the Foxglove app's subprotocol; ws-protocol's and Lichtblick's
WATCHED = (graph.UAV_STATE, graph.COMMAND, graph.LQTI_COMMAND, graph.MPC_COMMAND, graph.CLOCK)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cdr_string(text: str) -> bytes:
    """std_msgs/String as CDR (little-endian): header, uint32 length with the NUL, the bytes, the NUL."""
    data = text.encode() + b"\0"
    return b"\x00\x01\x00\x00" + len(data).to_bytes(4, "little") + data


def cdr_clock(ns: int) -> bytes:
    return b"\x00\x01\x00\x00" + (ns // 10**9).to_bytes(4, "little") + (ns % 10**9).to_bytes(4, "little")


def recorded_messages(mcap: Path) -> dict[tuple[str, int], bytes]:
    """(topic, log time) -> the bytes the recorder wrote, read with the mcap library alone."""
    from mcap.reader import make_reader

    with open(mcap, "rb") as stream:
        return {(channel.topic, message.log_time): message.data
                for _, channel, message in make_reader(stream).iter_messages()}


def decoder_for(advertised: dict):
    """mcap-ros2-support's decoder built from the advertised schema, as Foxglove would decode the channel."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    schema = Schema(id=1, name=advertised["schemaName"], encoding=advertised["schemaEncoding"],
                    data=advertised["schema"].encode())
    return DecoderFactory().decoder_for(advertised["encoding"], schema)


def values(msg):
    """A decoded message (mcap-ros2-support's classes) as nested plain values, every field."""
    if hasattr(msg, "__slots__"):
        return {name: values(getattr(msg, name)) for name in msg.__slots__}
    if isinstance(msg, (list, tuple)):
        return [values(v) for v in msg]
    return msg


# ------------------------------------------------------------------------------------------ the server alone

def test_every_run_topic_is_advertised_as_cdr_with_the_schema_the_recording_carries():
    with LiveServer(port=0) as server:
        viewer = Viewer(server.url)
        assert "time" in viewer.server_info["capabilities"]
        for topic in served_topics():
            channel = viewer.channels[topic.name]
            assert (channel["encoding"], channel["schemaEncoding"]) == ("cdr", "ros2msg")
            assert channel["schemaName"] == topic.type_name and channel["schema"] == schema_text(topic.type_name)
        for series in (MPC_PREDICTION, DECK_FORECAST):
            assert viewer.channels[series.name]["encoding"] == "json"
        # a decoder that is not ours reads a message with the advertised schema
        clock = decoder_for(viewer.channels[graph.CLOCK.name])(cdr_clock(1_234_567_891))
        assert (clock.clock.sec, clock.clock.nanosec) == (1, 234_567_891)
        viewer.close()


def test_topics_are_read_only_while_watched_and_a_late_viewer_gets_the_latched_messages():
    with LiveServer(port=0) as server:
        assert server.wanted() == {t.name for t in served_topics() if t.role is graph.Role.ONE_SHOT}
        scenario = cdr_string("name: paper\n")
        server.forward(graph.SCENARIO.name, [scenario])          # before anybody watches
        viewer = Viewer(server.url)
        viewer.subscribe(graph.SCENARIO.name, graph.CLOCK.name, MPC_PREDICTION.name)
        wait_until(lambda: server.watched(graph.CLOCK.name), 5.0, "the subscription")
        assert {graph.CLOCK.name, graph.MPC_DIAGNOSTICS.name} <= server.wanted()
        assert graph.UAV_STATE.name not in server.wanted()
        server.refresh()                                        # the latched scenario goes to the new subscriber
        server.forward(graph.CLOCK.name, [cdr_clock(n * 20_000_000) for n in range(3)])
        server.refresh()
        viewer.read(5.0, until=lambda v: len(v.of(graph.CLOCK.name)) == 3 and v.times and v.of(graph.SCENARIO.name))
        assert [m.payload for m in viewer.of(graph.SCENARIO.name)] == [scenario]
        assert [(m.log_time, m.payload) for m in viewer.of(graph.CLOCK.name)] == [
            (n * 20_000_000, cdr_clock(n * 20_000_000)) for n in range(3)]
        assert viewer.times[-1] == 40_000_000                   # the viewer's timeline is sim time
        viewer.close()
        wait_until(lambda: not server.watched(graph.CLOCK.name), 5.0, "the viewer gone")
        assert graph.CLOCK.name not in server.wanted()


@pytest.mark.parametrize("offer, chosen", [((SDK,), SDK), ((WEBSOCKET,), WEBSOCKET), ((SDK, WEBSOCKET), SDK),
                                           ((WEBSOCKET, SDK), SDK)])
def test_a_viewer_offering_either_subprotocol_connects_and_receives_the_messages(offer, chosen):
    with LiveServer(port=0) as server:
        viewer = Viewer(server.url, timeout=10.0, subprotocols=offer)
        assert viewer.subprotocol == chosen
        assert set(viewer.channels) >= {t.name for t in served_topics()}
        viewer.subscribe(graph.CLOCK.name)
        wait_until(lambda: server.watched(graph.CLOCK.name), 5.0, "the subscription")
        sent = [cdr_clock(n * 20_000_000) for n in range(50)]
        server.forward(graph.CLOCK.name, sent)
        server.refresh()
        viewer.read(5.0, until=lambda v: len(v.of(graph.CLOCK.name)) == len(sent) and v.times)
        assert [(m.log_time, m.payload) for m in viewer.of(graph.CLOCK.name)] == [
            (n * 20_000_000, data) for n, data in enumerate(sent)]
        assert viewer.times[-1] == 49 * 20_000_000
        viewer.close()
        wait_until(lambda: not server.watched(graph.CLOCK.name), 5.0, "the viewer gone")


def test_a_viewer_offering_no_foxglove_subprotocol_is_refused_by_the_sdk():
    with LiveServer(port=0) as server:
        with pytest.raises(ConnectionError, match=" 400 "):
            StalledViewer(server.url, timeout=5.0, subprotocols=("chat.v2",))
        assert Viewer(server.url, timeout=5.0, subprotocols=(WEBSOCKET,)).subprotocol == WEBSOCKET  # still serving


def test_only_an_offer_of_websocket_v1_alone_is_renamed_for_the_sdk():
    request = (b"GET / HTTP/1.1\r\nHost: h\r\nsec-websocket-protocol: x.v1, " + WEBSOCKET.encode()
               + b"\r\nUpgrade: websocket")
    renamed, rename = translate_request(request)
    assert rename and renamed == (b"GET / HTTP/1.1\r\nSec-WebSocket-Protocol: " + SDK.encode()
                                  + b"\r\nHost: h\r\nUpgrade: websocket")
    both = b"GET / HTTP/1.1\r\nSec-WebSocket-Protocol: " + f"{WEBSOCKET}, {SDK}".encode()
    assert translate_request(both) == (both, False)
    assert translate_request(b"GET / HTTP/1.1\r\nHost: h") == (b"GET / HTTP/1.1\r\nHost: h", False)


def test_a_viewer_that_never_reads_never_holds_up_the_forwarding():
    with LiveServer(port=0, backlog=256) as server:
        stalled = StalledViewer(server.url)
        wait_until(lambda: server.watched(graph.CLOCK.name), 5.0, "the stalled viewer's subscription")
        slowest, start = 0.0, time.perf_counter()
        for batch in range(200):                     # 200 refreshes of 100 clock ticks, 300-byte padded
            messages = [cdr_clock((batch * 100 + n) * 20_000_000) + bytes(300) for n in range(100)]
            t0 = time.perf_counter()
            server.forward(graph.CLOCK.name, messages)
            server.refresh()
            slowest = max(slowest, time.perf_counter() - t0)
        total = time.perf_counter() - start
        assert server.watched(graph.CLOCK.name)      # still connected: its queue dropped, nothing waited
        assert slowest < 0.05 and total < 5.0, (slowest, total)
        t0 = time.perf_counter()
        server.close()                               # bounded whether or not the stalled connection closes
        assert time.perf_counter() - t0 < 3.0
        stalled.close()


def test_the_deck_forecast_is_points_on_sim_time_with_a_band_around_the_height():
    decoder = SeriesDecoder([graph.DECK_PREDICTION.type_name])
    store = decoder.store
    types = store.types
    stamp = types["builtin_interfaces/msg/Time"](sec=12, nanosec=340_000_000)
    header = types["std_msgs/msg/Header"](stamp=stamp, frame_id="world")
    t = 12.34 + 0.1 * np.arange(5)
    msg = types[graph.DECK_PREDICTION.type_name](
        header=header, step=617, x=-300.0, ship_speed=15.0, converged=True, status="AR(8)", rejected_samples=0,
        mean_height=0.1, time=t, height=np.sin(t), vertical_rate=np.cos(t),
        height_std=np.array([0.0, 0.05, 0.1, np.nan, 0.2]))
    data = store.serialize_cdr(msg, graph.DECK_PREDICTION.type_name)
    series = json.loads(DECK_FORECAST.message(decoder.decode(bytes(data), graph.DECK_PREDICTION.type_name)))
    assert series["step"] == 617 and series["converged"] and math.isclose(series["time"], 12.34)
    points = series["points"]
    assert [p["time"] for p in points] == pytest.approx(t.tolist())
    for p in points:
        if p["height_std"] is None:              # not finite: no band, and valid JSON (null, never NaN)
            assert p["upper"] is None and p["lower"] is None
        else:
            assert p["lower"] <= p["height"] <= p["upper"]
    assert points[0]["upper"] == points[0]["lower"] == points[0]["height"]
    assert deck_forecast(decoder.decode(bytes(data), graph.DECK_PREDICTION.type_name)) == series


def test_the_shipped_foxglove_layout_is_generated_and_names_only_what_the_live_view_serves():
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_layout", ROOT / "docker/foxglove/make_layout.py")
    make_layout = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_layout)
    assert make_layout.LAYOUT.read_text() == make_layout.layout_text(), "run docker/foxglove/make_layout.py"
    with LiveServer(port=0) as server:
        schemas = {c.name: c for c in server.channels}
        decoder = SeriesDecoder(t.type_name for t in served_topics())
    paths = []
    for panel in make_layout.layout()["configById"].values():
        paths += [p["value"] for p in panel.get("paths", ())]
        paths += [panel[key]["value"] if isinstance(panel[key], dict) else panel[key]
                  for key in ("xAxisPath", "topicPath") if key in panel]
    named = 0
    for path in paths:
        try:
            float(path)                          # a reference line (a limit)
            continue
        except ValueError:
            pass
        channel, _, fields = path.partition(".")
        assert channel in schemas, path
        if fields:
            first = fields.split(".")[0].removesuffix("[:]")
            if schemas[channel].message_encoding == "json":
                assert first in json.loads(schemas[channel].schema)["properties"], path
            else:
                names = [name for name, _ in decoder.store.fielddefs[schemas[channel].schema_name][1]]
                assert first in names, path
        named += 1
    assert named >= 12


# ------------------------------------------------------------------------------------------ a launched landing

@pytest.fixture(scope="module")
def watched_landing(tmp_path_factory):
    """A landing in one process with the live view held until a viewer subscribed: one viewer reads the states
    and commands offering `foxglove.sdk.v1`, another the same offering `foxglove.websocket.v1` only, one subscribes
    to everything and never reads, one comes and goes during the flight."""
    runs = tmp_path_factory.mktemp("live")
    port = free_port()
    url = f"ws://127.0.0.1:{port}"
    with launched(runs, "--single-process", "--live", str(port), "--live-hold", "30", "--no-report") as run:
        viewer = Viewer(url, timeout=60.0, subprotocols=(SDK,))
        legacy = Viewer(url, timeout=60.0, subprotocols=(WEBSOCKET,))
        legacy.subscribe(*(t.name for t in WATCHED))
        viewer.subscribe(*(t.name for t in WATCHED), MPC_PREDICTION.name)
        stalled = StalledViewer(url)
        visits = 0
        while run.proc.poll() is None:
            viewer.read(0.1)
            legacy.poll()
            if visits < 5:                  # connects, subscribes to everything, leaves
                try:
                    passing = Viewer(url, timeout=1.0)
                    passing.subscribe()
                    passing.read(0.05)
                    passing.close()
                    visits += 1
                except OSError:
                    pass
        assert run.communicate() == 0, run.report()
        viewer.read(1.0)
        legacy.read(1.0)
        viewer.close()
        legacy.close()
        stalled.close()
        yield run, viewer, visits, legacy


@pytest.mark.ros
@pytest.mark.slow
def test_a_stalled_and_a_passing_viewer_change_nothing_in_the_landing(watched_landing, paper_flights):
    run, _, visits, _ = watched_landing
    assert visits >= 1
    assert run.printed["result"] == paper_flights["lqti+mpc"].result.to_dict()


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("which", [SDK, WEBSOCKET])
def test_a_viewer_receives_the_recorded_bytes_stamps_and_values(watched_landing, which):
    run, sdk_viewer, _, websocket_viewer = watched_landing
    viewer = sdk_viewer if which == SDK else websocket_viewer
    assert viewer.subprotocol == which
    recorded = recorded_messages(Path(run.printed["mcap"]))
    end_ns = max(t for (topic, t) in recorded if topic == graph.UAV_STATE.name)
    for topic in WATCHED:
        decode = decoder_for(viewer.channels[topic.name])
        got = [m for m in viewer.of(topic.name) if m.log_time <= end_ns]
        in_file = sorted(t for (name, t) in recorded if name == topic.name)
        assert len(got) >= 0.9 * len(in_file) > 0, (topic.name, len(got), len(in_file))
        for m in got:
            if (topic.name, m.log_time) not in recorded:     # the controllers' answers after the end step
                assert topic in graph.CONTROLLER_TOPICS, (topic.name, m.log_time)
                continue
            # The bytes DDS handed over: the recorded ones, padded to a multiple of 4 when they crossed processes
            # (Fast DDS pads the serialized payload it sends; a reader in the publisher's process gets it as is).
            file_bytes = recorded[(topic.name, m.log_time)]
            assert m.payload[:len(file_bytes)] == file_bytes and not m.payload[len(file_bytes):].strip(b"\0")
            assert len(m.payload) - len(file_bytes) < 4
            live, file = decode(m.payload), decode(file_bytes)
            stamp = live.clock if topic is graph.CLOCK else live.header.stamp
            assert stamp.sec * 10**9 + stamp.nanosec == m.log_time
            assert values(live) == values(file)


@pytest.mark.ros
@pytest.mark.slow
def test_the_mpc_prediction_series_lies_on_the_trajectory_flown(watched_landing):
    """A solved MPC step's predicted altitude, placed on sim time by the series, meets the altitude the UAV then
    flew within 2 cm over the first half second (one step of shift, 0.02 s at 2 m/s of sink, would be 4 cm); the
    MPC's model is the plant's up to its discretisation, and further out the plan is revised by later steps."""
    from acls_graph.recording import read_run

    run, viewer, _, _ = watched_landing
    flown = read_run(run.printed["mcap"]).messages[graph.UAV_STATE.name]
    t = np.array([ns / 1e9 for ns, _ in flown])
    altitude = np.array([m.altitude for _, m in flown])
    series = [json.loads(m.payload) for m in viewer.of(MPC_PREDICTION.name)]
    solved = [s for s in series if s["solved"] and s["points"][-1]["time"] <= t[-1]]
    assert solved, f"{len(series)} prediction messages, none solved inside the flight"
    for s in solved:
        times = np.array([p["time"] for p in s["points"]])
        predicted = np.array([p["altitude"] for p in s["points"]])
        assert times[0] == pytest.approx(s["time"]) and np.all(np.diff(times) > 0)
        near = times <= times[0] + 0.5
        assert np.max(np.abs(predicted - np.interp(times, t, altitude))[near]) < 0.02


@pytest.mark.ros
@pytest.mark.slow
def test_a_replayed_run_feeds_the_live_view(watched_landing, domain_id):
    from rclpy.parameter import Parameter

    from acls_graph.live.live_view_node import LiveViewNode
    from acls_graph.recording.replay_node import ReplayNode

    run, _, _, _ = watched_landing
    mcap = Path(run.printed["mcap"])
    recorded = sorted((t, data) for (topic, t), data in recorded_messages(mcap).items()
                      if topic == graph.UAV_STATE.name)
    with ros_graph(domain_id) as ros:
        live = ros.add(LiveViewNode(context=ros.ctx, parameter_overrides=[Parameter("port", value=0)]))
        viewer = Viewer(live.server.url)
        viewer.subscribe(graph.UAV_STATE.name)
        ros.spin_until(lambda: live.server.watched(graph.UAV_STATE.name), what="the viewer's subscription")
        replay = ros.add(ReplayNode(context=ros.ctx, parameter_overrides=[
            Parameter("input", value=str(mcap)), Parameter("rate", value=0.0), Parameter("min_subscribers", value=1),
            Parameter("topics", value=[graph.UAV_STATE.name]), Parameter("clock", value=False)]))

        def all_arrived() -> bool:
            viewer.poll()
            return replay.finished.done() and len(viewer.of(graph.UAV_STATE.name)) >= len(recorded)

        ros.spin_until(all_arrived, timeout=30.0, what="the replayed UAV states at the viewer")
        viewer.close()
    assert [(m.log_time, m.payload) for m in viewer.of(graph.UAV_STATE.name)] == recorded

