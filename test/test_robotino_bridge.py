"""robotino_bridge: eq. (53) through the node, saturation, acceleration limit, watchdog,
e-stop, zero on SIGINT/SIGTERM, and the REST backend against a local Robotino emulator.

Real numbers, real processes: the node runs as a subprocess on its own ROS_DOMAIN_ID
(localhost discovery); this test process publishes ``cmd_vel`` and reads the topics
over DDS, and serves the Robotino REST endpoints from ``robotino_emulator``.  Timing is
never asserted tightly: only loose lower bounds on rates and "not before" bounds on
delays, which a stalled machine can only make easier to meet.
"""
from __future__ import annotations

import json
import math
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from robotino_emulator import RobotinoEmulator
from uav_ugv_formation.core.robotino import RobotinoGeometry, wheel_speeds_to_body
from uav_ugv_formation.ros.robotino_rest import (
    Backoff, RestError, RobotinoRestClient, RobotinoRestDriver, omnidrive_body, parse_bumper,
    parse_odometry)

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src" / "uav_ugv_formation"
GEOM = RobotinoGeometry()
RPM_PER_RAD_S = 16.0 * 60.0 / (2.0 * math.pi)   # gear 16

if os.environ.get("UAV_UGV_REQUIRE_ROS") == "1":
    import rclpy
else:
    rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Twist, TwistStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Bool  # noqa: E402

from uav_ugv_formation.nodes.robotino_bridge import CommandShaper, Limits  # noqa: E402


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------
def _domain() -> int:
    return random.SystemRandom().randint(100, 230)


class BridgeProcess:
    """The node as a subprocess (in-tree sources), killed for sure at the end."""

    def __init__(self, tmp_path: Path, domain: int, ns: str, params: dict | None = None,
                 params_file: Path | None = None) -> None:
        env = dict(os.environ)
        env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                   PYTHONUNBUFFERED="1",
                   PYTHONPATH=os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")]))
        cmd = [sys.executable, "-m", "uav_ugv_formation.nodes.robotino_bridge",
               "--ros-args", "-r", f"__ns:=/{ns}"]
        if params_file is not None:
            cmd += ["--params-file", str(params_file)]
        for k, v in (params or {}).items():
            cmd += ["-p", f"{k}:={v}"]
        self.log_path = tmp_path / f"bridge_{ns}.log"
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._log, stderr=subprocess.STDOUT)

    def log(self) -> str:
        self._log.flush()
        return self.log_path.read_text()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def signal(self, sig: int) -> None:
        self.proc.send_signal(sig)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()


