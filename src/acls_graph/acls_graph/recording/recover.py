"""Recovery: what is readable of a run (typically a truncated file) rewritten as a finished bag."""
from __future__ import annotations

import os
from pathlib import Path

from mcap.writer import CompressionType, Writer

from .bag import write_bag_metadata
from .scan import PROFILE, scan
from .writer import DEFAULT_CHUNK_SIZE


def recover(src: str | os.PathLike, dst: str | os.PathLike) -> int:
    """Rewrite what is readable of a run file or directory as a valid, finished MCAP file `dst`.

    The one scan of `src` (indexed, or record by record up to the first damaged record: a
    chunk cut short is lost as a whole) gives the header, schemas, channels, messages
    (log/publish times and sequence numbers kept) and metadata records; they are written to
    `dst` in the recorder's layout (ros2 profile, the same library, zstd chunks of
    DEFAULT_CHUNK_SIZE, messages in file order, then the metadata records by name) plus a
    `recovered` record (source, whether it was complete, why not, messages written), and
    metadata.yaml is written (or refreshed) beside `dst`, so that its directory is a rosbag2
    bag of it. `dst` may be `src` (written to a temporary file, then renamed). Returns the
    number of messages written.

    RunFileError when `src` is not one of our runs (nothing of a run is recoverable).
    """
    found = scan(src)
    dst = Path(dst)
    tmp = dst.with_name(f".{dst.name}.recovering")
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        with open(tmp, "wb") as out:
            writer = Writer(out, chunk_size=DEFAULT_CHUNK_SIZE, compression=CompressionType.ZSTD)
            writer.start(profile=PROFILE, library=found.library)
            schema_ids = {old: writer.register_schema(name=s.name, encoding=s.encoding, data=s.data)
                          for old, s in sorted(found.schemas.items())}
            channel_ids = {old: writer.register_channel(topic=c.topic, message_encoding=c.message_encoding,
                                                        schema_id=schema_ids[c.schema_id], metadata=dict(c.metadata))
                           for old, c in sorted(found.channels.items())}
            for m in found.messages:
                writer.add_message(channel_id=channel_ids[m.channel_id], log_time=m.log_time, data=m.data,
                                   publish_time=m.publish_time, sequence=m.sequence)
            writer.flush()                   # the last chunk, so that the metadata follows all messages
            metadata = dict(found.metadata)
            metadata["recovered"] = {"source": str(found.path), "source_complete": str(found.complete).lower(),
                                     "problem": found.problem, "messages": str(len(found.messages))}
            for name in sorted(metadata):
                writer.add_metadata(name, metadata[name])
            writer.finish()
        os.replace(tmp, dst)
    finally:
        if tmp.exists():
            tmp.unlink()
    write_bag_metadata(dst)
    return len(found.messages)
