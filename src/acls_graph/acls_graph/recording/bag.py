"""A run directory as a rosbag2 bag: its `metadata.yaml`, and which MCAP file a path means.

rosbag2 opens a directory through `metadata.yaml` (`ros2 bag info DIR`, `ros2 bag play DIR`,
rosbags' `Reader(DIR)`). `write_bag_metadata(mcap)` writes it beside a finished MCAP file in
rosbag2's format 9 (storage `mcap`, the file's name as its relative path, starting time,
duration and message count from the file's statistics, and per topic its type,
serialization format, message count, offered QoS profiles and type hash from the channels),
reading only the file's summary section. `resolve_run(path)` is the MCAP file a tool was
handed: the file itself, a bag directory's file, or the one .mcap file of a directory without
metadata.yaml (a run whose recorder was killed before writing it).

Times are the file's log times: sim time, so a run's bag starts at 0.
"""
from __future__ import annotations

import os
from pathlib import Path

import yaml
from mcap.reader import make_reader

from acls_graph.spec import load_yaml

from .errors import RunFileError
from .qos import format9_offers
from .schema import DISTRO

METADATA_FILE = "metadata.yaml"
BAG_KEY = "rosbag2_bagfile_information"
ROSBAG2_VERSION = 9
STORAGE = "mcap"


def read_bag_metadata(directory: str | os.PathLike) -> dict:
    """The `rosbag2_bagfile_information` mapping of a bag directory's metadata.yaml."""
    path = Path(directory) / METADATA_FILE
    data = load_yaml(path, RunFileError, "the bag's metadata")
    info = data.get(BAG_KEY) if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise RunFileError(f"{path}: not a rosbag2 metadata file (no {BAG_KEY} mapping)")
    return info


def resolve_run(path: str | os.PathLike) -> Path:
    """The MCAP file a run path means: a file itself, or the file of a run (bag) directory."""
    path = Path(path)
    if not path.is_dir():
        if path.exists() and not path.is_file():     # a FIFO would block the reader, /dev/zero never end
            raise RunFileError(f"{path}: not a regular file (a pipe, device or socket); a run is an MCAP file "
                               "or its directory")
        return path
    if (path / METADATA_FILE).is_file():
        info = read_bag_metadata(path)
        if info.get("storage_identifier") != STORAGE:
            raise RunFileError(f"{path}: a rosbag2 bag with storage {info.get('storage_identifier')!r}, "
                               f"not one of our runs (storage {STORAGE!r})")
        files = info.get("relative_file_paths") or []
        if len(files) != 1:
            raise RunFileError(f"{path}: a bag of {len(files)} files ({files}); a run is one MCAP file")
        return path / Path(str(files[0])).name
    found = sorted(path.glob("*.mcap"))
    if len(found) != 1:
        what = "no .mcap file" if not found else f"{len(found)} .mcap files ({', '.join(p.name for p in found)})"
        raise RunFileError(f"{path}: a directory with {what} and no {METADATA_FILE}; name the run's file")
    return found[0]


def bag_metadata(mcap_path: str | os.PathLike) -> dict:
    """metadata.yaml's content for a finished MCAP file (read from its summary section)."""
    mcap_path = Path(mcap_path)
    with open(mcap_path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    if summary is None or summary.statistics is None:
        raise RunFileError(f"{mcap_path}: no summary section (the writer did not finish); "
                           f"recover it first (python -m acls_graph.recover)")
    stats = summary.statistics
    start = stats.message_start_time if stats.message_count else 0
    duration = stats.message_end_time - stats.message_start_time if stats.message_count else 0
    topics = []
    for channel_id, channel in sorted(summary.channels.items()):
        schema = summary.schemas.get(channel.schema_id)
        topics.append({
            "topic_metadata": {
                "name": channel.topic,
                "type": schema.name if schema is not None else "",
                "serialization_format": channel.message_encoding,
                "offered_qos_profiles": format9_offers(channel.metadata.get("offered_qos_profiles", "")),
                "type_description_hash": channel.metadata.get("topic_type_hash", ""),
            },
            "message_count": stats.channel_message_counts.get(channel_id, 0),
        })
    return {BAG_KEY: {
        "version": ROSBAG2_VERSION,
        "storage_identifier": STORAGE,
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": stats.message_count,
        "topics_with_message_count": topics,
        "compression_format": "",          # MCAP's own chunk compression is the storage's business
        "compression_mode": "",
        "relative_file_paths": [mcap_path.name],
        "files": [{"path": mcap_path.name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": stats.message_count}],
        "custom_data": None,
        "ros_distro": os.environ.get("ROS_DISTRO") or DISTRO,
    }}


def write_bag_metadata(mcap_path: str | os.PathLike) -> Path:
    """Write (or refresh) metadata.yaml beside a finished MCAP file; returns its path."""
    mcap_path = Path(mcap_path)
    text = yaml.safe_dump(bag_metadata(mcap_path), sort_keys=False, default_flow_style=False)
    target = mcap_path.parent / METADATA_FILE
    tmp = target.with_name(f".{METADATA_FILE}.writing")
    tmp.write_text(text)
    os.replace(tmp, target)
    return target
