"""One run's MCAP file, written from the CDR bytes the recorder receives, the way rosbag2 writes it.

mcap's Writer does the format (chunks, zstd, index, statistics, metadata records); this module
decides what goes in and in which order. The `ros2` profile, one `ros2msg` schema per type
(`schema.schema_text`), one `cdr` channel per topic carrying rosbag2's channel metadata
(`offered_qos_profiles`, `topic_type_hash`), metadata records for the scenario and the nodes'
parameters.

The file is deterministic in simulated time: a message's log and publish time are the
sim-time stamp it carries (`stamp_ns`; 0 on the topic table's stampless topics), messages are
written sorted by (stamp, topic, order on the topic), schemas and channels are registered in
topic order, and sequence numbers count per channel. Two runs that receive the same messages
in a different interleaving give the same bytes.
"""
from __future__ import annotations

import heapq
import os
import struct
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from mcap.writer import CompressionType, Writer

from acls_graph.topics import Role, Topic

from .qos import offered_qos_profiles
from .scan import PROFILE, SCHEMA_ENCODING
from .schema import schema_text, type_hash

LIBRARY = "acls-recorder/2"
STAMP_FLUSH_LAG_NS = 1_000_000_000   # messages older than (latest /clock - this) are written out
DEFAULT_CHUNK_SIZE = 256 * 1024      # smaller chunks: less is lost when a recorder is killed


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


class EndOfRunFilter:
    """A keep(topic, log_time_ns) predicate dropping messages on `topics` stamped after step `end_step`.

    The end is `round(end_step * time_step)` in integer ns (`end_ns`, for logs and metadata); a message is
    dropped when its stamp is later than that by more than half a step (so stamp rounding of the step grid
    cannot flip the decision).
    """

    def __init__(self, end_step: int, time_step: float, topics: Iterable[str]):
        self.end_ns = round(end_step * time_step * 1e9)
        self._limit = self.end_ns + round(time_step * 1e9) // 2
        self._dropped = frozenset(topics)

    def __call__(self, topic: str, log_time: int) -> bool:
        return topic not in self._dropped or log_time <= self._limit



class RunWriter:
    """Writes one run's MCAP file from CDR bytes, deterministically in sim time.

    `topics`: entries of the topic table (`acls_graph.topics.Topic`); every schema and channel
    is registered at construction, in topic-name order.

    `add(topic, data)` buffers a message with log_time = publish_time = its stamp
    (`stamp_ns`) or, on stampless topics (one-shot configuration: the scenario, the
    parameters), 0. Buffered messages are written in (log_time, topic, order on the topic)
    order once they are more than 1 s of sim time older than the latest clock tick;
    stampless messages with the same log time on one topic are ordered by their bytes
    (several publishers' arrival order is not reproducible); `held_topics` are written only
    at finish; nothing is written before each of `awaited_topics` has brought its first message
    (the scenario: a late joiner's latched copy can come after seconds of a fast lock-step run, and
    would then land out of place). `finish()` writes the rest and the metadata, and closes the file.
    """

    def __init__(self, path: str | os.PathLike, topics: Iterable[Topic], *, library: str = LIBRARY,
                 chunk_size: int = DEFAULT_CHUNK_SIZE, compression: CompressionType = CompressionType.ZSTD,
                 held_topics: Iterable[str] = (), awaited_topics: Iterable[str] = ()):
        self.path = Path(path)
        self._awaited = set(awaited_topics)
        # Topics written only at finish: one-shot messages from many publishers (the nodes' parameters)
        # arrive whenever discovery lets them, sometimes after writing has begun; held back, they land in
        # the same place of the file whatever their timing.
        self._held_topics = frozenset(held_topics)
        self._held: list[tuple] = []
        recorded = sorted(topics, key=lambda t: t.name)
        if not all(isinstance(t, Topic) for t in recorded):
            raise TypeError("RunWriter records entries of the topic table (acls_graph.topics.Topic)")
        names = [t.name for t in recorded]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate topic names: {names}")
        if not recorded:
            raise ValueError("a run needs at least one topic")
        types = sorted({t.type_name for t in recorded})
        schemas = {name: schema_text(name) for name in types}      # before touching the file
        hashes = {name: type_hash(name) for name in types}
        self.topics: dict[str, Topic] = {t.name: t for t in recorded}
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
            self._writer.start(profile=PROFILE, library=library)
            schema_ids = {name: self._writer.register_schema(name=name, encoding=SCHEMA_ENCODING,
                                                             data=schemas[name].encode())
                          for name in types}
            self._channel_ids = {
                t.name: self._writer.register_channel(
                    topic=t.name, message_encoding="cdr", schema_id=schema_ids[t.type_name],
                    metadata={"offered_qos_profiles": offered_qos_profiles(t.qos),
                              "topic_type_hash": hashes[t.type_name]})
                for t in recorded}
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
        entry = self.topics.get(topic)
        if entry is None:
            raise KeyError(f"{topic!r} is not a recorded topic; recorded: {', '.join(self.topics)}")
        data = bytes(data)
        stamp = stamp_ns(data) if entry.stamped else None
        # Stampless messages (the scenario, the nodes' parameters) are one-shot configuration of the run:
        # log time 0, so that when they happen to arrive cannot change the file.
        log_time = max(0, stamp or 0)
        tiebreak = self._arrival if entry.stamped else (data, self._arrival)
        self._arrival += 1
        self.added[topic] += 1
        due = topic in self._awaited        # the last awaited one in: what is due can be written
        self._awaited.discard(topic)
        if topic in self._held_topics:
            self._held.append((log_time, topic, tiebreak, data))
            return log_time
        heapq.heappush(self._heap, (log_time, topic, tiebreak, data))
        if entry.role is Role.CLOCK and stamp is not None and stamp > self._clock_ns:
            self._clock_ns = stamp
            due = True
        if due and not self._awaited:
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

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.finish()
