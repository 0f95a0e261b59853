"""Node ``robotino_bridge``: ``cmd_vel`` -> Festo Robotino omni-drive (eq. 53), one per robot.

Runs in the robot's namespace (``-r __ns:=/robotino1``).  Parameters and their
sources: :mod:`uav_ugv_formation.ros.robotino_params`; what is sent for a
command: :class:`core.robotino_command.CommandShaper` (admission of stamps,
e-stop/bumper latches, watchdog, saturation keeping the path, the ramp); the
REST loops: :mod:`uav_ugv_formation.drivers.robotino_rest`.

Every control tick (``send_rate_hz``) and on every ``cmd_vel``: the shaped
twist (v_x, v_y, w) (v_y = 0 unless ``holonomic``) goes to (53), published as
``wheel_speeds`` (JointState, rad/s at the wheel) and ``motor_speeds_rpm``;
backend ``rest`` POSTs it to the robot, and publishes each body actually
POSTed on ``cmd_vel_sent`` (TwistStamped), the robot's odometry (anchored at
``initial_pose``, covariance set) on ``odom`` and ``odom -> base_link`` on
/tf where tf2_msgs is installed, the bumper on ``bumper``, the distance
sensors on ``ir_scan`` and the battery on ``battery``.  /diagnostics: at
``diagnostics_rate_hz`` and at once when its level changes.

Under ``run_scenario.sh --robots`` (:mod:`ros.recorder_gate`): with
``wait_for_recorder_topics`` set it publishes none of its topics (and holds zero)
until the recorder records every listed topic; with ``stats_dir`` set it writes
how many messages it published on each of them at exit. Every publisher of
those topics then waits (1 s in all at most) for the subscribers' acknowledgements.

Exit status: 0 after SIGINT/SIGTERM with zero acknowledged by the robot;
2 on a bad parameter (one line naming it); 4 when zero could not be delivered
at shutdown (the robot's own 500 ms timeout then stops it).
"""
from __future__ import annotations

import math
import sys
import threading
import time
from typing import Any, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState, JointState, LaserScan
from std_msgs.msg import Bool

from ..core.robotino import body_to_wheel_speeds, rad_s_to_motor_rpm
from ..core.robotino_command import CommandShaper
from ..core.se2 import OdometryAnchor
from ..core.status import ExitStatus
from ..drivers.robotino_payloads import OdometryReading, PowerReading, RestError, ir_distance
from ..drivers.robotino_rest import RobotinoRestDriver
from ..ros import robotino_convert as rc
from ..ros import topics
from ..ros.convert import stamp_ns
from ..ros.node_base import run_many
from ..ros.recorder_gate import GatedPublisher, RecorderGate, write_published
from ..ros.robotino_params import DEFAULTS, bridge_config

