"""A recorder SIGKILLed mid-run, as real processes over DDS: bounded loss, recovery, report and replay.

A publisher process sends /ugv1/odom, /ugv1/tracking and /ugv1/cmd_vel at a fixed
rate and logs the wall time of every tick; the recorder (default flush period) is
SIGKILLed once its bag holds 2 s of them. The bag is read with the mcap library's
stream reader (``count_messages``), rosbags' rosbag2 reader and, if on PATH, the
official MCAP CLI; never with the writer's own counters. The loss bound is a
message count derived from the publish rate; no duration is asserted.
"""
import json
import math
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from graph_util import REPO, import_ros_or_skip

import_ros_or_skip()

from uav_ugv_formation.bag import metadata as md  # noqa: E402
from uav_ugv_formation.bag.reader import count_messages, custom_data, open_bag  # noqa: E402

PKG = REPO / "src" / "uav_ugv_formation"
SCRIPTS = REPO / "scripts"
MCAP_CLI = os.environ.get("MCAP_CLI") or shutil.which("mcap")
RATE_HZ = 200                      # publisher ticks per second, 3 messages per tick
TOPICS = {"/ugv1/odom": "nav_msgs/msg/Odometry", "/ugv1/tracking": "uav_ugv_msgs/msg/TrackingState",
          "/ugv1/cmd_vel": "geometry_msgs/msg/TwistStamped"}
FLUSH_S = 0.1                      # the recorder's default flush_period_s
SLACK_S = 0.4                      # allowance for the recorder's queue and stalls of a loaded machine
LOSS_BOUND = math.ceil(len(TOPICS) * RATE_HZ * (FLUSH_S + SLACK_S))   # 300 messages

PUBLISHER = textwrap.dedent(r"""
    import json, signal, sys, time, rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
    from uav_ugv_msgs.msg import TrackingState
    from nav_msgs.msg import Odometry
    from geometry_msgs.msg import TwistStamped
    rate, log = float(sys.argv[1]), sys.argv[2]
    rclpy.init()
    node = rclpy.create_node("test_pub")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    po = node.create_publisher(Odometry, "/ugv1/odom", qos)
    pt = node.create_publisher(TrackingState, "/ugv1/tracking", qos)
    pc = node.create_publisher(TwistStamped, "/ugv1/cmd_vel", qos)
    stop = []
    signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
    signal.signal(signal.SIGINT, lambda *a: stop.append(1))
    end = time.monotonic() + 60
    while any(p.get_subscription_count() == 0 for p in (po, pt, pc)) and time.monotonic() < end:
        time.sleep(0.02)
    print("matched", flush=True)
    ticks, k, t0, end = [], 0, time.monotonic(), time.monotonic() + 120
    while not stop and time.monotonic() < end:
        ticks.append(time.time_ns())
        sec, nsec = k // 50, (k % 50) * 20_000_000
        o = Odometry(); o.header.stamp.sec, o.header.stamp.nanosec = sec, nsec; o.pose.pose.position.x = float(k)
        po.publish(o)
        t = TrackingState(robot_name="ugv1", phase=1 if k < 50 else 2, e_x=0.001 * (k % 100), e_y=-0.002, reentry_scale=1.0)
        t.header.stamp.sec, t.header.stamp.nanosec = sec, nsec
        pt.publish(t)
        c = TwistStamped(); c.header.stamp.sec, c.header.stamp.nanosec = sec, nsec; c.twist.linear.x = float(k)
        pc.publish(c)
        k += 1
        time.sleep(max(0.0, t0 + k / rate - time.monotonic()))
    json.dump(ticks, open(log, "w"))
""")

SUBSCRIBER = textwrap.dedent(r"""
    import sys, json, threading, importlib, time, rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
    topics, expect, out = json.loads(sys.argv[1]), json.loads(sys.argv[2]), sys.argv[3]
    rclpy.init()
    node = rclpy.create_node("test_sub")
    got = {t: 0 for t in topics}
    pubs_seen = {t: 0 for t in topics}
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    subs = {}
    for t, typ in topics.items():
        pkg, ns, name = typ.split("/")
        cls = getattr(importlib.import_module(pkg + "." + ns), name)
        subs[t] = node.create_subscription(cls, t, lambda m, t=t: got.__setitem__(t, got[t] + 1), qos)
    done = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.readline(), done.set()), daemon=True).start()
    print("ready", flush=True)
    end = time.monotonic() + 180
    while time.monotonic() < end and not (done.is_set() and all(got[t] >= n for t, n in expect.items())):
        rclpy.spin_once(node, timeout_sec=0.05)
        for t, s in subs.items():
            pubs_seen[t] = max(pubs_seen[t], s.get_publisher_count())
    for _ in range(10):
        rclpy.spin_once(node, timeout_sec=0.05)
    json.dump({"got": got, "publishers_seen": pubs_seen}, open(out, "w"))
""")


