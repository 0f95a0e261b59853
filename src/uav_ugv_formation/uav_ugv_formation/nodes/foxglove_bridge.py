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

Latched topics for late clients: DDS delivers a transient-local sample once,
when the bridge's reader matches the writer, which is usually before any
client has subscribed; forwarded only to subscribed clients, it would be lost
to every client that comes later (as ROS' own latching would not be). So the
bridge holds the latest state of each latched topic and re-sends it to the
channel when a client subscribes (``ServerListener.on_subscribe``; the
re-send happens on the node's 0.1 s timer, not on the server's thread):
``/tf_static`` as tf2's static buffer holds it, the newest transform of each
child frame over all its publishers, merged into one ``TFMessage``;
``/formation/phase`` as its last sample. A client already subscribed gets
that state again, which for latched data changes nothing.

Parameters: ``scenario`` (robot names for the topic list), ``host``
(127.0.0.1), ``port`` (8765; 0 = any free port, logged), ``topics`` (default:
``ros.topics.graph_topics`` of the scenario's robots). A port already in use
is a bad input: one line naming ``port``, exit 2.
"""
from __future__ import annotations

import importlib
import queue
from typing import Any, Optional

from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from ..bag import typestore as ts
from ..core.errors import ScenarioError
from ..ros import topics
from ..ros.node_base import GraphNode, run

TF_STATIC = topics.TF_STATIC
RESEND_TICKS = 50               # 0.1 s ticks a subscribed latched topic waits for the client's sink
LATCHED = {TF_STATIC, topics.FORMATION_PHASE}
LIVE_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST, depth=10,
                      durability=DurabilityPolicy.VOLATILE)
# depth 100, as tf2_ros' StaticListenerQoS: the topics are unkeyed, so a reader's history is shared by all the
# writers; at depth 1, two /tf_static writers matched at once would leave one latched sample, the other's lost
LATCHED_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _msg_class(msgtype: str) -> Any:
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


class LatchedState:
    """The latest state of the latched topics, for clients that subscribe after DDS delivered it.

    ``/tf_static``: the newest transform per child frame (tf2's static buffer), re-serialised as one
    ``TFMessage``; any other latched topic: its last serialised sample."""

    def __init__(self) -> None:
        self.frames: dict[str, Any] = {}
        self.samples: dict[str, bytes] = {}

    def hold(self, topic: str, data: bytes) -> bool:
        """Take a sample of ``topic``; True when the held state gained something (a new static frame, a
        latched topic's first sample)."""
        if topic != TF_STATIC:
            first = topic not in self.samples
            self.samples[topic] = bytes(data)
            return first
        from tf2_msgs.msg import TFMessage

        msg = deserialize_message(bytes(data), TFMessage)
        new = any(t.child_frame_id not in self.frames for t in msg.transforms)
        self.frames.update({t.child_frame_id: t for t in msg.transforms})
        if self.frames:
            self.samples[topic] = serialize_message(TFMessage(transforms=list(self.frames.values())))
        return new

    def get(self, topic: str) -> Optional[bytes]:
        return self.samples.get(topic)


def _listener(pending: "queue.SimpleQueue[tuple[str, int]]") -> Any:
    """A ``foxglove.websocket.ServerListener`` (the protocol's no-op defaults for every other event) that queues
    the topic a client subscribed to, with no tick waited yet; it runs on the server's thread."""
    from foxglove.websocket import ServerListener

    class Subscribed(ServerListener):
        def on_subscribe(self, client: Any, channel: Any) -> None:
            pending.put((str(channel.topic), 0))

    return Subscribed()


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
        self.latched = LatchedState()
        self.subscribed: "queue.SimpleQueue[tuple[str, int]]" = queue.SimpleQueue()    # (topic, ticks waited)
        try:
            self.server = foxglove.start_server(name=f"uav_ugv_formation {self.sc.name}", host=host, port=port,
                                                server_listener=_listener(self.subscribed))
        except RuntimeError as exc:           # address in use, bad host
            raise ScenarioError("port", f"cannot serve ws://{host}:{port}: {exc}") from exc
        self.port = int(self.server.port)
        self.channels: dict[str, Any] = {}
        self.forwarded = 0
        self.resent = 0
        self.create_timer(0.1, self.tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"Foxglove WebSocket server on ws://{host}:{self.port} "
                               f"({len(self.wanted)} topics)")

    def tick(self) -> None:
        self.resend_latched()
        self.discover()

    def resend_latched(self) -> None:
        """The held state of each latched topic a client subscribed to since the last tick, to its channel.

        The SDK calls ``on_subscribe`` before it adds the client's sink to the channel (foxglove-sdk PR #533):
        a topic whose channel has no sink yet waits for a later tick (up to ``RESEND_TICKS``)."""
        waiting: list[tuple[str, int]] = []
        while True:
            try:
                topic, tries = self.subscribed.get_nowait()
            except queue.Empty:
                break
            data, channel = self.latched.get(topic), self.channels.get(topic)
            if data is None or channel is None:
                continue            # nothing held yet: the sample, when it comes, is forwarded live
            if not channel.has_sinks():
                if tries < RESEND_TICKS:
                    waiting.append((topic, tries + 1))
                continue
            channel.log(data, log_time=self.get_clock().now().nanoseconds)
            self.resent += 1
        for item in waiting:
            self.subscribed.put(item)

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
        latched = topic in LATCHED

        def forward(data: bytes, channel: Any = channel) -> None:
            if latched and self.latched.hold(topic, data):
                held = (f"{len(self.latched.frames)} static frames" if topic == TF_STATIC else "its sample")
                self.get_logger().info(f"{topic}: holding {held} for clients that subscribe later")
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
        self.get_logger().info(f"forwarded {self.forwarded} messages, re-sent {self.resent} latched states")


def main(argv: Optional[list] = None) -> int:
    return run(FoxgloveBridge, argv)


if __name__ == "__main__":
    raise SystemExit(main())
