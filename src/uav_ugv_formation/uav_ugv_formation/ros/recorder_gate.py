"""A source node holds its messages until the recorder records every topic of the run; published counts.

In a simulated run the plant is the one source (``ugv_plant``'s ``wait_for_recorder``):
nothing moves before its first step. In a run through Robotino bridges there is no
plant; the sources are the leader (a wall-clock timer) and the bridges (the robots'
odometry, wheel speeds, sensors, from the moment they start). Each of them takes
``wait_for_recorder_topics`` (string[], default none: no wait), the recorder's topic
list, and publishes none of them until

1. the recorder reports on ``/recorder/matched`` (``ros.topics.RECORDER_MATCHED``,
   latched) that its subscription of every listed topic is matched, and
2. ``match_settle_s`` (0.5 s) more have passed: DDS matching is two-sided, the
   recorder sees only its readers' side, and a writer that has not matched the
   recorder's reader yet would publish past the bag (the plant's rule);

or ``wait_for_recorder_s`` (30 s) after the node started, whichever comes first
(then one warning names the topics not matched). Downstream nodes (broadcaster,
controllers) publish only what their sources' messages cause, so they need no gate.

:class:`GateState` is the decision (pure); :class:`RecorderGate` feeds it from the
node's subscription; :class:`GatedPublisher` drops (and does not count) what is
published while the gate is shut and counts the rest (thread-safe: the bridge
publishes from its REST threads), until :meth:`GatedPublisher.freeze` (shutdown),
after which nothing is published, so the counts written by :func:`write_published`
are exactly what went out. The supervisor compares them with the bag.
"""
from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

from . import topics


@dataclass
class GateState:
    """Open once every topic is matched for ``settle_s`` [s], or at ``deadline`` (monotonic s)."""

    wanted: tuple[str, ...]
    settle_s: float
    deadline: float
    matched: frozenset[str] = frozenset()
    complete_since: Optional[float] = None
    opened: bool = False
    missing_at_open: tuple[str, ...] = field(default_factory=tuple)

    def missing(self) -> list[str]:
        return [t for t in self.wanted if t not in self.matched]

    def update(self, now: float) -> bool:
        """True from the moment the gate opens (it never shuts again)."""
        if self.opened:
            return True
        missing = self.missing()
        if missing:
            self.complete_since = None
        elif self.complete_since is None:
            self.complete_since = now
        if (not missing and now - self.complete_since >= self.settle_s) or now >= self.deadline:
            self.opened, self.missing_at_open = True, tuple(missing)
        return self.opened


def declare(node: Any) -> Optional["RecorderGate"]:
    """Declare the gate's parameters on ``node``; the gate, or None when no topic is listed."""
    wanted = [t for t in node.declare_parameter("wait_for_recorder_topics", [""]).value if t]
    wait_s = float(node.declare_parameter("wait_for_recorder_s", 30.0).value)
    settle_s = float(node.declare_parameter("match_settle_s", 0.5).value)
    return RecorderGate(node, wanted, settle_s, wait_s) if wanted else None


class RecorderGate:
    """The gate of one node (module docstring)."""

    def __init__(self, node: Any, wanted: Sequence[str], settle_s: float, wait_s: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        self.node, self.clock = node, clock
        self._lock = threading.Lock()       # is_open is called from several threads (the bridge's REST loops)
        self.state = GateState(tuple(wanted), settle_s, clock() + wait_s)
        latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(String, topics.RECORDER_MATCHED, self._on_matched, latched)

    def _on_matched(self, msg: Any) -> None:
        self.state.matched = frozenset(json.loads(msg.data))

    def is_open(self) -> bool:
        if self.state.opened:
            return True
        with self._lock:
            was = self.state.opened
            now_open = self.state.update(self.clock())
        if now_open and not was:
            missing = self.state.missing_at_open
            log = self.node.get_logger()
            if missing:
                log.warning(f"the recorder has not matched {', '.join(missing)}: publishing anyway "
                            f"(those messages are not recorded)")
            else:
                log.info(f"the recorder records all {len(self.state.wanted)} topics: publishing")
        return now_open


class GatedPublisher:
    """A publisher that publishes only while ``gate()`` is true, and counts what it published."""

    def __init__(self, pub: Any, gate: Callable[[], bool], lock: threading.Lock, counts: dict[str, int]) -> None:
        self.pub, self.gate, self.lock, self.counts = pub, gate, lock, counts
        self.topic = pub.topic_name
        self.frozen = False

    def publish(self, msg: Any) -> bool:
        if not self.gate():
            return False
        with self.lock:
            if self.frozen:
                return False
            self.pub.publish(msg)
            self.counts[self.topic] = self.counts.get(self.topic, 0) + 1
        return True

    def freeze(self) -> None:
        """From now on nothing is published (shutdown): the counts are final."""
        with self.lock:
            self.frozen = True


def write_published(directory: str, node_fqn: str, published: dict[str, int],
                    extra: Optional[dict[str, Any]] = None) -> Path:
    """``DIR/<fqn with / as __>.json`` = {"node", "published": {topic: n}}: what the supervisor sums.

    ``extra``: more keys beside those (a node's refused or rejected messages, ``GraphNode.extra_stats``).
    """
    path = Path(directory) / (node_fqn.strip("/").replace("/", "__") + ".json")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({**(extra or {}), "node": node_fqn, "published": dict(published)}))
    return path


__all__ = ["GateState", "GatedPublisher", "RecorderGate", "declare", "write_published"]
