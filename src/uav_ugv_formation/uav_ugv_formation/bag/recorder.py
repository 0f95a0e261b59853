"""Recorder node and the rosbag2 (MCAP) bag writer shared with :mod:`.synthetic`.

Bag layout (what ``ros2 bag record -s mcap`` on Jazzy writes)::

    <bag>/metadata.yaml          rosbag2 metadata, version 9 (written on close)
    <bag>/<bag>_0.mcap           MCAP, profile ros2, cdr messages, ros2msg schemas
    <bag>/recording_summary.json ours: received vs written per topic (ignored by rosbag2)

Written with ``rosbags.rosbag2.Writer`` (version 9, MCAP) and a small storage
subclass that follows rosbag2_storage_mcap more closely than rosbags does:
channel metadata carries ``offered_qos_profiles`` *and* ``topic_type_hash``,
the file is ``<bag>_0.mcap``, messages carry ``publish_time`` (the publisher's
source timestamp) and a per-channel sequence number, ``ros_distro`` is the
running distro instead of ``rosbags``, and :meth:`BagWriter.flush` closes the
current chunk and fsyncs so a SIGKILLed recording keeps everything up to the
last flush (a truncated MCAP without summary, readable by a streaming reader).

Message timestamps (MCAP ``log_time``, rosbag2 ``recv_timestamp``): the
receive time in the recorder node's clock, i.e. sim time (``/clock``) when the
node runs with ``use_sim_time``, else system time. Messages that arrive before
the first ``/clock`` under sim time are stamped 0, as rosbag2 would.

Node ``recorder`` parameters:

* ``output`` (string): bag directory to create; default ``bags/rec_<YYYYmmdd_HHMMSS>``.
* ``topics`` (string[]): ``/name`` or ``/name:pkg/msg/Type``; default: the graph
  topics of ``robots`` (``ros.topics.graph_topics``).
* ``robots`` (string[]): robot names for the default topic list (ugv1..ugv3).
* ``record_all`` (bool): also record every topic discovered with
  ``get_topic_names_and_types`` (ROS-internal ``/rosout``, ``/parameter_events``
  excluded).
* ``flush_period_s`` (double, 1.0) and ``flush_messages`` (int, 2000): flush
  (chunk + fsync) after this time or this many messages, whichever first.
* ``custom_data`` (string[]): ``key=value`` pairs for metadata ``custom_data``.

The recorder publishes on ``/recorder/matched`` (std_msgs/String, transient
local) the JSON list of topics whose subscription is matched with a publisher,
whenever it changes: ``ugv_plant`` with ``wait_for_recorder`` starts the run
only when every topic of the graph is in it, so the first message of each
topic is recorded.

Subscriptions are serialized (``raw=True``) and created once a topic has
publishers, with a QoS adapted to their offers (reliable if all are reliable,
transient-local if all are, depth max(offered, 1000)) like rosbag2's
``adapt_request_to_offers``; the offered profiles go into the metadata.
Nothing is dropped: callbacks put messages on an unbounded queue drained by a
writer thread. On SIGINT/SIGTERM the queue is drained, the bag closed
(metadata.yaml written) and ``recording_summary.json`` written.
"""
from __future__ import annotations

import gc
import json
import os
import queue
import sys
import threading
import time
from collections import defaultdict
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import (McapWriter, PendingChunk, write_channel, write_record,
                                          write_string, write_uint16, write_uint32, write_uint64)

from . import typestore as ts

ROS_DISTRO = os.environ.get("ROS_DISTRO") or "jazzy"
LIBRARY = "uav_ugv_formation.bag (rosbags writer)"
INFINITE_NS = 2**63 - 1
MATCHED_TOPIC = "/recorder/matched"   # std_msgs/String, latched: JSON list of topics matched with a publisher
EXCLUDED_TOPICS = {"/rosout", "/parameter_events", MATCHED_TOPIC}


def _qos_time(ns: int) -> QosTime:
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def default_qos(depth: int = 10, reliable: bool = True, transient_local: bool = False) -> Qos:
    """An offered profile as rmw reports it (infinite durations as 2^63-1 ns)."""
    inf = _qos_time(INFINITE_NS)
    return Qos(QosHistory.KEEP_LAST, depth,
               QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               inf, inf, QosLiveliness.AUTOMATIC, inf, False)


