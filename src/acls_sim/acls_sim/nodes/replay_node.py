"""replay: republish a recorded run (its directory or MCAP file) onto the original topics, types and QoS.

    ros2 run acls_sim replay RUN [--rate R] [--topics T ...] [--start S] [--end E] [--min-subscribers N]
    ros2 run acls_sim replay --ros-args -p input:=RUN -p rate:=0.0 -p "topics:=['/acls/uav_state']"
    python -m acls_sim.replay RUN ...          (the same command line)

What goes out, in which order and with which QoS is decided ROS-free by
`acls_graph.recording.plan_replay` (see there): the selected topics plus the recorded
/clock (unless `clock` is false), so `use_sim_time` subscribers follow the recorded sim
time, in log-time order with /clock first at a tie, so a recorder receiving the replay
gives stampless messages (scenario, parameters) the same sim time as the original. Every
message is published as its recorded CDR bytes (`Publisher.publish(bytes)` publishes raw,
no deserialisation) with the type named by its channel's schema.

Pacing (`rate`):
  * rate > 0: a message logged at sim time t is published at wall time
    start + (t - t_first) / rate (1.0 real speed, 0.5 half, 10 ten times faster), from a
    2 ms steady-clock timer.
  * rate 0, as fast as subscribers keep up: RELIABLE publishing as fast as possible with a
    bounded number of unacknowledged messages. A timer callback publishes at most one
    message per topic (a batch; /clock and stampless messages start a new one) and then
    yields to the executor, so subscribers spun by the same executor take every message
    before the next one on their topic arrives, in recorded order. Per topic, at most half
    the writer's history depth may be unacknowledged (`wait_for_all_acked`): a KEEP_LAST
    writer never overwrites a sample a reader still lacks. In one process acknowledgements
    are immediate, so this never holds the replay back; from another process they come
    with Fast DDS's writer heartbeat (every 3 s by default), which is why per-message
    acknowledgement pacing is not used: it would replay 1 message per 3 s across
    processes. An acknowledgement means "in the reader's history", not "processed": a
    subscriber in another process that is slower than the replay keeps up only within its
    own history depth (5000 on the lock-step topics), and a recorder there may time a
    stampless message by a later /clock than the original did; use rate > 0 (e.g. 5) when
    another process must see the exact interleaving. An acknowledgement that takes longer
    than `ack_timeout` is given up with a warning.

`start_time`/`end_time` (s of sim time, -1 open) bound the log times replayed; the stampless
one-shot data (/acls/scenario, /acls/parameters) is still published first, so that nodes
configured by the scenario work on a window. `min_subscribers` waits
(up to `wait_timeout` s, then starts with a warning) until every replayed topic has that
many matched subscribers; the leading stampless messages go out as soon as their own
topics have them, because a node may choose its other subscriptions from the scenario
(guidance and MPC subscribe the deck they are told to read). `main` keeps the node alive
for `linger` s after the end: Fast DDS drops the samples a reader has not taken yet when
their writer leaves. The node publishes nothing of its own (no /acls/parameters), so a
recording of the replay holds only the replayed messages. Spin it with a
SingleThreadedExecutor (as `main` does): rclpy's EventsExecutor runs the rate-0 timer back
to back without serving other nodes in between.

A truncated file (the recorder was killed: no summary/footer) is replayed as far as it is
readable, with a warning; a file that is not one of our runs is refused (exit code 2, one
line on stderr, no traceback). `finished` (an rclpy Future) is done, with the number of
messages published, once the last message was published and acknowledged (or
`ack_timeout` passed).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future

from acls_graph import topics as graph
from acls_graph.node.parameters import ParameterError, declare_settings
from acls_graph.node.qos import message_class, profile
from acls_graph.node.runtime import spin_until
from acls_graph.recording import RawMessage, RunFileError, UnknownTopicError, plan_replay
from acls_graph.spec import Setting

REPLAY_SETTINGS = (
    Setting("input", str, "", doc="path of the run's directory or .mcap file"),
    Setting("rate", float, 1.0, 0.0, 10000.0,
            doc="1 real speed, 0.5 half, 10 ten times; 0 as fast as subscribers acknowledge"),
    Setting("start_time", float, -1.0, -1.0, 1e9, unit="s", doc="first sim time replayed (-1: from the start)"),
    Setting("end_time", float, -1.0, -1.0, 1e9, unit="s", doc="last sim time replayed (-1: to the end)"),
    Setting("clock", bool, True, doc="republish the recorded /clock also when topics does not name it"),
    Setting("min_subscribers", int, 0, 0, 1000, doc="wait for this many subscribers on every replayed topic"),
    Setting("wait_timeout", float, 30.0, 0.0, 3600.0, unit="s",
            doc="start anyway (with a warning) after waiting this long for subscribers"),
    Setting("ack_timeout", float, 5.0, 0.0, 3600.0, unit="s",
            doc="rate 0 and at the end: longest wait for a topic's acknowledgements"),
    Setting("linger", float, 2.0, 0.0, 3600.0, unit="s",
            doc="main(): keep the publishers this long after the end (readers drop samples of a writer "
                "that left before they took them)"),
)
TOPICS_PARAMETER = "topics"
TICK_PERIOD = 0.002            # s, wall, the timer of rate > 0
KEEP_ALL_WINDOW = 1000         # rate 0: unacknowledged messages allowed on a KEEP_ALL writer
_NS = 1_000_000_000


class ReplayError(RunFileError):
    """The run cannot be replayed (a type that is not installed, nothing selected, ...)."""


# --------------------------------------------------------------------------------------------- node

def _topics_value(value) -> tuple[str, ...]:
    """The `topics` parameter: a string array (or one comma-separated string); empty = all."""
    if value is None or value == "" or (isinstance(value, (list, tuple, bytes)) and len(value) == 0):
        return ()
    if isinstance(value, str):
        value = [v for v in value.replace(",", " ").split()]
    if not all(isinstance(v, str) and v for v in value):
        raise ParameterError(f"replay: parameter topics: got {value!r}; allowed: a string array of topic names")
    return tuple(dict.fromkeys(v if v.startswith("/") else "/" + v for v in value))


class ReplayNode(Node):
    """Republishes the run named by parameter `input`; `finished` is done when all went out."""

    def __init__(self, **kwargs):
        super().__init__("replay", **kwargs)
        # `topics` is a string array, which a Setting cannot declare: declared here, before the settings
        # (declare_settings accepts overrides of parameters the node has already declared).
        self.declare_parameter(TOPICS_PARAMETER, [], ParameterDescriptor(
            dynamic_typing=True, description="topics replayed (string array; empty: all)",
            additional_constraints="a string array of recorded topic names; empty: all"))
        self.settings = declare_settings(self, REPLAY_SETTINGS)
        self.add_on_set_parameters_callback(
            lambda params: SetParametersResult(
                successful=all(p.name != TOPICS_PARAMETER for p in params),
                reason="topics is read at start; restart the node to change it"))
        self.selected_topics = _topics_value(self.get_parameter(TOPICS_PARAMETER).value)
        s = self.settings
        if not s["input"]:
            raise ParameterError("replay: parameter input: missing; allowed: the path of a run's directory or "
                                 ".mcap file")
        if s["start_time"] >= 0 and s["end_time"] >= 0 and s["end_time"] < s["start_time"]:
            raise ParameterError(f"replay: parameter end_time: {s['end_time']:g} s is before start_time "
                                 f"{s['start_time']:g} s")
        self.input = Path(s["input"]).expanduser()
        self.rate = s["rate"]
        self.finished = Future()
        self.published = 0
        start, end = (None if s[key] < 0 else round(s[key] * _NS) for key in ("start_time", "end_time"))
        try:       # RunFileError for what is not one of our runs
            plan = plan_replay(self.input, self.selected_topics, start, end, s["clock"])
        except UnknownTopicError as error:
            raise ParameterError(f"replay: parameter topics: {error}") from None
        self.complete = plan.complete
        if not self.complete:
            self.get_logger().warning(
                f"{plan.path} is an INCOMPLETE recording ({plan.problem}); replaying what is readable")
        self.queue = plan.queue
        self.total = len(self.queue)
        if not self.queue:
            raise ReplayError(f"{self.input}: no message selected (topics {list(self.selected_topics) or 'all'}, "
                              f"start {s['start_time']:g} s, end {s['end_time']:g} s)")
        self.publishers_by_topic = {}
        for name in sorted({m.topic for _, m in self.queue}):
            topic = plan.topics[name]
            try:
                message_type = message_class(topic.type_name)
            except ImportError as error:
                raise ReplayError(str(error)) from None
            self.publishers_by_topic[name] = self.create_publisher(message_type, name, profile(topic.qos))
        self._stamped = {name: plan.topics[name].stamped for name in self.publishers_by_topic}
        self._index = 0
        self._early: set[int] = set()     # queue positions published before the start
        self._started_at: float | None = None        # wall (monotonic) of the first message
        self._first_ns = self.queue[0][0]
        self._wait_started = time.monotonic()
        # rate 0 flow control: at most half a writer's history unacknowledged (a KEEP_LAST writer would
        # otherwise overwrite samples a reader has not acknowledged yet)
        self._window = {name: max(1, plan.topics[name].qos.depth // 2)
                        if plan.topics[name].qos.history == "keep_last" else KEEP_ALL_WINDOW
                        for name in self.publishers_by_topic}
        self._unacked = {topic: 0 for topic in self.publishers_by_topic}
        self._blocked_since: float | None = None
        self._draining_since: float | None = None
        self._warned_lag = False
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = self.create_timer(0.0 if self.rate == 0 else TICK_PERIOD, self._tick, clock=wall)
        counts = {}
        for _, message in self.queue:
            counts[message.topic] = counts.get(message.topic, 0) + 1
        span = (self.queue[-1][0] - self._first_ns) / _NS
        pace = "as fast as subscribers acknowledge" if self.rate == 0 else f"at rate {self.rate:g}"
        self.get_logger().info(f"replaying {self.total} messages on {len(counts)} topics ({span:.2f} s of sim "
                               f"time) from {self.input} {pace}")

    # ---------------------------------------------------------------- publishing

    def _subscribers_ready(self) -> bool:
        need = self.settings["min_subscribers"]
        if need <= 0:
            return True
        if all(p.get_subscription_count() >= need for p in self.publishers_by_topic.values()):
            return True
        if time.monotonic() - self._wait_started > self.settings["wait_timeout"]:
            short = sorted(t for t, p in self.publishers_by_topic.items() if p.get_subscription_count() < need)
            self.get_logger().warning(f"starting without {need} subscriber(s) on {', '.join(short)} after "
                                      f"{self.settings['wait_timeout']:g} s")
            return True
        return False

    def _publish_leading_stampless(self) -> None:
        """Before the start: the stampless messages at the head of the queue, once their topics have their
        subscribers (the scenario configures the nodes that wait for the rest)."""
        need = self.settings["min_subscribers"]
        for index in range(self._index, self.total):
            log_time, message = self.queue[index]
            if log_time != self._first_ns:
                return
            publisher = self.publishers_by_topic[message.topic]
            if (not self._stamped[message.topic] and index not in self._early
                    and publisher.get_subscription_count() >= need):
                self._publish(message)
                self._early.add(index)

    def _skip_early(self) -> None:
        while self._index < self.total and self._index in self._early:
            self._index += 1

    def _window_open(self, topic: str) -> bool:
        """rate 0: may another message go out on `topic`? Not while `window` messages are unacknowledged."""
        if self._unacked[topic] < self._window[topic]:
            return True
        publisher = self.publishers_by_topic[topic]
        if publisher.wait_for_all_acked(Duration(nanoseconds=0)):
            self._unacked[topic] = 0
            self._blocked_since = None
            return True
        now = time.monotonic()
        if self._blocked_since is None:
            self._blocked_since = now
        elif now - self._blocked_since > self.settings["ack_timeout"]:
            self.get_logger().warning(f"{topic}: {self._unacked[topic]} messages not acknowledged within "
                                      f"{self.settings['ack_timeout']:g} s; going on")
            self._unacked[topic] = 0
            self._blocked_since = None
            return True
        # another process acknowledges with the writer's next heartbeat: wait a little instead of spinning
        if publisher.wait_for_all_acked(Duration(nanoseconds=1_000_000)):
            self._unacked[topic] = 0
            self._blocked_since = None
            return True
        return False

    def _publish(self, message: RawMessage) -> None:
        publisher = self.publishers_by_topic[message.topic]
        publisher.publish(message.data)
        self._unacked[message.topic] += 1
        self.published += 1

    def _tick(self) -> None:
        if self.finished.done():
            return
        if self._started_at is None:
            self._publish_leading_stampless()
            if not self._subscribers_ready():
                return
            self._started_at = time.monotonic()
        if self._index < self.total:
            if self.rate == 0:
                self._publish_acked_batch()
            else:
                self._publish_due()
        if self._index >= self.total:
            self._drain()

    def _publish_acked_batch(self) -> None:
        """At most one message per topic, within the ack window; /clock and stampless messages start a batch.

        A subscriber spun by the same executor takes what one batch published before the next
        batch goes out, one message per subscription in its own subscription order; starting
        a batch at /clock and at stampless messages keeps each stampless message (which a
        recorder times by the latest /clock) between the same two /clock ticks as recorded.
        """
        used: set[str] = set()
        while self._index < self.total:
            self._skip_early()
            if self._index >= self.total:
                return
            _, message = self.queue[self._index]
            starts_batch = message.topic == graph.CLOCK.name or not self._stamped[message.topic]
            if message.topic in used or (used and starts_batch):
                return
            if not self._window_open(message.topic):
                return
            self._publish(message)
            used.add(message.topic)
            self._index += 1

    def _publish_due(self) -> None:
        elapsed_ns = (time.monotonic() - self._started_at) * self.rate * _NS
        due = self._first_ns + elapsed_ns
        while self._index < self.total and self.queue[self._index][0] <= due:
            if self._index not in self._early:
                self._publish(self.queue[self._index][1])
            self._index += 1
        if self._index < self.total and not self._warned_lag and due - self.queue[self._index][0] > 0.5 * _NS:
            self._warned_lag = True
            self.get_logger().warning("replay is running late (more than 0.5 s of sim time behind)")

    def _drain(self) -> None:
        """After the last message: done once every publisher's messages are acknowledged (or ack_timeout)."""
        now = time.monotonic()
        if self._draining_since is None:
            self._draining_since = now
        acked = all(p.wait_for_all_acked(Duration(nanoseconds=0)) for p in self.publishers_by_topic.values())
        if not acked and now - self._draining_since <= self.settings["ack_timeout"]:
            return
        if not acked:
            self.get_logger().warning(f"not every message acknowledged within {self.settings['ack_timeout']:g} s")
        self._timer.cancel()
        wall = now - (self._started_at or now)
        note = "" if self.complete else " (INCOMPLETE recording: replayed what was readable)"
        self.get_logger().info(f"replayed {self.published} messages in {wall:.2f} s wall{note}")
        self.finished.set_result(self.published)


