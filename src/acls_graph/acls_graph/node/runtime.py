"""What every node's process shares: sim-time stamps, joining messages of one step, the executor, and main().

Nodes never ask the clock what step it is: each message carries its step and
its sim-time stamp (t = step * Ts) and answers copy them forward, so the graph
is deterministic whatever the scheduling.
"""
from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable

import rclpy
from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from acls_graph.topics import Topic

from . import signals
from .parameters import ParameterError
from .qos import LivelinessWatch, subscription

FLUSH_TIMEOUT = 8.0     # s a leaving node waits for its readers' acknowledgements (re-sends come with heartbeats, 3 s)
TEARDOWN_GRACE = 3.0    # s a node's process gets to end once its work is done (its flush, the recorder's file)
START_NOTE = 5.0        # s (wall) between the notes of a node still waiting for its first step


def step_duration_ns(time_step: float) -> int:
    return int(round(time_step * 1e9))


def stamp(step: int, step_ns: int) -> Time:
    """Sim-time stamp of a step, exact in integer nanoseconds."""
    ns = step * step_ns
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_of_time(seconds: float) -> Time:
    """Sim-time stamp of an instant inside a step (e.g. the touchdown), rounded to the nanosecond."""
    ns = int(round(seconds * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_ns(time: Time) -> int:
    return time.sec * 1_000_000_000 + time.nanosec


class StepJoin:
    """Collects the messages of one step from several topics; calls back once a step is complete, in step order.

    Steps older than the one completed are dropped (in real-time mode a step
    may be overtaken; in lock-step mode none is).
    """

    def __init__(self, names: tuple[str, ...], on_complete: Callable[[int, dict], None]):
        self.names = names
        self.on_complete = on_complete
        self.pending: dict[int, dict] = {}
        self.ready = True
        self.last_completed = -1

    def add(self, name: str, step: int, msg) -> None:
        if step <= self.last_completed:
            return
        self.pending.setdefault(step, {})[name] = msg
        self.flush()

    def flush(self) -> None:
        if not self.ready:
            return
        for step in sorted(self.pending):
            if len(self.pending[step]) < len(self.names):
                continue
            for older in [s for s in self.pending if s <= step]:
                msgs = self.pending.pop(older)
                if older == step:
                    self.last_completed = step
                    self.on_complete(step, msgs)


def note_until_first_step(node, join: StepJoin) -> None:
    """Until the node's first complete step: every START_NOTE s of waiting, one log line of what it still lacks
    (the scenario, the inputs of the oldest pending step, each subscription's matched publishers), so that a
    graph that never starts names the node and the input it waits for. On a steady clock (sim time stands still
    before step 0); it only logs, so it changes no landing, and it is cancelled with the first step."""
    waited = [0]

    def note() -> None:
        if join.last_completed >= 0:
            timer.cancel()
            return
        waited[0] += 1
        oldest = min(join.pending, default=None)
        has = sorted(join.pending.get(oldest, {})) if oldest is not None else []
        inputs = (f"step {oldest} has {', '.join(has)}, lacks {', '.join(n for n in join.names if n not in has)}"
                  if oldest is not None else "no step's input received")
        matched = ", ".join(f"{s.topic_name} {s.get_publisher_count()}" for s in node.subscriptions)
        node.get_logger().info(f"waiting {waited[0] * START_NOTE:.0f} s for a first step: scenario "
                               f"{'received' if join.ready else 'not received'}; {inputs}; publishers matched: "
                               f"{matched}")

    timer = node.create_timer(START_NOTE, note, clock=Clock(clock_type=ClockType.STEADY_TIME))


def make_executor(context=None):
    """EventsExecutor where this rclpy has it (Kilted), else the single-threaded executor.

    ACLS_EXECUTOR=single forces the single-threaded executor (as on Jazzy).
    """
    if os.environ.get("ACLS_EXECUTOR", "events") != "single":
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor(context=context)
        except ImportError:
            pass
    return SingleThreadedExecutor(context=context)


def spin_until(executor, future, timeout_sec: float | None = None, context=None,
               until: Callable[[], bool] | None = None) -> bool:
    """Spin until the future is done (None: until shutdown), the timeout, a stop signal inside
    `signals.deferred()`, or `until()` holds (asked between slices); True if it is done.

    Spins in slices: rclpy's EventsExecutor busy-waits in spin() and in an
    unbounded spin_until_future_complete and then misses SIGINT, while bounded
    slices sleep and stay interruptible; a noted signal ends the spin with its slice (0.5 s at most).
    """
    from rclpy.task import Future

    future = future if future is not None else Future()
    deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
    while (rclpy.ok(context=context) and not future.done() and not signals.noted()
           and not (until is not None and until())):
        remaining = 0.5 if deadline is None else min(0.5, deadline - time.monotonic())
        if remaining <= 0:
            break
        executor.spin_until_future_complete(future, timeout_sec=remaining)
    return future.done()


def flush(node, timeout: float = FLUSH_TIMEOUT) -> list[str]:
    """Wait until every reader has acknowledged what the node's publishers sent, `timeout` wall seconds at most in
    all; the topics still unacknowledged then.

    A node leaving the graph takes what its readers have not acknowledged with it: a reader that was stopped
    for a while (the recorder in a debugger) gets what it missed as reliable re-sends, and only while the
    writer is there.
    """
    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout
    pending = []
    for publisher in list(node.publishers):
        if not publisher.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic()))):
            pending.append(publisher.topic_name)
    return pending


