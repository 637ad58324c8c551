"""What a replay publishes, decided without ROS: the topics, the messages in their order, each topic's QoS.

`plan_replay(path, ...)` scans a run (file or directory; a truncated file gives what is
readable) and selects:

- the topics asked for (all when none), plus the recorded clock unless `clock` is false;
- the messages logged inside [start_ns, end_ns] (None: open); messages on stampless topics
  (one-shot configuration logged at 0: the scenario, the parameters) recorded before the
  window still go out, at its start, so that nodes configured by them work on a window;
- in replay order: log time, the clock first at a tie (a recorder receiving the replay then
  times stampless messages by the same clock tick as the original), then file order.

Each topic is published with its recorded type and the QoS parsed from its recorded
`offered_qos_profiles` (`qos.parse_offered_qos`; where that is unreadable, the topic table's
QoS for our topics, rclcpp's default offer for others). `stamped` comes from the topic table
(`schema.is_stamped`).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from acls_graph.topics import BY_NAME, CLOCK, Qos

from .qos import DEFAULT_OFFER, parse_offered_qos
from .reader import file_typestore
from .scan import scan
from .schema import is_stamped


class UnknownTopicError(ValueError):
    """Topics asked for that the recording does not have."""


@dataclass(frozen=True)
class RawMessage:
    topic: str
    log_time: int        # ns
    data: bytes


@dataclass(frozen=True)
class ReplayTopic:
    name: str
    type_name: str
    qos: Qos
    stamped: bool


@dataclass
class ReplayPlan:
    path: Path                      # the MCAP file
    complete: bool
    problem: str
    recorded: tuple[str, ...]       # every recorded topic
    topics: dict[str, ReplayTopic] = field(default_factory=dict)          # the replayed ones
    queue: list[tuple[int, RawMessage]] = field(default_factory=list)     # (time it goes out at, message)


def plan_replay(path: str | os.PathLike, topics: tuple[str, ...] = (), start_ns: int | None = None,
                end_ns: int | None = None, clock: bool = True) -> ReplayPlan:
    """The replay of a run; UnknownTopicError naming the topics asked for that are not in the recording."""
    found = scan(path)
    channels = found.channel_info()
    recorded = tuple(channels)
    unknown = sorted(set(topics) - set(recorded))
    if unknown:
        raise UnknownTopicError(f"{', '.join(unknown)} not in the recording (recorded: {', '.join(sorted(recorded))})")
    wanted = set(topics) if topics else set(recorded)
    if clock and CLOCK.name in channels:
        wanted.add(CLOCK.name)
    store = file_typestore(found)
    plan = ReplayPlan(found.path, found.complete, found.problem, recorded)
    for name in sorted(wanted):
        info = channels[name]
        table = BY_NAME.get(name)
        plan.topics[name] = ReplayTopic(
            name, info.type_name, parse_offered_qos(info.offered_qos_profiles, table.qos if table else DEFAULT_OFFER),
            is_stamped(name, info.type_name, store))
    selected = []
    for order, message in enumerate(found.messages):
        topic = found.topic(message)
        if topic not in wanted:
            continue
        t = message.log_time
        if end_ns is not None and t > end_ns:
            continue
        if start_ns is not None and t < start_ns:
            if plan.topics[topic].stamped:
                continue
            t = start_ns
        selected.append(((t, 0 if topic == CLOCK.name else 1, order), RawMessage(topic, message.log_time,
                                                                                 bytes(message.data))))
    selected.sort(key=lambda item: item[0])
    plan.queue = [(key[0], message) for key, message in selected]
    return plan
