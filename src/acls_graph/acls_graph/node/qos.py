"""The topic table's QoS values as rclpy profiles (the only place that maps them)."""
from __future__ import annotations

from functools import cache

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from acls_graph.topics import Qos, Topic

_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {"volatile": DurabilityPolicy.VOLATILE, "transient_local": DurabilityPolicy.TRANSIENT_LOCAL}
_HISTORY = {"keep_last": HistoryPolicy.KEEP_LAST, "keep_all": HistoryPolicy.KEEP_ALL}


@cache
def profile(qos: Qos) -> QoSProfile:
    return QoSProfile(history=_HISTORY[qos.history], depth=qos.depth, reliability=_RELIABILITY[qos.reliability],
                      durability=_DURABILITY[qos.durability])


def topic_qos(topic: Topic) -> QoSProfile:
    return profile(topic.qos)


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


def publisher(node, topic: Topic):
    return node.create_publisher(message_class(topic.type_name), topic.name, topic_qos(topic))


def subscription(node, topic: Topic, callback, raw: bool = False):
    return node.create_subscription(message_class(topic.type_name), topic.name, callback, topic_qos(topic), raw=raw)
