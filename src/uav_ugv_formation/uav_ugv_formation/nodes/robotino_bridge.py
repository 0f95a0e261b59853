"""Node ``robotino_bridge``: a unicycle ``cmd_vel`` -> Festo Robotino omni-drive (eq. 53).

One per robot, in its namespace (``-r __ns:=/robotino1``).  The maths is in
:mod:`uav_ugv_formation.core.robotino`; this node only wires it up.

Data flow, every control tick (``send_rate_hz``) and on every ``cmd_vel``:

1. the last command (v, w) (geometry_msgs/TwistStamped, or Twist with
   ``cmd_vel_stamped: false``; linear.y is ignored, v_y = 0) is saturated by
   :func:`saturate_unicycle`: one common factor on v and w so the curvature
   w/v is kept while |v| <= max_linear_speed, |w| <= max_angular_speed and
   every motor |rpm| <= max_motor_rpm;
2. it is rate-limited towards that target by max_linear_accel and
   max_angular_accel, again with one common factor on (dv, dw), so the path
   of (v, w) is a straight segment (from rest the curvature is kept too);
3. eq. (53) with v_y = 0, :func:`unicycle_to_wheel_speeds`, gives the three
   wheel speeds, published as sensor_msgs/JointState on ``wheel_speeds``
   (``velocity`` in rad/s at the wheel, names ``wheel0_joint``,
   ``wheel1_joint``, ``wheel2_joint`` for the wheels at wheel_angles_deg,
   default 60, 180, 300 deg); when gear_ratio > 0, the motor speeds in rpm
   go on ``motor_speeds_rpm`` (JointState, same names, ``velocity`` in rpm);
4. backend ``topic``: nothing more; backend ``rest``: (v, 0, w) goes to a
   Robotino 4 as ``POST /data/omnidrive`` from a background thread
   (:mod:`uav_ugv_formation.ros.robotino_rest`), re-sent at send_rate_hz;
   ``GET /data/odometry`` is published as nav_msgs/Odometry on ``odom``
   (``<ns>/odom`` -> ``<ns>/base_link``; the pose is ``initial_pose`` (+) the
   robot's odometry, the twist is in the robot frame) and ``GET /data/bumper``
   stops it.

Safety (all of them bypass the acceleration limit: they stop at once):

* watchdog: zero when no ``cmd_vel`` has arrived for watchdog_timeout (0.2 s);
* ``estop`` (std_msgs/Bool): true stops and latches zero, false releases;
* bumper (rest backend): a press stops and latches zero until the bumper
  reads released *and* a new ``cmd_vel`` arrives after that;
* the REST thread replaces a command the node has not refreshed for
  watchdog_timeout + one tick by zero (a stalled executor cannot keep the
  robot driving), and the robot itself stops after 200 ms without a POST;
* on shutdown, SIGINT (Ctrl-C) or SIGTERM: zero is published on
  ``wheel_speeds`` and POSTed through the backend before the process exits.
"""
from __future__ import annotations

import gc
import math
import signal
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from uav_ugv_formation.core.robotino import (
    DEFAULT_CENTER_TO_WHEEL, DEFAULT_GEAR_RATIO, DEFAULT_WHEEL_ANGLES_DEG, DEFAULT_WHEEL_RADIUS,
    RobotinoGeometry, rad_s_to_motor_rpm, saturate_unicycle, unicycle_to_wheel_speeds)
from uav_ugv_formation.ros import topics
from uav_ugv_formation.ros.executor import LeanExecutor
from uav_ugv_formation.ros.robotino_rest import MIN_SEND_RATE_HZ, OdometryReading, RobotinoRestDriver

NODE_NAME = "robotino_bridge"
JOINT_NAMES = ("wheel0_joint", "wheel1_joint", "wheel2_joint")
MOTOR_RPM_TOPIC = "motor_speeds_rpm"
DIAGNOSTICS_TOPIC = "/diagnostics"

