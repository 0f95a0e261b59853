"""robotino_bridge as a process over DDS: eq. (53), saturation, ramp, watchdog, e-stop, stamps,
shutdown, and the REST backend against the emulated robot (a real HTTP server on 127.0.0.1).

The node runs as a subprocess on its own ROS_DOMAIN_ID (localhost discovery); this test
process publishes ``cmd_vel`` and reads the topics over DDS and serves the robot's REST
endpoints from :mod:`uav_ugv_formation.drivers.robotino_emulator`.  No timing is asserted:
waits are on conditions with generous timeouts; "not before" bounds on delays only (a
stalled machine can only make them easier to meet); durations are printed as figures.
"""
from __future__ import annotations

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

from uav_ugv_formation.core.robotino import RobotinoGeometry, wheel_speeds_to_body

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src" / "uav_ugv_formation"
GEOM = RobotinoGeometry()                        # robotino4: R_w 0.060 m, L 0.175 m, gear 32
RPM_PER_RAD_S = 32.0 * 60.0 / (2.0 * math.pi)
S3 = math.sqrt(3.0)

if os.environ.get("UAV_UGV_REQUIRE_ROS") == "1":
    import rclpy
else:
    rclpy = pytest.importorskip("rclpy")
from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Twist, TwistStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import BatteryState, JointState, LaserScan  # noqa: E402
from std_msgs.msg import Bool  # noqa: E402

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _domain() -> int:
    return random.SystemRandom().randint(100, 230)


