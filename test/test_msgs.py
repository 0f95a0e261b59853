"""uav_ugv_msgs: CDR round trips of every message and a two-process pub/sub.

Needs the built workspace (``scripts/test.sh`` sets it up).  Without it the
tests skip, unless UAV_UGV_REQUIRE_ROS=1 (set by scripts/test.sh), when a
missing ROS / uav_ugv_msgs is a failure.
"""
import array
import importlib
import json
import math
import os
import random
import subprocess
import sys
import textwrap

import pytest

if os.environ.get("UAV_UGV_REQUIRE_ROS") == "1":
    import rclpy  # noqa: F401
    from rclpy.serialization import deserialize_message, serialize_message
    from uav_ugv_msgs import msg as uav_msg
else:
    pytest.importorskip("rclpy")
    uav_msg = pytest.importorskip("uav_ugv_msgs.msg")
    from rclpy.serialization import deserialize_message, serialize_message

MESSAGES = ["IpfTerm", "FormationShape", "LeaderState", "TrackingState", "WheelTorques"]

_INT_RANGES = {
    "int8": (-128, 127), "uint8": (1, 255), "int16": (-32768, 32767), "uint16": (1, 65535),
    "int32": (-2**31, 2**31 - 1), "uint32": (1, 2**32 - 1),
    "int64": (-2**63, 2**63 - 1), "uint64": (1, 2**64 - 1),
}


def _msg_class(type_name):
    pkg, name = type_name.split("/")
    return getattr(importlib.import_module(pkg + ".msg"), name)


def _value(type_name, rng, n_seq):
    """A random non-default value for a field of ROS IDL type ``type_name``."""
    if type_name.startswith("sequence<"):
        inner = type_name[len("sequence<"):-1].split(",")[0].strip()
        return [_value(inner, rng, n_seq) for _ in range(n_seq)]
    if type_name in ("double", "float"):
        # float32 fields would need rounding; every float here is float64 anyway
        return rng.uniform(-1e3, 1e3) or 0.5
    if type_name in _INT_RANGES:
        lo, hi = _INT_RANGES[type_name]
        return rng.randint(max(lo, 1) if lo >= 0 else lo, hi) or 1
    if type_name == "boolean":
        return True
    if type_name == "string":
        return "s%06d_δ" % rng.randint(0, 999999)
    if "/" in type_name:
        return _filled(_msg_class(type_name), rng)
    raise AssertionError("test helper does not know field type %r" % type_name)


def _filled(cls, rng):
    """An instance of ``cls`` with every field (recursively) set to a non-default value."""
    m = cls()
    for field, type_name in m.get_fields_and_field_types().items():
        val = _value(type_name, rng, n_seq=rng.randint(2, 5))
        if field == "nanosec":
            val = rng.randint(1, 999_999_999)
        if type_name.startswith("sequence<") and isinstance(getattr(m, field), array.array):
            val = array.array(getattr(m, field).typecode, val)
        setattr(m, field, val)
    return m


def _assert_equal(a, b, path):
    assert type(a) is type(b), path
    for field in a.get_fields_and_field_types():
        va, vb = getattr(a, field), getattr(b, field)
        p = path + "." + field
        if hasattr(va, "get_fields_and_field_types"):
            _assert_equal(va, vb, p)
        elif isinstance(va, (list, array.array)):
            assert len(va) == len(vb), p
            for k, (xa, xb) in enumerate(zip(va, vb)):
                if hasattr(xa, "get_fields_and_field_types"):
                    _assert_equal(xa, xb, "%s[%d]" % (p, k))
                else:
                    assert xa == xb, "%s[%d]" % (p, k)
        else:
            assert va == vb, p
    assert a == b, path


def _assert_not_default(m, path):
    default = type(m)()
    for field in m.get_fields_and_field_types():
        v, d = getattr(m, field), getattr(default, field)
        p = path + "." + field
        if hasattr(v, "get_fields_and_field_types"):
            _assert_not_default(v, p)
        else:
            assert v != d, "%s still has its default value %r" % (p, d)


@pytest.mark.parametrize("name", MESSAGES)
def test_round_trip_every_field(name):
    rng = random.Random(name)
    cls = getattr(uav_msg, name)
    m = _filled(cls, rng)
    _assert_not_default(m, name)
    data = serialize_message(m)
    assert isinstance(data, bytes) and len(data) > 0
    back = deserialize_message(data, cls)
    _assert_equal(m, back, name)
    assert serialize_message(back) == data


def test_phase_constants():
    for cls in (uav_msg.FormationShape, uav_msg.TrackingState):
        assert (cls.PHASE_DEPLOYMENT, cls.PHASE_TVF, cls.PHASE_DONE) == (1, 2, 3)


