"""The live view's channels made from the topic table: one `cdr` channel per run topic with its `ros2msg` schema.

A viewer (the Foxglove app) decodes a channel's CDR bytes with the schema it is advertised
with, the same definition text the recorder writes into a run's MCAP file
(`acls_graph.recording.schema_text`), so the live view and a recording show the same messages.

What the live view reads from the graph, and how:

- the one-shot topics (scenario, parameters, result) always, with the table's QoS
  (RELIABLE + TRANSIENT_LOCAL: a live view started late still gets them), so that a viewer that
  connects at any time is shown them;
- every other topic only while a viewer is subscribed to it (or to a series made from it), BEST_EFFORT
  and VOLATILE with the table's depth, requesting no liveliness: compatible with the RELIABLE writers and
  whatever lease they offer, and a reader that never acknowledges, so it adds no acknowledgement traffic
  to the lock-step flight (a RELIABLE reader on every topic cost the one-process flight about 18 % of
  its speed, a BEST_EFFORT one a few per cent, and none costs nothing). A live view may therefore miss
  a message under load; the recording never does.

A message's log time is its sim-time stamp (`recording.stamp_ns`) and 0 on the stampless
one-shot topics, as in the recording, so the viewer's timeline is sim time.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace

from acls_graph.recording.scan import SCHEMA_ENCODING
from acls_graph.recording.schema import full_type_name, schema_text
from acls_graph.recording.writer import stamp_ns
from acls_graph.topics import RUN_TOPICS, Qos, Role, Topic

MESSAGE_ENCODING = "cdr"
JSON_ENCODING = "json"
JSON_SCHEMA_ENCODING = "jsonschema"


@dataclass(frozen=True)
class LiveChannel:
    """One channel a viewer can subscribe to: its name, where its messages come from, and how they are encoded."""

    name: str                 # the channel's topic as the viewer shows it
    source: Topic             # the graph topic its messages are made from
    message_encoding: str     # "cdr" (the graph's bytes) or "json" (a series)
    schema_name: str
    schema_encoding: str      # "ros2msg" or "jsonschema"
    schema: bytes


def served_topics() -> tuple[Topic, ...]:
    """The graph topics the live view serves: every run topic (a topic added to the table appears by itself)."""
    return RUN_TOPICS


def raw_channel(topic: Topic) -> LiveChannel:
    """The channel forwarding a topic's CDR bytes, advertised with the topic type's ros2msg definition."""
    name = full_type_name(topic.type_name)
    return LiveChannel(topic.name, topic, MESSAGE_ENCODING, name, SCHEMA_ENCODING, schema_text(name).encode())


def always_read(topic: Topic) -> bool:
    """The one-shot topics are read whether or not a viewer is watching (a few messages a run)."""
    return topic.role is Role.ONE_SHOT


def reader_qos(topic: Topic) -> Qos:
    """The live view's reader: the table's QoS on one-shot topics, best effort and volatile on the others; no
    liveliness requirement (an infinite lease), so that it matches whatever lease a publisher offers."""
    if always_read(topic):
        return replace(topic.qos, liveliness_lease=None)
    return replace(topic.qos, reliability="best_effort", durability="volatile", liveliness_lease=None)


def log_time(topic: Topic, data: bytes) -> int:
    """A message's log time (ns): its sim-time stamp, 0 on a stampless topic (as the recorder writes it)."""
    if not topic.stamped:
        return 0
    stamp = stamp_ns(data)
    return max(0, stamp) if stamp is not None else 0


def channel_names(channels: Iterable[LiveChannel]) -> list[str]:
    names = [c.name for c in channels]
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate live channel names: {sorted(names)}")
    return names