class BridgeProcess:
    """The node as a subprocess (in-tree sources), killed for sure at the end."""

    def __init__(self, tmp_path: Path, domain: int, ns: str, params: dict | None = None,
                 params_file: Path | None = None) -> None:
        env = dict(os.environ)
        env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1",
                   PYTHONPATH=os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")]))
        cmd = [sys.executable, "-m", "uav_ugv_formation.nodes.robotino_bridge", "--ros-args", "-r", f"__ns:=/{ns}"]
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
        self.pub_estop = self.node.create_publisher(Bool, f"/{ns}/estop", LATCHED)   # as the supervisor does
        self.got: dict[str, list] = {}
        for name, typ in (("wheel_speeds", JointState), ("motor_speeds_rpm", JointState), ("odom", Odometry),
                          ("cmd_vel_sent", TwistStamped), ("bumper", Bool), ("ir_scan", LaserScan),
                          ("battery", BatteryState)):
            store = self.got.setdefault(name, [])
            self.node.create_subscription(typ, f"/{ns}/{name}", lambda m, s=store: s.append((time.monotonic(), m)), 50)
        self.diag: list = []
        self.node.create_subscription(DiagnosticArray, "/diagnostics",
                                      lambda m: self.diag.append((time.monotonic(), m)), 50)
        self.wheels, self.rpm, self.odom = self.got["wheel_speeds"], self.got["motor_speeds_rpm"], self.got["odom"]
        self.cmd: tuple | None = None        # (v, w) or (v, w, vy) published every cmd_period
        self.stamp_offset_s = 0.0            # stamps this far from now (stale/future tests)
        self.cmd_period = 0.05
        self._next_pub = 0.0
        self.last_pub_time = -math.inf
        self.first_pub_time: dict[tuple, float] = {}

    def publish_cmd(self, v: float, w: float, vy: float = 0.0) -> None:
        if self.stamped:
            m = TwistStamped()
            ns = self.node.get_clock().now().nanoseconds + int(self.stamp_offset_s * 1e9)
            m.header.stamp = Time(sec=max(ns, 0) // 10**9, nanosec=max(ns, 0) % 10**9)
            t = m.twist
        else:
            m = t = Twist()
        t.linear.x, t.linear.y, t.angular.z = float(v), float(vy), float(w)
        self.pub_cmd.publish(m)
        self.last_pub_time = time.monotonic()
        self.first_pub_time.setdefault((v, w, vy), self.last_pub_time)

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

    def diag_values(self) -> dict:
        return {kv.key: kv.value for kv in self.diag[-1][1].status[0].values} if self.diag else {}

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


def _wheels_of(vx, vy, w):
    """(53) written out for a = 60, 180, 300 deg, R_w = 0.06, L = 0.175 (not through the library)."""
    return np.array([-S3 / 2 * vx + 0.5 * vy + 0.175 * w, -vy + 0.175 * w, S3 / 2 * vx + 0.5 * vy + 0.175 * w]) / 0.06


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


def _wait_discovery(probe: Probe, bridge: BridgeProcess, timeout: float = 30.0) -> None:
    ok = probe.spin_until(lambda: len(probe.wheels) > 0 or not bridge.alive(), timeout)
    assert ok and bridge.alive(), "bridge did not come up:\n" + bridge.log()


NO_ACCEL = {"max_linear_accel": 0.0, "max_angular_accel": 0.0, "startup_hold_s": 0.0}


# ---------------------------------------------------------------------------------------------
# topic backend
# ---------------------------------------------------------------------------------------------
HAND_CASES = [((0.3, 0.5), [-2.871793685589, 1.458333333333, 5.788460352256]),
              ((0.2, 0.0), [-2.886751345948, 0.0, 2.886751345948]),
              ((0.0, 1.0), [2.916666666667, 2.916666666667, 2.916666666667]),
              ((-0.1, -0.4), [0.276709006307, -1.166666666667, -2.610042339641])]


def test_node_eq53_hand_cases_and_saturation(ros_env):
    start, probe_for = ros_env
    bridge = start("ugv_k", params=NO_ACCEL)
    probe = probe_for("ugv_k")
    _wait_discovery(probe, bridge)
    assert np.allclose(_vel(probe.wheels[-1][1]), 0.0)
    assert list(probe.wheels[-1][1].name) == ["wheel0_joint", "wheel1_joint", "wheel2_joint"]
    for (v, w), expected in HAND_CASES:
        np.testing.assert_allclose(_wheels_of(v, 0, w), expected, atol=1e-11)
        probe.cmd = (v, w)
        assert probe.spin_until(_last_wheels_close(probe, expected, 1e-9), 15.0), (v, w, probe.wheels[-1][1])
        np.testing.assert_allclose(wheel_speeds_to_body(_vel(probe.wheels[-1][1]), GEOM), (v, 0.0, w), atol=1e-12)
        assert probe.spin_until(lambda expected=expected: bool(probe.rpm) and np.allclose(
            _vel(probe.rpm[-1][1]), np.array(expected) * RPM_PER_RAD_S, atol=1e-7), 5.0)
    # (2, 2): every bound exceeded; the 3000 rpm motor bound binds (10 605 rpm asked), w/v = 1 kept
    probe.cmd = (2.0, 2.0)
    assert probe.spin_until(lambda: bool(probe.rpm) and abs(np.max(np.abs(_vel(probe.rpm[-1][1]))) - 3000) < 1e-6, 15.0)
    vb, vyb, wb = wheel_speeds_to_body(_vel(probe.wheels[-1][1]), GEOM)
    assert vyb == pytest.approx(0.0, abs=1e-12) and wb / vb == pytest.approx(1.0, rel=1e-9)
    assert vb == pytest.approx(3000 / RPM_PER_RAD_S * 0.06 / (S3 / 2 + 0.175), rel=1e-9)
    sent = probe.got["cmd_vel_sent"]                                                  # the command actually sent
    assert probe.spin_until(lambda: bool(sent) and (sent[-1][1].twist.linear.x, sent[-1][1].twist.angular.z)
                            == pytest.approx((vb, wb), rel=1e-9), 10.0)
    assert probe.spin_until(lambda: "cmd_vel asks" in bridge.log(), 10.0)
    ratio = 2.0 / vb
    assert f"asks {ratio:.2f}x" in bridge.log() and bridge.log().count("cmd_vel asks") == 1   # once per episode
    assert bridge.alive()


def test_node_params_file_ramp_and_unstamped_opt_in(ros_env):
    """config/robotino_bridge.yaml (ramp 0.4 m/s^2, 3.14 rad/s^2) and plain Twist input, explicitly allowed."""
    start, probe_for = ros_env
    bridge = start("ugv_r", params_file=REPO / "config" / "robotino_bridge.yaml",
                   params={"cmd_vel_stamped": "false", "allow_unstamped": "true"})
    probe = probe_for("ugv_r", stamped=False)
    _wait_discovery(probe, bridge)
    assert "unstamped cmd_vel" in bridge.log()
    target = _wheels_of(0.3, 0, 0.3)
    probe.cmd = (0.3, 0.3)
    assert probe.spin_until(_last_wheels_close(probe, target), 20.0), bridge.log()
    t_first = probe.first_pub_time[(0.3, 0.3, 0.0)]
    ramp = [(t, wheel_speeds_to_body(_vel(m), GEOM)) for t, m in probe.wheels if t >= t_first]
    vs, ws = np.array([b[0] for _, b in ramp]), np.array([b[2] for _, b in ramp])
    assert np.all(np.diff(vs) >= -1e-12) and (vs > 1e-9).sum() >= 2
    np.testing.assert_allclose(ws[vs > 1e-9] / vs[vs > 1e-9], 1.0, rtol=1e-9)   # curvature kept on the ramp
    t_reached = next(t for (t, b) in ramp if abs(b[0] - 0.3) < 1e-9)
    assert t_reached - t_first >= 0.3 / 0.4 - 0.02                              # not before 0.75 s


@pytest.mark.parametrize("params, names", [
    ({"cmd_vel_stamped": "false"}, "allow_unstamped"),
    ({"max_linear_speed": "2.5"}, "max_linear_speed"),
    ({"max_angular_speed": "0.0"}, "max_angular_speed"),
    ({"robot_model": "robotino9"}, "robot_model")])
def test_node_bad_parameters_exit_2_naming_them(ros_env, params, names):
    start, _ = ros_env
    bridge = start("ugv_p", params=params)
    assert bridge.proc.wait(timeout=60) == 2
    lines = [ln for ln in bridge.log().splitlines() if "bad parameter" in ln]
    assert len(lines) == 1 and names in lines[0], bridge.log()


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
    assert not any(_nonzero(m) for t, m in probe.wheels if t > t_zero)


def test_node_estop_latched_also_for_a_late_bridge(ros_env):
    """The supervisor's estop (reliable, transient-local, depth 1) stops a running bridge and one started after it."""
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
    bridge.close()
    n0 = len(probe.wheels)
    # a bridge (re)started while the estop stands: its start-up hold (generous here: a loaded machine
    # may take seconds to discover) keeps it at zero until the latched sample arrives
    late = start("ugv_e", params={**NO_ACCEL, "startup_hold_s": 30.0})
    assert probe.spin_until(lambda: "estop ENGAGED" in late.log() or not late.alive(), 60.0), late.log()
    probe.spin(1.0)
    assert not any(_nonzero(m) for _, m in probe.wheels[n0:])
    probe.estop(False)                                # released (the start-up hold ends 30 s after start)
    assert probe.spin_until(_last_wheels_close(probe, _wheels_of(0.25, 0, -0.3)), 60.0), late.log()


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
# rest backend against the emulated robot
# ---------------------------------------------------------------------------------------------
def _rest_params(emu, **extra) -> dict:
    return {**NO_ACCEL, "backend": "rest", "host": "127.0.0.1", "port": emu.port,
            "request_timeout": 0.2, "backoff_max": 0.5, **extra}


def _posts_with(emu, body, since=-math.inf):
    return [r for r in emu.omnidrive_requests(since) if r.body == body]


def _rest_bridge(ros_env, emulator, ns: str, emu_kw: dict | None = None, **params):
    """An emulated robot, a bridge on it (rest backend) and a probe, the bridge up: (emu, bridge, probe)."""
    emu = emulator(**(emu_kw or {}))
    start, probe_for = ros_env
    bridge = start(ns, params=_rest_params(emu, **params))
    probe = probe_for(ns)
    _wait_discovery(probe, bridge)
    return emu, bridge, probe


def test_rest_bodies_resend_rate_latency_and_idle_courtesy(ros_env, emulator):
    emu = emulator()
    start, probe_for = ros_env
    # the watchdog (tested on its own) at 1 s: a stall of this process must not read as a wrong body
    bridge = start("ugv_h", params=_rest_params(emu, watchdog_timeout=1.0, idle_zero_posts=20))
    probe = probe_for("ugv_h")
    _wait_discovery(probe, bridge)
    # idle from the start: 20 zero POSTs, then quiet (the robot's own timeout holds it)
    assert probe.spin_until(lambda: probe.diag_values().get("idle") == "True", 20.0), bridge.log()
    n_idle = len(emu.omnidrive_requests())
    probe.spin(1.0)
    assert n_idle >= 20 and len(emu.omnidrive_requests()) == n_idle     # 20 acknowledged, then quiet
    assert all(r.body == [0.0, 0.0, 0.0] for r in emu.omnidrive_requests())
    latencies = []
    for k in range(10):
        v = round(0.05 + 0.02 * k, 3)
        probe.cmd, probe._next_pub = (v, 0.5), 0.0
        assert probe.spin_until(lambda v=v: bool(_posts_with(emu, [v, 0.0, 0.5])), 10.0), bridge.log()
        latencies.append(_posts_with(emu, [v, 0.0, 0.5])[0].t - probe.first_pub_time[(v, 0.5, 0.0)])
        probe.spin(0.15)
    probe.cmd = (0.3, 0.5)
    assert probe.spin_until(lambda: bool(_posts_with(emu, [0.3, 0.0, 0.5])), 10.0)
    t1 = time.monotonic()
    probe.spin(3.0)
    driving = emu.omnidrive_requests(t1)
    drive_rate = len(driving) / (time.monotonic() - t1)
    assert all(r.body == [0.3, 0.0, 0.5] for r in driving), [(r.t - t1, r.body) for r in driving]
    sent = [m for t, m in probe.got["cmd_vel_sent"] if t > t1 + 0.2]
    assert sent and all((m.twist.linear.x, m.twist.angular.z) == (0.3, 0.5) for m in sent)
    gaps = np.diff([r.t for r in driving])
    print(f"\n[robotino_bridge] REST re-send {drive_rate:.1f} Hz driving (send_rate_hz 20); gaps median "
          f"{1000 * np.median(gaps):.1f} ms, worst {1000 * gaps.max():.1f} ms; cmd_vel -> POST latency median "
          f"{1000 * np.median(latencies):.1f} ms, worst {1000 * max(latencies):.1f} ms; idle after {n_idle} zeros")
    probe.cmd = None                                  # watchdog zero, then quiet again
    assert probe.spin_until(lambda: probe.diag_values().get("idle") == "True", 20.0)
    assert drive_rate >= 8.0 and bridge.alive()


def test_rest_odometry_anchored_with_covariance(ros_env, emulator):
    emu = emulator(odometry_start=(5.0, -1.0, 2.0))    # the robot's odometry was not reset
    start, probe_for = ros_env
    x0, y0, th0 = -2.0, 0.3, 0.5
    bridge = start("ugv_o", params=_rest_params(emu, odom_rate_hz=25.0, initial_pose=f"[{x0}, {y0}, {th0}]"))
    probe = probe_for("ugv_o")
    _wait_discovery(probe, bridge)
    assert probe.spin_until(lambda: bool(probe.odom), 20.0), bridge.log()
    first = probe.odom[0][1].pose.pose
    assert (first.position.x, first.position.y) == pytest.approx((x0, y0), abs=1e-9)
    assert 2 * math.atan2(first.orientation.z, first.orientation.w) == pytest.approx(th0, abs=1e-9)
    probe.cmd = (0.3, 0.5)
    assert probe.spin_until(lambda: probe.odom[-1][1].twist.twist.linear.x > 0.29, 15.0)
    probe.spin(1.0)
    probe.cmd = None
    assert probe.spin_until(lambda: emu.drive.twist == (0.0, 0.0, 0.0) and probe.odom[-1][1].twist.twist.linear.x == 0.0
                            and probe.odom[-1][1].twist.twist.angular.z == 0.0, 20.0)
    probe.spin(0.3)
    m = probe.odom[-1][1]
    x, y, phi = emu.pose_now()
    dx, dy, dphi = x - 5.0, y + 1.0, phi - 2.0          # the motion in the robot's odometry frame
    c, s = math.cos(-2.0), math.sin(-2.0)
    lx, ly = c * dx - s * dy, s * dx + c * dy          # ... in the frame of the robot at start
    c, s = math.cos(th0), math.sin(th0)
    assert (m.pose.pose.position.x, m.pose.pose.position.y) == pytest.approx(
        (x0 + c * lx - s * ly, y0 + s * lx + c * ly), abs=1e-6)
    yaw = 2 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w)
    assert math.remainder(yaw - (th0 + dphi), 2 * math.pi) == pytest.approx(0.0, abs=1e-6)
    assert (m.header.frame_id, m.child_frame_id) == ("ugv_o/odom", "ugv_o/base_link")
    assert [m.pose.covariance[7 * i] for i in range(6)] == [1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-2]
    assert [m.twist.covariance[7 * i] for i in range(6)] == [1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-2]
    try:
        import tf2_msgs  # noqa: F401
    except ImportError:
        assert "tf2_msgs is not installed: odom -> base_link is NOT broadcast" in bridge.log()
        assert probe.diag_values().get("tf") == "absent (tf2_msgs not installed)"


