"""The run recorder: every run topic into one MCAP file, deterministic in sim time, in a rosbag2 bag directory.

Subscribes raw (CDR bytes, no deserialisation) to every topic of the topic table
(`acls_graph.topics.RUN_TOPICS`) with the topic's own QoS and hands the bytes to
`acls_graph.recording.RunWriter`. The scenario and each node's parameters are
also stored as metadata records (`scenario`, `parameters:<node>`), next to a
`run` record. When the supervisor's /acls/touchdown result has arrived, the
controllers' answers to states after the result's step are dropped at
finish, so that repeated runs record the same messages however long the
graph kept running after the end.

The run counts as completely recorded (`completed`) once the result is in and
every lock-step topic has either reached the run's end or lost its last
publisher. The flight does not wait for the recorder, so a recorder that was
stopped for a while (a debugger, a swap storm) gets what it missed as the
writers' reliable re-sends, which come with their heartbeats: it waits for
them as long as the writer is there. A topic that ends early (a node silenced
or lost, the MPC never reached) is complete when its publishers have left,
and nodes leave only once their readers have acknowledged what they sent
(`acls_graph.node.runtime.flush`).

The file is finished (summary, footer) and rosbag2's metadata.yaml written beside
it on `destroy_node()`, and by `main` on Ctrl-C (SIGINT) and SIGTERM, so the
directory is a readable bag after either (`ros2 bag info DIR`).
"""
from __future__ import annotations

import sys
from pathlib import Path

import rclpy
import yaml
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from acls_graph import topics as graph
from acls_graph.node.parameters import ParameterError, declare_settings
from acls_graph.node.qos import message_class, topic_qos
from acls_graph.recording import RunWriter, end_of_run_filter, write_bag_metadata
from acls_graph.spec import Setting

RECORDER_SETTINGS = (
    Setting("output", str, "run.mcap", doc="path of the .mcap file written (parent directory created)"),
    Setting("exit_when_complete", bool, False, doc="finish the file and stop once the run's end is recorded"),
)
SETTINGS = RECORDER_SETTINGS
DEFAULT_TIME_STEP = 0.02
# the controllers' answers to the states: dropped after the run's last step
CONTROLLER_TOPICS = tuple(t.name for t in graph.CONTROLLER_TOPICS)
# topics whose message for the end step must be in (while they have a publisher) before the run counts as
# completely recorded
END_TOPICS = tuple(t.name for t in graph.RUN_TOPICS if t.role in (graph.Role.CLOCK, graph.Role.LOCK_STEP))
END_CHECK_PERIOD = 0.1      # s of wall time between checks for publishers gone, once the result is in
# published with each state (the end step's state included), not in answer to one
STATE_TOPICS = (graph.CLOCK.name, graph.UAV_STATE.name, graph.DECK_STATE.name, graph.DECK_MEASUREMENT.name)


def _time_step(scenario_yaml: str | None) -> float:
    if not scenario_yaml:
        return DEFAULT_TIME_STEP
    try:
        data = yaml.safe_load(scenario_yaml)
        value = float((data.get("simulation") or {}).get("time_step", DEFAULT_TIME_STEP))
    except (yaml.YAMLError, AttributeError, TypeError, ValueError):
        return DEFAULT_TIME_STEP
    return value if value > 0 else DEFAULT_TIME_STEP


