"""The supervisor's own ROS node: it listens, looks at the graph, and commands zero.

* Every watched topic (:class:`supervisor.watch.Watched`) is subscribed raw,
  best effort, depth 5 (no acknowledgements: a publisher never waits for the
  supervisor, and its lag never blocks the graph); only the header stamp is
  read, at bytes 4..11 of the CDR buffer (every watched type starts with a
  ``builtin_interfaces/Time``: ``std_msgs/Header.stamp``, ``Clock.clock``).
* ``/formation/phase`` (latched) gives the phase and the end of the run.
* ``/<r>/estop``: std_msgs/Bool, reliable, transient local, depth 1
  (``ros.qos.ESTOP_QOS``), one publisher per robot, created at start so the
  plant and the bridges are matched long before they are needed; ``estop()``
  publishes true on each and waits for the acknowledgements. The plant and
  ``robotino_bridge`` latch zero on it. Only then are the robots' ``odom``
  topics subscribed (raw, best effort), to see each robot at zero velocity:
  the plant's ``/clock`` already tells its progress, and ~700-byte odometry
  messages of every robot at every step would cost the supervisor most of its CPU.
"""
from __future__ import annotations

import importlib
import struct
import time
from typing import Callable, Optional

import rclpy
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from nav_msgs.msg import Odometry
from std_msgs.msg import Bool, UInt8

from ..core.stamps import join_ns
from ..ros import topics
from ..ros.executor import LeanExecutor
from ..ros.qos import ESTOP_QOS, PHASE_QOS
from .dupes import fqn
from .watch import Watched

WATCH_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST, depth=5)


def _msg_class(type_name: str):
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def stamp_of(data: bytes) -> int:
    """Header stamp [ns] of a raw CDR message whose first field is a builtin_interfaces/Time."""
    endian = "<" if data[1] & 1 else ">"      # encapsulation: CDR_LE = 0x0001, CDR_BE = 0x0000
    sec, nsec = struct.unpack_from(endian + "iI", data, 4)
    return join_ns(sec, nsec)


class SupervisorNode:
    """rclpy context, node and executor of the supervisor (spun from its main loop)."""

    def __init__(self, robots: list[str], watched: list[Watched], on_message: Callable[[str, int, float], None],
                 types: dict[str, str], name: str = "supervisor") -> None:
        self.ctx = rclpy.Context()
        rclpy.init(args=[], context=self.ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.ctx, start_parameter_services=False)
        self.executor = LeanExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.robots = list(robots)
        self.phase: Optional[int] = None
        self.last_odom: dict[str, bytes] = {}
        self.estop_sent_wall: Optional[float] = None
        self.zero_seen: set[str] = set()
        for w in watched:
            cls = _msg_class(types[w.topic])
            self.node.create_subscription(cls, w.topic, self._raw_callback(w.topic, on_message), WATCH_QOS, raw=True)
        self.node.create_subscription(UInt8, topics.FORMATION_PHASE, self._on_phase, PHASE_QOS)
        self.estop_pubs = [self.node.create_publisher(Bool, topics.robot_topic(r, topics.ESTOP), ESTOP_QOS)
                           for r in self.robots]
        self._odom_topics = {topics.robot_topic(r, topics.ODOM): r for r in self.robots}
        self._on_message = on_message

    def _raw_callback(self, topic: str, on_message: Callable[[str, int, float], None]) -> Callable[[bytes], None]:
        return lambda data: self._on_raw(topic, data, on_message)     # one argument: rclpy passes no message info

    def _on_raw(self, topic: str, data: bytes, on_message: Callable[[str, int, float], None]) -> None:
        on_message(topic, stamp_of(data), time.monotonic())

    def _odom_callback(self, robot: str) -> Callable[[bytes], None]:
        return lambda data: self._on_odom(robot, data)

    def _on_odom(self, robot: str, data: bytes) -> None:
        if robot not in self.zero_seen:
            tw = deserialize_message(bytes(data), Odometry).twist.twist
            if tw.linear.x == 0.0 and tw.angular.z == 0.0:
                self.zero_seen.add(robot)

    def _on_phase(self, msg: UInt8) -> None:
        self.phase = int(msg.data)

    def spin_once(self, timeout_s: float) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    # ------------------------------------------------------------------ graph
    def graph(self, single_writer: list[str]) -> tuple[list[tuple[str, str]], dict[str, list[str]]]:
        """(node names and namespaces, publishing nodes per topic of ``single_writer``), ourselves excluded."""
        me = (self.node.get_name(), self.node.get_namespace())
        nodes = [nn for nn in self.node.get_node_names_and_namespaces() if nn != me]
        pubs = {t: [fqn(i.node_name, i.node_namespace) for i in self.node.get_publishers_info_by_topic(t)]
                for t in single_writer}
        return nodes, pubs

    def any_writer(self, topic_names: tuple[str, ...]) -> bool:
        """Whether any of ``topic_names`` has a publisher in the graph (a robot host: the ground station's)."""
        return any(self.node.count_publishers(t) > 0 for t in topic_names)

    # ------------------------------------------------------------------ estop
    def estop(self, ack_timeout_s: float) -> int:
        """Publish true on every robot's estop; wait for the acknowledgements. Returns the subscribers reached."""
        self.estop_sent_wall = time.monotonic()
        for pub in self.estop_pubs:
            pub.publish(Bool(data=True))
        for topic, robot in self._odom_topics.items():
            self.node.create_subscription(Odometry, topic, self._odom_callback(robot), WATCH_QOS, raw=True)
        reached = 0
        for pub in self.estop_pubs:
            pub.wait_for_all_acked(Duration(seconds=ack_timeout_s))
            reached += pub.get_subscription_count()
        return reached

    def close(self) -> None:
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        if self.ctx.ok():
            rclpy.shutdown(context=self.ctx)


__all__ = ["SupervisorNode", "WATCH_QOS", "stamp_of"]
