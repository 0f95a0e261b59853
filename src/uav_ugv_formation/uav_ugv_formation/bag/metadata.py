"""rosbag2 (Jazzy, version 9) bag metadata: the ``metadata.yaml`` and the MCAP ``rosbag2`` record.

rosbag2 keeps a bag's metadata in two places (read in ros2/rosbag2, branch jazzy):

* ``SequentialWriter::open`` calls ``storage_->update_metadata(metadata_)`` right after
  ``init_metadata()``, and ``close`` calls it again with the final metadata; the MCAP
  plugin (``rosbag2_storage_mcap``, ``MCAPStorage::update_metadata``) writes each call as
  an MCAP Metadata record named ``rosbag2`` whose single key ``serialized_metadata`` is
  the YAML of ``BagMetadata`` (``YAML::convert<BagMetadata>::encode``). A reader takes
  the last such record (``MCAPStorage::read_metadata`` decodes them in file order).
  At open it holds version, storage id, ``custom_data``, ``ros_distro``, the file name,
  ``starting_time`` = 2^63-1 ns ("none yet") and zero counts.
* ``<bag>/metadata.yaml`` (``MetadataIo::write_metadata``, on close only): the same
  fields under the key ``rosbag2_bagfile_information``.

Field order, value types and the QoS encoding below follow ``rosbag2_storage``'s
``yaml.hpp`` / ``qos.cpp`` for version 9: policies as strings (``keep_last``,
``reliable``, ...), durations as ``{sec, nsec}``, infinite = 9223372036 s 854775807 ns
(``RMW_DURATION_INFINITE``); ``offered_qos_profiles`` is a list in the YAML and the YAML
text of that list in the MCAP channel metadata. Times are integer nanoseconds.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import yaml

from ..core.stamps import split_ns

VERSION = 9
STORAGE_ID = "mcap"
INFINITE_NS = 2**63 - 1          # RMW_DURATION_INFINITE, and rosbag2's "no message yet" starting_time
ROS_DISTRO = os.environ.get("ROS_DISTRO") or "jazzy"
RECORD_NAME = "rosbag2"          # MCAP Metadata record name (rosbag2_storage_mcap)
RECORD_KEY = "serialized_metadata"
SUMMARY_FILE = "recording_summary.json"   # ours, beside metadata.yaml: the recorder's summary (bag/recorder.py)


def _duration(ns: int) -> dict[str, int]:
    ns = INFINITE_NS if ns < 0 else int(ns)
    sec, nsec = split_ns(ns)
    return {"sec": sec, "nsec": nsec}


def qos_profile(history: str = "keep_last", depth: int = 10, reliability: str = "reliable",
                durability: str = "volatile", deadline_ns: int = INFINITE_NS, lifespan_ns: int = INFINITE_NS,
                liveliness: str = "automatic", lease_ns: int = INFINITE_NS, avoid_ros_namespace_conventions: bool = False
                ) -> dict[str, Any]:
    """One offered QoS profile as rosbag2 v9 writes it (policy names lower case, durations {sec, nsec})."""
    return {"history": history, "depth": int(depth), "reliability": reliability, "durability": durability,
            "deadline": _duration(deadline_ns), "lifespan": _duration(lifespan_ns), "liveliness": liveliness,
            "liveliness_lease_duration": _duration(lease_ns),
            "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions)}


def qos_from_rclpy(profile: Any) -> dict[str, Any]:
    """rclpy ``QoSProfile`` (e.g. ``TopicEndpointInfo.qos_profile``) -> rosbag2 v9 profile dict."""
    def ns(d: Any) -> int:
        v = int(d.nanoseconds) if hasattr(d, "nanoseconds") else int(d)
        return v if v >= 0 else INFINITE_NS

    def name(policy: Any) -> str:
        return str(getattr(policy, "name", policy)).lower()

    return qos_profile(name(profile.history), int(profile.depth), name(profile.reliability), name(profile.durability),
                       ns(profile.deadline), ns(profile.lifespan), name(profile.liveliness),
                       ns(profile.liveliness_lease_duration), bool(profile.avoid_ros_namespace_conventions))


def dump_qos(profiles: Sequence[Mapping[str, Any]]) -> str:
    """The channel-metadata text of ``offered_qos_profiles`` (YAML of the list)."""
    return yaml.safe_dump([dict(p) for p in profiles], sort_keys=False, width=1000)


def load_qos(text: str) -> list[dict[str, Any]]:
    """Inverse of :func:`dump_qos` (empty list for empty or unreadable text)."""
    try:
        out = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return [p for p in out if isinstance(p, dict)] if isinstance(out, list) else []


@dataclass
class TopicEntry:
    """One ``topics_with_message_count`` entry."""

    name: str
    type: str
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_description_hash: str = ""
    serialization_format: str = "cdr"
    message_count: int = 0

    def as_dict(self) -> dict[str, Any]:
        return {"topic_metadata": {"name": self.name, "type": self.type,
                                   "serialization_format": self.serialization_format,
                                   "offered_qos_profiles": self.offered_qos_profiles,
                                   "type_description_hash": self.type_description_hash},
                "message_count": int(self.message_count)}


def bag_metadata(files: Sequence[str], topics: Sequence[TopicEntry], start_ns: Optional[int], end_ns: Optional[int],
                 custom_data: Mapping[str, str], ros_distro: str = ROS_DISTRO) -> dict[str, Any]:
    """``BagMetadata`` as a dict in rosbag2's key order (one MCAP file: all messages in ``files[0]``).

    ``start_ns``/``end_ns`` (int ns) are the first and last message log times, None
    when there is no message (then starting_time = 2^63-1 and duration = 0, as rosbag2).
    """
    n = sum(int(t.message_count) for t in topics)
    start = INFINITE_NS if start_ns is None else int(start_ns)
    dur = 0 if start_ns is None or end_ns is None else int(end_ns) - int(start_ns)
    return {
        "version": VERSION, "storage_identifier": STORAGE_ID, "duration": {"nanoseconds": dur},
        "starting_time": {"nanoseconds_since_epoch": start}, "message_count": n,
        "topics_with_message_count": [t.as_dict() for t in topics],
        "compression_format": "", "compression_mode": "", "relative_file_paths": list(files),
        "files": [{"path": f, "starting_time": {"nanoseconds_since_epoch": start}, "duration": {"nanoseconds": dur},
                   "message_count": n if i == 0 else 0} for i, f in enumerate(files)],
        "custom_data": {str(k): str(v) for k, v in custom_data.items()}, "ros_distro": ros_distro,
    }


def serialized(meta: Mapping[str, Any]) -> dict[str, str]:
    """The MCAP ``rosbag2`` Metadata record's key/value map for ``meta``."""
    return {RECORD_KEY: yaml.safe_dump(dict(meta), sort_keys=False, width=1000)}


def parse_serialized(record: Mapping[str, str]) -> Optional[dict[str, Any]]:
    """``BagMetadata`` dict of a ``rosbag2`` record's map (None if absent or unreadable)."""
    try:
        out = yaml.safe_load(record.get(RECORD_KEY, "") or "")
    except yaml.YAMLError:
        return None
    return out if isinstance(out, dict) else None


def write_yaml(bag_dir: Path, meta: Mapping[str, Any]) -> Path:
    """Write ``bag_dir/metadata.yaml`` atomically (temporary file, fsync, rename)."""
    path = Path(bag_dir) / "metadata.yaml"
    tmp = path.with_name(".metadata.yaml.tmp")
    with open(tmp, "w") as f:
        yaml.safe_dump({"rosbag2_bagfile_information": dict(meta)}, f, sort_keys=False, width=1000)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


__all__ = ["INFINITE_NS", "RECORD_NAME", "ROS_DISTRO", "SUMMARY_FILE", "TopicEntry", "bag_metadata", "dump_qos", "load_qos",
           "parse_serialized", "qos_from_rclpy", "qos_profile", "serialized", "write_yaml"]
