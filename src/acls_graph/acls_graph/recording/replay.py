"""What a replay publishes and when, decided without ROS: the topics, the messages in their order, each topic's
QoS, and the pacing.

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

`ReplayPacer` decides when each message of a plan goes out, tick by tick of the replay node's
timer; the node lends it its publishers (`Endpoints`: subscriber counts, acknowledgements,
publishing) and a steady wall clock. Pacing (`rate`):

- rate > 0: a message logged at sim time t is published at wall time
  start + (t - t_first) / rate (1.0 real speed, 0.5 half, 10 ten times faster), from a
  2 ms timer (`TICK_PERIOD`).
- rate 0, as fast as subscribers keep up: RELIABLE publishing as fast as possible with a
  bounded number of unacknowledged messages. A tick publishes at most one message per topic
  (a batch; /clock and stampless messages start a new one) and then yields to the executor,
  so subscribers spun by the same executor take every message before the next one on their
  topic arrives, in recorded order. Per topic, at most half the writer's history depth may be
  unacknowledged: a KEEP_LAST writer never overwrites a sample a reader still lacks. In one
  process acknowledgements are immediate, so this never holds the replay back; from another
  process they come with Fast DDS's writer heartbeat (every 3 s by default), which is why
  per-message acknowledgement pacing is not used: it would replay 1 message per 3 s across
  processes. An acknowledgement means "in the reader's history", not "processed": a
  subscriber in another process that is slower than the replay keeps up only within its own
  history depth (5000 on the lock-step topics), and a recorder there may time a stampless
  message by a later /clock than the original did; use rate > 0 (e.g. 5) when another
  process must see the exact interleaving. An acknowledgement that takes longer than
  `ack_timeout` is given up with a warning.

Before the start it waits until every replayed topic has `min_subscribers`, saying what it
waits for and how many it has (at once, then every WAIT_REPORT s), and gives up after
`wait_timeout` s (`gave_up` names the topics short of subscribers; nothing more is
published); the leading stampless messages go out as soon as their
own topics have them, because a node may choose its other subscriptions from the scenario
(guidance and MPC subscribe the deck they are told to read). It is over once the last message
was published and every topic's messages are acknowledged (or `ack_timeout` passed).
"""
from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from acls_graph.topics import BY_NAME, CLOCK, Qos

from .qos import DEFAULT_OFFER, parse_offered_qos
from .reader import file_typestore
from .scan import scan
from .schema import is_stamped

TICK_PERIOD = 0.002            # s, wall, the timer of rate > 0
KEEP_ALL_WINDOW = 1000         # rate 0: unacknowledged messages allowed on a KEEP_ALL writer
WAIT_REPORT = 5.0              # s, wall, between two reports of a wait for subscribers
LAG_WARNING = 0.5              # s of sim time behind the pace before the one warning that the replay is late
_NS = 1_000_000_000


class UnknownTopicError(ValueError):
    """Topics asked for that the recording does not have."""


def topic_names(value) -> tuple[str, ...]:
    """The topics asked for, from a string array or one comma- or space-separated string; empty = all.

    Names get their leading "/" and come once each, in the order given; ValueError for anything else.
    """
    if value is None or value == "" or (isinstance(value, (list, tuple, bytes)) and len(value) == 0):
        return ()
    if isinstance(value, str):
        value = [v for v in value.replace(",", " ").split()]
    if not all(isinstance(v, str) and v for v in value):
        raise ValueError(f"got {value!r}; allowed: a string array of topic names")
    return tuple(dict.fromkeys(v if v.startswith("/") else "/" + v for v in value))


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

    @property
    def sent_topics(self) -> list[str]:
        """The topics with a message in the queue, sorted: a publisher each."""
        return sorted({m.topic for _, m in self.queue})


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


# --------------------------------------------------------------------------------------------- pacing

@dataclass(frozen=True)
class Endpoints:
    """What a replay asks of the graph, by topic: the node's publishers, one a replayed topic."""

    subscribers: Callable[[str], int]           # matched subscriptions
    acked: Callable[[str, float], bool]         # every message on the topic acknowledged, waiting up to s for it
    publish: Callable[[RawMessage], None]
    warn: Callable[[str], None]
    info: Callable[[str], None] = print         # what the replay is waiting for


