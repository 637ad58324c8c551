"""Message definitions of the recorded types: the `ros2msg` schema text and type hash rosbag2 writes.

The standard types (std_msgs, builtin_interfaces, rosgraph_msgs, ...) come from rosbags' own
type store for ROS 2 Kilted; a package that store does not know (our acls_msgs) is parsed by
rosbags from its installed .msg files, found through the ament index (`share/<pkg>/msg/`), the
same files rosbag2's own definition source reads. Everything else is rosbags' work:
`schema_text` is `Typestore.generate_msgdef` (the top-level definition, then each nested type
after a line of 80 '=' and `MSG: pkg/Type`), `type_hash` is `Typestore.hash_rihs01` (the RIHS01
hash the graph reports as a publisher's `topic_type_hash`).

Whether a topic's messages carry a sim-time stamp is a fact of the topic table
(`acls_graph.topics.Topic.stamped`). A recorded topic that is not in the table (a file that
someone else's recorder added topics to) counts as stamped when its type's first field is a
std_msgs/Header or a builtin_interfaces/Time, read from rosbags' field definitions of the
file's own schema (`leading_stamp`).
"""
from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from acls_graph.topics import BY_NAME, split_type

DISTRO = "kilted"                       # the ROS 2 release our standard definitions are taken from
STORE = Stores.ROS2_KILTED
_STAMP_TYPES = frozenset({"std_msgs/msg/Header", "builtin_interfaces/msg/Time"})


def full_type_name(type_name: str) -> str:
    """"pkg/msg/Type" of "pkg/msg/Type" or "pkg/Type"."""
    return "/".join(split_type(type_name))


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """The recorder's type store: Kilted's standard types, installed packages added on first use."""
    return get_typestore(STORE)


def _installed_types(package: str, namespace: str) -> dict:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    try:
        share = Path(get_package_share_directory(package))
    except (PackageNotFoundError, OSError):        # OSError: AMENT_PREFIX_PATH not set
        raise LookupError(f"package {package!r} is neither a standard ROS 2 {DISTRO} package nor in the ament "
                          f"index (AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH', '')!r})") from None
    types: dict = {}
    for path in sorted((share / namespace).glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{package}/{namespace}/{path.stem}"))
    return types


def nested_types(store: Typestore, type_name: str) -> list[str]:
    """The message types a type's fields use directly (rosbags' parsed field definitions)."""
    found = []
    for _, (kind, argument) in store.fielddefs[type_name][1]:
        if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (kind, argument), _ = argument          # type: ignore[str-unpack, assignment]  # (element, bound)
        if kind == Nodetype.NAME:
            found.append(str(argument))
    return found


def _ensure(type_name: str) -> str:
    """Register `type_name` and what it nests (from the ament index where the store lacks them)."""
    store = typestore()
    name = full_type_name(type_name)
    pending, seen = [name], set()
    while pending:
        current = pending.pop()
        if current in seen:
            continue
        seen.add(current)
        if current not in store.fielddefs:
            package, namespace, _ = split_type(current)
            store.register(_installed_types(package, namespace))
            if current not in store.fielddefs:
                raise LookupError(f"{current}: package {package!r} has no {namespace}/{split_type(current)[2]}."
                                  f"{namespace} definition")
        pending.extend(nested_types(store, current))
    return name


def schema_text(type_name: str) -> str:
    """The `ros2msg` schema of a type ("pkg/msg/Type" or "pkg/Type"): its definition and every nested one."""
    name = _ensure(type_name)
    return typestore().generate_msgdef(name, ros_version=2)[0]


def type_hash(type_name: str) -> str:
    """The RIHS01 type hash of a type, as `ros2 topic info -v` and rosbag2 give it."""
    return typestore().hash_rihs01(_ensure(type_name))


def leading_stamp(store: Typestore, type_name: str) -> bool:
    """Whether the type's first field is a std_msgs/Header or a builtin_interfaces/Time."""
    fields = store.fielddefs[full_type_name(type_name)][1]
    if not fields:
        return False
    kind, argument = fields[0][1]
    return kind == Nodetype.NAME and argument in _STAMP_TYPES


def is_stamped(topic: str, type_name: str, store: Typestore) -> bool:
    """The topic table's `stamped`; for a topic not in the table, `leading_stamp` of its type."""
    known = BY_NAME.get(topic)
    if known is not None:
        return known.stamped
    return leading_stamp(store, type_name)