# Defaults; sources in README "Driving a real Robotino".
DEFAULTS: dict[str, Any] = {
    "wheel_radius": DEFAULT_WHEEL_RADIUS,            # m, REC API2 OmniDriveModel
    "center_to_wheel": DEFAULT_CENTER_TO_WHEEL,      # m, REC API2 OmniDriveModel
    "wheel_angles_deg": list(DEFAULT_WHEEL_ANGLES_DEG),
    "gear_ratio": DEFAULT_GEAR_RATIO,                # motor : wheel, REC API2 OmniDriveModel
    "max_motor_rpm": 3000.0,                         # conservative choice, no public figure found
    "max_linear_speed": 0.5,                         # m/s, openrobotino robotino_node.launch
    "max_angular_speed": 3.0,                        # rad/s, openrobotino robotino_node.launch
    "max_linear_accel": 1.0,                         # m/s^2, our choice (0 = no limit)
    "max_angular_accel": 4.0,                        # rad/s^2, our choice (0 = no limit)
    "watchdog_timeout": 0.2,                         # s
    "cmd_vel_stamped": True,
    "backend": "topic",                              # topic | rest
    "host": "192.168.0.1",                           # Robotino access-point address
    "port": 80,                                      # Robotino web server
    "send_rate_hz": 20.0,                            # >= 10 (robot stops after 200 ms)
    "odom_rate_hz": 20.0,                            # 0 = no odometry polling
    "bumper_rate_hz": 10.0,                          # 0 = no bumper polling
    "request_timeout": 0.2,                          # s, per HTTP request
    "backoff_initial": 0.05,                         # s, first retry delay after an error
    "backoff_max": 1.0,                              # s, cap of the exponential backoff
    "initial_pose": [0.0, 0.0, 0.0],                 # x, y, theta of the robot's odometry origin in odom_frame
    "odom_frame": "",                                # "" -> "<ns>/odom"
    "base_frame": "",                                # "" -> "<ns>/base_link"
    "diagnostics_rate_hz": 1.0,
}


@dataclass(frozen=True)
class Limits:
    max_motor_rpm: float
    gear_ratio: float
    max_linear_speed: float
    max_angular_speed: float
    max_linear_accel: float
    max_angular_accel: float


def _bounded(limit: float) -> bool:
    return limit > 0 and math.isfinite(limit)


class CommandShaper:
    """Saturation, acceleration limit, watchdog and latches; pure, time passed in (seconds)."""

    def __init__(self, geom: RobotinoGeometry, limits: Limits, watchdog_timeout: float,
                 max_dt: float = 0.25) -> None:
        self.geom, self.limits = geom, limits
        self.watchdog_timeout, self.max_dt = watchdog_timeout, max_dt
        self.cmd = (0.0, 0.0)
        self.cmd_time: Optional[float] = None
        self.v, self.w = 0.0, 0.0
        self.t_update: Optional[float] = None
        self.estop = False
        self.bumper_latched = False
        self.bumper_cleared = False
        self.reason = "idle"
        self.watchdog_trips = 0

    def command(self, v: float, w: float, now: float) -> bool:
        """A new cmd_vel; False (and treated as zero) when not finite."""
        ok = math.isfinite(v) and math.isfinite(w)
        self.cmd = (v, w) if ok else (0.0, 0.0)
        self.cmd_time = now
        if self.bumper_latched and self.bumper_cleared:
            self.bumper_latched = self.bumper_cleared = False
        return ok

    def set_estop(self, active: bool) -> None:
        self.estop = bool(active)

    def set_bumper(self, pressed: bool) -> bool:
        """Bumper reading; True when it newly latched a stop."""
        if pressed:
            newly = not self.bumper_latched
            self.bumper_latched, self.bumper_cleared = True, False
            return newly
        if self.bumper_latched:
            self.bumper_cleared = True
        return False

    def target(self, now: float) -> tuple[float, float, str]:
        if self.estop:
            return 0.0, 0.0, "estop"
        if self.bumper_latched:
            return 0.0, 0.0, "bumper"
        if self.cmd_time is None:
            return 0.0, 0.0, "idle"
        if now - self.cmd_time > self.watchdog_timeout:
            return 0.0, 0.0, "watchdog"
        lim = self.limits
        v, w, _ = saturate_unicycle(self.cmd[0], self.cmd[1], self.geom, lim.max_motor_rpm,
                                    lim.gear_ratio, lim.max_linear_speed, lim.max_angular_speed)
        return v, w, "cmd"

    def update(self, now: float) -> tuple[float, float]:
        vt, wt, reason = self.target(now)
        if reason == "watchdog" and self.reason == "cmd":
            self.watchdog_trips += 1
        self.reason = reason
        dt = 0.0 if self.t_update is None else min(max(now - self.t_update, 0.0), self.max_dt)
        self.t_update = now
        if reason != "cmd":          # safety stops are immediate
            self.v, self.w = 0.0, 0.0
            return self.v, self.w
        dv, dw = vt - self.v, wt - self.w
        scale = 1.0
        if _bounded(self.limits.max_linear_accel) and abs(dv) > 0:
            scale = min(scale, self.limits.max_linear_accel * dt / abs(dv))
        if _bounded(self.limits.max_angular_accel) and abs(dw) > 0:
            scale = min(scale, self.limits.max_angular_accel * dt / abs(dw))
        self.v, self.w = self.v + scale * dv, self.w + scale * dw
        return self.v, self.w

    def stop_now(self) -> None:
        self.v, self.w, self.reason = 0.0, 0.0, "shutdown"