@pytest.mark.parametrize("fmt", ["object", "bare"])
def test_rest_bumper_stops_latches_and_is_published(ros_env, emulator, fmt):
    emu, bridge, probe = _rest_bridge(ros_env, emulator, "ugv_b", emu_kw=dict(bumper_format=fmt))
    probe.cmd = (0.2, 0.2)
    assert probe.spin_until(lambda: bool(_posts_with(emu, [0.2, 0.0, 0.2])), 10.0), bridge.log()
    emu.set_bumper(True)
    t_hit = time.monotonic()
    assert probe.spin_until(lambda: emu.omnidrive_requests()[-1].body == [0.0, 0.0, 0.0], 10.0)
    t_stop = next(r.t for r in emu.omnidrive_requests(t_hit) if r.body == [0.0, 0.0, 0.0])
    print(f"\n[robotino_bridge] bumper hit -> zero POSTed after {1000 * (t_stop - t_hit):.0f} ms (bumper 50 Hz)")
    assert probe.spin_until(lambda: any(m.data for _, m in probe.got["bumper"]), 10.0)
    probe.spin(1.0)                                   # commands keep coming, bumper still pressed
    assert not _posts_with(emu, [0.2, 0.0, 0.2], since=t_stop + 1e-6)
    emu.set_bumper(False)                             # released; the next cmd_vel resumes
    assert probe.spin_until(lambda: emu.omnidrive_requests()[-1].body == [0.2, 0.0, 0.2], 10.0)