NODE_NAME = "robotino_bridge"
JOINT_NAMES = ("wheel0_joint", "wheel1_joint", "wheel2_joint")
ACK_WAIT_S = 1.0      # at shutdown, after zero went to the robot: wait this long at most for the last acknowledgements
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class RobotinoBridge(Node):
    exit_code: Optional[int] = None       # runs until stopped; set by on_shutdown (ros.node_base.run_many)

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        for name, value in DEFAULTS.items():
            self.declare_parameter(name, value)
        p = self.p = {name: self.get_parameter(name).value for name in DEFAULTS}
        cfg = self.cfg = bridge_config(p)
        self.geom, self.gear = cfg.geom, cfg.model.gear_ratio
        self.send_period = 1.0 / float(p["send_rate_hz"])
        self.shaper = CommandShaper(cfg.geom, cfg.bounds, cfg.ramp, float(p["watchdog_timeout"]), cfg.admission,
                                    max_dt=max(0.1, 2 * self.send_period))
        self.shaper.hold_until = time.monotonic() + float(p["startup_hold_s"])
        self._lock = threading.Lock()   # shaper state: executor callbacks + REST bumper thread
        self.anchor = OdometryAnchor(cfg.initial_pose, bool(p["odom_origin_at_start"]))
        ns = self.get_namespace().strip("/")
        prefix = f"{ns}/" if ns else ""
        self.odom_frame = str(p["odom_frame"]) or f"{prefix}odom"
        self.base_frame = str(p["base_frame"]) or f"{prefix}base_link"
        rest = p["backend"] == "rest"
        wanted = [t for t in p["wait_for_recorder_topics"] if t]
        self.gate = RecorderGate(self, wanted, float(p["match_settle_s"]), float(p["wait_for_recorder_s"])) \
            if wanted else None
        self.published: dict[str, int] = {}
        self.gated: list[GatedPublisher] = []
        lock = threading.Lock()
        gate_open = self.gate.is_open if self.gate is not None else (lambda: True)

        def pub(msg_type, topic):       # the topics of ros/topics.py: gated and counted (the recording check)
            self.gated.append(GatedPublisher(self.create_publisher(msg_type, topic, 10), gate_open, lock,
                                             self.published))
            return self.gated[-1]

        self.pub_wheels = pub(JointState, topics.WHEEL_SPEEDS)
        self.pub_rpm = pub(JointState, topics.MOTOR_SPEEDS_RPM)
        self.pub_sent = pub(TwistStamped, topics.CMD_VEL_SENT)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_odom = pub(Odometry, topics.ODOM) if rest else None
        self.pub_bumper = pub(Bool, topics.BUMPER) if rest and p["bumper_rate_hz"] > 0 else None
        self.pub_ir = pub(LaserScan, topics.IR_SCAN) if rest and p["ir_rate_hz"] > 0 else None
        self.pub_battery = pub(BatteryState, topics.BATTERY) if rest and p["battery_rate_hz"] > 0 else None
        self.pub_tf, self.tf_status = self._tf_publisher(rest and bool(p["publish_tf"]))
        if cfg.stamped:
            self.create_subscription(TwistStamped, topics.CMD_VEL, self._on_stamped, 10)
        else:
            self.get_logger().warning("unstamped cmd_vel (allow_unstamped): stale or replayed commands are not refused")
            self.create_subscription(Twist, topics.CMD_VEL, lambda m: self._on_cmd(m, None), 10)
        # estop: latched (the supervisor's transient-local publisher) and volatile publishers alike
        self.create_subscription(Bool, topics.ESTOP, self._on_estop, LATCHED)
        self.create_subscription(Bool, topics.ESTOP, self._on_estop, 10)
        self.driver: Optional[RobotinoRestDriver] = None
        if rest:
            sensors = (("odometry", p["odom_rate_hz"], self._on_odometry), ("distances", p["ir_rate_hz"], self._on_ir),
                       ("power", p["battery_rate_hz"], self._on_power))
            self.driver = RobotinoRestDriver(
                str(p["host"]), int(p["port"]), send_rate_hz=float(p["send_rate_hz"]), sid=cfg.sid,
                request_timeout=float(p["request_timeout"]), hold_timeout=float(p["watchdog_timeout"]) + self.send_period,
                idle_after=int(p["idle_zero_posts"]), stop_after=int(p["stop_zero_posts"]), backoff_initial=float(p["backoff_initial"]),
                backoff_max=float(p["backoff_max"]), bumper_rate_hz=float(p["bumper_rate_hz"]), on_bumper=self._on_bumper,
                sensors=sensors, on_error=self._on_rest_error, on_recovered=self._on_rest_recovered,
                on_sent=self._on_sent)
        steady = Clock(clock_type=ClockType.STEADY_TIME)  # the watchdog ticks with use_sim_time and no /clock
        self.create_timer(self.send_period, self._step, clock=steady)
        if p["diagnostics_rate_hz"] > 0:
            self.create_timer(1.0 / p["diagnostics_rate_hz"], self._publish_diagnostics, clock=steady)
        self._diag_level = DiagnosticStatus.OK
        self._refusal_logged: dict[str, float] = {}
        self._closed = False
        if self.driver is not None:
            self.driver.start()
        m = cfg.model
        where = f" http://{p['host']}:{p['port']}" if rest else ""
        self.get_logger().info(
            f"backend={p['backend']}{where} "
            f"model={m.name} R_w={m.wheel_radius} L={m.center_to_wheel} gear={m.gear_ratio} ({m.source}); limits "
            f"{cfg.bounds.max_linear} m/s {cfg.bounds.max_angular} rad/s {cfg.bounds.max_motor_rpm:g} rpm, ramp "
            f"{cfg.ramp.linear} m/s^2 {cfg.ramp.angular} rad/s^2; login {'sid set' if cfg.sid else 'none'}; tf {self.tf_status}")

    def _tf_publisher(self, wanted: bool) -> tuple[Any, str]:
        if not wanted:
            return None, "off"
        try:
            from tf2_msgs.msg import TFMessage   # lazily: not every install builds tf2_msgs
        except ImportError:
            self.get_logger().warning("tf2_msgs is not installed: odom -> base_link is NOT broadcast on /tf "
                                      f"(the pose is on {self.get_namespace().rstrip('/')}/odom)")
            return None, "absent (tf2_msgs not installed)"
        return (self.create_publisher(TFMessage, "/tf", 10), TFMessage), "on"

    # -- inputs ---------------------------------------------------------------------------------------
    def _on_stamped(self, msg: TwistStamped) -> None:
        self._on_cmd(msg.twist, stamp_ns(msg.header.stamp))

    def _on_cmd(self, twist: Twist, stamp: Optional[int]) -> None:
        vy = float(twist.linear.y) if self.p["holonomic"] else 0.0
        now_ns = self.get_clock().now().nanoseconds
        with self._lock:
            verdict = self.shaper.command(float(twist.linear.x), vy, float(twist.angular.z), time.monotonic(),
                                          stamp, now_ns if stamp is not None else None)
        if verdict != "ok":
            now = time.monotonic()
            if now - self._refusal_logged.get(verdict, -math.inf) > 2.0:     # throttled per kind
                self._refusal_logged[verdict] = now
                age = "" if stamp is None else f", stamp {(now_ns - stamp) * 1e-9:+.3f} s old"
                self.get_logger().warning(f"cmd_vel refused ({verdict}{age}): it does not move the robot "
                                          f"(counted in /diagnostics)")
            return
        self._step()

    def _on_estop(self, msg: Bool) -> None:
        with self._lock:
            was = self.shaper.estop
            self.shaper.set_estop(msg.data)
        if msg.data and not was:
            self.get_logger().warning("estop ENGAGED: zero latched")
        elif was and not msg.data:
            self.get_logger().info("estop released")
        self._step()

    def _on_bumper(self, pressed: bool) -> None:   # REST bumper thread
        with self._lock:
            newly = self.shaper.set_bumper(pressed)
        if self.pub_bumper is not None and not self._closed:
            self.pub_bumper.publish(Bool(data=bool(pressed)))
        if newly:
            self.get_logger().warning("bumper pressed: zero latched until released and a new cmd_vel")
            self._step()

    def _on_odometry(self, r: OdometryReading) -> None:   # REST sensor thread
        if self._closed or (r.seq is not None and r.seq == self.anchor.last_seq):
            return
        pose, restarted = self.anchor.pose((r.x, r.y, r.phi), r.seq)
        if restarted:
            self.get_logger().error("the robot's odometry restarted (seq went back): re-anchored at the last pose")
        stamp = self.get_clock().now().to_msg()
        sent = self.pub_odom.publish(rc.odometry_msg(stamp, self.odom_frame, self.base_frame, pose, r,
                                                     self.p["odom_pose_covariance_diagonal"],
                                                     self.p["odom_twist_covariance_diagonal"]))
        if self.pub_tf is not None and sent:
            pub, tf_type = self.pub_tf
            pub.publish(tf_type(transforms=[rc.transform_msg(stamp, self.odom_frame, self.base_frame, pose)]))

    def _on_ir(self, readings: list[float]) -> None:
        if not self._closed:
            d = [ir_distance(v, self.p["ir_unit"]) for v in readings]
            self.pub_ir.publish(rc.ir_scan_msg(self.get_clock().now().to_msg(), self.base_frame, d,
                                               1.0 / self.p["ir_rate_hz"]))

    def _on_power(self, reading: PowerReading) -> None:
        if not self._closed:
            self.pub_battery.publish(rc.battery_msg(self.get_clock().now().to_msg(), self.base_frame, reading))

    def _on_sent(self, body: tuple[float, float, float], _t: float) -> None:   # REST drive thread
        if not self._closed:
            self.pub_sent.publish(rc.twist_stamped(self.get_clock().now().to_msg(), self.base_frame, body))

    def _on_rest_error(self, channel: str, exc: RestError, total: int) -> None:
        self.get_logger().warning(f"REST {channel}: {exc} (errors so far: {total}; retrying with backoff)",
                                  throttle_duration_sec=2.0)

    def _on_rest_recovered(self, channel: str, down_s: float) -> None:
        self.get_logger().info(f"REST {channel}: back after {down_s:.2f} s")

    # -- output ---------------------------------------------------------------------------------------
    def _step(self) -> None:
        with self._lock:
            if self._closed:
                return
            now = time.monotonic()
            if self.gate is not None and not self.gate.is_open():     # the run has not begun: hold zero
                self.shaper.hold_until = max(self.shaper.hold_until, now + self.send_period)
            out = self.shaper.update(now)
        if out.episode_started is not None:
            s = out.episode_started
            self.get_logger().info(f"cmd_vel asks {s.ratio:.2f}x what the robot can do ({s.binding} limit): sent "
                                   f"scaled by {s.scale:.3f}, path kept (logged once per episode)")
        self._emit(out.twist, out.stop)
        if self._level() != self._diag_level:
            self._publish_diagnostics()

    def _emit(self, twist: tuple[float, float, float], stop: bool) -> None:
        phid = body_to_wheel_speeds(*twist, self.geom)
        stamp = self.get_clock().now().to_msg()
        for pub, values in ((self.pub_wheels, phid), (self.pub_rpm, rad_s_to_motor_rpm(phid, self.gear))):
            js = JointState(name=list(JOINT_NAMES), velocity=[float(v) for v in values])
            js.header.stamp = stamp
            pub.publish(js)
        if self.driver is not None:
            self.driver.set_command(*twist, stop=stop)
        else:
            self.pub_sent.publish(rc.twist_stamped(stamp, self.base_frame, twist))

    def _level(self) -> int:
        snap = self.driver.stats.snapshot() if self.driver is not None else None
        return rc.diagnostics_level(snap, self.shaper.reason)

    def _publish_diagnostics(self) -> None:
        with self._lock:
            s = self.shaper
            values: dict[str, Any] = {"backend": self.p["backend"], "reason": s.reason, "estop": s.estop,
                                      "bumper_latched": s.bumper_latched, "watchdog_trips": s.watchdog_trips,
                                      "sent": list(s.out), "saturation_episodes": s.episodes,
                                      "saturation_peak_ratio": round(s.peak_ratio, 4),
                                      **{f"refused_{k}": n for k, n in s.refused.items()}, "tf": self.tf_status}
        hw = f"robotino@{self.p['host']}:{self.p['port']}" if self.driver else "robotino (topic backend)"
        snap = self.driver.stats.snapshot() if self.driver is not None else None
        arr = rc.diagnostics_msg(self.get_clock().now().to_msg(), f"{self.get_fully_qualified_name()}: robotino drive",
                                 hw, values, snap)
        self._diag_level = arr.status[0].level
        self.pub_diag.publish(arr)

    def on_shutdown(self) -> None:
        """Zero to the robot (:meth:`shutdown_zero`): exit 0 when it was acknowledged, else 4."""
        self.exit_code = ExitStatus.SUCCESS if self.shutdown_zero() else ExitStatus.NODE_FAILURE

    def shutdown_zero(self, deadline_s: float = 0.5) -> bool:
        """Publish zero, send zero through the backend within ``deadline_s``, stop the REST loops."""
        with self._lock:
            if self._closed:
                return True
            self.shaper.stop_now()
        self._emit((0.0, 0.0, 0.0), True)
        self._closed = True      # from here on no callback (executor or REST thread) publishes
        ok = True
        if self.driver is not None:
            ok = self.driver.stop(send_zero=True, deadline_s=deadline_s)
            if ok:
                self.get_logger().info("zero sent to the robot")
            else:
                self.get_logger().error("could not send zero to the robot (it stops by itself after 500 ms)")
        for g in self.gated:
            g.freeze()
        if self.p["stats_dir"]:
            write_published(str(self.p["stats_dir"]), self.get_fully_qualified_name(), self.published)
        end = time.monotonic() + ACK_WAIT_S     # the last messages reach the recorder (and the rest)
        for g in self.gated:
            g.pub.wait_for_all_acked(Duration(seconds=max(0.0, end - time.monotonic())))
        return ok


def main(args: Optional[list[str]] = None) -> int:
    """Spin the bridge until SIGINT/SIGTERM (``ros.node_base.run_many``); bad parameter values or types: one line, 2."""
    return run_many([RobotinoBridge], args, bad_parameter=(Exception,))


if __name__ == "__main__":
    sys.exit(main())
