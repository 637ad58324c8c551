"""The topic table's QoS values as rclpy profiles (the only place that maps them), and publisher liveliness.

Publishers offer the table's QoS; a plain subscription requests no liveliness
at all, which accepts any publisher (the recorder, replay, tools and tests stay
compatible whatever a writer offers). A publisher of a judged topic
(`acls_graph.topics.JUDGED`) also creates the idle writer of its companion
topic (`liveliness_topic`), offering AUTOMATIC liveliness with a short lease.
A subscription that judges whether its publishers are still there (the
supervisor for the controllers, the sim for the supervisor) requests a longer
lease on the companion and watches DDS's own events there (`LivelinessWatch`):
a publisher whose liveliness lapses (a killed or hung process, or one paused
for longer than the lease) or that leaves the graph is lost. The companion
carries no messages, so judging costs nothing per message; nothing here runs a
wall-clock timer of ours.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from functools import cache

from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from acls_graph.causes import LAPSED, LEFT
from acls_graph.topics import Qos, Role, Topic, liveliness_topic

from .domain import own_run_only

_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {"volatile": DurabilityPolicy.VOLATILE, "transient_local": DurabilityPolicy.TRANSIENT_LOCAL}
_HISTORY = {"keep_last": HistoryPolicy.KEEP_LAST, "keep_all": HistoryPolicy.KEEP_ALL}


@cache
def profile(qos: Qos) -> QoSProfile:
    lease = {} if qos.liveliness_lease is None else {
        "liveliness": LivelinessPolicy.AUTOMATIC,
        "liveliness_lease_duration": Duration(nanoseconds=int(round(qos.liveliness_lease * 1e9)))}
    return QoSProfile(history=_HISTORY[qos.history], depth=qos.depth, reliability=_RELIABILITY[qos.reliability],
                      durability=_DURABILITY[qos.durability], **lease)


def offered_qos(topic: Topic) -> QoSProfile:
    """What the topic's publishers offer: the table's QoS."""
    return profile(topic.qos)


def topic_qos(topic: Topic) -> QoSProfile:
    """What a plain subscriber of the topic requests: the table's QoS without a liveliness requirement."""
    return profile(replace(topic.qos, liveliness_lease=None))


def message_class(type_name: str):
    """The installed Python class of a message type ("pkg/msg/Type"); ImportError says what is missing."""
    import importlib

    from acls_graph.topics import split_type

    package, namespace, name = split_type(type_name)
    try:
        return getattr(importlib.import_module(f"{package}.{namespace}"), name)
    except (ImportError, AttributeError):
        raise ImportError(f"message type {type_name!r} is not installed (cannot import {package}.{namespace}."
                          f"{name}); source the workspace (scripts/run.sh)") from None


class LivelinessWatch:
    """Whether the publishers of one subscription are there, from DDS liveliness and matching events.

    `lease` (s; None: unlimited, nothing is ever lost) is what the judging subscription requests on the
    companion topic: a publisher is lost once its process has not asserted its liveliness for that long (DDS's
    lease, on the wall clock; the companion writers assert every 2/3 of their own, shorter, lease), or when it
    leaves the graph. `on_lost(how)` is called
    with `acls_graph.causes.LAPSED` or `LEFT` once the last publisher is lost; `on_back()` when one is alive
    again. DDS reports a lapse only for a writer this reader has seen alive, and the first assertion comes up to
    2/3 of the publisher's lease after the match: a publisher killed before it is only dropped once discovery
    gives up on its participant (LEFT, much later), and the launcher's fallback ends such a run first.
    """

    def __init__(self, lease: float | None, on_lost: Callable[[str], None], on_back: Callable[[], None]):
        self.lease, self.on_lost, self.on_back = lease, on_lost, on_back
        self.alive = False       # a publisher has been seen alive and not lost since
        self.lost = False
        self.companion = None    # the subscription to the companion topic, once made

    def matched(self) -> bool:
        """A publisher is matched on the companion topic too (or nothing is judged): its loss will be seen."""
        return self.lease is None or (self.companion is not None and self.companion.get_publisher_count() > 0)

    def callbacks(self) -> SubscriptionEventCallbacks:
        return SubscriptionEventCallbacks(liveliness=self._liveliness, matched=self._matched)

    # The statuses' *_change fields add up every change since the last event taken (a match and an unmatch
    # in between cancel out), so only the counts are read.

    def _liveliness(self, info) -> None:
        if info.alive_count > 0:
            self.alive = True
            if self.lost:
                self.lost = False
                self.on_back()
        elif not self.lost and (self.alive or info.not_alive_count > 0):
            # not_alive counts lapsed writers; a writer that left the graph is only dropped from alive
            self._lose(LAPSED if info.not_alive_count > 0 else LEFT)

    def _matched(self, info) -> None:
        if info.current_count == 0 and info.total_count > 0 and not self.lost:
            self._lose(LEFT)

    def _lose(self, how: str) -> None:
        self.alive, self.lost = False, True
        self.on_lost(how)


def publisher(node, topic: Topic):
    """The topic's publisher (and, for a judged topic, its companion's idle writer, which the node keeps)."""
    companion = liveliness_topic(topic)
    if companion is not None:
        node.create_publisher(message_class(companion.type_name), companion.name, offered_qos(companion))
    return node.create_publisher(message_class(topic.type_name), topic.name, offered_qos(topic))


def subscription(node, topic: Topic, callback, raw: bool = False, liveliness: LivelinessWatch | None = None):
    """A subscription with the table's QoS; with `liveliness`, its publishers judged on the companion topic. A
    message with a header (lock-step, the result) reaches `callback` only from the node's own run
    (`acls_graph.node.domain.own_run_only`)."""
    if not raw and topic.stamped and topic.role is not Role.CLOCK:
        callback = own_run_only(node, topic.name, callback)
    if liveliness is not None and liveliness.lease is not None:
        companion = liveliness_topic(topic)
        if companion is None:
            raise ValueError(f"{topic.name}: nobody is judged by it (acls_graph.topics.JUDGED)")
        liveliness.companion = node.create_subscription(
            message_class(companion.type_name), companion.name, lambda _: None,
            profile(replace(companion.qos, liveliness_lease=liveliness.lease)), event_callbacks=liveliness.callbacks())
    return node.create_subscription(message_class(topic.type_name), topic.name, callback, topic_qos(topic), raw=raw)