class _Rosbag2Mcap(McapWriter):
    """rosbags' MCAP storage, adjusted to rosbag2_storage_mcap's conventions (see module doc)."""

    def __init__(self, path: Path, compression: Any) -> None:  # noqa: D107
        from rosbags.rosbag2.enums import CompressionMode
        from rosbags.rosbag2.storage_mcap import zstd

        self.path = path / f"{path.name}_0.mcap"
        self.bio = self.path.open("xb")
        self.bio.write(b"\x89MCAP\x30\r\n")
        rec = BytesIO()
        write_string(rec, "ros2")
        write_string(rec, LIBRARY)
        write_record(self.bio, 0x01, rec)
        self.schemas = []
        self.channels = []
        self.chunks = []
        self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
        if compression == CompressionMode.STORAGE:
            self.compression, self.compressor = "zstd", zstd.compress
        else:
            self.compression, self.compressor = "", (lambda x: x)
        self.message_start_time = 2**63 - 1
        self.message_end_time = 0
        self.channel_stats = {}
        self.sequence: dict[int, int] = {}
        self.publish_time: Optional[int] = None

    def add_connection(self, connection: Any, offered_qos_profiles: str) -> None:  # noqa: D102
        from rosbags.rosbag2.storage_mcap import Channel

        meta = BytesIO()
        for k, v in (("offered_qos_profiles", offered_qos_profiles), ("topic_type_hash", connection.digest)):
            write_string(meta, k)
            write_string(meta, v)
        self.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                     connection.ext.serialization_format, meta.getvalue()))
        self.channel_stats[connection.id] = 0
        self.sequence[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def write(self, connection: Any, timestamp: int, data: bytes | memoryview) -> None:  # noqa: D102
        cid = connection.id
        self.message_start_time = min(timestamp, self.message_start_time)
        self.message_end_time = max(timestamp, self.message_end_time)
        self.channel_stats[cid] += 1
        self.sequence[cid] += 1
        ch = self.chunk
        ch.message_start_time = min(timestamp, ch.message_start_time)
        ch.message_end_time = max(timestamp, ch.message_end_time)
        ch.msgs[cid].append((timestamp, ch.bio.tell()))
        rec = BytesIO()
        write_uint16(rec, cid)
        write_uint32(rec, self.sequence[cid] & 0xFFFFFFFF)
        write_uint64(rec, timestamp)
        write_uint64(rec, timestamp if self.publish_time is None else self.publish_time)
        rec.write(data)
        write_record(ch.bio, 0x05, rec)
        if ch.bio.tell() > 768 * 1024:  # mcap's default chunk size
            self.close_chunk()

    def flush(self) -> None:
        """Write the pending chunk (if it holds messages) and fsync the file."""
        if self.chunk.msgs:
            self.close_chunk()
        self.bio.flush()
        os.fsync(self.bio.fileno())

    def close(self, version: int, metadata: str) -> None:  # noqa: D102
        super().close(version, metadata.replace("ros_distro: rosbags", f"ros_distro: {ROS_DISTRO}"))


class _Rosbag2Writer(Writer):
    STORAGE_PLUGINS = {StoragePlugin.MCAP: _Rosbag2Mcap}


@dataclass
class TopicCount:
    """Per-topic bookkeeping of a recording."""

    msgtype: str
    received: int = 0
    written: int = 0


@dataclass
class BagWriter:
    """A rosbag2 bag directory being written (version 9, MCAP, CDR). Not thread-safe."""

    path: Path
    custom_data: Mapping[str, str] = field(default_factory=dict)
    flush_period_s: float = 1.0
    flush_messages: int = 2000

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        self._writer = _Rosbag2Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        for k, v in {"recorder": "uav_ugv_formation", **self.custom_data}.items():
            self._writer.set_custom_data(str(k), str(v))  # never empty: Jazzy needs a map here
        self._writer.open()
        self._conns: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self._since_flush = 0
        self._last_flush = time.monotonic()
        self.closed = False

    @property
    def mcap_path(self) -> Path:
        """The bag's (single) MCAP file."""
        return self.path / f"{self.path.name}_0.mcap"

    def has_topic(self, topic: str) -> bool:
        return topic in self._conns

    def add_topic(self, topic: str, msgtype: str, offered_qos: Sequence[Qos] = ()) -> None:
        """Declare a topic (schema + channel). Raises ts.UnknownTypeError for unknown types."""
        if topic in self._conns:
            return
        self._conns[topic] = self._writer.add_connection(
            topic, msgtype, msgdef=ts.message_definition(msgtype), rihs01=ts.type_hash(msgtype),
            offered_qos_profiles=list(offered_qos) or [default_qos()])
        self.counts[topic] = 0

    def write(self, topic: str, log_time_ns: int, data: bytes, publish_time_ns: Optional[int] = None) -> None:
        """Append one serialized message; flushes by time / count."""
        storage = self._writer.storage
        storage.publish_time = publish_time_ns  # type: ignore[union-attr]
        self._writer.write(self._conns[topic], int(log_time_ns), data)
        self.counts[topic] += 1
        self._since_flush += 1
        if self._since_flush >= self.flush_messages or time.monotonic() - self._last_flush >= self.flush_period_s:
            self.flush()

    def flush(self) -> None:
        self._writer.storage.flush()  # type: ignore[union-attr]
        self._since_flush = 0
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Write the summary, footer and metadata.yaml."""
        if not self.closed:
            self._writer.close()
            self.closed = True
            meta = self.path / "metadata.yaml"
            meta.write_text(meta.read_text().replace("ros_distro: rosbags", f"ros_distro: {ROS_DISTRO}"))


# --------------------------------------------------------------------------- node

def parse_topic_specs(specs: Sequence[str]) -> dict[str, Optional[str]]:
    """['/a', '/b:pkg/msg/T'] -> {'/a': None, '/b': 'pkg/msg/T'}."""
    out: dict[str, Optional[str]] = {}
    for s in specs:
        s = s.strip()
        if not s:
            continue
        name, _, typ = s.partition(":")
        out[name if name.startswith("/") else "/" + name] = typ or None
    return out


def qos_from_rclpy(profile: Any) -> Qos:
    """rclpy QoSProfile (as in TopicEndpointInfo.qos_profile) -> rosbags Qos."""
    def dur(d: Any) -> QosTime:
        ns = int(d.nanoseconds) if hasattr(d, "nanoseconds") else int(d)
        return _qos_time(ns if ns >= 0 else INFINITE_NS)

    def enum(cls: Any, v: Any) -> Any:
        try:
            return cls[v.name.upper()]
        except KeyError:
            return cls.UNKNOWN

    return Qos(enum(QosHistory, profile.history), int(profile.depth), enum(QosReliability, profile.reliability),
               enum(QosDurability, profile.durability), dur(profile.deadline), dur(profile.lifespan),
               enum(QosLiveliness, profile.liveliness), dur(profile.liveliness_lease_duration),
               bool(profile.avoid_ros_namespace_conventions))


def main(argv: Optional[list[str]] = None) -> int:
    """Entry point ``recorder`` (ROS parameters, or ``--out DIR`` / ``--all`` / ``--topics ...``)."""
    import argparse

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from ..ros.executor import LeanExecutor
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if argv is None else argv)
    ap = argparse.ArgumentParser(prog="recorder", description="Record graph topics into a rosbag2 MCAP bag.")
    ap.add_argument("-o", "--out", help="bag directory (overrides parameter 'output')")
    ap.add_argument("-a", "--all", action="store_true", help="record every discovered topic")
    ap.add_argument("--topics", nargs="*", help="topics ('/name' or '/name:pkg/msg/Type')")
    args = ap.parse_args(remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    node = None
    try:
        node = _make_node(args)
        ex = LeanExecutor()            # the nodes' executor: every ready message per wake-up
        ex.add_node(node)
        gc.collect()
        gc.freeze()                    # start-up objects out of the cyclic GC (no full-collection stalls)
        try:
            while rclpy.ok():          # rclpy's SIGINT/SIGTERM handler shuts the context down
                ex.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
    except (ts.UnknownTypeError, FileExistsError, ValueError) as e:
        print(f"recorder: {e}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.finish()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


def _make_node(args: Any) -> Any:
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from ..ros import topics as graph

    class Recorder(Node):
        """Subscribes (raw) to the wanted topics and hands messages to a writer thread."""

        def __init__(self) -> None:
            super().__init__("recorder")
            p = self.declare_parameter
            out = args.out or p("output", "").value or time.strftime("bags/rec_%Y%m%d_%H%M%S")
            robots = list(p("robots", ["ugv1", "ugv2", "ugv3"]).value)
            specs = args.topics if args.topics is not None else list(p("topics", [""]).value)
            self.record_all = bool(args.all or p("record_all", False).value)
            custom = dict(kv.split("=", 1) for kv in p("custom_data", [""]).value if "=" in kv)
            wanted = parse_topic_specs(specs)
            self.wanted = wanted if wanted else dict(graph.graph_topics(robots))
            if Path(out).exists():
                raise FileExistsError(f"{out} exists already, not overwriting")
            Path(out).parent.mkdir(parents=True, exist_ok=True)
            self.bag = BagWriter(Path(out), {"robots": ",".join(robots), **custom},
                                 float(p("flush_period_s", 1.0).value), int(p("flush_messages", 2000).value))
            self.stats: dict[str, TopicCount] = {}
            self.q: "queue.Queue[Optional[tuple]]" = queue.Queue()
            self._subs: dict[str, Any] = {}
            self._lock = threading.Lock()
            self._thread = threading.Thread(target=self._drain, name="bag-writer", daemon=True)
            self._thread.start()
            from std_msgs.msg import String
            latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self._matched_pub = self.create_publisher(String, MATCHED_TOPIC, latched)
            self._matched: list[str] = []
            self._string = String
            # steady clock: under use_sim_time a ROS-time timer would wait for a /clock that waits for us
            from rclpy.clock import Clock, ClockType
            self.create_timer(0.05, self._discover, clock=Clock(clock_type=ClockType.STEADY_TIME))
            self._discover()
            self.get_logger().info(f"recording {len(self.wanted)} topic(s){' + all' if self.record_all else ''} into {out}")

        def _discover(self) -> None:
            names = dict(self.get_topic_names_and_types())
            cands = dict(self.wanted)
            if self.record_all:
                for n, types in names.items():
                    if n not in EXCLUDED_TOPICS and n not in cands and types:
                        cands[n] = types[0]
            for topic, typ in cands.items():
                if topic in self._subs or topic not in names:
                    continue
                pubs = self.get_publishers_info_by_topic(topic)
                if not pubs:
                    continue
                found = names[topic][0]
                if typ and typ != found:
                    self.get_logger().warn(f"{topic}: expected {typ}, graph has {found}; recording {found}")
                self._subscribe(topic, found, pubs)
            matched = sorted(t for t, sub in self._subs.items() if sub is not None and sub.get_publisher_count() > 0)
            if matched != self._matched:     # tell the graph which topics are really being recorded
                self._matched = matched
                self._matched_pub.publish(self._string(data=json.dumps(matched)))

        def _subscribe(self, topic: str, msgtype: str, pubs: list) -> None:
            import importlib

            try:
                pkg, _, name = msgtype.split("/")
                cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
                ts.message_definition(msgtype)
            except (ImportError, AttributeError, ValueError, ts.UnknownTypeError):
                self.get_logger().error(f"{topic}: unknown message type {msgtype}, not recorded")
                self._subs[topic] = None
                return
            offered = [qos_from_rclpy(i.qos_profile) for i in pubs]
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in pubs)
            latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in pubs)
            depth = max([1000] + [int(i.qos_profile.depth) for i in pubs])
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                             reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
            self.stats[topic] = TopicCount(msgtype)
            self.q.put(("topic", topic, msgtype, offered))
            self._subs[topic] = self.create_subscription(
                cls, topic, lambda data, info, t=topic: self._on_msg(t, data, info), qos, raw=True)

        def _on_msg(self, topic: str, data: bytes, info: Any) -> None:
            stamp = self.get_clock().now().nanoseconds
            src = info.get("source_timestamp") if isinstance(info, dict) else None
            self.stats[topic].received += 1
            self.q.put(("msg", topic, stamp, bytes(data), src))

        def _drain(self) -> None:
            while True:
                try:
                    item = self.q.get(timeout=0.2)
                except queue.Empty:
                    with self._lock:
                        if not self.bag.closed:
                            self.bag.flush() if any(self.bag.counts.values()) else None
                    continue
                if item is None:
                    return
                with self._lock:
                    if item[0] == "topic":
                        self.bag.add_topic(item[1], item[2], item[3])
                    else:
                        _, topic, stamp, data, src = item
                        self.bag.write(topic, stamp, data, src)
                        self.stats[topic].written += 1

        def finish(self) -> None:
            """Drain the queue, close the bag and write the summary (idempotent)."""
            if self.bag.closed:
                return
            for s in list(self._subs.values()):
                if s is not None:
                    try:
                        self.destroy_subscription(s)
                    except Exception:  # noqa: BLE001 - context may already be shut down
                        pass
            self.q.put(None)
            self._thread.join()
            with self._lock:
                self.bag.close()
            summary = {"bag": str(self.bag.path), "complete": True,
                       "topics": {t: {"type": c.msgtype, "received": c.received, "written": c.written}
                                  for t, c in sorted(self.stats.items())},
                       "missing_topics": sorted(t for t in self.wanted if t not in self.stats)}
            summary["received"] = sum(c.received for c in self.stats.values())
            summary["written"] = sum(c.written for c in self.stats.values())
            summary["complete"] = summary["received"] == summary["written"]
            (self.bag.path / "recording_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
            print(f"[recorder] closed {self.bag.path}: {summary['written']}/{summary['received']} messages written "
                  f"on {len(self.stats)} topic(s)" + "".join(f"\n  {t}: {c.written}/{c.received}"
                                                           for t, c in sorted(self.stats.items())),
                  file=sys.stderr, flush=True)

    return Recorder()


if __name__ == "__main__":
    sys.exit(main())