def test_rest_sensors_ir_scan_and_battery(ros_env, emulator):
    emu = emulator()
    emu.distances_v = [0.25, 1.3, 2.55, 0.3, 0.25, 0.25, 0.25, 0.25, 1.35]    # volts
    start, probe_for = ros_env
    bridge = start("ugv_i", params=_rest_params(emu, ir_rate_hz=10.0, battery_rate_hz=2.0))
    probe = probe_for("ugv_i")
    _wait_discovery(probe, bridge)
    assert probe.spin_until(lambda: bool(probe.got["ir_scan"]) and bool(probe.got["battery"]), 20.0), bridge.log()
    scan = probe.got["ir_scan"][-1][1]
    assert len(scan.ranges) == 9 and scan.angle_increment == pytest.approx(2 * math.pi / 9)
    assert scan.ranges[0] == math.inf and scan.ranges[1] == pytest.approx(0.10) and scan.ranges[2] == pytest.approx(0.04)
    assert scan.ranges[3] == pytest.approx(0.41) and scan.ranges[8] == pytest.approx(0.095)
    assert (scan.range_min, scan.range_max) == pytest.approx((0.04, 0.41))
    bat = probe.got["battery"][-1][1]
    assert (bat.voltage, bat.current) == pytest.approx((24.1, 1.2)) and bat.present


