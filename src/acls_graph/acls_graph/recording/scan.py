"""The one reading of a run's MCAP file, which reading, recovery and replay all start from.

`scan(path)` takes a run's file or directory (`bag.resolve_run`), checks that it is one of our
runs (the MCAP magic, the `ros2` profile, `ros2msg` schemas, a channel on the run's marker
topic), and reads it with its index (summary, then every chunk in file order) or, when that
fails because the writer never finished (no summary or footer), record by record with the
stream reader up to the first damaged record: a chunk cut short is lost as a whole, and the
metadata records (written at finish) with it. Nothing is decoded; messages stay CDR bytes.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import SeekingReader
from mcap.records import Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from acls_graph import topics

from .bag import resolve_run
from .errors import RunFileError

MCAP_MAGIC = b"\x89MCAP0\r\n"
PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
RUN_MARKER = topics.UAV_STATE          # every run records it; a file without it is not one of ours


@dataclass
class ChannelInfo:
    """A recorded topic: its message type and the offered_qos_profiles text stored with it."""

    topic: str
    type_name: str
    offered_qos_profiles: str


@dataclass
class Scan:
    """What a run file holds, undecoded; `messages` in file order."""

    path: Path
    library: str = ""
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    complete: bool = False
    problem: str = ""          # why the file is incomplete ("" when complete)

    def topic(self, message: Message) -> str:
        return self.channels[message.channel_id].topic

    def channel_info(self) -> dict[str, ChannelInfo]:
        """{topic: ChannelInfo}, in channel order."""
        return {c.topic: ChannelInfo(c.topic, self.schemas[c.schema_id].name,
                                     c.metadata.get("offered_qos_profiles", ""))
                for _, c in sorted(self.channels.items())}


def scan(path: str | os.PathLike) -> Scan:
    """Read a run file or directory; a truncated file gives what is readable, complete=False.

    RunFileError when the path is not an MCAP file, not ros2-profile, or has no channel on the
    run's marker topic (/acls/uav_state).
    """
    path = resolve_run(path)
    try:
        with open(path, "rb") as stream:
            head = stream.read(len(MCAP_MAGIC))
    except OSError as error:
        raise RunFileError(f"{path}: cannot read run file ({error.strerror})") from None
    if head != MCAP_MAGIC:
        raise RunFileError(f"{path}: not an MCAP file (starts with {head[:8]!r}, expected the MCAP magic)")
    try:
        result = _read_indexed(path)
    except RunFileError:
        raise
    except Exception as error:           # no footer/summary: the writer did not finish
        result, footer = _read_stream(path)
        result.complete = footer and not result.problem       # a finished file without a summary section
        if not result.complete:
            result.problem = result.problem or f"no valid footer/summary ({type(error).__name__}: {error})"
    _check_run(result)
    return result


def _check_profile(path: Path, header: Header) -> None:
    if header.profile != PROFILE:
        raise RunFileError(f"{path}: not an acls run recording: MCAP profile {header.profile!r}, "
                           f"expected {PROFILE!r} (library {header.library!r})")


def _read_indexed(path: Path) -> Scan:
    with open(path, "rb") as stream:
        reader = SeekingReader(stream)
        header = reader.get_header()
        _check_profile(path, header)
        summary = reader.get_summary()
        if summary is None:
            raise ValueError("file has no summary section")
        result = Scan(path, header.library, dict(summary.schemas), dict(summary.channels), complete=True)
        result.messages = [message for _, _, message in reader.iter_messages(log_time_order=False)]
        result.metadata = {record.name: dict(record.metadata) for record in reader.iter_metadata()}
    return result


def _read_stream(path: Path) -> tuple[Scan, bool]:
    result = Scan(path)
    footer = False
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream, validate_crcs=False).records:
                if isinstance(record, Header):
                    _check_profile(path, record)
                    result.library = record.library
                elif isinstance(record, Schema):
                    result.schemas.setdefault(record.id, record)
                elif isinstance(record, Channel):
                    result.channels.setdefault(record.id, record)
                elif isinstance(record, Message):
                    if record.channel_id in result.channels:
                        result.messages.append(record)
                elif isinstance(record, Metadata):
                    result.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    footer = True
        except RunFileError:
            raise
        except Exception as error:
            result.problem = f"truncated after {len(result.messages)} messages ({type(error).__name__}: {error})"
    return result, footer


def _check_run(result: Scan) -> None:
    path = result.path
    found = {c.topic for c in result.channels.values()}
    if RUN_MARKER.name not in found:
        note = "" if result.complete else " (the file is truncated: the writer may have died before its first chunk)"
        raise RunFileError(f"{path}: not an acls run recording: no {RUN_MARKER.name} channel "
                           f"(channels: {', '.join(sorted(found)) or 'none'}){note}")
    for channel in result.channels.values():
        schema = result.schemas.get(channel.schema_id)
        if schema is None:
            raise RunFileError(f"{path}: channel {channel.topic!r} has no schema")
        if schema.encoding != SCHEMA_ENCODING:
            raise RunFileError(f"{path}: schema {schema.name!r} has encoding {schema.encoding!r}, "
                               f"expected {SCHEMA_ENCODING!r}")
