"""A run's MCAP file, written the way rosbag2 writes it, and read back without ROS.

The recorder node hands over the CDR bytes of every message it receives;
`RunWriter` turns them into an MCAP file with the `ros2` profile: one
`ros2msg` schema per type (the complete .msg text, nested types appended
after a line of 80 '=' and `MSG: pkg/Type`, as rosbag2 does), one `cdr`
channel per topic carrying its `offered_qos_profiles`, and metadata records
for the scenario and the nodes' parameters.

The file is deterministic in simulated time: a message's log and publish
time are the sim-time stamp it carries (`stamp_ns`), messages are written
sorted by (stamp, topic, order on the topic), schemas and channels are
registered in topic order, and sequence numbers count per channel. Two runs
that receive the same messages in a different interleaving give the same
bytes.

This module imports no ROS package (the bytes stay bytes); reading decodes
with the schemas stored in the file.
"""
from __future__ import annotations

import heapq
import os
import re
import struct
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

from mcap.writer import CompressionType, Writer

RUN_MARKER_TOPIC = "/acls/uav_state"
CLOCK_TOPIC = "/clock"
SCHEMA_DELIMITER = "=" * 80
LIBRARY = "acls-recorder/1"
STAMP_FLUSH_LAG_NS = 1_000_000_000   # messages older than (latest /clock - this) are written out
DEFAULT_CHUNK_SIZE = 256 * 1024      # smaller chunks: less is lost when a recorder is killed
MCAP_MAGIC = b"\x89MCAP0\r\n"

_PRIMITIVE_TYPES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
                              "int32", "uint32", "int64", "uint64", "string", "wstring"})
# rosbag2's field-type pattern (rosbag2_cpp LocalMessageDefinitionSource): a line's first word, arrays allowed
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_TIME_TYPES = frozenset({"builtin_interfaces/Time", "std_msgs/Header"})


class RunFileError(ValueError):
    """A file that is not a readable run recording; the message says what is wrong with it."""


# --------------------------------------------------------------------------------------------- schemas

