"""A run recorded and read back without ROS: an MCAP file in rosbag2's layout, in a rosbag2 bag directory.

One job per module:

- `schema`: the message definitions and type hashes written into the file (rosbags' type store)
- `qos`: the offered-QoS text, written and parsed (`offered_qos_profiles`, `parse_offered_qos`)
- `writer`: `RunWriter`, the run's MCAP file from CDR bytes, deterministic in sim time
- `scan`: the one reading of a file (indexed, or record by record when truncated), undecoded
- `reader`: `read_run`, the messages decoded from the file's own schemas (rosbags)
- `bag`: metadata.yaml beside the file (rosbag2 format 9), and which file a run path means
- `recover`: a truncated run rewritten as a finished bag
- `replay`: what a replay publishes (topics, order, QoS) and when (`ReplayPacer`)
- `run_end`: when a recorded run is complete (every lock-step topic at the run's end, or gone)

Every reader takes the run's MCAP file or its directory.
"""
from .bag import METADATA_FILE, bag_metadata, read_bag_metadata, resolve_run, write_bag_metadata
from .errors import RunFileError
from .qos import offered_qos_profiles, parse_offered_qos
from .reader import Run, file_typestore, read_run
from .recover import recover
from .replay import (
    Endpoints,
    RawMessage,
    ReplayPacer,
    ReplayPlan,
    ReplayTopic,
    UnknownTopicError,
    plan_replay,
    topic_names,
)
from .scan import ChannelInfo, Scan, scan
from .schema import is_stamped, schema_text, type_hash, typestore
from .writer import DEFAULT_CHUNK_SIZE, EndOfRunFilter, RunWriter, stamp_ns

__all__ = [
    "METADATA_FILE", "DEFAULT_CHUNK_SIZE", "ChannelInfo", "Endpoints", "RawMessage", "ReplayPacer", "ReplayPlan",
    "ReplayTopic", "Run", "RunFileError", "RunWriter", "Scan", "bag_metadata", "EndOfRunFilter", "file_typestore",
    "is_stamped", "offered_qos_profiles", "parse_offered_qos", "plan_replay", "read_bag_metadata", "read_run",
    "recover", "resolve_run", "scan", "schema_text", "stamp_ns", "topic_names", "type_hash", "typestore",
    "UnknownTopicError", "write_bag_metadata",
]
