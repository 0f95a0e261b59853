"""Recorder node: the graph's topics into a rosbag2 (MCAP) bag that survives a SIGKILL.

Bag layout (what ``ros2 bag record -s mcap`` on Jazzy writes, :mod:`.writer`)::

    <bag>/metadata.yaml          rosbag2 metadata, version 9 (written on close)
    <bag>/<bag>_0.mcap           MCAP, profile ros2; its 'rosbag2' metadata record is written at open
    <bag>/recording_summary.json ours: closed or not, received vs written per topic (ignored by rosbag2)

Message timestamps (MCAP ``log_time``, rosbag2 ``recv_timestamp``): the receive
time in the node's clock, i.e. sim time (``/clock``) under ``use_sim_time``, else
system time; before the first ``/clock`` under sim time, 0, as rosbag2 would.
``publish_time`` is the publisher's DDS source timestamp.

Node ``recorder`` parameters:

* ``output`` (string): bag directory to create; default ``bags/rec_<YYYYmmdd_HHMMSS>``.
* ``topics`` (string[]): ``/name`` or ``/name:pkg/msg/Type``; default: the graph
  topics of ``robots`` (``ros.topics.graph_topics``).
* ``robots`` (string[]): robot names for the default topic list (ugv1..ugv3).
* ``viz`` (bool, true): the default topic list includes the 3-D view's topics
  (``ros.topics.VIZ_TOPICS``: ``/tf``, ``/tf_static``, ``/formation/markers``,
  ``/diagnostics``); false for a graph without ``formation_visualizer``.
* ``record_all`` (bool): also record every discovered topic (not ``/rosout``,
  ``/parameter_events``).
* ``flush_period_s`` (double, 0.1 s), ``flush_messages`` (int, 2000): a chunk is
  closed and handed to the OS when its oldest message was written this long ago or
  after this many messages; a SIGKILL loses at most that tail (plus the queue).
* ``fsync_period_s`` (double, 1.0 s): fsync at most this often (power loss).
* ``summary_period_s`` (double, 1.0 s): how often ``recording_summary.json`` is rewritten.
* ``custom_data`` (string[]): ``key=value`` pairs for metadata ``custom_data``.

``recording_summary.json`` is written at open with ``"closed": false``, rewritten
(atomically) every ``summary_period_s`` right after a flush (its ``written`` counts
are then what the file holds), and at close with ``"closed": true``; after a SIGKILL
it says ``"closed": false``. ``complete`` is true only when closed with every received
message written. Readers must not take a missing summary as a clean close: the
MCAP footer and metadata.yaml are the proof (``reader.integrity``).

The recorder publishes on ``/recorder/matched`` (std_msgs/String, transient local)
the JSON list of topics whose subscription is matched with a publisher, whenever it
changes: ``ugv_plant`` with ``wait_for_recorder`` starts the run only when every
topic of the graph is in it. Subscriptions are serialized (``raw=True``), created once
a topic has publishers, with a QoS adapted to their offers (reliable if all are,
transient-local if all are, depth max(offered, 1000)) like rosbag2's
``adapt_request_to_offers``; the offered profiles go into the metadata. Callbacks put
messages on an unbounded queue drained by a writer thread. SIGINT/SIGTERM: the queue
is drained, the bag closed, the summary written; exit 0. Exit 2: bad output or topic
type; exit 5 (``RECORDING_INCOMPLETE``): the writer failed (e.g. disk full), one line.
"""
from __future__ import annotations

import gc
import json
import os
import queue
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

from ..core.status import ExitStatus
from ..ros.topics import RECORDER_MATCHED
from . import metadata as md
from . import typestore as ts
from .writer import BagWriter

MATCHED_TOPIC = RECORDER_MATCHED      # std_msgs/String, latched: JSON list of topics matched with a publisher
EXCLUDED_TOPICS = {"/rosout", "/parameter_events", MATCHED_TOPIC}
SUMMARY_FILE = md.SUMMARY_FILE


@dataclass
class TopicCount:
    """Per-topic bookkeeping of a recording."""

    msgtype: str
    received: int = 0
    written: int = 0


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


