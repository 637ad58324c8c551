"""A topic's offered QoS as rosbag2 records it: the one writer and the one reader of that text.

rosbag2 stores, per topic, the QoS profiles its publishers offered as YAML
(`offered_qos_profiles`: a list of profiles with history, depth, reliability, durability,
deadline, lifespan, liveliness, liveliness lease duration and namespace convention; format 9
writes the policies by name). The text is rosbags' (`dump_qos_v9`, `parse_qos`), the values are
the ROS-free `acls_graph.topics.Qos`; `acls_graph.node.qos.profile` maps those to rclpy.

Our publishers leave deadline and lifespan unspecified, which the graph reports as infinite
durations (`ros2 topic info -v`), and offer automatic liveliness with the table's lease
(`Qos.liveliness_lease`, infinite where None), so that is what is written. Reading gives back
the lease (a replay offers it again, which every subscriber of ours accepts: they request none,
or a longer one) and ignores deadline and lifespan.
"""
from __future__ import annotations

from typing import Any

import yaml
from rosbags.interfaces import Qos as BagQos
from rosbags.interfaces import QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

from acls_graph.topics import Qos

# RMW_DURATION_INFINITE, as the graph reports an unspecified duration
INFINITE = QosTime(sec=9223372036, nsec=854775807)
# rclcpp's default publisher offer (KEEP_LAST 10, RELIABLE, VOLATILE): a replayed topic we know nothing of
DEFAULT_OFFER = Qos(10)


def _duration(seconds: float | None) -> QosTime:
    if seconds is None:
        return INFINITE
    ns = int(round(seconds * 1e9))
    return QosTime(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _bag_qos(qos: Qos) -> BagQos:
    return BagQos(history=QosHistory[qos.history.upper()], depth=int(qos.depth),
                  reliability=QosReliability[qos.reliability.upper()],
                  durability=QosDurability[qos.durability.upper()], deadline=INFINITE, lifespan=INFINITE,
                  liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=_duration(qos.liveliness_lease),
                  avoid_ros_namespace_conventions=False)


def _lease(offers, fallback: float | None) -> float | None:
    """The longest lease offered (what a subscriber requesting it accepts from all): None if one is infinite;
    the fallback's where one is 0 (the system default, unknown)."""
    ns = [int(o.liveliness_lease_duration.sec) * 1_000_000_000 + int(o.liveliness_lease_duration.nsec)
          for o in offers]
    infinite = INFINITE.sec * 1_000_000_000 + INFINITE.nsec
    if any(n == 0 for n in ns):
        return fallback
    return None if max(ns) >= infinite else max(ns) * 1e-9


def offered_qos_profiles(*profiles: Qos) -> str:
    """The `offered_qos_profiles` YAML text of publisher profiles (what an MCAP channel's metadata holds)."""
    offers = dump_qos_v9([_bag_qos(qos) for qos in profiles])
    return yaml.safe_dump(offers, sort_keys=False, default_flow_style=False).strip()


def format9_offers(text: str) -> list[Any]:
    """A channel's `offered_qos_profiles` text (any format version) as format-9 mappings, for metadata.yaml;
    [] where it is empty or unreadable."""
    try:
        return dump_qos_v9(parse_qos(text))
    except Exception:          # rosbags raises for bad YAML and KeyError/TypeError for missing or odd keys
        return []


def parse_offered_qos(offers: str | list, fallback: Qos = DEFAULT_OFFER) -> Qos:
    """The QoS to publish a recorded topic with: the one offer every recorded publisher's subscribers accept.

    `offers`: rosbag2's `offered_qos_profiles` (YAML text of any format version, or the parsed list).
    RELIABLE / TRANSIENT_LOCAL only when every offer was; KEEP_LAST with the deepest offer's depth; the
    longest liveliness lease.
    Where the text is empty or unreadable, `fallback` (for one of our topics: the table's QoS);
    history `unknown` or depth 0 (rosbag2 recording what the graph reports) take the fallback's
    history and depth.
    """
    try:
        parsed = parse_qos(offers)
    except Exception:          # rosbags raises for bad YAML and KeyError/TypeError for missing or odd keys
        return fallback
    if not parsed:
        return fallback
    reliability = {o.reliability for o in parsed}
    durability = {o.durability for o in parsed}
    histories = {o.history for o in parsed}
    depth = max(int(o.depth or 0) for o in parsed)
    if histories == {QosHistory.KEEP_ALL}:
        history = "keep_all"
    elif histories <= {QosHistory.KEEP_LAST, QosHistory.KEEP_ALL} and depth > 0:
        history = "keep_last"
    else:
        history, depth = fallback.history, fallback.depth
    return Qos(depth=max(depth, 1),
               reliability=("reliable" if reliability == {QosReliability.RELIABLE}
                            else "best_effort" if QosReliability.BEST_EFFORT in reliability
                            else fallback.reliability),
               durability=("transient_local" if durability == {QosDurability.TRANSIENT_LOCAL}
                           else "volatile" if QosDurability.VOLATILE in durability
                           else fallback.durability),
               history=history, liveliness_lease=_lease(parsed, fallback.liveliness_lease))
