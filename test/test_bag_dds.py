"""Recorder and replay as real processes over DDS (unique ROS_DOMAIN_ID, localhost only).

No timing is asserted: processes wait for discovery/matching, counts and bytes are compared.
"""
import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from graph_util import REPO, import_ros_or_skip

import_ros_or_skip()

from uav_ugv_formation.bag import typestore as ts  # noqa: E402
from uav_ugv_formation.bag.reader import count_messages, open_bag  # noqa: E402
from uav_ugv_formation.bag.writer import BagWriter  # noqa: E402

PKG = REPO / "src" / "uav_ugv_formation"
N = 150
TOPICS = {"/ugv1/tracking": "uav_ugv_msgs/msg/TrackingState", "/ugv1/odom": "nav_msgs/msg/Odometry",
          "/formation/shape": "uav_ugv_msgs/msg/FormationShape"}

PUBLISHER = textwrap.dedent(r"""
    import sys, time, rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
    from uav_ugv_msgs.msg import TrackingState, FormationShape
    from nav_msgs.msg import Odometry
    n, linger = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("test_pub")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    pubs = {"/ugv1/tracking": node.create_publisher(TrackingState, "/ugv1/tracking", qos),
            "/ugv1/odom": node.create_publisher(Odometry, "/ugv1/odom", qos),
            "/formation/shape": node.create_publisher(FormationShape, "/formation/shape", qos)}
    end = time.monotonic() + 60
    while any(p.get_subscription_count() == 0 for p in pubs.values()) and time.monotonic() < end:
        time.sleep(0.05)
    time.sleep(0.3)
    for i in range(n):
        t = TrackingState(robot_name="ugv1", phase=1 + (i > n // 2), e_x=0.001 * i, e_y=-0.002 * i)
        t.header.stamp.sec, t.header.stamp.nanosec = i // 50, (i % 50) * 20_000_000
        pubs["/ugv1/tracking"].publish(t)
        o = Odometry(); o.pose.pose.position.x = float(i); pubs["/ugv1/odom"].publish(o)
        s = FormationShape(phase=1, n_h=1, a=[float(i)], b=[0.0], c=[0.0], d=[1.0])
        pubs["/formation/shape"].publish(s)
        time.sleep(0.002)
    from rclpy.duration import Duration
    for p in pubs.values():
        p.wait_for_all_acked(Duration(seconds=10))
    print("published", n, flush=True)
    time.sleep(linger)
""")

SUBSCRIBER = textwrap.dedent(r"""
    import sys, time, json, importlib, rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
    topics = json.loads(sys.argv[1]); out = sys.argv[2]; expect = int(sys.argv[3])
    rclpy.init()
    node = rclpy.create_node("test_sub")
    got = []
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    for t, typ in topics.items():
        pkg, ns, name = typ.split("/")
        cls = getattr(importlib.import_module(pkg + "." + ns), name)
        node.create_subscription(cls, t, lambda d, t=t: got.append((t, bytes(d).hex())), qos, raw=True)
    print("ready", flush=True)
    end = time.monotonic() + 90
    while rclpy.ok() and time.monotonic() < end and sum(1 for g in got if g[0] != "/clock") < expect:
        rclpy.spin_once(node, timeout_sec=0.1)
    t_idle = time.monotonic() + 0.5
    while time.monotonic() < t_idle:
        rclpy.spin_once(node, timeout_sec=0.05)
    json.dump(got, open(out, "w"))
""")


@pytest.fixture
def env():
    e = dict(os.environ)
    e["ROS_DOMAIN_ID"] = str(random.randint(100, 230))
    e["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    e["PYTHONPATH"] = str(PKG) + os.pathsep + e.get("PYTHONPATH", "")
    e["PYTHONUNBUFFERED"] = "1"
    return e


class Procs:
    def __init__(self):
        self.procs = []

    def start(self, args, env, **kw):
        p = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
        self.procs.append(p)
        return p

    def kill_all(self):
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=10)


@pytest.fixture
def procs():
    ps = Procs()
    yield ps
    ps.kill_all()


def _recorder(procs, env, out, *extra):
    spec = [f"{t}:{ty}" for t, ty in TOPICS.items()]
    return procs.start([sys.executable, "-m", "uav_ugv_formation.bag.recorder", "--out", str(out), "--topics", *spec,
                        "--ros-args", "-p", "flush_period_s:=0.2", *extra], env)


def _wait_file_or_exit(p, pred, timeout=60):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not pred():
        assert p.poll() is None, p.communicate()
        time.sleep(0.05)
    assert pred()


def test_recorder_sigterm_counts_published_equal_recorded(tmp_path, env, procs):
    out = tmp_path / "bag"
    rec = _recorder(procs, env, out)
    _wait_file_or_exit(rec, lambda: out.exists())
    pub = procs.start([sys.executable, "-c", PUBLISHER, str(N), "0.5"], env)
    assert pub.wait(timeout=120) == 0, pub.communicate()
    _wait_file_or_exit(rec, lambda: sum(count_messages(out).values()) == N * len(TOPICS))   # all taken and flushed
    rec.send_signal(signal.SIGTERM)
    _, err = rec.communicate(timeout=60)
    assert rec.returncode == 0, err
    assert (out / "metadata.yaml").is_file()
    summary = json.loads((out / "recording_summary.json").read_text())
    assert summary["complete"] and summary["closed"] and summary["error"] is None
    for t in TOPICS:
        assert summary["topics"][t] == {"type": TOPICS[t], "received": N, "written": N}
    bag = open_bag(out)
    assert not bag.truncated and not bag.metadata_reconstructed
    assert {t: bag.topics[t].count for t in TOPICS} == {t: N for t in TOPICS}
    xs = [bag.decode(m).pose.pose.position.x for m in bag.messages(["/ugv1/odom"])]
    assert xs == [float(i) for i in range(N)]
    q = bag.metadata["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"]
    assert q and q[0]["reliability"] == "reliable" and q[0]["history"] in ("keep_last", "unknown")  # rmw reports depth 0