def ack_window(qos: Qos) -> int:
    """rate 0: the unacknowledged messages allowed on a writer (half a KEEP_LAST history: it overwrites the rest)."""
    return max(1, qos.depth // 2) if qos.history == "keep_last" else KEEP_ALL_WINDOW


class ReplayPacer:
    """Where a replay is in its plan (not empty) and what goes out at each `tick` (see the module docstring)."""

    def __init__(self, plan: ReplayPlan, rate: float, endpoints: Endpoints, wall: Callable[[], float],
                 min_subscribers: int = 0, wait_timeout: float = 30.0, ack_timeout: float = 5.0):
        self.queue, self.total = plan.queue, len(plan.queue)
        self.rate, self.out, self.wall = rate, endpoints, wall
        self.min_subscribers, self.wait_timeout, self.ack_timeout = min_subscribers, wait_timeout, ack_timeout
        self.period = 0.0 if rate == 0 else TICK_PERIOD      # s, wall, of the node's timer
        self.topics = plan.sent_topics
        self.stamped = {name: plan.topics[name].stamped for name in self.topics}
        self.window = {name: ack_window(plan.topics[name].qos) for name in self.topics}
        self.unacked = dict.fromkeys(self.topics, 0)
        self.first_ns = self.queue[0][0]
        self.span = (self.queue[-1][0] - self.first_ns) / _NS      # s of sim time
        self.index = 0
        self.early: set[int] = set()        # queue positions published before the start
        self.published = 0
        self.started_at: float | None = None        # wall of the start
        self.duration: float | None = None          # s of wall time from the start to the end, once over
        self._wait_started = wall()
        self._wait_reported: float | None = None    # wall of the last report of the wait for subscribers
        self.gave_up: str | None = None             # why the replay gave up waiting for subscribers, if it did
        self._blocked_since: float | None = None
        self._draining_since: float | None = None
        self._warned_lag = False

    def tick(self) -> bool:
        """Publish what is due; True once the replay is over."""
        if self.duration is not None or self.gave_up is not None:
            return True
        if self.started_at is None:
            self._publish_leading_stampless()
            if not self._subscribers_ready():
                return self.gave_up is not None
            self.started_at = self.wall()
        if self.index < self.total:
            if self.rate == 0:
                self._publish_acked_batch()
            else:
                self._publish_due()
        if self.index >= self.total:
            self._drain()
        return self.duration is not None

    def _subscribers_ready(self) -> bool:
        need = self.min_subscribers
        if need <= 0:
            return True
        counts = {t: self.out.subscribers(t) for t in self.topics}
        if all(n >= need for n in counts.values()):
            if self._wait_reported is not None:
                self.out.info(f"every replayed topic has {need} subscriber(s): starting")
            return True
        short = ", ".join(f"{t} {counts[t]}" for t in sorted(counts) if counts[t] < need)
        waited = self.wall() - self._wait_started
        if waited > self.wait_timeout:
            self.gave_up = (f"gave up after {self.wait_timeout:g} s waiting for {need} subscriber(s) on every "
                            f"replayed topic; these have fewer: {short} (start the subscribers first, or ask for "
                            f"fewer with --min-subscribers)")
            return False
        if self._wait_reported is None or self.wall() - self._wait_reported >= WAIT_REPORT:
            self._wait_reported = self.wall()
            self.out.info(f"waiting for {need} subscriber(s) on each of {len(counts)} replayed topics "
                          f"({waited:.0f} s of at most {self.wait_timeout:g} s); short of them: {short}")
        return False

    def _publish_leading_stampless(self) -> None:
        """Before the start: the stampless messages at the head of the queue, once their topics have their
        subscribers (the scenario configures the nodes that wait for the rest)."""
        for index in range(self.index, self.total):
            log_time, message = self.queue[index]
            if log_time != self.first_ns:
                return
            if (not self.stamped[message.topic] and index not in self.early
                    and self.out.subscribers(message.topic) >= self.min_subscribers):
                self._publish(message)
                self.early.add(index)

    def _skip_early(self) -> None:
        while self.index < self.total and self.index in self.early:
            self.index += 1

    def _reopen(self, topic: str) -> bool:
        self.unacked[topic] = 0
        self._blocked_since = None
        return True

    def _window_open(self, topic: str) -> bool:
        """rate 0: may another message go out on `topic`? Not while its window is unacknowledged."""
        if self.unacked[topic] < self.window[topic]:
            return True
        if self.out.acked(topic, 0.0):
            return self._reopen(topic)
        now = self.wall()
        if self._blocked_since is None:
            self._blocked_since = now
        elif now - self._blocked_since > self.ack_timeout:
            self.out.warn(f"{topic}: {self.unacked[topic]} messages not acknowledged within "
                          f"{self.ack_timeout:g} s; going on")
            return self._reopen(topic)
        # another process acknowledges with the writer's next heartbeat: wait a little instead of spinning
        if self.out.acked(topic, 0.001):
            return self._reopen(topic)
        return False

    def _publish(self, message: RawMessage) -> None:
        self.out.publish(message)
        self.unacked[message.topic] += 1
        self.published += 1

    def _publish_acked_batch(self) -> None:
        """At most one message per topic, within the ack window; /clock and stampless messages start a batch.

        A subscriber spun by the same executor takes what one batch published before the next
        batch goes out, one message per subscription in its own subscription order; starting
        a batch at /clock and at stampless messages keeps each stampless message (which a
        recorder times by the latest /clock) between the same two /clock ticks as recorded.
        """
        used: set[str] = set()
        while self.index < self.total:
            self._skip_early()
            if self.index >= self.total:
                return
            _, message = self.queue[self.index]
            starts_batch = message.topic == CLOCK.name or not self.stamped[message.topic]
            if message.topic in used or (used and starts_batch):
                return
            if not self._window_open(message.topic):
                return
            self._publish(message)
            used.add(message.topic)
            self.index += 1

    def _publish_due(self) -> None:
        assert self.started_at is not None, "only called once the replay has started"
        due = self.first_ns + (self.wall() - self.started_at) * self.rate * _NS
        while self.index < self.total and self.queue[self.index][0] <= due:
            if self.index not in self.early:
                self._publish(self.queue[self.index][1])
            self.index += 1
        if (self.index < self.total and not self._warned_lag
                and due - self.queue[self.index][0] > LAG_WARNING * _NS):
            self._warned_lag = True
            self.out.warn(f"replay is running late (more than {LAG_WARNING:g} s of sim time behind)")

    def _drain(self) -> None:
        """After the last message: over once every topic's messages are acknowledged (or ack_timeout)."""
        now = self.wall()
        if self._draining_since is None:
            self._draining_since = now
        acked = all(self.out.acked(t, 0.0) for t in self.topics)
        if not acked and now - self._draining_since <= self.ack_timeout:
            return
        if not acked:
            self.out.warn(f"not every message acknowledged within {self.ack_timeout:g} s")
        self.duration = now - (now if self.started_at is None else self.started_at)


# ------------------------------------------------------------------------------ the command line

def replay_settings(argv: list[str]) -> dict[str, object]:
    """The node's parameters the options set (what they leave out the parameters' own values decide)."""
    parser = argparse.ArgumentParser(
        prog="replay", description="Republish a recorded acls run (bag directory or MCAP) onto its topics.",
        epilog="ROS arguments (--ros-args -p input:=... -p rate:=...) are accepted as well; "
               "options given here override them.")
    parser.add_argument("input", nargs="?", help="the run's directory or .mcap file")
    parser.add_argument("--rate", type=float, help="1 real speed (default), 0.5 half, 0 as fast as acknowledged")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="topics to replay (default: all)")
    parser.add_argument("--start", type=float, help="first sim time replayed, s")
    parser.add_argument("--end", type=float, help="last sim time replayed, s")
    parser.add_argument("--min-subscribers", type=int, help="wait for this many subscribers on every topic")
    parser.add_argument("--wait-timeout", type=float, metavar="S",
                        help="give up waiting for --min-subscribers after S seconds (default 30)")
    parser.add_argument("--no-clock", action="store_true", help="do not add /clock to --topics")
    parser.add_argument("--linger", type=float, help="s to keep publishing endpoints after the end (default 2)")
    args = parser.parse_args(argv)
    values = {"input": args.input, "rate": args.rate, "start_time": args.start, "end_time": args.end,
              "min_subscribers": args.min_subscribers, "wait_timeout": args.wait_timeout, "topics": args.topics,
              "linger": args.linger}
    if args.no_clock:
        values["clock"] = False
    return {name: value for name, value in values.items() if value is not None}