class RobotinoBridge(Node):
    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        for name, value in DEFAULTS.items():
            self.declare_parameter(name, value)
        p = {name: self.get_parameter(name).value for name in DEFAULTS}
        self.params = p
        backend = str(p["backend"])
        if backend not in ("topic", "rest"):
            raise ValueError(f"backend must be 'topic' or 'rest', not {backend!r}")
        if not float(p["send_rate_hz"]) >= MIN_SEND_RATE_HZ:
            raise ValueError(f"send_rate_hz must be >= {MIN_SEND_RATE_HZ:g} (the robot stops after 200 ms)")
        if not float(p["watchdog_timeout"]) > 0:
            raise ValueError("watchdog_timeout must be > 0")
        angles = tuple(float(a) for a in p["wheel_angles_deg"])
        self.geom = RobotinoGeometry(float(p["wheel_radius"]), float(p["center_to_wheel"]), angles)
        self.limits = Limits(float(p["max_motor_rpm"]), float(p["gear_ratio"]),
                             float(p["max_linear_speed"]), float(p["max_angular_speed"]),
                             float(p["max_linear_accel"]), float(p["max_angular_accel"]))
        self.send_period = 1.0 / float(p["send_rate_hz"])
        self.shaper = CommandShaper(self.geom, self.limits, float(p["watchdog_timeout"]),
                                    max_dt=max(0.1, 2 * self.send_period))
        self._lock = threading.Lock()   # shaper state: executor callbacks + REST sensor thread
        pose0 = [float(x) for x in p["initial_pose"]]
        if len(pose0) != 3 or not all(math.isfinite(x) for x in pose0):
            raise ValueError("initial_pose must be [x, y, theta]")
        self.initial_pose = (pose0[0], pose0[1], pose0[2])
        ns = self.get_namespace().strip("/")
        prefix = f"{ns}/" if ns else ""
        self.odom_frame = str(p["odom_frame"]) or f"{prefix}odom"
        self.base_frame = str(p["base_frame"]) or f"{prefix}base_link"

        self.pub_wheels = self.create_publisher(JointState, topics.WHEEL_SPEEDS, 10)
        self.pub_rpm = (self.create_publisher(JointState, MOTOR_RPM_TOPIC, 10)
                        if self.limits.gear_ratio > 0 else None)
        self.pub_odom = self.create_publisher(Odometry, topics.ODOM, 10) if backend == "rest" else None
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        if bool(p["cmd_vel_stamped"]):
            self.create_subscription(TwistStamped, topics.CMD_VEL, lambda m: self._on_cmd(m.twist), 10)
        else:
            self.create_subscription(Twist, topics.CMD_VEL, self._on_cmd, 10)
        self.create_subscription(Bool, topics.ESTOP, self._on_estop, 10)

        self.driver: Optional[RobotinoRestDriver] = None
        if backend == "rest":
            self.driver = RobotinoRestDriver(
                str(p["host"]), int(p["port"]), send_rate_hz=float(p["send_rate_hz"]),
                odom_rate_hz=float(p["odom_rate_hz"]), bumper_rate_hz=float(p["bumper_rate_hz"]),
                request_timeout=float(p["request_timeout"]),
                hold_timeout=float(p["watchdog_timeout"]) + self.send_period,
                backoff_initial=float(p["backoff_initial"]), backoff_max=float(p["backoff_max"]),
                on_odometry=self._on_odometry, on_bumper=self._on_bumper,
                on_error=self._on_rest_error, on_recovered=self._on_rest_recovered)
        # steady-clock timers: the watchdog must tick even with use_sim_time and no /clock
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.send_period, self._tick, clock=steady)
        if float(p["diagnostics_rate_hz"]) > 0:
            self.create_timer(1.0 / float(p["diagnostics_rate_hz"]), self._publish_diagnostics, clock=steady)
        self._last_odom_seq: Optional[int] = None
        self._invalid_cmds = 0
        self._closed = False
        if self.driver is not None:
            self.driver.start()
        where = f" http://{p['host']}:{p['port']}" if backend == "rest" else ""
        self.get_logger().info(
            f"backend={backend}{where} "
            f"R_w={self.geom.wheel_radius} L={self.geom.center_to_wheel} angles={list(angles)} "
            f"gear={self.limits.gear_ratio} max_rpm={self.limits.max_motor_rpm} "
            f"watchdog={self.shaper.watchdog_timeout}s send={float(p['send_rate_hz']):g}Hz")

    # -- inputs -------------------------------------------------------------------------------
    def _on_cmd(self, twist: Twist) -> None:
        with self._lock:
            ok = self.shaper.command(float(twist.linear.x), float(twist.angular.z), time.monotonic())
        if not ok:
            self._invalid_cmds += 1
            self.get_logger().warning("non-finite cmd_vel treated as zero", throttle_duration_sec=2.0)
        self._step()

    def _on_estop(self, msg: Bool) -> None:
        with self._lock:
            was = self.shaper.estop
            self.shaper.set_estop(msg.data)
        # (one call site per severity: rclpy refuses a severity change at the same call site)
        if msg.data and not was:
            self.get_logger().warning("estop ENGAGED: zero latched")
        elif was and not msg.data:
            self.get_logger().info("estop released")
        self._step()

    def _on_bumper(self, pressed: bool) -> None:   # REST sensor thread
        with self._lock:
            newly = self.shaper.set_bumper(pressed)
        if newly:
            self.get_logger().warning("bumper pressed: zero latched until released and a new cmd_vel")
            self._step()

    def _on_odometry(self, r: OdometryReading) -> None:   # REST sensor thread
        if r.seq is not None and r.seq == self._last_odom_seq:
            return
        self._last_odom_seq = r.seq
        m = Odometry()
        m.header.stamp = self.get_clock().now().to_msg()
        m.header.frame_id, m.child_frame_id = self.odom_frame, self.base_frame
        # the robot's odometry starts at (0, 0, 0) where it was reset; initial_pose puts that origin
        # into odom_frame (the scenario's world), so the controller sees x0 (+) reading
        x0, y0, th0 = self.initial_pose
        c, s = math.cos(th0), math.sin(th0)
        phi = th0 + r.phi
        m.pose.pose.position.x, m.pose.pose.position.y = x0 + c * r.x - s * r.y, y0 + s * r.x + c * r.y
        m.pose.pose.orientation.z, m.pose.pose.orientation.w = math.sin(phi / 2), math.cos(phi / 2)
        m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z = r.vx, r.vy, r.omega
        if self.pub_odom is not None and not self._closed:
            self.pub_odom.publish(m)

    def _on_rest_error(self, channel: str, message: str, total: int) -> None:
        self.get_logger().warning(f"REST {channel}: {message} (errors so far: {total}; retrying with backoff)",
                                  throttle_duration_sec=2.0)

    def _on_rest_recovered(self, channel: str, down_s: float) -> None:
        self.get_logger().info(f"REST {channel}: back after {down_s:.2f} s")

    # -- output -------------------------------------------------------------------------------
    def _tick(self) -> None:
        self._step()

    def _step(self) -> None:
        with self._lock:
            if self._closed:
                return
            v, w = self.shaper.update(time.monotonic())
        self._emit(v, w)

    def _emit(self, v: float, w: float) -> None:
        phid = unicycle_to_wheel_speeds(v, w, self.geom)
        stamp = self.get_clock().now().to_msg()
        js = JointState()
        js.header.stamp = stamp
        js.name = list(JOINT_NAMES)
        js.velocity = [float(x) for x in phid]
        self.pub_wheels.publish(js)
        if self.pub_rpm is not None:
            rpm = JointState()
            rpm.header.stamp = stamp
            rpm.name = list(JOINT_NAMES)
            rpm.velocity = [float(x) for x in np.asarray(rad_s_to_motor_rpm(phid, self.limits.gear_ratio))]
            self.pub_rpm.publish(rpm)
        if self.driver is not None:
            self.driver.set_command(v, 0.0, w)

    def _publish_diagnostics(self) -> None:
        with self._lock:
            s = self.shaper
            state = {"reason": s.reason, "estop": s.estop, "bumper_latched": s.bumper_latched,
                     "watchdog_trips": s.watchdog_trips, "v": s.v, "w": s.w}
        st = DiagnosticStatus()
        st.name = f"{self.get_fully_qualified_name()}: robotino drive"
        st.hardware_id = (f"robotino@{self.params['host']}:{self.params['port']}"
                          if self.driver is not None else "robotino (topic backend)")
        st.level, st.message = DiagnosticStatus.OK, "ok"
        values: dict[str, Any] = {"backend": self.params["backend"], **state,
                                  "invalid_cmd_vel": self._invalid_cmds}
        if self.driver is not None:
            snap = self.driver.stats.snapshot()
            values.update({k: snap[k] for k in ("connected", "omnidrive_sent", "odometry_read",
                                                "bumper_read", "errors", "consecutive_errors",
                                                "reconnects", "stale_zeroed", "last_error")})
            if snap["consecutive_errors"] > 0:
                st.level, st.message = DiagnosticStatus.ERROR, "robot unreachable, retrying"
        if state["reason"] in ("estop", "bumper") and st.level == DiagnosticStatus.OK:
            st.level, st.message = DiagnosticStatus.WARN, f"stopped by {state['reason']}"
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [st]
        self.pub_diag.publish(arr)

    def shutdown_zero(self) -> bool:
        """Publish zero, send zero through the backend, stop the REST threads. Idempotent."""
        with self._lock:
            if self._closed:
                return True
            self._closed = True      # from here on no callback (executor or REST thread) emits
            self.shaper.stop_now()
        self._emit(0.0, 0.0)
        ok = True
        if self.driver is not None:
            ok = self.driver.stop(send_zero=True, deadline_s=1.0)
            if ok:
                self.get_logger().info("zero sent to the robot")
            else:
                self.get_logger().error("could not send zero to the robot (it stops by itself after 200 ms)")
        for pub in (self.pub_wheels, self.pub_rpm):
            if pub is not None:
                pub.wait_for_all_acked(Duration(seconds=0.5))
        return ok


def main(args: Optional[list[str]] = None) -> int:
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = RobotinoBridge()
    except Exception as exc:  # noqa: BLE001 - bad parameter values or types: one line, status 2
        print(f"[{NODE_NAME}] bad parameters: {type(exc).__name__}: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    stop = threading.Event()

    def on_signal(signum: int, _frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    executor = LeanExecutor()           # the graph's executor: every ready entity per wake-up
    executor.add_node(node)
    gc.collect()
    gc.freeze()                         # start-up objects out of the cyclic GC (no full-collection stalls)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    finally:
        node.shutdown_zero()
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