def test_recorder_sigkill_leaves_readable_truncated_bag(tmp_path, env, procs):
    out = tmp_path / "bag"
    rec = _recorder(procs, env, out)
    _wait_file_or_exit(rec, lambda: out.exists())
    pub = procs.start([sys.executable, "-c", PUBLISHER, str(N), "0"], env)
    assert pub.wait(timeout=120) == 0, pub.communicate()
    # idle after the last message: the writer flushes it within flush_period_s, without another message
    _wait_file_or_exit(rec, lambda: sum(count_messages(out).values()) == N * len(TOPICS))
    rec.kill()
    rec.wait(timeout=10)
    assert not (out / "metadata.yaml").exists()
    bag = open_bag(out)
    assert bag.truncated and bag.metadata_reconstructed and not bag.clean
    assert {t: bag.topics[t].count for t in TOPICS} == {t: N for t in TOPICS}
    assert json.loads((out / "recording_summary.json").read_text())["closed"] is False
    from uav_ugv_formation.bag import report
    assert report.main([str(out), "--out", str(tmp_path / "rep"), "--no-plots"]) == 0


def test_replay_delivers_every_message_in_order_byte_identical(tmp_path, env, procs):
    bag_dir = tmp_path / "src_bag"
    w = BagWriter(bag_dir)
    expected = {t: [] for t in TOPICS}
    for t, ty in TOPICS.items():
        w.add_topic(t, ty)
    for i in range(60):
        vals = {"/ugv1/tracking": {"robot_name": "ugv1", "e_x": 0.1 * i, "phase": 1},
                "/ugv1/odom": {"child_frame_id": f"b{i}"},
                "/formation/shape": {"n_h": 1, "a": [float(i)], "robot_names": ["ugv1"], "delta": [0.5 * i]}}
        for t, ty in TOPICS.items():
            data = ts.serialize(ty, vals[t])
            expected[t].append(data.hex())
            w.write(t, 1_000_000_000 + i * 10_000_000, data)
    w.close()
    got_file = tmp_path / "got.json"
    listen = {**TOPICS, "/clock": "rosgraph_msgs/msg/Clock"}
    sub = procs.start([sys.executable, "-c", SUBSCRIBER, json.dumps(listen), str(got_file), str(60 * 3)], env)
    assert sub.stdout.readline().strip() == "ready"
    rp = procs.start([sys.executable, "-m", "uav_ugv_formation.bag.replay", str(bag_dir), "--rate", "2",
                      "--wait-subscribers", "30"], env)
    assert rp.wait(timeout=120) == 0, rp.communicate()
    assert sub.wait(timeout=120) == 0, sub.communicate()
    got = json.loads(got_file.read_text())
    for t in TOPICS:
        g = [h for tt, h in got if tt == t]
        bad = [(i, next(k for k in range(min(len(a), len(b))) if a[k] != b[k]) if a[:len(b)] != b else -1, len(a), len(b))
               for i, (a, b) in enumerate(zip(g, expected[t])) if a != b]
        assert not bad, (t, bad[:3])
        assert g == expected[t], (t, [expected[t].index(h) if h in expected[t] else -1 for h in g])
    clocks = [h for tt, h in got if tt == "/clock"]
    assert clocks, "no synthesized /clock"
    from rosbags.typesys import Stores, get_typestore
    st = get_typestore(Stores.ROS2_JAZZY)
    secs = [(c.clock.sec, c.clock.nanosec) for c in
            (st.deserialize_cdr(bytes.fromhex(h), "rosgraph_msgs/msg/Clock") for h in clocks)]
    assert secs == sorted(secs) and secs[0] >= (1, 0)


def test_replay_bad_input_exit2(tmp_path, env):
    run = lambda *a: subprocess.run([sys.executable, "-m", "uav_ugv_formation.bag.replay", *map(str, a)],  # noqa: E731
                                    env=env, capture_output=True, text=True, timeout=60)
    p = run(tmp_path / "missing")
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "does not exist" in p.stderr
    (tmp_path / "x.txt").write_text("no")
    p = run(tmp_path / "x.txt")
    assert p.returncode == 2 and "not an MCAP" in p.stderr
    from mcap.writer import Writer
    with open(tmp_path / "u.mcap", "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("foo_msgs/msg/Bar", "ros2msg", b"int32 x\n")
        w.add_message(w.register_channel("/foo", "cdr", sid), 1, b"\x00\x01\x00\x00\x01\x00\x00\x00", 1)
        w.finish()
    p = run(tmp_path / "u.mcap")
    assert p.returncode == 2 and "unknown message type foo_msgs/msg/Bar" in p.stderr, p.stderr
