"""A run read back: every message decoded with the message definitions the file carries.

Decoding is rosbags' (`get_types_from_msg` on each `ros2msg` schema, `deserialize_cdr`), from
the file alone: no ROS installation or ament index is needed, and a file recorded with other
versions of our messages still reads as it was written.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from .errors import RunFileError
from .scan import ChannelInfo, Scan, scan


@dataclass
class Run:
    """A run read back: messages per topic as (log_time_ns, decoded message), metadata records by name.

    `path` is the MCAP file (also when a run directory was named).
    """

    path: Path
    messages: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    complete: bool = False
    channels: dict[str, ChannelInfo] = field(default_factory=dict)
    library: str = ""
    problem: str = ""        # why the file is incomplete ("" when complete)


def file_typestore(run_scan: Scan) -> Typestore:
    """A type store of the file's own schemas (nothing from the ament index or the installed packages)."""
    store = get_typestore(Stores.EMPTY)
    types: dict = {}
    for schema in run_scan.schemas.values():
        try:
            types.update(get_types_from_msg(schema.data.decode(), schema.name))
        except Exception as error:
            raise RunFileError(f"{run_scan.path}: schema {schema.name!r} cannot be parsed: {error}") from None
    store.register(types)
    return store


def read_run(path: str | os.PathLike) -> Run:
    """Read a run file or directory; a truncated file gives what is readable, complete=False.

    RunFileError when the path is not an MCAP file, not ros2-profile, or has no /acls/uav_state
    channel (see `scan`), or a message cannot be decoded.
    """
    run_scan = scan(path)
    store = file_typestore(run_scan)
    run = Run(path=run_scan.path, metadata=run_scan.metadata, complete=run_scan.complete,
              channels=run_scan.channel_info(), library=run_scan.library, problem=run_scan.problem)
    run.messages = {topic: [] for topic in run.channels}
    for index, message in enumerate(run_scan.messages):
        channel = run_scan.channels[message.channel_id]
        type_name = run.channels[channel.topic].type_name
        try:
            decoded = deserialize(store, message.data, type_name)
        except Exception as error:
            raise RunFileError(f"{run.path}: message {index} on {channel.topic} ({type_name}) "
                               f"cannot be decoded: {error}") from None
        run.messages[channel.topic].append((message.log_time, decoded))
    return run


def deserialize(store: Typestore, data: bytes, type_name: str):
    """rosbags' CDR decoding, tolerating trailing bytes after the message.

    `rclpy.serialization.serialize_message` can return a buffer longer than the
    message (rmw's size estimate for types with sequences; the tail is
    uninitialised memory), and rosbags refuses more than 3 trailing bytes. Bytes
    received from DDS are exact; files written from serialize_message output are
    read all the same.
    """
    try:
        return store.deserialize_cdr(data, type_name)
    except SerdeError as error:
        if "size mismatch" not in str(error):
            raise
    msgdef = store.get_msgdef(type_name)
    decode = msgdef.deserialize_cdr_le if data[1] & 1 else msgdef.deserialize_cdr_be
    message, _ = decode(memoryview(data)[4:], 0, msgdef.cls, store)
    return message