def leave(node, timeout: float = FLUSH_TIMEOUT, flush_first: bool = True) -> None:
    """Flush the node's publishers (saying what was not acknowledged), then destroy it; say how many messages of
    another graph it ignored (the launcher adds them up from the logs)."""
    for topic, count in sorted(node.__dict__.get("foreign", {}).items()):
        node.get_logger().warning(f"ignored {count} message{'s' * (count != 1)} of another graph on {topic}")
    if not flush_first:
        node.destroy_node()
        return
    try:
        pending = flush(node, timeout)
        if pending:
            node.get_logger().warning(f"leaving with messages not acknowledged within {timeout:g} s on "
                                      f"{', '.join(sorted(pending))} (a reader stopped or gone)")
    finally:
        node.destroy_node()


def run_node(node_class, args=None) -> int:
    """main() of a node process: init, construct (a bad parameter is an error naming it), spin, leave.

    A stop signal (SIGINT, SIGTERM, SIGHUP) ends the spin with the context still up, so that the node can flush
    its publishers before it goes (rclpy's own handlers would shut the context down first), and never in the
    middle of a callback (`signals.deferred`). The spin's bounded waits see the signal within half a second; a
    second SIGINT cuts the flush short. A node whose launcher is gone is killed by its parent-death signal
    (`signals.die_with_launcher`); where there is none, it sees it between slices (`signals.orphaned`) and
    leaves at once without the flush: its readers are going too.
    """
    signals.die_with_launcher()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    code = 0
    try:
        node = node_class()
        executor = make_executor()
        executor.add_node(node)
        with signals.deferred():
            spin_until(executor, None, until=signals.orphaned)
    except ParameterError as error:
        print(f"error: {error}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():         # a shutdown racing the executor's wait ends as an RCLError: a normal end
            raise
    finally:
        if node is not None:
            if signals.orphaned():
                node.get_logger().warning("the launcher that started this node is gone: leaving")
                leave(node, flush_first=False)
                signals.exit_if_orphaned()
            elif rclpy.ok() and code == 0:
                signals.end_within(FLUSH_TIMEOUT + TEARDOWN_GRACE)      # under the launcher's STOP_GRACE
                leave(node)
            else:
                node.destroy_node()
        rclpy.try_shutdown()
    return code


def take_all_raw(subscription) -> list[bytes]:
    """The CDR bytes of every message a raw subscription's reader holds, oldest first, taken as the executor's
    own take does (rclpy keeps no public take)."""
    taken = []
    with subscription.handle:
        while (got := subscription.handle.take_message(subscription.msg_type, True)) is not None:
            taken.append(got[0])
    return taken


def subscribe_once(node, topic: Topic, on_message: Callable) -> None:
    """Call on_message(msg) for the first message of a latched one-shot topic (e.g. the scenario) only."""
    state = {"done": False}

    def receive(msg) -> None:
        if not state["done"]:
            state["done"] = True
            on_message(msg)

    subscription(node, topic, receive)


def guarded_subscription(node, topic: Topic, check: Callable, callback: Callable,
                         on_rejected: Callable | None = None, liveliness: LivelinessWatch | None = None):
    """A subscription to a topic of the table whose messages `check` must pass (see `guarded`); with
    `liveliness`, its publishers' liveliness is judged (see `acls_graph.node.qos.subscription`)."""
    return subscription(node, topic, guarded(node, check, callback, topic.name, on_rejected), liveliness=liveliness)


def guarded(node, check: Callable, callback: Callable, label: str, on_rejected: Callable | None = None) -> Callable:
    """A subscription callback that rejects what `check` finds wrong: counted in node.rejected, logged, dropped;
    `on_rejected(msg, problem)` is told (a lock-step receiver must not wait for a better answer that never comes)."""
    counts = node.__dict__.setdefault("rejected", {})

    def receive(msg) -> None:
        problem = check(msg)
        if problem is not None:
            counts[label] = counts.get(label, 0) + 1
            node.get_logger().warning(f"rejected {label} of step {getattr(msg, 'step', '?')}: {problem} "
                                      f"({counts[label]} rejected so far)")
            if on_rejected is not None:
                on_rejected(msg, problem)
            return
        callback(msg)

    return receive