class Probe:
    """The test's own ROS node: publishes cmd_vel/estop, records what the bridge publishes."""

    def __init__(self, domain: int, ns: str, stamped: bool = True) -> None:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("bridge_probe", context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.stamped = stamped
        self.pub_cmd = self.node.create_publisher(TwistStamped if stamped else Twist, f"/{ns}/cmd_vel", 10)
        self.pub_estop = self.node.create_publisher(Bool, f"/{ns}/estop", 10)
        self.wheels: list[tuple[float, JointState]] = []
        self.rpm: list[tuple[float, JointState]] = []
        self.odom: list[tuple[float, Odometry]] = []
        self.diag: list[tuple[float, DiagnosticArray]] = []
        for topic, typ, store in ((f"/{ns}/wheel_speeds", JointState, self.wheels),
                                  (f"/{ns}/motor_speeds_rpm", JointState, self.rpm),
                                  (f"/{ns}/odom", Odometry, self.odom),
                                  ("/diagnostics", DiagnosticArray, self.diag)):
            self.node.create_subscription(typ, topic, lambda m, s=store: s.append((time.monotonic(), m)), 50)
        self.cmd: tuple[float, float] | None = None
        self.cmd_period = 0.05
        self._next_pub = 0.0
        self.last_pub_time = -math.inf
        self.first_pub_time: dict[tuple[float, float], float] = {}

    def publish_cmd(self, v: float, w: float) -> None:
        if self.stamped:
            m = TwistStamped()
            m.header.stamp = self.node.get_clock().now().to_msg()
            m.twist.linear.x, m.twist.angular.z = float(v), float(w)
        else:
            m = Twist()
            m.linear.x, m.angular.z = float(v), float(w)
        self.pub_cmd.publish(m)
        self.last_pub_time = time.monotonic()
        self.first_pub_time.setdefault((v, w), self.last_pub_time)

    def estop(self, on: bool) -> None:
        self.pub_estop.publish(Bool(data=on))

    def spin(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def spin_until(self, pred, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while True:
            now = time.monotonic()
            if self.cmd is not None and now >= self._next_pub:
                self.publish_cmd(*self.cmd)
                self._next_pub = now + self.cmd_period
            if pred():
                return True
            if now > end:
                return False
            self.executor.spin_once(timeout_sec=0.005)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def _vel(js: JointState) -> np.ndarray:
    return np.array(js.velocity, dtype=float)


def _last_wheels_close(probe: Probe, expected, tol: float = 1e-9):
    return lambda: bool(probe.wheels) and np.allclose(_vel(probe.wheels[-1][1]), expected, atol=tol, rtol=0)


def _nonzero(js: JointState) -> bool:
    return bool(np.any(np.abs(_vel(js)) > 1e-9))


@pytest.fixture
def ros_env(tmp_path):
    """(start_bridge, probe_factory); everything started is stopped at the end."""
    domain = _domain()
    procs: list[BridgeProcess] = []
    probes: list[Probe] = []

    def start(ns: str, **kw) -> BridgeProcess:
        p = BridgeProcess(tmp_path, domain, ns, **kw)
        procs.append(p)
        return p

    def probe(ns: str, stamped: bool = True) -> Probe:
        pr = Probe(domain, ns, stamped)
        probes.append(pr)
        return pr

    yield start, probe
    for p in procs:
        p.close()
    for pr in probes:
        pr.close()


@pytest.fixture
def emulator():
    emus: list[RobotinoEmulator] = []

    def make(**kw) -> RobotinoEmulator:
        e = RobotinoEmulator(**kw).start()
        emus.append(e)
        return e

    yield make
    for e in emus:
        e.stop()


def _wait_discovery(probe: Probe, bridge: BridgeProcess, timeout: float = 20.0) -> None:
    ok = probe.spin_until(lambda: len(probe.wheels) > 0 or not bridge.alive(), timeout)
    assert ok and bridge.alive(), "bridge did not come up:\n" + bridge.log()


NO_ACCEL = {"max_linear_accel": 0.0, "max_angular_accel": 0.0}


# ---------------------------------------------------------------------------------------------
# pure parts: REST payloads, backoff, the command shaper
# ---------------------------------------------------------------------------------------------
def test_parse_odometry_forms():
    r = parse_odometry([1.0, -2.0, 0.5, 0.1, 0.0, 0.2, 17])
    assert (r.x, r.y, r.phi, r.vx, r.vy, r.omega, r.seq) == (1.0, -2.0, 0.5, 0.1, 0.0, 0.2, 17)
    r = parse_odometry({"x": 1, "y": 2, "rot": 3, "vx": 4, "vy": 5, "omega": 6, "seq": 7})
    assert (r.x, r.phi, r.omega, r.seq) == (1.0, 3.0, 6.0, 7)
    assert parse_odometry([0, 0, 0, 0, 0, 0]).seq is None
    for bad in ([1, 2, 3], "x", {"x": 1}, [1, 2, float("nan"), 0, 0, 0, 1], [True, 0, 0, 0, 0, 0, 1]):
        with pytest.raises(ValueError):
            parse_odometry(bad)


def test_parse_bumper_forms():
    assert parse_bumper({"value": True}) is True and parse_bumper({"value": False}) is False
    assert parse_bumper(True) is True and parse_bumper(False) is False
    for bad in ({}, "yes", 3, None):
        with pytest.raises(ValueError):
            parse_bumper(bad)


def test_omnidrive_body_is_json_triple():
    assert json.loads(omnidrive_body(0.3, 0.0, -0.5)) == [0.3, 0.0, -0.5]
    with pytest.raises(ValueError):
        omnidrive_body(float("inf"), 0, 0)


def test_backoff_doubles_and_caps():
    b = Backoff(0.05, 0.4)
    assert [b.failure() for _ in range(6)] == [0.05, 0.1, 0.2, 0.4, 0.4, 0.4]
    b.success()
    assert b.failure() == 0.05


LIMITS = Limits(max_motor_rpm=3000.0, gear_ratio=16.0, max_linear_speed=0.5, max_angular_speed=3.0,
                max_linear_accel=0.0, max_angular_accel=0.0)


def test_shaper_saturation_keeps_curvature():
    s = CommandShaper(GEOM, LIMITS, 0.2)
    s.command(2.0, 2.0, 0.0)
    v, w = s.update(0.0)
    assert (v, w) == pytest.approx((0.5, 0.5), abs=1e-12)      # linear limit, w/v = 1 kept
    s.command(0.5, 3.0, 0.01)
    v, w = s.update(0.01)
    rpm = np.abs(RPM_PER_RAD_S * (GEOM.inverse_kinematics_matrix() @ [v, 0, w]) / GEOM.wheel_radius)
    assert rpm.max() == pytest.approx(3000.0, rel=1e-12)        # motor limit binds (3166 rpm unsaturated)
    assert w / v == pytest.approx(6.0, rel=1e-12)


def test_shaper_accel_limit_moves_on_a_segment():
    lim = Limits(3000.0, 16.0, 0.5, 3.0, max_linear_accel=1.0, max_angular_accel=4.0)
    s = CommandShaper(GEOM, lim, 10.0)
    out = []
    for k in range(40):
        t = 0.05 * k
        s.command(0.3, -0.6, t)
        out.append(s.update(t))
    out = np.array(out)
    steps = np.diff(out, axis=0)
    assert np.all(np.abs(steps[:, 0]) <= 1.0 * 0.05 + 1e-12)
    assert np.all(np.abs(steps[:, 1]) <= 4.0 * 0.05 + 1e-12)
    moving = out[np.abs(out[:, 0]) > 0]
    np.testing.assert_allclose(moving[:, 1] / moving[:, 0], -2.0, rtol=1e-12)   # curvature kept from rest
    assert out[-1] == pytest.approx((0.3, -0.6))
    assert int(np.argmax(out[:, 0] >= 0.3 - 1e-12)) == 6     # 0.3 m/s at 1 m/s^2: 0.3 s = 6 ticks


def test_shaper_watchdog_estop_bumper():
    s = CommandShaper(GEOM, LIMITS, 0.2)
    assert s.update(0.0) == (0.0, 0.0) and s.reason == "idle"
    s.command(0.2, 0.1, 1.0)
    assert s.update(1.1) == pytest.approx((0.2, 0.1))
    assert s.update(1.21) == (0.0, 0.0) and s.reason == "watchdog" and s.watchdog_trips == 1
    s.command(0.2, 0.1, 2.0)
    s.set_estop(True)
    s.command(0.2, 0.1, 2.05)
    assert s.update(2.05) == (0.0, 0.0) and s.reason == "estop"
    s.set_estop(False)
    assert s.update(2.06) == pytest.approx((0.2, 0.1))
    assert s.set_bumper(True) is True
    assert s.update(2.07) == (0.0, 0.0) and s.reason == "bumper"
    s.command(0.2, 0.1, 2.08)                      # still pressed: command does not release
    s.set_bumper(False)                            # released, but no new command yet
    assert s.update(2.09) == (0.0, 0.0) and s.reason == "bumper"
    s.command(0.2, 0.1, 2.10)                      # first command after release
    assert s.update(2.10) == pytest.approx((0.2, 0.1))
    s.command(float("nan"), 0.1, 2.2)
    assert s.update(2.2) == (0.0, 0.0)


# ---------------------------------------------------------------------------------------------
# REST driver alone against the emulator (no ROS)
# ---------------------------------------------------------------------------------------------
def test_client_http_errors_raise_rest_error(emulator):
    emu = emulator()
    c = RobotinoRestClient("127.0.0.1", emu.port, timeout=1.0)
    with pytest.raises(RestError, match="HTTP 404"):
        c.request("GET", "/data/nothing")
    c.post_omnidrive(0.1, 0.0, 0.2)
    assert emu.requests[-1].body == [0.1, 0.0, 0.2]
    assert c.get_bumper() is False and c.get_odometry().seq == 1
    c.close()
    dead = RobotinoRestClient("127.0.0.1", emu.port + 0, timeout=0.5)
    emu.stop()
    with pytest.raises(RestError):
        dead.get_bumper()


def test_driver_zeroes_a_command_that_is_not_refreshed(emulator):
    emu = emulator()
    d = RobotinoRestDriver("127.0.0.1", emu.port, send_rate_hz=20.0, odom_rate_hz=0, bumper_rate_hz=0,
                           hold_timeout=0.25)
    d.start()
    try:
        t0 = time.monotonic()
        d.set_command(0.2, 0.0, 0.1)          # set once, never refreshed (a stalled owner)
        deadline = t0 + 10.0
        while time.monotonic() < deadline:
            posts = emu.omnidrive_requests(t0)
            if any(p.body == [0.2, 0.0, 0.1] for p in posts) and posts[-1].body == [0.0, 0.0, 0.0]:
                break
            time.sleep(0.02)
        posts = emu.omnidrive_requests(t0)
        first = next(p.t for p in posts if p.body == [0.2, 0.0, 0.1])
        first_zero = next(p.t for p in posts if p.t > first and p.body == [0.0, 0.0, 0.0])
        assert first_zero - t0 >= 0.25 - 0.01           # not before the hold timeout
        assert d.stats.snapshot()["stale_zeroed"] >= 1
    finally:
        d.stop(send_zero=False)


# ---------------------------------------------------------------------------------------------
# the node over DDS, topic backend
# ---------------------------------------------------------------------------------------------
# hand-computed with R_w = 0.04, L = 0.132, a = (60, 180, 300) deg:
# phid_i = (-sin(a_i) v + L w) / R_w; rpm = phid * 16 * 60 / (2 pi)
HAND_CASES = [
    # (v, w) -> wheel speeds [rad/s]
    ((0.3, 0.5), [-4.845190528383290, 1.65, 8.145190528383290]),
    ((0.2, 0.0), [-4.330127018922193, 0.0, 4.330127018922193]),
    ((0.0, 1.0), [3.3, 3.3, 3.3]),
    ((-0.1, -0.4), [0.845063509461097, -1.32, -3.485063509461097]),
]


def test_node_eq53_hand_cases_inverse_and_saturation(ros_env):
    start, probe_for = ros_env
    bridge = start("ugv_k", params=NO_ACCEL)
    probe = probe_for("ugv_k")
    _wait_discovery(probe, bridge)
    # idle: zero is published at the control rate
    assert np.allclose(_vel(probe.wheels[-1][1]), 0.0)
    assert list(probe.wheels[-1][1].name) == ["wheel0_joint", "wheel1_joint", "wheel2_joint"]
    for (v, w), expected in HAND_CASES:
        probe.cmd = (v, w)
        assert probe.spin_until(_last_wheels_close(probe, expected), 15.0), (v, w, probe.wheels[-1][1])
        phid = _vel(probe.wheels[-1][1])
        np.testing.assert_allclose(wheel_speeds_to_body(phid, GEOM), (v, 0.0, w), atol=1e-12)
        assert probe.spin_until(lambda: bool(probe.rpm) and np.allclose(
            _vel(probe.rpm[-1][1]), np.array(expected) * RPM_PER_RAD_S, atol=1e-7), 5.0)
    # (0.3, 0.5): motor rpm hand-computed
    probe.cmd = (0.3, 0.5)
    assert probe.spin_until(lambda: bool(probe.rpm) and np.allclose(
        _vel(probe.rpm[-1][1]), [-740.2892, 252.1014, 1244.4920], atol=1e-3), 15.0)
    # saturation through the node: linear limit 0.5 m/s, then the 3000 rpm motor limit; w/v kept
    for cmd, ratio in (((2.0, 2.0), 1.0), ((0.5, 3.0), 6.0)):
        probe.cmd = cmd
        target = None
        if cmd == (2.0, 2.0):
            target = GEOM.inverse_kinematics_matrix() @ [0.5, 0, 0.5] / GEOM.wheel_radius
            assert probe.spin_until(_last_wheels_close(probe, target), 15.0)
        else:
            assert probe.spin_until(lambda: bool(probe.rpm) and abs(
                np.max(np.abs(_vel(probe.rpm[-1][1]))) - 3000.0) < 1e-6, 15.0)
        vb, vyb, wb = wheel_speeds_to_body(_vel(probe.wheels[-1][1]), GEOM)
        assert vyb == pytest.approx(0.0, abs=1e-12) and wb / vb == pytest.approx(ratio, rel=1e-9)
        assert np.max(np.abs(_vel(probe.rpm[-1][1]))) <= 3000.0 + 1e-6
    assert bridge.alive()


def test_node_plain_twist_params_file_accel_ramp(ros_env):
    """config/robotino_bridge.yaml (1 m/s^2, 4 rad/s^2) and plain Twist input."""
    start, probe_for = ros_env
    bridge = start("ugv_r", params_file=REPO / "config" / "robotino_bridge.yaml",
                   params={"cmd_vel_stamped": "false"})
    probe = probe_for("ugv_r", stamped=False)
    _wait_discovery(probe, bridge)
    target = GEOM.inverse_kinematics_matrix() @ [0.3, 0, 0.3] / GEOM.wheel_radius
    probe.cmd = (0.3, 0.3)
    assert probe.spin_until(_last_wheels_close(probe, target), 15.0), bridge.log()
    t_first = probe.first_pub_time[(0.3, 0.3)]
    ramp = [(t, wheel_speeds_to_body(_vel(m), GEOM)) for t, m in probe.wheels if t >= t_first]
    vs = np.array([b[0] for _, b in ramp])
    ws = np.array([b[2] for _, b in ramp])
    assert np.all(np.diff(vs) >= -1e-12)                      # monotonic ramp
    moving = vs > 1e-9
    assert moving.sum() >= 2
    np.testing.assert_allclose(ws[moving] / vs[moving], 1.0, rtol=1e-9)   # curvature kept on the ramp
    t_reached = next(t for (t, b) in ramp if abs(b[0] - 0.3) < 1e-9)
    assert t_reached - t_first >= 0.3 - 0.02                   # 0.3 m/s at 1 m/s^2: not before 0.3 s
    assert np.all(vs[vs < 0.3 - 1e-9] < 0.3)


def test_node_watchdog_zero_after_timeout(ros_env):
    start, probe_for = ros_env
    bridge = start("ugv_w", params={**NO_ACCEL, "watchdog_timeout": 0.5})
    probe = probe_for("ugv_w")
    _wait_discovery(probe, bridge)
    probe.cmd = (0.2, 0.1)
    assert probe.spin_until(lambda: bool(probe.wheels) and _nonzero(probe.wheels[-1][1]), 15.0)
    probe.spin(0.5)
    probe.cmd = None
    t_last = probe.last_pub_time
    assert probe.spin_until(lambda: not _nonzero(probe.wheels[-1][1]), 10.0)
    t_zero = next(t for t, m in probe.wheels if t > t_last and not _nonzero(m))
    assert t_zero - t_last >= 0.5 - 0.02, "zero came before the watchdog timeout"
    probe.spin(0.5)
    assert not any(_nonzero(m) for t, m in probe.wheels if t > t_zero)   # stays zero


def test_node_estop_latch_and_release(ros_env):
    start, probe_for = ros_env
    bridge = start("ugv_e", params=NO_ACCEL)
    probe = probe_for("ugv_e")
    _wait_discovery(probe, bridge)
    probe.cmd = (0.25, -0.3)
    assert probe.spin_until(lambda: bool(probe.wheels) and _nonzero(probe.wheels[-1][1]), 15.0)
    probe.estop(True)
    t_on = time.monotonic()
    assert probe.spin_until(lambda: not _nonzero(probe.wheels[-1][1]), 10.0)
    t_zero = next(t for t, m in probe.wheels if t > t_on and not _nonzero(m))
    probe.spin(1.0)                                   # commands keep coming: latched at zero
    assert not any(_nonzero(m) for t, m in probe.wheels if t > t_zero)
    probe.estop(False)
    target = GEOM.inverse_kinematics_matrix() @ [0.25, 0, -0.3] / GEOM.wheel_radius
    assert probe.spin_until(_last_wheels_close(probe, target), 10.0), (bridge.log(), probe.wheels[-1][1], target)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_node_signal_publishes_zero_last(ros_env, sig):
    start, probe_for = ros_env
    bridge = start("ugv_s", params=NO_ACCEL)
    probe = probe_for("ugv_s")
    _wait_discovery(probe, bridge)
    probe.cmd = (0.3, 0.5)
    assert probe.spin_until(lambda: bool(probe.wheels) and _nonzero(probe.wheels[-1][1]), 15.0)
    probe.spin(0.3)
    bridge.signal(sig)                              # commands keep coming while it shuts down
    assert probe.spin_until(lambda: not bridge.alive(), 15.0)
    probe.spin(0.3)
    assert bridge.proc.returncode == 0, bridge.log()
    assert not _nonzero(probe.wheels[-1][1]), "last wheel_speeds is not zero"


# ---------------------------------------------------------------------------------------------
# the node over DDS, REST backend against the emulator
# ---------------------------------------------------------------------------------------------
def _rest_params(emu: RobotinoEmulator, **extra) -> dict:
    return {**NO_ACCEL, "backend": "rest", "host": "127.0.0.1", "port": emu.port,
            "request_timeout": 0.2, "backoff_max": 0.5, **extra}


def _posts_with(emu, body, since=-math.inf):
    return [r for r in emu.omnidrive_requests(since) if r.body == body]


def test_rest_bodies_resend_rate_and_latency(ros_env, emulator):
    emu = emulator()
    start, probe_for = ros_env
    # This test is about bodies, re-send rate and latency, not the watchdog (tested on its own):
    # a watchdog of 1 s instead of 0.2 s keeps a stall of this test process (it publishes
    # cmd_vel at 20 Hz) from reading as a wrong body. A full-suite run on a loaded 2-core VM
    # once saw a body other than the command in the driving window, most likely such a stall
    # and the watchdog's zero (not confirmed: the assertion now prints the bodies).
    bridge = start("ugv_h", params=_rest_params(emu, watchdog_timeout=1.0))
    probe = probe_for("ugv_h")
    _wait_discovery(probe, bridge)
    assert probe.spin_until(lambda: len(emu.omnidrive_requests()) > 0, 10.0), bridge.log()
    # idle: zero re-sent at the fixed rate (20 Hz configured)
    t0 = time.monotonic()
    probe.spin(2.0)
    idle = emu.omnidrive_requests(t0)
    idle_rate = len(idle) / (time.monotonic() - t0)
    assert all(r.body == [0.0, 0.0, 0.0] for r in idle)
    # command-to-request latency: publish a new value, time to the first POST carrying it
    latencies = []
    for k in range(10):
        v = round(0.05 + 0.02 * k, 3)
        probe.cmd = (v, 0.5)
        probe._next_pub = 0.0
        assert probe.spin_until(lambda: bool(_posts_with(emu, [v, 0.0, 0.5])), 10.0), bridge.log()
        latencies.append(_posts_with(emu, [v, 0.0, 0.5])[0].t - probe.first_pub_time[(v, 0.5)])
        probe.spin(0.15)
    # steady driving: (0.3, 0.5) -> bodies exactly [0.3, 0, 0.5], re-sent >= 8 Hz
    probe.cmd = (0.3, 0.5)
    assert probe.spin_until(lambda: bool(_posts_with(emu, [0.3, 0.0, 0.5])), 10.0)
    t1 = time.monotonic()
    probe.spin(2.0)
    driving = emu.omnidrive_requests(t1)
    drive_rate = len(driving) / (time.monotonic() - t1)
    for r in emu.omnidrive_requests():
        assert isinstance(r.body, list) and len(r.body) == 3 and r.body[1] == 0.0
        assert all(isinstance(x, float) for x in r.body)
    assert all(r.body == [0.3, 0.0, 0.5] for r in driving), [(r.t - t1, r.body) for r in driving
                                                               if r.body != [0.3, 0.0, 0.5]]
    gaps = np.diff([r.t for r in driving])
    print(f"\n[robotino_bridge] REST re-send rate idle {idle_rate:.1f} Hz, driving {drive_rate:.1f} Hz "
          f"(send_rate_hz 20, cmd_vel at 20 Hz); max gap {1000 * gaps.max():.1f} ms")
    print(f"[robotino_bridge] cmd_vel publish -> POST latency over {len(latencies)} commands: "
          f"median {1000 * np.median(latencies):.1f} ms, max {1000 * max(latencies):.1f} ms")
    assert idle_rate >= 8.0 and drive_rate >= 8.0
    assert bridge.alive()


def test_rest_odometry_published(ros_env, emulator):
    emu = emulator()
    start, probe_for = ros_env
    x0, y0, th0 = -2.0, 0.3, 0.5       # where the robot stands in the scenario's world at odometry reset
    bridge = start("ugv_o", params=_rest_params(emu, odom_rate_hz=25.0, initial_pose=f"[{x0}, {y0}, {th0}]"))
    probe = probe_for("ugv_o")
    _wait_discovery(probe, bridge)
    assert probe.spin_until(lambda: bool(probe.odom), 10.0), bridge.log()
    probe.cmd = (0.3, 0.5)
    assert probe.spin_until(lambda: bool(probe.odom) and probe.odom[-1][1].twist.twist.linear.x == 0.3, 10.0)
    probe.spin(1.5)
    probe.cmd = None
    # stopped (watchdog, then the robot's 200 ms rule): the pose freezes; odom must equal it
    assert probe.spin_until(lambda: probe.odom[-1][1].twist.twist.linear.x == 0.0, 10.0)
    probe.spin(0.5)
    m = probe.odom[-1][1]
    x, y, phi = emu.pose_now()
    assert x > 0.2 and phi > 0.3
    c, s = math.cos(th0), math.sin(th0)
    expected = (x0 + c * x - s * y, y0 + s * x + c * y)
    assert (m.pose.pose.position.x, m.pose.pose.position.y) == pytest.approx(expected, abs=1e-12)
    yaw = 2 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w)
    assert yaw == pytest.approx(th0 + phi, abs=1e-12)
    assert (m.header.frame_id, m.child_frame_id) == ("ugv_o/odom", "ugv_o/base_link")
    moving = [o for _, o in probe.odom if o.twist.twist.linear.x != 0.0]
    assert moving and all((o.twist.twist.linear.x, o.twist.twist.angular.z) == (0.3, 0.5) for o in moving)


@pytest.mark.parametrize("fmt", ["object", "bare"])
def test_rest_bumper_stops_and_latches(ros_env, emulator, fmt):
    emu = emulator(bumper_format=fmt)
    start, probe_for = ros_env
    bridge = start("ugv_b", params=_rest_params(emu, bumper_rate_hz=20.0))
    probe = probe_for("ugv_b")
    _wait_discovery(probe, bridge)
    probe.cmd = (0.2, 0.2)
    assert probe.spin_until(lambda: bool(_posts_with(emu, [0.2, 0.0, 0.2])), 10.0), bridge.log()
    emu.set_bumper(True)
    t_hit = time.monotonic()
    assert probe.spin_until(lambda: emu.omnidrive_requests()[-1].body == [0.0, 0.0, 0.0], 10.0)
    t_stop = next(r.t for r in emu.omnidrive_requests(t_hit) if r.body == [0.0, 0.0, 0.0])
    probe.spin(1.0)                                   # commands keep coming, bumper still pressed
    assert not _posts_with(emu, [0.2, 0.0, 0.2], since=t_stop + 1e-6)
    assert not _nonzero(probe.wheels[-1][1])
    emu.set_bumper(False)                             # released; the next cmd_vel resumes
    assert probe.spin_until(lambda: emu.omnidrive_requests()[-1].body == [0.2, 0.0, 0.2], 10.0)
    assert bridge.alive()


def test_rest_server_down_and_back_then_sigint_sends_zero(ros_env, emulator):
    emu = emulator()
    start, probe_for = ros_env
    bridge = start("ugv_d", params=_rest_params(emu))
    probe = probe_for("ugv_d")
    _wait_discovery(probe, bridge)
    probe.cmd = (0.3, -0.2)
    assert probe.spin_until(lambda: bool(_posts_with(emu, [0.3, 0.0, -0.2])), 10.0), bridge.log()
    emu.stop()                                        # the robot goes away
    t_down = time.monotonic()
    probe.spin(2.0)
    assert bridge.alive(), bridge.log()

    def diag_value(key):
        if not probe.diag:
            return None
        vals = {kv.key: kv.value for kv in probe.diag[-1][1].status[0].values}
        return vals.get(key)

    assert probe.spin_until(lambda: diag_value("errors") not in (None, "0") and
                            probe.diag[-1][0] > t_down + 0.5, 10.0)
    assert probe.diag[-1][1].status[0].level == b"\x02"      # ERROR while unreachable
    emu.start()                                       # back on the same port
    t_up = time.monotonic()
    assert probe.spin_until(lambda: bool(_posts_with(emu, [0.3, 0.0, -0.2], since=t_up)), 15.0), bridge.log()
    assert probe.spin_until(lambda: diag_value("reconnects") not in (None, "0"), 10.0)
    assert "retrying with backoff" in bridge.log()
    bridge.signal(signal.SIGINT)
    assert probe.spin_until(lambda: not bridge.alive(), 15.0)
    assert bridge.proc.returncode == 0, bridge.log()
    assert emu.omnidrive_requests()[-1].body == [0.0, 0.0, 0.0], "last POST is not zero"


def test_run_script_drives_and_stops_on_sigterm(tmp_path, emulator):
    """scripts/run_robotino_bridge.sh with the installed executable; SIGTERM to the script -> zero."""
    if not (REPO / "install" / "lib" / "uav_ugv_formation" / "robotino_bridge").exists():
        pytest.skip("workspace not built (scripts/setup.sh)")
    emu = emulator()
    env = dict(os.environ, ROS_DOMAIN_ID=str(_domain()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    log = open(tmp_path / "script.log", "w")
    proc = subprocess.Popen([str(REPO / "scripts" / "run_robotino_bridge.sh"), "--ns", "ugv_x",
                             "--backend", "rest", "--host", "127.0.0.1", "--port", str(emu.port),
                             "--", "-p", "send_rate_hz:=15.0"],
                            env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        end = time.monotonic() + 30
        while time.monotonic() < end and len(emu.omnidrive_requests()) < 5 and proc.poll() is None:
            time.sleep(0.05)
        assert len(emu.omnidrive_requests()) >= 5, (tmp_path / "script.log").read_text()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == 0, (tmp_path / "script.log").read_text()
        assert emu.omnidrive_requests()[-1].body == [0.0, 0.0, 0.0]
        assert "zero sent to the robot" in (tmp_path / "script.log").read_text()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        log.close()