def _env():
    e = dict(os.environ)
    e["ROS_DOMAIN_ID"] = str(random.randint(100, 230))
    e["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    e.pop("ROS_LOCALHOST_ONLY", None)
    e["PYTHONPATH"] = str(PKG) + os.pathsep + e.get("PYTHONPATH", "")
    e["PYTHONUNBUFFERED"] = "1"
    return e


def _wait(pred, timeout, proc=None):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        if proc is not None and proc.poll() is not None:
            break
        time.sleep(0.05)
    return pred()


def _recorder(env, out, *extra, **kw):
    spec = [f"{t}:{ty}" for t, ty in TOPICS.items()]
    return subprocess.Popen([sys.executable, "-m", "uav_ugv_formation.bag.recorder", "--out", str(out), "--topics",
                             *spec, "--ros-args", "-p", "custom_data:=['case=2','scenario=survival']", *extra],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    """A bag whose recorder was SIGKILLed mid-stream, and what was published before the kill."""
    tmp = tmp_path_factory.mktemp("survival")
    env, bag, log = _env(), tmp / "bag", tmp / "ticks.json"
    procs = []
    try:
        rec = _recorder(env, bag)
        procs.append(rec)
        assert _wait(lambda: (bag / md.SUMMARY_FILE).exists(), 60, rec), rec.communicate()
        pub = subprocess.Popen([sys.executable, "-c", PUBLISHER, str(RATE_HZ), str(log)], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(pub)
        want = len(TOPICS) * RATE_HZ * 2                       # 2 s worth of messages in the file
        assert _wait(lambda: sum(count_messages(bag).values()) >= want, 120, rec), "the bag did not grow"
        t_kill = time.time_ns()
        rec.kill()
        rec.wait(timeout=30)
        pub.send_signal(signal.SIGINT)
        assert pub.wait(timeout=60) == 0, pub.communicate()
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait(timeout=10)
    ticks = json.loads(log.read_text())
    return {"bag": bag, "t_kill": t_kill, "ticks": ticks, "env": env, "tmp": tmp}


def _x(bag, topic):
    b = open_bag(bag)
    vals = []
    for m in b.messages([topic]):
        d = b.decode(m)
        vals.append(int(d.pose.pose.position.x if topic.endswith("odom") else d.twist.linear.x))
    return vals


def test_sigkill_loses_at_most_a_bounded_tail(killed):
    bag, ticks = killed["bag"], killed["ticks"]
    counts = count_messages(bag)
    assert set(counts) == set(TOPICS)
    odom = _x(bag, "/ugv1/odom")
    first = odom[0]
    assert odom == list(range(first, first + len(odom)))            # a gapless prefix of what was published
    assert _x(bag, "/ugv1/cmd_vel") == list(range(first, first + counts["/ugv1/cmd_vel"]))
    ticks_before = sum(1 for t in ticks if t < killed["t_kill"]) - first
    published_before = len(TOPICS) * ticks_before
    lost = published_before - sum(counts.values())
    print(f"published before the kill {published_before}, in the bag {sum(counts.values())}, lost {lost} "
          f"(bound {LOSS_BOUND} = {len(TOPICS) * RATE_HZ} msg/s x {FLUSH_S + SLACK_S} s)")
    assert 0 <= lost <= LOSS_BOUND
    assert all(abs(n - counts["/ugv1/odom"]) <= 1 for n in counts.values())
    summary = json.loads((bag / md.SUMMARY_FILE).read_text())
    assert summary["closed"] is False and summary["complete"] is False and summary["flush_period_s"] == FLUSH_S
    b = open_bag(bag)
    assert b.truncated and b.metadata_reconstructed and not b.clean
    assert custom_data(b)["case"] == "2" and custom_data(b)["scenario"] == "survival"   # from the open-time record


def test_report_and_replay_warn_on_the_cut_bag_and_use_what_it_holds(killed, tmp_path):
    bag, env = killed["bag"], killed["env"]
    n = count_messages(bag)
    p = subprocess.run([str(SCRIPTS / "report.sh"), str(bag), "--out", str(tmp_path / "rep"), "--no-plots"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    warn = [ln for ln in p.stderr.splitlines() if "warning" in ln]
    assert len(warn) == 1 and "not closed cleanly" in warn[0] and "no MCAP footer" in warn[0], p.stderr
    rep = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert rep["case"] == 2 and rep["bag"]["messages"] == sum(n.values())
    first = _x(bag, "/ugv1/odom")[0]           # tracking k = first, first+1, ...; phase 2 (Task 2) from k = 50
    assert rep["table2"]["ugv1"]["samples"] == sum(1 for k in range(first, first + n["/ugv1/tracking"]) if k >= 50)
    got = _replay(bag, tmp_path / "sub.json", env, {"/ugv1/odom": n["/ugv1/odom"],
                                                     "/replay/ugv1/cmd_vel": n["/ugv1/cmd_vel"]})
    assert got["got"]["/ugv1/odom"] == n["/ugv1/odom"] and got["got"]["/replay/ugv1/cmd_vel"] == n["/ugv1/cmd_vel"]
    assert got["got"]["/ugv1/cmd_vel"] == 0 and got["publishers_seen"]["/ugv1/cmd_vel"] == 0
    warn = [ln for ln in got["stderr"].splitlines() if "warning" in ln]
    assert len(warn) == 1 and "not closed cleanly" in warn[0], got["stderr"]
    assert "--allow-commands" in got["stderr"] and "/ugv1/cmd_vel" in got["stderr"]


def test_replay_publishes_command_topics_only_with_allow_commands(killed, tmp_path):
    n = count_messages(killed["bag"])
    got = _replay(killed["bag"], tmp_path / "sub.json", killed["env"], {"/ugv1/cmd_vel": n["/ugv1/cmd_vel"]},
                  "--allow-commands", "--topics", "/ugv1/cmd_vel")
    assert got["got"]["/ugv1/cmd_vel"] == n["/ugv1/cmd_vel"] and got["got"]["/replay/ugv1/cmd_vel"] == 0
    assert got["got"]["/ugv1/odom"] == 0


def _replay(bag, out, env, expect, *args):
    listen = {"/ugv1/odom": TOPICS["/ugv1/odom"], "/ugv1/cmd_vel": TOPICS["/ugv1/cmd_vel"],
              "/replay/ugv1/cmd_vel": TOPICS["/ugv1/cmd_vel"]}
    sub = subprocess.Popen([sys.executable, "-c", SUBSCRIBER, json.dumps(listen), json.dumps(expect), str(out)],
                           env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert sub.stdout.readline().strip() == "ready"
        rp = subprocess.run([str(SCRIPTS / "replay.sh"), str(bag), "--rate", "4", "--no-clock",
                             "--wait-subscribers", "30", *args], capture_output=True, text=True, env=env, timeout=300)
        assert rp.returncode == 0, rp.stderr
        sub.stdin.write("done\n")
        sub.stdin.flush()
        assert sub.wait(timeout=240) == 0, sub.communicate()
    finally:
        if sub.poll() is None:
            sub.kill()
            sub.wait(timeout=10)
    return {**json.loads(out.read_text()), "stderr": rp.stderr}


def test_reindex_repairs_the_cut_bag(killed, tmp_path):
    bag = tmp_path / "bag"
    shutil.copytree(killed["bag"], bag)
    n = count_messages(bag)
    p = subprocess.run([str(SCRIPTS / "reindex.sh"), str(bag)], capture_output=True, text=True,
                       env=killed["env"], timeout=300)
    assert p.returncode == 0 and f"wrote metadata.yaml ({sum(n.values())} messages on 3 topics)" in p.stdout, p.stderr
    b = open_bag(bag)
    assert not b.truncated and not b.metadata_reconstructed and count_messages(bag) == n
    from rosbags.rosbag2 import Reader
    with Reader(bag) as rb:
        assert {c.topic: c.msgcount for c in rb.connections} == n
    if MCAP_CLI is None:
        pytest.skip("repaired bag checked with rosbags; the official MCAP CLI (mcap) is not on PATH for mcap doctor")
    ok = subprocess.run([MCAP_CLI, "doctor", str(bag / "bag_0.mcap")], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stdout + ok.stderr


def test_recorder_exits_5_naming_the_failed_write(tmp_path):
    """A write that fails (file size limit: EFBIG, as on a full disk) stops the recording with status 5."""
    env, bag, log = _env(), tmp_path / "bag", tmp_path / "ticks.json"

    def limit():          # SIGXFSZ ignored (kept across exec): writes past 256 KiB fail with EFBIG instead
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (256 * 1024, 256 * 1024))

    rec = _recorder(env, bag, "-p", "flush_messages:=50", preexec_fn=limit)   # chunks of <= 50 messages (~40 KB)
    pub = subprocess.Popen([sys.executable, "-c", PUBLISHER, str(RATE_HZ), str(log)], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _, err = rec.communicate(timeout=180)
    finally:
        for p in (rec, pub):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                p.wait(timeout=60)
    assert rec.returncode == 5, err
    lines = [ln for ln in err.splitlines() if ln.startswith("recorder: writing")]
    assert len(lines) == 1 and "File too large" in lines[0], err
    s = json.loads((bag / md.SUMMARY_FILE).read_text())
    assert s["closed"] is False and s["complete"] is False and "File too large" in s["error"]
    assert sum(count_messages(bag).values()) >= 50      # the chunks written before the failure are readable