def test_rest_holonomic_passthrough(ros_env, emulator):
    emu, bridge, probe = _rest_bridge(ros_env, emulator, "ugv_y", holonomic="true")
    probe.cmd = (0.2, 0.1, -0.15)                    # (v, w, vy)
    assert probe.spin_until(lambda: bool(_posts_with(emu, [0.2, -0.15, 0.1])), 15.0), bridge.log()
    assert probe.spin_until(_last_wheels_close(probe, _wheels_of(0.2, -0.15, 0.1)), 10.0)


def test_rest_stale_and_future_stamps_never_move_the_robot(ros_env, emulator):
    """Issue #13 item 6: cmd_vel stamped 1 h old, at 0, or 1 year ahead is refused, counted, logged."""
    emu, bridge, probe = _rest_bridge(ros_env, emulator, "ugv_t")
    t0 = time.monotonic()
    for offset, key, v in ((-3600.0, "refused_stale", 0.21), (-1e12, "refused_stale", 0.22),
                           (365 * 86400.0, "refused_future", 0.23)):
        probe.stamp_offset_s = offset                 # -1e12 s: clamped to stamp 0
        base = int(probe.diag_values().get(key, 0))
        probe.cmd = (v, 0.3)
        assert probe.spin_until(lambda key=key, base=base: int(probe.diag_values().get(key, 0)) >= base + 20, 30.0), bridge.log()
        assert not _posts_with(emu, [v, 0.0, 0.3])
    assert not any(r.body != [0.0, 0.0, 0.0] for r in emu.omnidrive_requests(t0))
    assert probe.spin_until(lambda: "cmd_vel refused (stale" in bridge.log()
                            and "cmd_vel refused (future" in bridge.log(), 10.0), bridge.log()
    probe.stamp_offset_s, probe.cmd = 0.0, (0.24, 0.3)   # a fresh command moves it
    assert probe.spin_until(lambda: bool(_posts_with(emu, [0.24, 0.0, 0.3])), 15.0)