def write_summary(bag_dir: Path, summary: dict[str, Any]) -> None:
    """``recording_summary.json`` atomically (a reader never sees half a file)."""
    tmp = bag_dir / f".{SUMMARY_FILE}.tmp"
    tmp.write_text(json.dumps(summary, indent=2) + "\n")
    os.replace(tmp, bag_dir / SUMMARY_FILE)


def main(argv: Optional[list[str]] = None) -> int:
    """Entry point ``recorder`` (ROS parameters, or ``--out DIR`` / ``--all`` / ``--topics ...``)."""
    import argparse

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.utilities import remove_ros_args

    from ..ros.executor import LeanExecutor

    argv = list(sys.argv if argv is None else argv)
    ap = argparse.ArgumentParser(prog="recorder", description="Record graph topics into a rosbag2 MCAP bag.")
    ap.add_argument("-o", "--out", help="bag directory (overrides parameter 'output')")
    ap.add_argument("-a", "--all", action="store_true", help="record every discovered topic")
    ap.add_argument("--topics", nargs="*", help="topics ('/name' or '/name:pkg/msg/Type')")
    args = ap.parse_args(remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    node = None
    status = ExitStatus.SUCCESS
    try:
        node = _make_node(args)
        ex = LeanExecutor()            # the nodes' executor: every ready message per wake-up
        ex.add_node(node)
        gc.collect()
        gc.freeze()                    # start-up objects out of the cyclic GC (no full-collection stalls)
        try:
            while rclpy.ok() and node.error is None:   # rclpy's SIGINT/SIGTERM handler shuts the context down
                ex.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
    except (ts.UnknownTypeError, FileExistsError, ValueError) as e:
        print(f"recorder: {e}", file=sys.stderr)
        return ExitStatus.BAD_INPUT
    finally:
        if node is not None and not node.finish():
            status = ExitStatus.RECORDING_INCOMPLETE
        if rclpy.ok():
            rclpy.shutdown()
    return status


def _make_node(args: Any) -> Any:
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from ..ros import topics as graph

    class Recorder(Node):
        """Subscribes (raw) to the wanted topics and hands messages to a writer thread."""

        def __init__(self) -> None:
            super().__init__("recorder")
            p = self.declare_parameter
            out = Path(args.out or p("output", "").value or time.strftime("bags/rec_%Y%m%d_%H%M%S"))
            robots = list(p("robots", ["ugv1", "ugv2", "ugv3"]).value)
            specs = args.topics if args.topics is not None else list(p("topics", [""]).value)
            self.record_all = bool(args.all or p("record_all", False).value)
            custom = dict(kv.split("=", 1) for kv in p("custom_data", [""]).value if "=" in kv)
            wanted = parse_topic_specs(specs)
            self.wanted = wanted if wanted else dict(graph.graph_topics(robots, viz=bool(p("viz", True).value)))
            flush_s, flush_n = float(p("flush_period_s", 0.1).value), int(p("flush_messages", 2000).value)
            fsync_s, self.summary_period_s = float(p("fsync_period_s", 1.0).value), float(p("summary_period_s", 1.0).value)
            if not (flush_s > 0 and flush_n > 0 and fsync_s >= 0):
                raise ValueError("flush_period_s and flush_messages must be > 0, fsync_period_s >= 0")
            if out.exists():
                raise FileExistsError(f"{out} exists already, not overwriting")
            out.parent.mkdir(parents=True, exist_ok=True)
            self.bag = BagWriter(out, {"robots": ",".join(robots), **custom}, flush_s, flush_n, fsync_s)
            self.stats: dict[str, TopicCount] = {}
            self.error: Optional[str] = None
            self._summary_at = 0.0
            self._write_summary(closed=False)
            self.q: "queue.Queue[Optional[tuple]]" = queue.Queue()
            self._subs: dict[str, Any] = {}
            self._thread = threading.Thread(target=self._drain, name="bag-writer", daemon=True)
            self._thread.start()
            latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self._matched_pub = self.create_publisher(String, MATCHED_TOPIC, latched)
            self._matched: list[str] = []
            # steady clock: under use_sim_time a ROS-time timer would wait for a /clock that waits for us
            self.create_timer(0.05, self._discover, clock=Clock(clock_type=ClockType.STEADY_TIME))
            self._discover()
            self.get_logger().info(f"recording {len(self.wanted)} topic(s){' + all' if self.record_all else ''} "
                                   f"into {out} (flush every {flush_s} s or {flush_n} messages)")

        def _discover(self) -> None:
            names = dict(self.get_topic_names_and_types())
            cands = dict(self.wanted)
            if self.record_all:
                cands.update({n: t[0] for n, t in names.items() if n not in EXCLUDED_TOPICS and n not in cands and t})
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
                self._matched_pub.publish(String(data=json.dumps(matched)))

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
            offered = [md.qos_from_rclpy(i.qos_profile) for i in pubs]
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
            """Writer thread: write queued messages, flush when due, refresh the summary."""
            try:
                while True:
                    try:
                        item = self.q.get(timeout=self.bag.seconds_until_flush())
                    except queue.Empty:
                        item = ("tick",)
                    if item is None:
                        return
                    flushes = self.bag.flushes
                    if item[0] == "topic":
                        self.bag.add_topic(item[1], item[2], item[3])
                    elif item[0] == "msg":
                        _, topic, stamp, data, src = item
                        self.bag.write(topic, stamp, data, src)
                        self.stats[topic].written += 1
                    else:
                        self.bag.flush_if_due()
                    if self.bag.flushes != flushes and time.monotonic() - self._summary_at >= self.summary_period_s:
                        self._write_summary(closed=False)
            except Exception as e:  # noqa: BLE001 - disk full, I/O error: name it, stop, exit 5
                self.error = f"{type(e).__name__}: {e}"
                print(f"recorder: writing {self.bag.mcap_path} failed: {self.error}", file=sys.stderr, flush=True)

        def _write_summary(self, closed: bool) -> dict[str, Any]:
            self._summary_at = time.monotonic()
            topics = {t: {"type": c.msgtype, "received": c.received, "written": c.written}
                      for t, c in sorted(self.stats.items())}
            received, written = sum(c.received for c in self.stats.values()), sum(c.written for c in self.stats.values())
            summary = {"bag": str(self.bag.path), "closed": closed,
                       "complete": bool(closed and self.error is None and received == written),
                       "error": self.error, "received": received, "written": written, "topics": topics,
                       "missing_topics": sorted(t for t in self.wanted if t not in self.stats),
                       "flush_period_s": self.bag.flush_period_s, "flush_messages": self.bag.flush_messages,
                       "updated_unix_s": round(time.time(), 3)}
            write_summary(self.bag.path, summary)
            return summary

        def finish(self) -> bool:
            """Drain the queue, close the bag, write the summary (idempotent); False if incomplete."""
            if self.bag.closed:
                return self.error is None
            for s in list(self._subs.values()):
                if s is not None:
                    try:
                        self.destroy_subscription(s)
                    except Exception:  # noqa: BLE001 - context may already be shut down
                        pass
            self.q.put(None)
            self._thread.join()
            try:
                self.bag.close()
            except Exception as e:  # noqa: BLE001
                self.error = self.error or f"{type(e).__name__}: {e}"
                print(f"recorder: closing {self.bag.mcap_path} failed: {self.error}", file=sys.stderr, flush=True)
            s = self._write_summary(closed=self.bag.closed)
            print(f"[recorder] {'closed' if self.bag.closed else 'could not close'} {self.bag.path}: "
                  f"{s['written']}/{s['received']} messages written on {len(self.stats)} topic(s)"
                  + "".join(f"\n  {t}: {c['written']}/{c['received']}" for t, c in s["topics"].items()),
                  file=sys.stderr, flush=True)
            return s["complete"]

    return Recorder()


__all__ = ["BagWriter", "MATCHED_TOPIC", "SUMMARY_FILE", "TopicCount", "main", "parse_topic_specs", "write_summary"]

if __name__ == "__main__":
    sys.exit(main())
