"""replay: republish a recorded run (its directory or MCAP file) onto the original topics, types and QoS.

    ros2 run acls_graph replay RUN [--rate R] [--topics T ...] [--start S] [--end E] [--min-subscribers N]
    ros2 run acls_graph replay --ros-args -p input:=RUN -p rate:=0.0 -p "topics:=['/acls/uav_state']"
    python -m acls_graph.replay RUN ...          (the same command line)

What goes out (the selected topics plus the recorded /clock unless `clock` is false, so
`use_sim_time` subscribers follow the recorded sim time), in which order, with which QoS and
when (`rate`, the acknowledgement window at rate 0, the wait for `min_subscribers`) is decided
ROS-free by `acls_graph.recording.replay` (`plan_replay`, `ReplayPacer`: see there). This node
declares the settings, creates a publisher per replayed topic and lends them to the pacer from
a steady-clock timer. Every message goes out as its recorded CDR bytes (`Publisher.publish(bytes)`
publishes raw, no deserialisation) with the type named by its channel's schema.

`start_time`/`end_time` (s of sim time, -1 open) bound the log times replayed; the stampless
one-shot data (/acls/scenario, /acls/parameters) still goes first, so that nodes configured by
the scenario work on a window. `main` keeps the node alive for `linger` s after the end: Fast
DDS drops the samples a reader has not taken yet when their writer leaves. The node publishes
nothing of its own (no /acls/parameters), so a recording of the replay holds only the replayed
messages. Spin it with a SingleThreadedExecutor (as `main` does): rclpy's EventsExecutor runs
the rate-0 timer back to back without serving other nodes in between.

A truncated file (the recorder was killed: no summary/footer) is replayed as far as it is
readable, with a warning; a file that is not one of our runs is refused (exit code 2, one line
on stderr, no traceback). `finished` (an rclpy Future) is done, with the number of messages
published, once the last one was published and acknowledged (or `ack_timeout` passed).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from acls_graph.node.parameters import ParameterError, declare_settings
from acls_graph.node.qos import message_class, profile
from acls_graph.node.runtime import spin_until
from acls_graph.recording import Endpoints, ReplayPacer, RunFileError, UnknownTopicError, plan_replay, topic_names
from acls_graph.recording.replay import replay_settings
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
            doc="give up (exit code 1, naming the topics short of subscribers) after waiting this long for them"),
    Setting("ack_timeout", float, 5.0, 0.0, 3600.0, unit="s",
            doc="rate 0 and at the end: longest wait for a topic's acknowledgements"),
    Setting("linger", float, 2.0, 0.0, 3600.0, unit="s",
            doc="main(): keep the publishers this long after the end (readers drop samples of a writer "
                "that left before they took them)"),
)
TOPICS_PARAMETER = "topics"
_NS = 1_000_000_000


class ReplayError(RunFileError):
    """The run cannot be replayed (a type that is not installed, nothing selected, ...)."""


# --------------------------------------------------------------------------------------------- node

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
        try:
            self.selected_topics = topic_names(self.get_parameter(TOPICS_PARAMETER).value)
        except ValueError as error:
            raise ParameterError(f"replay: parameter topics: {error}") from None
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
        start, end = (None if s[key] < 0 else round(s[key] * _NS) for key in ("start_time", "end_time"))
        try:       # RunFileError for what is not one of our runs
            plan = plan_replay(self.input, self.selected_topics, start, end, s["clock"])
        except UnknownTopicError as error:
            raise ParameterError(f"replay: parameter topics: {error}") from None
        self.complete = plan.complete
        if not self.complete:
            self.get_logger().warning(
                f"{plan.path} is an INCOMPLETE recording ({plan.problem}); replaying what is readable")
        if not plan.queue:
            raise ReplayError(f"{self.input}: no message selected (topics {list(self.selected_topics) or 'all'}, "
                              f"start {s['start_time']:g} s, end {s['end_time']:g} s)")
        self.publishers_by_topic = {}
        for name in plan.sent_topics:
            topic = plan.topics[name]
            try:
                message_type = message_class(topic.type_name)
            except ImportError as error:
                raise ReplayError(str(error)) from None
            self.publishers_by_topic[name] = self.create_publisher(message_type, name, profile(topic.qos))
        publishers = self.publishers_by_topic
        endpoints = Endpoints(
            subscribers=lambda topic: publishers[topic].get_subscription_count(),
            acked=lambda topic, wait: publishers[topic].wait_for_all_acked(Duration(nanoseconds=round(wait * _NS))),
            publish=lambda message: publishers[message.topic].publish(message.data),
            warn=self.get_logger().warning, info=self.get_logger().info)
        self.pacer = ReplayPacer(plan, self.rate, endpoints, time.monotonic, min_subscribers=s["min_subscribers"],
                                 wait_timeout=s["wait_timeout"], ack_timeout=s["ack_timeout"])
        self._timer = self.create_timer(self.pacer.period, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        pace = "as fast as subscribers acknowledge" if self.rate == 0 else f"at rate {self.rate:g}"
        self.get_logger().info(f"replaying {self.total} messages on {len(self.publishers_by_topic)} topics "
                               f"({self.pacer.span:.2f} s of sim time) from {self.input} {pace}")

    @property
    def total(self) -> int:
        """Messages selected for the replay."""
        return self.pacer.total

    def _tick(self) -> None:
        if self.finished.done() or not self.pacer.tick():
            return
        self._timer.cancel()
        if self.pacer.gave_up is not None:
            self.get_logger().error(self.pacer.gave_up)
            self.finished.set_result(None)
            return
        note = "" if self.complete else " (INCOMPLETE recording: replayed what was readable)"
        published = self.pacer.published
        self.get_logger().info(f"replayed {published} messages in {self.pacer.duration:.2f} s wall{note}")
        self.finished.set_result(published)


# --------------------------------------------------------------------------------------------- main

def main(args: list[str] | None = None) -> int:
    """The command line (`acls_graph.recording.replay.replay_settings`) with ROS arguments; the exit code."""
    from rclpy.utilities import remove_ros_args

    argv = sys.argv if args is None else ["replay", *args]
    overrides = [Parameter(name, value=value) for name, value in replay_settings(remove_ros_args(argv)[1:]).items()]
    rclpy.init(args=argv)
    node = None
    code = 0
    executor = None
    try:
        node = ReplayNode(parameter_overrides=overrides)
        executor = SingleThreadedExecutor()      # the replay's timer runs back to back at rate 0
        executor.add_node(node)
        spin_until(executor, node.finished)
        if not node.finished.done():
            code = 130
        elif node.finished.result() is None:     # gave up waiting for subscribers (logged)
            code = 1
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