# --------------------------------------------------------------------------------------------- main

def _parse_arguments(argv: list[str]) -> argparse.Namespace:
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
    parser.add_argument("--no-clock", action="store_true", help="do not add /clock to --topics")
    parser.add_argument("--linger", type=float, help="s to keep publishing endpoints after the end (default 2)")
    return parser.parse_args(argv)


def overrides_from_arguments(args: argparse.Namespace) -> list:
    from rclpy.parameter import Parameter
    values = {"input": args.input, "rate": args.rate, "start_time": args.start, "end_time": args.end,
              "min_subscribers": args.min_subscribers, "topics": args.topics, "linger": args.linger}
    if args.no_clock:
        values["clock"] = False
    return [Parameter(name, value=value) for name, value in values.items() if value is not None]


def main(args: list[str] | None = None) -> int:
    from rclpy.utilities import remove_ros_args

    argv = sys.argv if args is None else ["replay", *args]
    options = _parse_arguments(remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    node = None
    code = 0
    executor = None
    try:
        node = ReplayNode(parameter_overrides=overrides_from_arguments(options))
        executor = SingleThreadedExecutor()      # the replay's timer runs back to back at rate 0
        executor.add_node(node)
        spin_until(executor, node.finished)
        if not node.finished.done():
            code = 130
        elif node.settings["linger"] > 0:        # subscribers in other processes may still be taking samples
            spin_until(executor, Future(), node.settings["linger"])
    except (RunFileError, ParameterError) as error:
        print(f"error: {error}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
