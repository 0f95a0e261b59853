"""Small rclpy processes for bench/perf.py: a latency probe and the ping-pong / ring floor.

    python bench/probe.py latency --robot ugv1 --out FILE [--dt 0.02]
    python bench/probe.py echo --in TOPIC --out TOPIC
    python bench/probe.py ping --out-topic TOPIC --in-topic TOPIC --count 2000 --json FILE [--warmup 200]

``latency``: subscribes ``/<robot>/odom`` and ``/<robot>/wheel_torques`` and records,
keyed by header stamp (in this graph the torques of step k carry the stamp of the
odometry of step k), the receive time (time.monotonic_ns) and the DDS source
timestamp (the publisher's write time, system clock, from the message info) of
each; on SIGINT/SIGTERM it writes {"odom": [[stamp_ns, recv_ns], ...], "torques":
[...], "odom_src": [[stamp_ns, source_ns], ...], "torques_src": [...]} to FILE.
Source timestamps give the graph's latency independent of when this probe
happens to wake up.

``echo``: re-publishes every Odometry of one topic on another. ``ping``: publishes
an Odometry (pose.position.x = sequence number), waits until it comes back through
the echo processes, and repeats, back to back; writes the round-trip times (ns).
All use the graph's control QoS (reliable, keep-last 10, volatile) and spin the
nodes' executor (ros/executor.py LeanExecutor, after gc.freeze(), as
ros/node_base.py does).
"""
from __future__ import annotations

import argparse
import gc
import json
import signal
import sys
import time

import rclpy
from nav_msgs.msg import Odometry
from uav_ugv_formation.core.stamps import stamp_ns
from uav_ugv_formation.ros.executor import LeanExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10,
                 durability=DurabilityPolicy.VOLATILE)   # = ros/qos.py CONTROL_QOS


def spin_until_signal(node, stop: dict) -> None:
    executor = LeanExecutor()
    executor.add_node(node)
    gc.collect()
    gc.freeze()
    while rclpy.ok() and not stop["sig"]:
        executor.spin_once(timeout_sec=0.05)
    executor.remove_node(node)


def install_signals() -> dict:
    stop = {"sig": False}

    def on_signal(_s, _f):
        stop["sig"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return stop


def latency(args) -> None:
    from uav_ugv_msgs.msg import WheelTorques
    stop = install_signals()
    node = rclpy.create_node("perf_latency_probe")
    odom: list[tuple[int, int]] = []
    torques: list[tuple[int, int]] = []
    odom_src: list[tuple[int, int]] = []
    torques_src: list[tuple[int, int]] = []

    def recorder(recv: list, src: list):
        def on_msg(m, info):
            k = stamp_ns(m.header.stamp)
            recv.append((k, time.monotonic_ns()))
            src.append((k, int(info["source_timestamp"])))
        return on_msg

    node.create_subscription(Odometry, f"/{args.robot}/odom", recorder(odom, odom_src), QOS)
    node.create_subscription(WheelTorques, f"/{args.robot}/wheel_torques", recorder(torques, torques_src), QOS)
    print("ready", flush=True)
    spin_until_signal(node, stop)
    with open(args.out, "w") as f:
        json.dump({"robot": args.robot, "odom": odom, "torques": torques, "odom_src": odom_src,
                   "torques_src": torques_src}, f)
    node.destroy_node()


def echo(args) -> None:
    stop = install_signals()
    node = rclpy.create_node("perf_echo")
    pub = node.create_publisher(Odometry, args.out_topic, QOS)
    node.create_subscription(Odometry, args.in_topic, pub.publish, QOS)
    print("ready", flush=True)
    spin_until_signal(node, stop)
    node.destroy_node()


def ping(args) -> None:
    stop = install_signals()
    node = rclpy.create_node("perf_ping")
    pub = node.create_publisher(Odometry, args.out_topic, QOS)
    got = {"seq": -1}
    node.create_subscription(Odometry, args.in_topic, lambda m: got.__setitem__("seq", int(m.pose.pose.position.x)),
                             QOS)
    executor = LeanExecutor()
    executor.add_node(node)
    gc.collect()
    gc.freeze()
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and not stop["sig"] and (
            pub.get_subscription_count() == 0 or node.count_publishers(args.in_topic) == 0):
        executor.spin_once(timeout_sec=0.05)
    time.sleep(0.5)                    # let the rest of the ring match too
    rtts: list[int] = []
    lost = 0
    msg = Odometry()
    msg.header.frame_id = "odom"
    msg.child_frame_id = "base_link"
    for seq in range(args.warmup + args.count):
        if stop["sig"]:
            break
        msg.pose.pose.position.x = float(seq)
        msg.header.stamp.nanosec = seq % 1_000_000_000
        t0 = time.monotonic_ns()
        pub.publish(msg)
        timeout = t0 + 1_000_000_000
        while got["seq"] != seq and time.monotonic_ns() < timeout:
            executor.spin_once(timeout_sec=0.05)
        t1 = time.monotonic_ns()
        if got["seq"] != seq:
            lost += 1
            continue
        if seq >= args.warmup:
            rtts.append(t1 - t0)
    with open(args.json, "w") as f:
        json.dump({"rtt_ns": rtts, "lost": lost}, f)
    executor.remove_node(node)
    node.destroy_node()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="role", required=True)
    a = sub.add_parser("latency")
    a.add_argument("--robot", default="ugv1")
    a.add_argument("--out", required=True)
    e = sub.add_parser("echo")
    e.add_argument("--in", dest="in_topic", required=True)
    e.add_argument("--out", dest="out_topic", required=True)
    p = sub.add_parser("ping")
    p.add_argument("--out-topic", required=True)
    p.add_argument("--in-topic", required=True)
    p.add_argument("--count", type=int, default=2000)
    p.add_argument("--warmup", type=int, default=200)
    p.add_argument("--json", required=True)
    args = ap.parse_args()
    rclpy.init(args=sys.argv[:1], signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    try:
        {"latency": latency, "echo": echo, "ping": ping}[args.role](args)
    finally:
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    main()
