"""``replay BAG [--rate R] [--loop] [--topics T ...] [--start-offset S] [--clock/--no-clock] [--allow-commands]``.

Publishes a bag's serialized messages (``publish(bytes)``, so every message
goes out byte for byte as stored) on their topics, in recording order, at
their original log-time spacing divided by ``--rate``. ``/clock``: if the bag
has a ``/clock`` topic it is republished as recorded (whatever ``--topics``
says); otherwise, unless ``--no-clock``, a ``rosgraph_msgs/Clock`` with the
bag time is synthesized at ``--clock-hz`` in bag time (ticks due before a
message go out before it, a last tick carries the bag's end time). Publisher QoS: the recorded offer when all
recorded publishers agree on reliability/durability (rosbag2's
``adapt_offer_to_recorded_offers``), depth max(recorded, 1000); else
reliable/volatile.

Command topics (every robot's ``cmd_vel``, ``wheel_torques`` and ``estop``,
``ros.topics.is_command_topic``) never reach the robots' own topics by default:
they are published under ``--commands-prefix`` (``/replay``: ``/ugv1/cmd_vel`` goes
out on ``/replay/ugv1/cmd_vel``, where plots can see it and no robot listens), with
one line saying so; ``--allow-commands`` publishes them on the recorded topics
(that drives any live robot or bridge listening). Messages go out byte for byte:
header stamps are the recorded ones, not re-stamped (a graph's stamps are its sim
time, k*dt from 0, so a bridge that rejects stale stamps against the wall clock
rejects them even with ``--allow-commands``).

A bag that was not closed cleanly (no MCAP footer, no metadata.yaml, or its
recording_summary.json says so) gets one warning line and is replayed up to its cut.

``--wait-subscribers SECONDS`` waits (up to that long) until every publisher
has a subscriber before the first message (useful for tests and lockstep
consumers); ``--delay`` sleeps before starting. Exit 2 with one line on a
missing/non-bag path or a message type this ROS install cannot publish.
"""
from __future__ import annotations

import argparse
import importlib
import sys
import time
from typing import Any, Optional

from ..core.stamps import split_ns
from ..ros import topics as graph
from .reader import Bag, BagError, BagMessage, open_bag

COMMANDS_PREFIX = "/replay"


def _msg_class(msgtype: str) -> Any:
    try:
        pkg, ns, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{pkg}.{ns}"), name)
    except (ValueError, ImportError, AttributeError):
        return None


def _qos(profiles: list) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    rel = {p.get("reliability") for p in profiles if isinstance(p, dict)}
    dur = {p.get("durability") for p in profiles if isinstance(p, dict)}
    depth = max([1000] + [int(p.get("depth", 0)) for p in profiles if isinstance(p, dict)])
    reliability = ReliabilityPolicy.BEST_EFFORT if rel == {"best_effort"} else ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.TRANSIENT_LOCAL if dur == {"transient_local"} else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability, durability=durability)


def parse_args(argv: Optional[list[str]]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="replay", description="Publish a bag's messages with their original timing "
                                 "(robot command topics under /replay unless --allow-commands).")
    ap.add_argument("bag")
    ap.add_argument("--rate", type=float, default=1.0, help="time scale factor (2 = twice as fast)")
    ap.add_argument("--loop", action="store_true", help="start over at the end")
    ap.add_argument("--topics", nargs="+", help="only these topics")
    ap.add_argument("--start-offset", type=float, default=0.0, help="skip the first S seconds of the bag")
    ap.add_argument("--clock", dest="clock", action="store_true", default=True, help="publish /clock (default)")
    ap.add_argument("--no-clock", dest="clock", action="store_false", help="no synthesized /clock")
    ap.add_argument("--clock-hz", type=float, default=100.0, help="synthesized /clock rate (bag time)")
    ap.add_argument("--wait-subscribers", type=float, default=0.0, metavar="S",
                    help="wait up to S s until every publisher is matched")
    ap.add_argument("--delay", type=float, default=0.0, help="sleep S s before playing")
    ap.add_argument("--allow-commands", action="store_true",
                    help="publish robot command topics (cmd_vel, wheel_torques, estop) on their recorded names: "
                         "this DRIVES any live robot listening (default: under --commands-prefix)")
    ap.add_argument("--commands-prefix", default=COMMANDS_PREFIX, metavar="PREFIX",
                    help=f"where command topics go without --allow-commands (default {COMMANDS_PREFIX})")
    a = ap.parse_args(argv)
    if a.rate <= 0:
        ap.error("--rate must be > 0")
    if not a.commands_prefix.startswith("/") or a.commands_prefix.rstrip("/") == "":
        ap.error("--commands-prefix must be an absolute namespace other than /, e.g. /replay")
    a.commands_prefix = a.commands_prefix.rstrip("/")
    return a


