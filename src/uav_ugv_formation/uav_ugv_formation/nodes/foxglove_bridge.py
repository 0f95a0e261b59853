"""Node ``foxglove_bridge``: the graph's topics on the Foxglove WebSocket protocol, for a live view.

The Foxglove app (desktop or browser, no ROS install) opens
``ws://HOST:PORT`` (default ``ws://127.0.0.1:8765``, subprotocol
``foxglove.sdk.v1``) during a run and sees the topics a bag of the run holds,
with the same schemas (``ros2msg`` text exactly as the recorder writes it,
:func:`bag.typestore.message_definition`) and the same CDR bytes, so
``config/foxglove/formation.json`` works on it as on a recorded bag.

Server: the ``foxglove-sdk`` package (``foxglove.start_server``, one
``foxglove.Channel`` per topic, message encoding ``cdr``). Subscriptions are
raw (no deserialisation here), best effort for the per-step topics (a live
view must never slow the lockstep graph: a best-effort reader is never waited
for) and reliable transient-local for the latched ones (``/tf_static``,
``/formation/phase``), created when a topic has a publisher. A message is
handed to the server only when a client is subscribed to its channel
(``Channel.has_sinks``); log time is the node clock (sim time under
``use_sim_time``, as the recorder stamps a bag).

Parameters: ``scenario`` (robot names for the topic list), ``host``
(127.0.0.1), ``port`` (8765; 0 = any free port, logged), ``topics`` (default:
``ros.topics.graph_topics`` of the scenario's robots). A port already in use
is a bad input: one line naming ``port``, exit 2.
"""
from __future__ import annotations

import importlib
from typing import Any, Optional

from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bag import typestore as ts
from ..core.errors import ScenarioError
from ..ros import topics
from ..ros.node_base import GraphNode, run

LATCHED = {topics.TF_STATIC, topics.FORMATION_PHASE}
LIVE_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST, depth=10,
                      durability=DurabilityPolicy.VOLATILE)
LATCHED_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _msg_class(msgtype: str) -> Any:
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


class FoxgloveBridge(GraphNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("foxglove_bridge", **kwargs)
        import foxglove

        self.declare_parameter("host", "127.0.0.1")
        self.declare_parameter("port", 8765)
        self.declare_parameter("topics", [""])
        host = str(self.get_parameter("host").value)
        port = int(self.get_parameter("port").value)
        wanted = [t for t in self.get_parameter("topics").value if t]
        graph = topics.graph_topics(list(self.sc.robot_names))
        self.wanted = {t: graph.get(t, "") for t in wanted} if wanted else graph
        self.foxglove = foxglove
        try:
            self.server = foxglove.start_server(name=f"uav_ugv_formation {self.sc.name}", host=host, port=port)
        except RuntimeError as exc:           # address in use, bad host
            raise ScenarioError("port", f"cannot serve ws://{host}:{port}: {exc}") from exc
        self.port = int(self.server.port)
        self.channels: dict[str, Any] = {}
        self.forwarded = 0
        self.create_timer(0.1, self.discover, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"Foxglove WebSocket server on ws://{host}:{self.port} "
                               f"({len(self.wanted)} topics)")

    def discover(self) -> None:
        names = dict(self.get_topic_names_and_types())
        for topic, typ in self.wanted.items():
            if topic in self.channels or topic not in names:
                continue
            found = names[topic][0]
            if typ and typ != found:
                self.get_logger().warning(f"{topic}: expected {typ}, graph has {found}; serving {found}")
            self.open_channel(topic, found)

    def open_channel(self, topic: str, msgtype: str) -> None:
        try:
            cls = _msg_class(msgtype)
            schema = ts.message_definition(msgtype)
        except (ImportError, AttributeError, ValueError, ts.UnknownTypeError):
            self.get_logger().error(f"{topic}: unknown message type {msgtype}, not served")
            self.channels[topic] = None
            return
        fx = self.foxglove
        channel = fx.Channel(topic, message_encoding="cdr",
                             schema=fx.Schema(name=msgtype, encoding="ros2msg", data=schema.encode()))
        self.channels[topic] = channel
        clock = self.get_clock()

        def forward(data: bytes, channel: Any = channel) -> None:
            if channel.has_sinks():
                channel.log(bytes(data), log_time=clock.now().nanoseconds)
                self.forwarded += 1

        self.create_subscription(cls, topic, forward, LATCHED_QOS if topic in LATCHED else LIVE_QOS, raw=True)

    def on_shutdown(self) -> None:
        super().on_shutdown()
        for channel in self.channels.values():
            if channel is not None:
                channel.close()
        self.server.stop()
        self.get_logger().info(f"forwarded {self.forwarded} messages")


def main(argv: Optional[list] = None) -> int:
    return run(FoxgloveBridge, argv)


if __name__ == "__main__":
    raise SystemExit(main())