def _split_type(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise ValueError(f"message type {type_name!r}: expected 'pkg/msg/Type' or 'pkg/Type'")


@lru_cache(maxsize=None)
def _msg_text(type_name: str) -> str:
    package, namespace, name = _split_type(type_name)
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    try:
        share = get_package_share_directory(package)
    except PackageNotFoundError:
        raise LookupError(f"{type_name}: package {package!r} is not in the ament index "
                          f"(AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH', '')!r})") from None
    path = Path(share) / namespace / f"{name}.msg"
    try:
        return path.read_text()
    except OSError as error:
        raise LookupError(f"{type_name}: cannot read {path} ({error.strerror})") from None


def _dependencies(text: str, package: str) -> list[str]:
    """Nested types of a .msg text, as rosbag2 names and orders them (sorted, package-qualified)."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        word = match.group(1)
        if word in _PRIMITIVE_TYPES:
            continue
        found.add(word if "/" in word else f"{package}/{word}")
    return sorted(found)


def schema_text(type_name: str) -> str:
    """The `ros2msg` schema of a type, as rosbag2 writes it.

    The top-level .msg text first; then each nested type once (depth first, in
    sorted order at each level): a newline, a line of 80 '=', `MSG: pkg/Type`,
    and its .msg text. `type_name` is "pkg/msg/Type" (or "pkg/Type").
    """
    seen: set[str] = set()

    def expand(name: str, depth: int) -> str:
        if depth > 50:
            raise ValueError(f"{type_name}: nested message definitions recurse too deep")
        text = _msg_text(name)
        result = text
        for dep in _dependencies(text, _split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                result += f"\n{SCHEMA_DELIMITER}\nMSG: {dep}\n" + expand(dep, depth + 1)
        return result

    return expand(type_name, 0)


@lru_cache(maxsize=None)
def has_leading_stamp(type_name: str) -> bool:
    """Whether the type's first field is a std_msgs/Header or builtin_interfaces/Time (what stamp_ns reads)."""
    package = _split_type(type_name)[0]
    for line in _msg_text(type_name).splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        words = line.split()
        if "=" in line:     # a constant (field defaults are written without '=')
            continue
        first = words[0]
        qualified = first if "/" in first else f"{package}/{first}"
        return qualified in _TIME_TYPES
    return False


# --------------------------------------------------------------------------------------------- stamps

def stamp_ns(cdr: bytes) -> int | None:
    """Sim-time stamp (ns) of a message whose first field is a builtin_interfaces/Time.

    Reads int32 sec and uint32 nanosec right after the 4-byte CDR encapsulation
    header, in the byte order the header states. None when the bytes are too
    short to hold a stamp.
    """
    if len(cdr) < 12:
        return None
    order = "<" if cdr[1] & 1 else ">"
    sec, nanosec = struct.unpack_from(order + "iI", cdr, 4)
    return sec * 1_000_000_000 + nanosec


def end_of_run_filter(end_step: int, time_step: float, topics: Iterable[str]) -> Callable[[str, int], bool]:
    """A keep(topic, log_time_ns) predicate dropping messages on `topics` stamped after step `end_step`.

    The end is `round(end_step * time_step)` in integer ns; a message is dropped when its stamp is later
    than that by more than half a step (so stamp rounding of the step grid cannot flip the decision).
    """
    step_ns = round(time_step * 1e9)
    end_ns = round(end_step * time_step * 1e9)
    limit = end_ns + step_ns // 2
    dropped = frozenset(topics)

    def keep(topic: str, log_time: int) -> bool:
        return topic not in dropped or log_time <= limit

    keep.end_ns = end_ns          # for logs and metadata
    return keep


# --------------------------------------------------------------------------------------------- writing

@dataclass(frozen=True)
class TopicSpec:
    """What RunWriter needs of a topic: its name, "pkg/msg/Type" and offered_qos_profiles YAML."""

    name: str
    type_name: str
    qos: str


def _topic_spec(topic: Any) -> TopicSpec:
    if isinstance(topic, TopicSpec):
        return topic
    if isinstance(topic, (tuple, list)):
        name, type_name, qos = topic
    else:
        name, type_name, qos = topic.name, topic.type_name, topic.qos
    if not isinstance(qos, str):
        raise TypeError(f"{name}: qos must be the offered_qos_profiles YAML text (render the QoSProfile "
                        f"first, e.g. with recorder_node.offered_qos_profiles), got {type(qos).__name__}")
    return TopicSpec(str(name), str(type_name), qos)


class RunWriter:
    """Writes one run's MCAP file from CDR bytes, deterministically in sim time.

    `topics`: (name, type_name, offered_qos_profiles YAML) tuples, or objects with
    those attributes (`name`, `type_name`, `qos`). Every schema and channel is
    registered at construction, in topic-name order.

    `add(topic, data)` buffers a message with log_time = publish_time = its
    stamp (`stamp_ns`) or, for types without a leading stamp (one-shot
    configuration: the scenario, the parameters), 0. Buffered messages are
    written in (log_time, topic, order on the topic) order once they are more
    than 1 s of sim time older than the latest /clock; stampless messages with
    the same log time on one topic are ordered by their bytes (several
    publishers' arrival order is not reproducible); `held_topics` are written
    only at finish. `finish()` writes the rest and the metadata, and closes
    the file.
    """

    def __init__(self, path: str | os.PathLike, topics: Iterable[Any], *, library: str = LIBRARY,
                 chunk_size: int = DEFAULT_CHUNK_SIZE, compression: CompressionType = CompressionType.ZSTD,
                 held_topics: Iterable[str] = ()):
        self.path = Path(path)
        # Topics written only at finish: one-shot messages from many publishers (the nodes' parameters)
        # arrive whenever discovery lets them, sometimes after writing has begun; held back, they land in
        # the same place of the file whatever their timing.
        self._held_topics = frozenset(held_topics)
        self._held: list[tuple] = []
        specs = sorted((_topic_spec(t) for t in topics), key=lambda s: s.name)
        names = [s.name for s in specs]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate topic names: {names}")
        if not specs:
            raise ValueError("a run needs at least one topic")
        schemas = {spec.type_name: schema_text(spec.type_name) for spec in specs}   # before touching the file
        self._stamped = {spec.name: has_leading_stamp(spec.type_name) for spec in specs}
        self.topics: dict[str, TopicSpec] = {spec.name: spec for spec in specs}
        self.end_step_filter: Callable[[str, int], bool] | None = None
        self.counts: dict[str, int] = {name: 0 for name in names}      # written to the file
        self.added: dict[str, int] = {name: 0 for name in names}       # handed to add()
        self.dropped: dict[str, int] = {name: 0 for name in names}     # removed by end_step_filter
        self.late = 0      # messages older than what had already been written (kept, written out of order)
        self._metadata: dict[str, dict[str, str]] = {}
        self._heap: list[tuple] = []
        self._arrival = 0
        self._clock_ns = 0
        self._written_until = -1
        self._sequence: dict[str, int] = {name: 0 for name in names}
        self._finished = False

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")
        try:
            self._writer = Writer(self._file, chunk_size=chunk_size, compression=compression)
            self._writer.start(profile="ros2", library=library)
            schema_ids: dict[str, int] = {}
            for type_name in sorted(schemas):
                schema_ids[type_name] = self._writer.register_schema(
                    name=type_name, encoding="ros2msg", data=schemas[type_name].encode())
            self._channel_ids = {
                spec.name: self._writer.register_channel(
                    topic=spec.name, message_encoding="cdr", schema_id=schema_ids[spec.type_name],
                    metadata={"offered_qos_profiles": spec.qos})
                for spec in specs}
        except BaseException:
            self._file.close()
            raise

    @property
    def finished(self) -> bool:
        return self._finished

    def add(self, topic: str, data: bytes) -> int:
        """Buffer one message (CDR bytes); returns the log time given to it (ns)."""
        if self._finished:
            raise RuntimeError(f"{self.path}: add({topic!r}) after finish()")
        if topic not in self._channel_ids:
            raise KeyError(f"{topic!r} is not a recorded topic; recorded: {', '.join(self.topics)}")
        data = bytes(data)
        stamped = self._stamped[topic]
        stamp = stamp_ns(data) if stamped else None
        # Stampless messages (the scenario, the nodes' parameters) are one-shot configuration of the run:
        # log time 0, so that when they happen to arrive cannot change the file.
        log_time = 0 if stamp is None else stamp
        if log_time < 0:
            log_time = 0
        tiebreak = self._arrival if stamped else (data, self._arrival)
        self._arrival += 1
        self.added[topic] += 1
        if topic in self._held_topics:
            self._held.append((log_time, topic, tiebreak, data))
            return log_time
        heapq.heappush(self._heap, (log_time, topic, tiebreak, data))
        if topic == CLOCK_TOPIC and stamp is not None and stamp > self._clock_ns:
            self._clock_ns = stamp
            self._drain(self._clock_ns - STAMP_FLUSH_LAG_NS)
        return log_time

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Store a metadata record (written at finish, records sorted by name; a repeated name replaces)."""
        if self._finished:
            raise RuntimeError(f"{self.path}: add_metadata({name!r}) after finish()")
        self._metadata[str(name)] = {str(k): str(v) for k, v in sorted(data.items())}

    def _drain(self, before: int | None) -> None:
        """Write buffered messages with log_time < before (all when None)."""
        wrote = False
        keep = self.end_step_filter
        while self._heap and (before is None or self._heap[0][0] < before):
            log_time, topic, _, data = heapq.heappop(self._heap)
            if keep is not None and not keep(topic, log_time):
                self.dropped[topic] += 1
                continue
            if log_time < self._written_until:
                self.late += 1
            self._written_until = max(self._written_until, log_time)
            self._sequence[topic] += 1
            self._writer.add_message(channel_id=self._channel_ids[topic], log_time=log_time, data=data,
                                     publish_time=log_time, sequence=self._sequence[topic])
            self.counts[topic] += 1
            wrote = True
        if wrote:
            self._file.flush()      # finished chunks reach the file (a killed recorder leaves them readable)

    def finish(self, end_step_filter: Callable[[str, int], bool] | None = None) -> None:
        """Write what is buffered (dropping what `end_step_filter(topic, log_time)` rejects), the metadata
        records, the summary and footer, and close the file. Idempotent."""
        if self._finished:
            return
        self._finished = True
        try:
            if end_step_filter is not None:
                self.end_step_filter = end_step_filter
            self._drain(None)
            for entry in self._held:
                heapq.heappush(self._heap, entry)
            self._written_until = -1       # held messages are placed, not late
            self._drain(None)
            self._writer.flush()           # the last chunk, so that the metadata follows all messages
            for name in sorted(self._metadata):
                self._writer.add_metadata(name, self._metadata[name])
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> "RunWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.finish()


# --------------------------------------------------------------------------------------------- reading

@dataclass
class ChannelInfo:
    topic: str
    type_name: str
    offered_qos_profiles: str


@dataclass
class Run:
    """A run file read back: messages per topic as (log_time_ns, decoded message), metadata records by name."""

    path: Path
    messages: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    complete: bool = False
    channels: dict[str, ChannelInfo] = field(default_factory=dict)
    library: str = ""
    problem: str = ""        # why the file is incomplete ("" when complete)


def read_run(path: str | os.PathLike) -> Run:
    """Read a run file; a truncated one (writer killed, no footer) gives what is readable, complete=False.

    Messages are decoded with the schemas stored in the file (rosbags' type
    system: no ROS installation needed). RunFileError when the file is not
    MCAP, not ros2-profile, or has no /acls/uav_state channel.
    """
    path = Path(path)
    try:
        with open(path, "rb") as stream:
            head = stream.read(len(MCAP_MAGIC))
    except OSError as error:
        raise RunFileError(f"{path}: cannot read run file ({error.strerror})") from None
    if head != MCAP_MAGIC:
        raise RunFileError(f"{path}: not an MCAP file (starts with {head[:8]!r}, expected the MCAP magic)")

    run = Run(path=path)
    try:
        schemas, channels, raw = _read_indexed(path, run)
        run.complete = True
    except RunFileError:
        raise
    except Exception as error:           # no footer/summary: the writer did not finish
        schemas, channels, raw, footer = _read_stream(path, run)
        run.complete = footer and not run.problem     # a finished file without a summary section
        if not run.complete:
            run.problem = run.problem or f"no valid footer/summary ({type(error).__name__}: {error})"

    if RUN_MARKER_TOPIC not in {c.topic for c in channels.values()}:
        found = ", ".join(sorted(c.topic for c in channels.values())) or "none"
        note = "" if run.complete else " (the file is truncated: the writer may have died before its first chunk)"
        raise RunFileError(f"{path}: not an acls run recording: no {RUN_MARKER_TOPIC} channel "
                           f"(channels: {found}){note}")
    _decode(run, schemas, channels, raw)
    return run


def _check_profile(path: Path, header) -> None:
    if header.profile != "ros2":
        raise RunFileError(f"{path}: not an acls run recording: MCAP profile {header.profile!r}, "
                           f"expected 'ros2' (library {header.library!r})")


def _read_indexed(path: Path, run: Run):
    from mcap.reader import SeekingReader
    with open(path, "rb") as stream:
        reader = SeekingReader(stream)
        header = reader.get_header()
        _check_profile(path, header)
        run.library = header.library
        summary = reader.get_summary()
        if summary is None:
            raise ValueError("file has no summary section")
        raw = [(channel.id, message.log_time, message.data)
               for _, channel, message in reader.iter_messages(log_time_order=True)]
        for record in reader.iter_metadata():
            run.metadata[record.name] = dict(record.metadata)
        return dict(summary.schemas), dict(summary.channels), raw


def _read_stream(path: Path, run: Run):
    from mcap.records import Channel, Footer, Header, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader
    schemas, channels, raw = {}, {}, []
    footer = False
    run.metadata.clear()
    with open(path, "rb") as stream:
        records = StreamReader(stream, validate_crcs=False).records
        try:
            for record in records:
                if isinstance(record, Header):
                    _check_profile(path, record)
                    run.library = record.library
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    raw.append((record.channel_id, record.log_time, record.data))
                elif isinstance(record, Metadata):
                    run.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    footer = True
        except RunFileError:
            raise
        except Exception as error:
            run.problem = f"truncated after {len(raw)} messages ({type(error).__name__}: {error})"
    return schemas, channels, raw, footer


def _decode(run: Run, schemas: dict, channels: dict, raw: list) -> None:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    typestore = get_typestore(Stores.EMPTY)
    types: dict = {}
    for schema in schemas.values():
        if schema.encoding != "ros2msg":
            raise RunFileError(f"{run.path}: schema {schema.name!r} has encoding {schema.encoding!r}, "
                               f"expected 'ros2msg'")
        types.update(get_types_from_msg(schema.data.decode(), schema.name))
    typestore.register(types)
    type_of: dict[int, str] = {}
    for channel_id, channel in sorted(channels.items()):
        schema = schemas.get(channel.schema_id)
        if schema is None:
            raise RunFileError(f"{run.path}: channel {channel.topic!r} has no schema")
        type_of[channel_id] = schema.name
        run.channels[channel.topic] = ChannelInfo(channel.topic, schema.name,
                                                  channel.metadata.get("offered_qos_profiles", ""))
        run.messages.setdefault(channel.topic, [])
    for index, (channel_id, log_time, data) in enumerate(raw):
        channel = channels.get(channel_id)
        if channel is None:
            continue
        try:
            message = _deserialize(typestore, data, type_of[channel_id])
        except Exception as error:
            raise RunFileError(f"{run.path}: message {index} on {channel.topic} ({type_of[channel_id]}) "
                               f"cannot be decoded: {error}") from None
        run.messages[channel.topic].append((log_time, message))


def _deserialize(typestore, data: bytes, type_name: str):
    """rosbags' CDR decoding, tolerating trailing bytes after the message.

    `rclpy.serialization.serialize_message` can return a buffer longer than the
    message (rmw's size estimate for types with sequences; the tail is
    uninitialised memory), and rosbags refuses more than 3 trailing bytes. Bytes
    received from DDS are exact; files written from serialize_message output are
    read all the same.
    """
    from rosbags.serde import SerdeError
    try:
        return typestore.deserialize_cdr(data, type_name)
    except SerdeError as error:
        if "size mismatch" not in str(error):
            raise
    msgdef = typestore.get_msgdef(type_name)
    decode = msgdef.deserialize_cdr_le if data[1] & 1 else msgdef.deserialize_cdr_be
    message, _ = decode(memoryview(data)[4:], 0, msgdef.cls, typestore)
    return message


# --------------------------------------------------------------------------------------------- recovery

def recover(src: str | os.PathLike, dst: str | os.PathLike) -> int:
    """Rewrite what is readable of a run file (e.g. a truncated one) as a valid, finished MCAP file.

    Reads `src` with the stream reader (no summary needed): the header, schemas, channels,
    messages (log/publish times and sequence numbers kept) and metadata records up to the
    first damaged record; a chunk cut short is lost as a whole. Writes them to `dst` in the
    recorder's layout (ros2 profile, the same library, zstd chunks of DEFAULT_CHUNK_SIZE,
    messages in file order, then the metadata records by name) plus a `recovered` metadata
    record (source, whether it was complete, why not, messages written). `dst` may be `src`
    (written to a temporary file, then renamed). Returns the number of messages written.

    RunFileError when `src` is not an MCAP file, not ros2-profile, or holds no
    /acls/uav_state channel (nothing of a run is recoverable).
    """
    from mcap.records import Channel, Footer, Header, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    src, dst = Path(src), Path(dst)
    try:
        with open(src, "rb") as stream:
            head = stream.read(len(MCAP_MAGIC))
    except OSError as error:
        raise RunFileError(f"{src}: cannot read run file ({error.strerror})") from None
    if head != MCAP_MAGIC:
        raise RunFileError(f"{src}: not an MCAP file (starts with {head[:8]!r}, expected the MCAP magic)")

    header = None
    schemas: dict[int, Any] = {}
    channels: dict[int, Any] = {}
    messages: list = []
    metadata: dict[str, dict[str, str]] = {}
    footer = False
    problem = ""
    with open(src, "rb") as stream:
        try:
            for record in StreamReader(stream, validate_crcs=False).records:
                if isinstance(record, Header):
                    _check_profile(src, record)
                    header = record
                elif isinstance(record, Schema):
                    schemas.setdefault(record.id, record)
                elif isinstance(record, Channel):
                    channels.setdefault(record.id, record)
                elif isinstance(record, Message):
                    if record.channel_id in channels:
                        messages.append(record)
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    footer = True
        except RunFileError:
            raise
        except Exception as error:
            problem = f"truncated after {len(messages)} messages ({type(error).__name__}: {error})"
    if header is None:
        raise RunFileError(f"{src}: no readable MCAP header: nothing to recover")
    if RUN_MARKER_TOPIC not in {c.topic for c in channels.values()}:
        found = ", ".join(sorted(c.topic for c in channels.values())) or "none"
        raise RunFileError(f"{src}: not an acls run recording: no {RUN_MARKER_TOPIC} channel (channels: {found})")
    if not footer and not problem:
        problem = "no footer"

    tmp = dst.with_name(f".{dst.name}.recovering")
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        with open(tmp, "wb") as out:
            writer = Writer(out, chunk_size=DEFAULT_CHUNK_SIZE, compression=CompressionType.ZSTD)
            writer.start(profile=header.profile, library=header.library)
            schema_ids = {old: writer.register_schema(name=s.name, encoding=s.encoding, data=s.data)
                          for old, s in sorted(schemas.items())}
            channel_ids = {}
            for old, c in sorted(channels.items()):
                if c.schema_id not in schema_ids:     # its schema was lost: the channel's messages cannot be read
                    continue
                channel_ids[old] = writer.register_channel(
                    topic=c.topic, message_encoding=c.message_encoding, schema_id=schema_ids[c.schema_id],
                    metadata=dict(c.metadata))
            written = 0
            for m in messages:
                if m.channel_id in channel_ids:
                    writer.add_message(channel_id=channel_ids[m.channel_id], log_time=m.log_time, data=m.data,
                                       publish_time=m.publish_time, sequence=m.sequence)
                    written += 1
            writer.flush()                   # the last chunk, so that the metadata follows all messages
            metadata["recovered"] = {"source": str(src), "source_complete": str(footer and not problem).lower(),
                                     "problem": problem, "messages": str(written)}
            for name in sorted(metadata):
                writer.add_metadata(name, metadata[name])
            writer.finish()
        os.replace(tmp, dst)
    finally:
        if tmp.exists():
            tmp.unlink()
    return written