def test_rest_login_with_sid(ros_env, emulator, tmp_path):
    emu = emulator(sid="k3y")
    start, probe_for = ros_env
    anon = start("ugv_l", params=_rest_params(emu))
    probe = probe_for("ugv_l")
    _wait_discovery(probe, anon)
    assert probe.spin_until(lambda: "login refused" in (probe.diag[-1][1].status[0].message if probe.diag else ""),
                            20.0), anon.log()
    assert probe.diag[-1][1].status[0].level == b"\x02" and "k3y" not in anon.log()
    anon.close()
    (tmp_path / "sid").write_text("k3y\n")
    bridge = start("ugv_l", params=_rest_params(emu, sid_file=str(tmp_path / "sid")))
    probe.cmd = (0.1, 0.1)
    assert probe.spin_until(lambda: bool(_posts_with(emu, [0.1, 0.0, 0.1])), 30.0), bridge.log()
    assert "k3y" not in bridge.log()


def test_rest_http_400_is_command_rejected(ros_env, emulator):
    emu = emulator(reject_above=0.1)                  # a robot whose own bounds are tighter than ours
    start, probe_for = ros_env
    bridge = start("ugv_j", params=_rest_params(emu))
    probe = probe_for("ugv_j")
    _wait_discovery(probe, bridge)
    probe.cmd = (0.2, 0.0)
    assert probe.spin_until(lambda: bool(probe.diag) and "rejected" in probe.diag[-1][1].status[0].message, 20.0)
    msg = probe.diag[-1][1].status[0].message
    assert "HTTP 400" in msg and "[0.2, 0.0, 0.0]" in msg and "unreachable" not in msg
    assert int(probe.diag_values()["rejected"]) >= 1


