"""The run recorder: every run topic into one MCAP file, deterministic in sim time, in a rosbag2 bag directory.

Subscribes raw (CDR bytes) to the topic table's run topics and every registered controller kind's answers
(`acls_graph.controllers.run_topics`), each with its own QoS, and hands the bytes to
`acls_graph.recording.RunWriter`. The scenario and each node's parameters are stored as metadata records
(`scenario`, `parameters:<node>`), next to a `run` record. When the supervisor's /acls/touchdown result has
arrived, the controllers' answers to states after the result's step are dropped at finish, so that
repeated runs record the same messages however long the graph kept running after the end.

The run counts as completely recorded (`completed`) by `recording.run_end`'s rule. The flight does not wait
for the recorder: one stopped for a while (a debugger, a swap storm) gets what it missed as the writers'
reliable re-sends, and waits for them while the writer is there.

The file is finished (summary, footer) and rosbag2's metadata.yaml written beside it on `destroy_node()`, and
by `main` on a stop signal or the launcher's death: a readable bag after any of them (`ros2 bag info DIR`).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from acls_graph import controllers
from acls_graph import topics as graph
from acls_graph.node import signals
from acls_graph.node.parameters import ParameterError, declare_settings
from acls_graph.node.qos import message_class, topic_qos
from acls_graph.node.runtime import TEARDOWN_GRACE, make_executor, spin_until, take_all_raw
from acls_graph.recording import RunWriter, write_bag_metadata
from acls_graph.recording.run_end import QUIET, RunEnd, end_filter, parameters_node, run_record, scenario_time_step
from acls_graph.spec import Setting

RECORDER_SETTINGS = (
    Setting("output", str, "run.mcap", doc="path of the .mcap file written (parent directory created)"),
    Setting("exit_when_complete", bool, False, doc="finish the file and stop once the run's end is recorded"),
)
SETTINGS = RECORDER_SETTINGS
END_CHECK_PERIOD = 0.1      # s of wall time between checks for publishers gone, once the result is in


class RecorderNode(Node):
    """Records the run topics (controllers.run_topics()) to the MCAP file named by parameter `output`."""

    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        self.settings = declare_settings(self, RECORDER_SETTINGS)
        self.topics = controllers.run_topics()
        self.output = Path(self.settings["output"]).expanduser().resolve()
        self.writer = RunWriter(self.output, self.topics, held_topics=(graph.PARAMETERS.name,),
                                awaited_topics=(graph.SCENARIO.name,))
        self.scenario_yaml: str | None = None
        self.result = None             # acls_msgs/TouchdownResult once it has arrived
        self.completed = Future()      # True once RunEnd says the run is all in; False at finish if never
        self.end = RunEnd()
        self._end_check = None         # a wall-clock timer, once the result is in
        self._gone: set[str] = set()   # end topics without a publisher at the last check, drained since
        self._last_end_message = 0.0   # wall time (monotonic) of the newest end topic's message after the result
        try:
            self._by_topic = {
                topic.name: self.create_subscription(message_class(topic.type_name), topic.name,
                                                     lambda data, name=topic.name: self._on_message(name, data),
                                                     topic_qos(topic), raw=True)
                for topic in self.topics}
            self.get_logger().info(f"recording {len(self._by_topic)} topics to {self.output}")
        except BaseException:          # e.g. Ctrl-C while starting: main never gets the node to finish
            self.writer.finish()
            raise

    @property
    def counts(self) -> dict[str, int]:
        """Messages per topic: received so far during the run; written to the file once finished."""
        return dict(self.writer.counts if self.writer.finished else self.writer.added)

    @property
    def finished(self) -> bool:
        return self.writer.finished

    def _string(self, data: bytes) -> str:
        return deserialize_message(data, message_class(graph.SCENARIO.type_name)).data

    def _on_message(self, topic: str, data: bytes) -> None:
        if self.writer.finished:
            return
        self.end.saw(topic, self.writer.add(topic, data))
        if topic == graph.SCENARIO.name:
            self.scenario_yaml = self._string(data)
            self.writer.add_metadata("scenario", {"yaml": self.scenario_yaml})
            if self.result is not None:          # the end step's time depends on the scenario's time step
                self._expect_end()
        elif topic == graph.PARAMETERS.name:
            text = self._string(data)
            node = parameters_node(text)
            if node is None:
                self.get_logger().warning(f"parameters message is not a YAML mapping: {text[:80]!r}")
            self.writer.add_metadata(f"parameters:{node or 'unknown'}", {"yaml": text})
        elif topic == graph.TOUCHDOWN.name:
            self.result = deserialize_message(data, message_class(graph.TOUCHDOWN.type_name))
            self._expect_end()
            self.get_logger().info(f"run ended: {self.result.outcome_name} at step {self.result.step}")
            if self._end_check is None:
                # on the wall clock: sim time stands still once the run has ended
                self._end_check = self.create_timer(END_CHECK_PERIOD, self._check_end,
                                                    clock=Clock(clock_type=ClockType.STEADY_TIME))
        elif self.result is not None and topic in self.end.topics:
            self._last_end_message = time.monotonic()
        self._check_end(seen_gone=False)

    def _expect_end(self) -> None:
        step = int(self.result.step)
        self.writer.end_step_filter = end_filter(step, self.scenario_yaml)
        self.end.expect(step, scenario_time_step(self.scenario_yaml), self.result.outcome_name == "aborted")
        self._last_end_message = time.monotonic()

    def _check_end(self, seen_gone: bool = True) -> None:
        if self.result is None or self.completed.done():
            return
        if seen_gone:
            gone = [topic for topic in self.end.topics if self.count_publishers(topic) == 0]
            self._gone = set()
            for topic in gone:
                # with its publishers gone nothing else is to come, but the subscription may still hold
                # thousands (the executor takes one message per subscription and wait)
                for data in take_all_raw(self._by_topic[topic]):
                    self._on_message(topic, data)
                self._gone.add(topic)       # only once drained: a message taken meanwhile checks the end too
        # a topic nobody publishes and none of whose messages came counts as gone on every message too
        silent = {t for t in self.end.topics if t not in self.end.latest_ns and self.count_publishers(t) == 0}
        quiet = seen_gone and time.monotonic() - self._last_end_message >= QUIET
        if not self.completed.done() and self.end.complete(self._gone | silent, quiet):
            self._end_check.cancel()
            self.completed.set_result(True)
            if self.settings["exit_when_complete"]:
                self.finish()
                rclpy.try_shutdown(context=self.context)   # main's spin returns; the process exits

    def finish(self) -> None:
        """Write the rest, the metadata and the summary; close the file; write metadata.yaml. Idempotent."""
        if self.writer.finished:
            return
        run, keep = run_record(self.scenario_yaml, self.result, self.context.get_domain_id(), self.run_id)
        self.writer.add_metadata("run", run)
        self.writer.finish(end_step_filter=keep)
        if not self.completed.done():
            self.completed.set_result(False)
        total = sum(self.writer.counts.values())
        dropped = sum(self.writer.dropped.values())
        self.get_logger().info(f"wrote {total} messages to {self.output}"
                               + (f" ({dropped} controller messages after the end step dropped)" if dropped else ""))
        try:
            write_bag_metadata(self.output)
        except OSError as error:     # the MCAP file stands on its own; only `ros2 bag` on the directory is lost
            self.get_logger().warning(f"{self.output.parent}: cannot write the bag's metadata.yaml: {error}")

    def destroy_node(self):
        try:
            self.finish()
        finally:
            super().destroy_node()


def main(args=None):
    # A stop signal (also the launcher's death: SIGTERM) ends the spin between callbacks (signals.deferred), never
    # half way through adding a message to a chunk; the file is then finished. exit_when_complete ends it too.
    signals.die_with_launcher(finish_first=True)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = RecorderNode()
        executor = make_executor()
        executor.add_node(node)
        with signals.deferred():
            spin_until(executor, None, until=signals.orphaned)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParameterError as error:
        print(f"recorder: {error}", file=sys.stderr)
        return 2
    except Exception:
        # A shutdown (signal, or exit_when_complete) racing the executor's wait surfaces as an RCLError
        # on the invalidated context; that is a normal end, anything else is not.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            try:
                node.finish()
            finally:
                signals.end_within(TEARDOWN_GRACE)      # the file is finished: the rest may not hang the launch
                node.destroy_node()
        signals.exit_if_orphaned()      # the file is finished: nothing else is worth waiting for
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