def test_formation_shape_explicit_values():
    from geometry_msgs.msg import Pose2D  # noqa: F401  (dependency is importable)

    n_h = 3
    m = uav_msg.FormationShape()
    m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = 12, 500_000_000, "world"
    m.phase = uav_msg.FormationShape.PHASE_TVF
    m.task_time, m.n_h, m.a0, m.c0, m.psi = 4.25, n_h, 1.5, -2.0, math.pi / 6
    for k, field in enumerate(["a", "b", "c", "d", "a_dot", "b_dot", "c_dot", "d_dot",
                               "a_ddot", "b_ddot", "c_ddot", "d_ddot"]):
        setattr(m, field, [0.1 * (k + 1) * (h + 1) for h in range(n_h)])
    m.ipf_degree = 4
    m.ipf_terms = [uav_msg.IpfTerm(i=i, j=j, a_ij=0.01 * (i + 2 * j) - 1.0)
                   for i in range(5) for j in range(5 - i)]
    m.ipf_max_curve_distance = 0.003
    m.robot_names = ["ugv1", "ugv2", "ugv3"]
    m.delta = [0.0, 2 * math.pi / 3, 4 * math.pi / 3]
    back = deserialize_message(serialize_message(m), uav_msg.FormationShape)
    _assert_equal(m, back, "FormationShape")
    assert len(back.ipf_terms) == 15 and back.ipf_terms[3].j == 3
    assert list(back.delta) == list(m.delta) and list(back.robot_names) == ["ugv1", "ugv2", "ugv3"]


_PUB = textwrap.dedent("""
    import json, sys, time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from uav_ugv_msgs.msg import LeaderState
    rclpy.init()
    node = rclpy.create_node("test_leader_pub")
    pub = node.create_publisher(LeaderState, "test_leader_state",
                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    m = LeaderState()
    m.header.frame_id = "world"
    m.pose.position.x, m.pose.position.y, m.pose.position.z = 1.25, -2.5, 3.0
    m.euler.z = 0.75
    m.twist.linear.x = 0.5
    m.u_z, m.u_psi = 19.62, -0.01
    m.reference_position.z = 3.0
    m.reference_yaw = 0.75
    deadline = time.monotonic() + 40.0
    seq = 0
    while rclpy.ok() and time.monotonic() < deadline:
        seq += 1
        m.header.stamp.sec = seq
        pub.publish(m)
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.shutdown()
""")

_SUB = textwrap.dedent("""
    import json, sys, time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from uav_ugv_msgs.msg import LeaderState
    rclpy.init()
    node = rclpy.create_node("test_leader_sub")
    got = []
    node.create_subscription(LeaderState, "test_leader_state", got.append,
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    deadline = time.monotonic() + float(sys.argv[1])
    while not got and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    if got:
        m = got[0]
        print(json.dumps({"frame_id": m.header.frame_id, "seq": m.header.stamp.sec,
                          "pos": [m.pose.position.x, m.pose.position.y, m.pose.position.z],
                          "yaw": m.euler.z, "vx": m.twist.linear.x, "u_z": m.u_z,
                          "u_psi": m.u_psi, "ref_z": m.reference_position.z,
                          "ref_yaw": m.reference_yaw}), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    sys.exit(0 if got else 3)
""")


def test_leader_state_pub_sub_two_processes(tmp_path):
    timeout = 30.0
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(random.SystemRandom().randint(100, 200))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # keep DDS traffic on this machine
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    env["PYTHONUNBUFFERED"] = "1"
    (tmp_path / "pub.py").write_text(_PUB)
    (tmp_path / "sub.py").write_text(_SUB)
    procs = []
    try:
        sub = subprocess.Popen([sys.executable, str(tmp_path / "sub.py"), str(timeout)], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(sub)
        pub_err = open(tmp_path / "pub.err", "w")
        pub = subprocess.Popen([sys.executable, str(tmp_path / "pub.py")], env=env,
                               stdout=subprocess.DEVNULL, stderr=pub_err)
        pub_err.close()
        procs.append(pub)
        try:
            out, err = sub.communicate(timeout=timeout + 15.0)
        except subprocess.TimeoutExpired:
            pytest.fail("subscriber process did not finish")
        assert sub.returncode == 0, "no LeaderState received (rc=%s)\nsub: %s\npub: %s" % (
            sub.returncode, err, (tmp_path / "pub.err").read_text())
        got = json.loads(out.strip().splitlines()[-1])
        assert got["frame_id"] == "world" and got["seq"] >= 1
        assert got["pos"] == [1.25, -2.5, 3.0]
        assert (got["yaw"], got["vx"], got["u_z"], got["u_psi"]) == (0.75, 0.5, 19.62, -0.01)
        assert (got["ref_z"], got["ref_yaw"]) == (3.0, 0.75)
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