class RecorderNode(Node):
    """Records graph.RUN_TOPICS to the MCAP file named by parameter `output`."""

    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        self.settings = declare_settings(self, RECORDER_SETTINGS)
        self.output = Path(self.settings["output"]).expanduser().resolve()
        self._topics = {t.name: t for t in graph.RUN_TOPICS}
        self.writer = RunWriter(self.output, graph.RUN_TOPICS, held_topics=(graph.PARAMETERS.name,),
                                awaited_topics=(graph.SCENARIO.name,))
        self.scenario_yaml: str | None = None
        self.result = None             # acls_msgs/TouchdownResult once it has arrived
        # done (True) once the result and, on each END_TOPICS topic that carried messages, the message for
        # the result's step have arrived; done (False) at finish if that never happened
        self.completed = Future()
        self._latest_ns: dict[str, int] = {}
        self._end_check = None         # a wall-clock timer, once the result is in
        self._gone: set[str] = set()   # END_TOPICS without a publisher at the last check, drained since
        try:
            self._by_topic = {
                topic.name: self.create_subscription(message_class(topic.type_name), topic.name,
                                                     lambda data, name=topic.name: self._on_message(name, data),
                                                     topic_qos(topic), raw=True)
                for topic in graph.RUN_TOPICS}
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
        log_time = self.writer.add(topic, data)
        if topic in END_TOPICS:
            self._latest_ns[topic] = max(log_time, self._latest_ns.get(topic, log_time))
        if topic == graph.SCENARIO.name:
            self.scenario_yaml = self._string(data)
            self.writer.add_metadata("scenario", {"yaml": self.scenario_yaml})
            if self.result is not None:          # the end step's time depends on the scenario's time step
                self.writer.end_step_filter = self._end_filter()
        elif topic == graph.PARAMETERS.name:
            text = self._string(data)
            try:
                node = str(yaml.safe_load(text).get("node", "unknown"))
            except (yaml.YAMLError, AttributeError):
                node = "unknown"
                self.get_logger().warning(f"parameters message is not a YAML mapping: {text[:80]!r}")
            self.writer.add_metadata(f"parameters:{node}", {"yaml": text})
        elif topic == graph.TOUCHDOWN.name:
            self.result = deserialize_message(data, message_class(graph.TOUCHDOWN.type_name))
            self.writer.end_step_filter = self._end_filter()
            self.get_logger().info(f"run ended: {self.result.outcome_name} at step {self.result.step}")
            if self._end_check is None:
                # on the wall clock: sim time stands still once the run has ended
                self._end_check = self.create_timer(END_CHECK_PERIOD, self._check_end,
                                                    clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._check_end(seen_gone=False)

    def _check_end(self, seen_gone: bool = True) -> None:
        if self.result is None or self.completed.done():
            return
        if seen_gone:
            gone = [topic for topic in END_TOPICS if self.count_publishers(topic) == 0]
            self._gone = set()
            for topic in gone:
                self._drain(topic)
                self._gone.add(topic)       # only once drained: a message taken meanwhile checks the end too
        if self._end_recorded(self._gone):
            self.completed.set_result(True)
            if self.settings["exit_when_complete"]:
                self.finish()
                rclpy.try_shutdown(context=self.context)   # main's spin returns; the process exits

    def _drain(self, topic: str) -> None:
        """Take what a topic's subscription still holds: with its publishers gone, nothing else is to come.

        The executor takes one message per subscription and wait, so a recorder catching up holds thousands.
        """
        subscription = self._by_topic[topic]
        while not self.writer.finished:
            with subscription.handle:
                taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
            if taken is None:
                return
            self._on_message(topic, taken[0])

    def _end_recorded(self, left: set[str]) -> bool:
        """Every END_TOPICS topic has reached the end of the run, or its publishers have `left`.

        The run ends with the state after the result's step (clock, UAV and deck state, and the
        supervisor's final status answering it); the controllers' topics end at the result's step. An
        aborted run may have no final status (the sim aborts when the supervisor is silent).
        """
        time_step = _time_step(self.scenario_yaml)
        step_ns = round(time_step * 1e9)
        end_ns = round(int(self.result.step) * time_step * 1e9) - step_ns // 2
        after = set(STATE_TOPICS)
        if self.result.outcome_name != "aborted":
            after.add(graph.SUPERVISOR_STATUS.name)

        def ended(topic: str) -> bool:
            if topic not in self._latest_ns:        # nothing sent, or nothing to send
                return topic in left or self.count_publishers(topic) == 0
            return topic in left or self._latest_ns[topic] >= (end_ns + step_ns if topic in after else end_ns)

        return all(ended(topic) for topic in END_TOPICS)

    def _end_filter(self):
        return end_of_run_filter(int(self.result.step), _time_step(self.scenario_yaml), CONTROLLER_TOPICS)

    def finish(self) -> None:
        """Write the rest, the metadata and the summary; close the file; write metadata.yaml. Idempotent."""
        if self.writer.finished:
            return
        run = {"recorder": "acls", "profile": "ros2", "format": "1",
               "topics": ",".join(sorted(self._topics)),
               "time_step": repr(_time_step(self.scenario_yaml)),
               "scenario_received": str(self.scenario_yaml is not None).lower(),
               "result_received": str(self.result is not None).lower()}
        keep = None
        if self.result is not None:
            keep = self._end_filter()
            run.update(outcome=self.result.outcome_name, end_step=str(int(self.result.step)),
                       end_stamp_ns=str(keep.end_ns))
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
    # rclpy's own handlers: SIGINT raises KeyboardInterrupt, SIGTERM shuts the context down (spin then
    # raises ExternalShutdownException); both wake the executor. A Python-level signal.signal(SIGTERM)
    # handler would replace rclpy's and only run once something else woke the wait.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.ALL)
    node = None
    try:
        node = RecorderNode()
        # Bounded waits: a shutdown that lands before the executor waits (a signal during start-up)
        # is still seen within half a second.
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.5)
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
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