def out_topic(topic: str, allow_commands: bool, prefix: str = COMMANDS_PREFIX) -> str:
    """The topic a recorded ``topic`` is published on (command topics under ``prefix`` unless allowed)."""
    return topic if allow_commands or not graph.is_command_topic(topic) else prefix + topic


def plan(bag: Bag, topics: Optional[list[str]]) -> tuple[list[str], bool]:
    """(topics to publish, whether the bag's own /clock is among them); BagError if unknown."""
    names = list(bag.topics)
    if topics:
        missing = [t for t in topics if t not in bag.topics]
        if missing:
            raise BagError("missing_topics", f"{bag.path}: no topic(s) {', '.join(missing)} in the bag")
        names = [t for t in names if t in topics or t == graph.CLOCK]
    for t in names:
        if _msg_class(bag.topics[t].msgtype) is None:
            raise BagError("unknown_type", f"{bag.path}: unknown message type {bag.topics[t].msgtype} on {t} "
                                           "(not importable in this ROS environment)")
    return names, graph.CLOCK in names


def main(argv: Optional[list[str]] = None) -> int:
    """Entry point ``replay``."""
    import rclpy
    from rclpy.utilities import remove_ros_args

    full = list(sys.argv if argv is None else ["replay", *argv])
    a = parse_args(remove_ros_args(full)[1:])
    try:
        bag = open_bag(a.bag)
        names, has_clock = plan(bag, a.topics)
    except BagError as e:
        print(f"replay: {e}", file=sys.stderr)
        return 2
    if bag.warning:
        print(f"replay: warning: {bag.warning}", file=sys.stderr, flush=True)
    moved = [t for t in names if out_topic(t, a.allow_commands, a.commands_prefix) != t]
    if moved:
        print(f"replay: {len(moved)} robot command topic(s) go out under {a.commands_prefix}, not to the robots "
              f"({', '.join(moved)}); --allow-commands publishes them as recorded", file=sys.stderr, flush=True)
    rclpy.init(args=full)
    node = rclpy.create_node("replay")
    try:
        pubs = {t: node.create_publisher(_msg_class(bag.topics[t].msgtype), out_topic(t, a.allow_commands,
                                         a.commands_prefix), _qos(bag.topics[t].offered_qos_profiles))
                for t in names}
        clock_pub = None
        if a.clock and not has_clock:
            from rosgraph_msgs.msg import Clock
            clock_pub = node.create_publisher(Clock, graph.CLOCK, 10)
        _wait(node, list(pubs.values()) + ([clock_pub] if clock_pub else []), a.wait_subscribers)
        if a.delay > 0:
            time.sleep(a.delay)
        sent = 0
        while True:
            sent += _play_once(bag, pubs, clock_pub, a)
            if not a.loop or not rclpy.ok():
                break
        # let reliable writers deliver before the process (and its DDS participant) goes away
        for p in pubs.values():
            if hasattr(p, "wait_for_all_acked"):
                from rclpy.duration import Duration
                p.wait_for_all_acked(Duration(seconds=5.0))
        print(f"replay: published {sent} message(s) from {bag.path}", file=sys.stderr)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


def _wait(node: Any, pubs: list, timeout: float) -> None:
    end = time.monotonic() + timeout
    while timeout > 0 and time.monotonic() < end and any(p.get_subscription_count() == 0 for p in pubs):
        time.sleep(0.02)
    if timeout > 0:
        time.sleep(0.5)  # the subscriber side matches a little after the publisher side sees it


def _play_once(bag: Bag, pubs: dict[str, Any], clock_pub: Any, a: argparse.Namespace) -> int:
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    t0 = bag.start_ns + int(a.start_offset * 1e9)
    wall0 = time.monotonic()
    tick = int(1e9 / a.clock_hz) if a.clock_hz > 0 else 0
    next_tick = t0
    sent = 0

    def wait_until(bag_ns: int) -> None:
        target = wall0 + (bag_ns - t0) * 1e-9 / a.rate
        dt = target - time.monotonic()
        if dt > 0:
            time.sleep(dt)

    def clock(bag_ns: int) -> None:
        sec, nanosec = split_ns(bag_ns)
        clock_pub.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))

    m: BagMessage
    for m in bag.messages(pubs):
        if m.log_time < t0:
            continue
        if clock_pub is not None and tick:
            while next_tick <= m.log_time:
                wait_until(next_tick)
                clock(next_tick)
                next_tick += tick
        wait_until(m.log_time)
        pubs[m.topic].publish(m.data)
        sent += 1
    if clock_pub is not None and bag.end_ns >= t0:
        clock(bag.end_ns)
    return sent


if __name__ == "__main__":
    sys.exit(main())