def test_rest_server_down_and_back_then_sigint_sends_zero(ros_env, emulator):
    emu, bridge, probe = _rest_bridge(ros_env, emulator, "ugv_d")
    probe.cmd = (0.3, -0.2)
    assert probe.spin_until(lambda: bool(_posts_with(emu, [0.3, 0.0, -0.2])), 10.0), bridge.log()
    emu.stop()                                        # the robot goes away
    assert probe.spin_until(lambda: bool(probe.diag) and probe.diag[-1][1].status[0].level == b"\x02", 20.0)
    msg = probe.diag[-1][1].status[0].message      # refused connections; a request cut in flight: its deadline
    assert msg.startswith(("robot unreachable", "request deadline exceeded")), msg
    emu.start()                                       # back on the same port
    t_up = time.monotonic()
    assert probe.spin_until(lambda: bool(_posts_with(emu, [0.3, 0.0, -0.2], since=t_up)), 15.0), bridge.log()
    assert probe.spin_until(lambda: probe.diag_values().get("reconnects") not in (None, "0"), 10.0)
    bridge.signal(signal.SIGINT)
    assert probe.spin_until(lambda: not bridge.alive(), 15.0)
    assert bridge.proc.returncode == 0, bridge.log()
    assert emu.omnidrive_requests()[-1].body == [0.0, 0.0, 0.0], "last POST is not zero"


def test_rest_trickling_server_shows_error_and_shutdown_is_prompt(ros_env, emulator):
    """Issue #13 item 7: a server answering one byte per 0.15 s is an ERROR within the request deadline,
    and SIGINT ends the bridge promptly (exit 4: zero could not be delivered; the robot's timeout stops it)."""
    emu, bridge, probe = _rest_bridge(ros_env, emulator, "ugv_z", diagnostics_rate_hz=0.2)
    probe.cmd = (0.2, 0.1)
    # healthy first (on a loaded machine even the healthy server can miss a 0.2 s deadline now and then)
    assert probe.spin_until(lambda: bool(_posts_with(emu, [0.2, 0.0, 0.1])) and bool(probe.diag)
                            and probe.diag[-1][1].status[0].level == b"\x00", 60.0)
    n = len(probe.diag)
    emu.slow_byte_s = 0.15                                      # the server starts to trickle
    t_slow = time.monotonic()
    assert probe.spin_until(lambda: any(d.status[0].level == b"\x02" for _, d in probe.diag[n:]), 20.0)
    t_err = next(t for t, d in probe.diag[n:] if d.status[0].level == b"\x02")
    assert "deadline" in probe.diag[-1][1].status[0].message
    t_sig = time.monotonic()
    bridge.signal(signal.SIGINT)
    assert probe.spin_until(lambda: not bridge.alive(), 30.0)
    t_exit = time.monotonic()
    assert bridge.proc.returncode == 4 and "could not send zero" in bridge.log()
    print(f"\n[robotino_bridge] trickling server: ERROR on /diagnostics {1000 * (t_err - t_slow):.0f} ms after it "
          f"began (deadline 200 ms; periodic diagnostics every 5 s); SIGINT -> exit {1000 * (t_exit - t_sig):.0f} ms")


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
