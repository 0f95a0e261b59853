"""ros/executor.py LeanExecutor: what the nodes rely on, over real rclpy entities and Fast DDS.

Subscriptions (plain and with message info) get every message in order, timers
fire and a cancelled one does not, coroutine callbacks run, the nodes'
parameter services answer a client in another context (what ``ros2 param``
does), and entities created inside a callback are served from the next wait.
"""
from __future__ import annotations

import os
import threading
import time

import pytest

if os.environ.get("UAV_UGV_REQUIRE_ROS") == "1":
    import rclpy
else:
    rclpy = pytest.importorskip("rclpy")

from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import Int32  # noqa: E402

from uav_ugv_formation.ros.executor import LeanExecutor  # noqa: E402

QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture()
def ctx(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", "173")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    c = Context()
    rclpy.init(context=c)
    yield c
    c.try_shutdown()


def spin_until(ex: LeanExecutor, cond, timeout: float = 10.0) -> None:
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    assert cond(), "condition not reached"


def test_messages_in_order_timers_and_coroutines(ctx):
    a = rclpy.create_node("lean_a", context=ctx)
    b = rclpy.create_node("lean_b", context=ctx)
    got: list[int] = []
    infos: list[int] = []
    b.create_subscription(Int32, "/lean/n", lambda m: got.append(m.data), QOS)
    b.create_subscription(Int32, "/lean/n", lambda m, info: infos.append(info["publication_sequence_number"]), QOS)
    pub = a.create_publisher(Int32, "/lean/n", QOS)
    ticks = {"n": 0, "cancelled": 0, "coro": 0}

    def tick():
        ticks["n"] += 1

    async def coro_tick():
        ticks["coro"] += 1

    a.create_timer(0.01, tick)
    a.create_timer(0.01, coro_tick)
    dead = a.create_timer(0.01, lambda: ticks.__setitem__("cancelled", ticks["cancelled"] + 1))
    dead.cancel()
    ex = LeanExecutor(context=ctx)
    ex.add_node(a)
    ex.add_node(b)
    spin_until(ex, lambda: pub.get_subscription_count() == 2)
    for i in range(40):
        pub.publish(Int32(data=i))
    spin_until(ex, lambda: len(got) == 40 and len(infos) == 40 and ticks["n"] >= 5 and ticks["coro"] >= 5)
    assert got == list(range(40))                       # every message, in order, none twice
    assert infos == sorted(infos) and len(set(infos)) == 40
    assert ticks["cancelled"] == 0
    a.destroy_node()
    b.destroy_node()


def test_entities_made_in_a_callback_are_served(ctx):
    node = rclpy.create_node("lean_dyn", context=ctx)
    pub = node.create_publisher(Int32, "/lean/dyn", QOS)
    got: list[int] = []

    def first_tick():
        node.destroy_timer(t0)
        node.create_subscription(Int32, "/lean/dyn", lambda m: got.append(m.data), QOS)

    t0 = node.create_timer(0.01, first_tick)
    ex = LeanExecutor(context=ctx)
    ex.add_node(node)
    spin_until(ex, lambda: pub.get_subscription_count() == 1)
    pub.publish(Int32(data=7))
    spin_until(ex, lambda: got == [7])
    assert t0 not in node.timers
    node.destroy_node()


def test_parameter_services_answer_another_process_style_client(ctx):
    from rcl_interfaces.srv import GetParameters
    server = rclpy.create_node("lean_params", context=ctx)
    server.declare_parameter("answer", 42)
    ex = LeanExecutor(context=ctx)
    ex.add_node(server)
    stop = threading.Event()
    th = threading.Thread(target=lambda: [ex.spin_once(0.05) for _ in iter(lambda: stop.is_set(), True)])
    th.start()
    other = Context()
    rclpy.init(context=other)
    try:
        client_node = rclpy.create_node("lean_param_client", context=other)
        cli = client_node.create_client(GetParameters, "/lean_params/get_parameters")
        assert cli.wait_for_service(timeout_sec=10.0)
        fut = cli.call_async(GetParameters.Request(names=["answer"]))
        cex = SingleThreadedExecutor(context=other)
        cex.add_node(client_node)
        cex.spin_until_future_complete(fut, timeout_sec=10.0)
        assert fut.done() and fut.result().values[0].integer_value == 42
        client_node.destroy_node()
    finally:
        other.try_shutdown()
        stop.set()
        th.join(timeout=5)
        server.destroy_node()


def test_intra_process_bus_same_objects_in_order_without_recursion(ctx):
    from std_msgs.msg import String
    from uav_ugv_formation.ros.intra import IntraProcessBus
    bus = IntraProcessBus()
    node = rclpy.create_node("lean_intra", namespace="/r1", context=ctx)
    bus.add_publisher("/r1/ping", Int32)
    got: list = []
    chain = {"n": 0}

    def on_ping(m):
        got.append(m)
        if chain["n"] < 20000:          # a loop through the bus, deeper than Python's recursion limit
            chain["n"] += 1
            bus.publish("/r1/ping", Int32(data=m.data + 1))

    assert bus.defer(node, Int32, "ping", on_ping, QOS, {})              # relative name, resolved in /r1
    assert bus.defer(node, String, "/elsewhere", lambda m: None, QOS, {})
    assert not bus.defer(node, Int32, "ping", lambda m, info: None, QOS, {})   # message-info callback: DDS
    assert bus.resolve() == {"intra": 1, "dds": 1}
    assert [s.topic_name for s in node.subscriptions] == ["/elsewhere"]
    first = Int32(data=0)
    bus.publish("/r1/ping", first)
    assert got == []                                     # never inside publish()
    ex = LeanExecutor(context=ctx, intra=bus)
    ex.add_node(node)
    while bus.queue:
        ex.spin_once(timeout_sec=1.0)
    assert got[0] is first                               # the same object, not a copy
    assert [m.data for m in got] == list(range(20001))
    bus.publish("/r1/ping", Int32(data=-1))
    bus.remove_node(node)                                # the node left the executor: nothing more for it
    assert not bus.queue and not bus.has_local_subscribers("/r1/ping")
    bad = IntraProcessBus()
    bad.add_publisher("/t", Int32)
    bad.defer(node, String, "/t", lambda m: None, QOS, {})
    with pytest.raises(ValueError, match="/t"):
        bad.resolve()
    with pytest.raises(ValueError, match="topic /t: published as Int32 and as String"):
        bad.add_publisher("/t", String)
    node.destroy_node()


def test_qos_events_are_served(ctx):
    """QoS event handlers (polled every events_period_s): an incompatible-QoS event reaches its callback."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.qos import DurabilityPolicy
    node = rclpy.create_node("lean_events", context=ctx)
    events: list = []
    node.create_subscription(Int32, "/lean/qos", lambda m: None,
                             QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL),
                             event_callbacks=SubscriptionEventCallbacks(incompatible_qos=events.append))
    node.create_publisher(Int32, "/lean/qos", QoSProfile(depth=1, durability=DurabilityPolicy.VOLATILE))
    ex = LeanExecutor(context=ctx, events_period_s=0.1)
    ex.add_node(node)
    spin_until(ex, lambda: len(events) > 0)
    assert events[0].total_count >= 1
    node.destroy_node()



def test_coroutine_awaiting_a_future_is_refused_not_spun_on(ctx):
    from rclpy.task import Future
    node = rclpy.create_node("lean_await", context=ctx)
    never = Future()

    async def waits():
        await never

    node.create_timer(0.01, waits)
    ex = LeanExecutor(context=ctx)
    ex.add_node(node)
    with pytest.raises(RuntimeError, match="awaits a future"):
        for _ in range(100):
            ex.spin_once(timeout_sec=0.05)
    node.destroy_node()


def test_written_against_the_pinned_rclpy_and_its_private_api_is_there():
    """ros/executor.py uses private rclpy API (its module docstring lists it): it was checked against
    ``RCLPY_VERSION`` (rclpy's package.xml). On an rclpy upgrade this fails: re-check that list (and run
    this file and ``bench/perf.py --parts rtf``), then move ``RCLPY_VERSION`` and the README's version."""
    import xml.etree.ElementTree as ET
    from pathlib import Path

    from ament_index_python.packages import get_package_share_directory
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.subscription import Subscription

    from uav_ugv_formation.ros.executor import RCLPY_VERSION
    installed = ET.parse(Path(get_package_share_directory("rclpy")) / "package.xml").getroot().findtext("version")
    assert installed == RCLPY_VERSION, f"rclpy {installed}, LeanExecutor checked against {RCLPY_VERSION}"
    ws = _rclpy.WaitSet
    for name in ("clear_entities", "add_subscription", "add_timer", "add_service", "add_client",
                 "add_guard_condition", "wait", "get_ready_entities"):
        assert hasattr(ws, name), name
    probe = Subscription.__new__(Subscription)      # the callback setter decides _callback_type
    probe.callback = lambda msg: None
    assert probe._callback_type is Subscription.CallbackType.MessageOnly
    probe.callback = lambda msg, info: None
    assert probe._callback_type is Subscription.CallbackType.WithMessageInfo
    README = Path(__file__).resolve().parents[1] / "README.md"
    assert f"rclpy {RCLPY_VERSION}" in README.read_text(), "the README names the rclpy version LeanExecutor is pinned to"


def test_an_executor_subclass_waking_on_the_base_guard_and_spinning_futures(ctx):
    """Public surface: nodes belong to it (node.executor), wake() ends a blocking wait at once (the base class's
    guard is in its wait set), spin_until_future_complete is the base class's over spin_once."""
    from rclpy.executors import Executor
    from rclpy.task import Future
    node = rclpy.create_node("lean_pub", context=ctx)
    ex = LeanExecutor(context=ctx)
    assert isinstance(ex, Executor)
    ex.add_node(node)
    assert node.executor is ex and ex.get_nodes() == [node]
    returned = threading.Event()

    def block():
        ex.spin_once(timeout_sec=None)          # no entity is ready: only wake() can end this wait
        returned.set()
    t = threading.Thread(target=block, daemon=True)
    t.start()
    ex.wake()
    assert returned.wait(30.0), "wake() did not end a blocking spin_once"
    t.join(30.0)
    done = Future()
    node.create_timer(0.01, lambda: done.set_result(7) if not done.done() else None)
    ex.spin_until_future_complete(done, timeout_sec=30.0)
    assert done.result() == 7
    ex.remove_node(node)
    assert ex.get_nodes() == []
    node.destroy_node()
    ex.shutdown()
