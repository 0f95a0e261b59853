"""Messages of the Robotino bridge: REST readings and commands <-> ROS messages.

* :func:`odometry_msg`: nav_msgs/Odometry of a world pose and the robot-frame
  twist, with the configured covariance diagonals (6 each, x y z roll pitch
  yaw; z, roll and pitch are not measured by a planar robot, hence 1e6 by
  default, as ros2_controllers' diff_drive_controller does with its
  ``pose_covariance_diagonal``);
* :func:`transform_msg`: the same pose as ``odom -> base_link``
  geometry_msgs/TransformStamped, for /tf;
* :func:`ir_scan_msg`: the nine distance sensors as one sensor_msgs/LaserScan,
  sensor i at 2 pi i / 9 (40 deg steps counter-clockwise from forward, api2
  ``DistanceSensorArrayImpl``), range 0.04-0.41 m, +inf where nothing is in
  range (REP 117);
* :func:`battery_msg`: sensor_msgs/BatteryState of ``/data/powermanagement``;
* :func:`twist_stamped`: the command actually sent (``cmd_vel_sent``);
* :func:`diagnostics_msg`: the bridge's /diagnostics status: ERROR while REST
  requests fail (the message names the kind and the last error), WARN while an
  e-stop or the bumper holds the robot, OK otherwise.
"""
from __future__ import annotations

import math
from typing import Sequence

from typing import Any, Optional

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TransformStamped, TwistStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState, LaserScan

from ..core.rotation import yaw_quaternion
from ..core.se2 import Pose2
from ..drivers.robotino_payloads import IR_RANGE_M, N_DISTANCE_SENSORS, OdometryReading, PowerReading


def _diag6(values: Sequence[float]) -> list[float]:
    cov = [0.0] * 36
    for i, v in enumerate(values):
        cov[7 * i] = float(v)
    return cov


def odometry_msg(stamp: Time, frame: str, child: str, pose: Pose2, r: OdometryReading,
                 pose_cov: Sequence[float], twist_cov: Sequence[float]) -> Odometry:
    m = Odometry()
    m.header.stamp, m.header.frame_id, m.child_frame_id = stamp, frame, child
    m.pose.pose.position.x, m.pose.pose.position.y = pose[0], pose[1]
    q = m.pose.pose.orientation
    q.x, q.y, q.z, q.w = yaw_quaternion(pose[2])
    m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z = r.vx, r.vy, r.omega
    m.pose.covariance = _diag6(pose_cov)
    m.twist.covariance = _diag6(twist_cov)
    return m


def transform_msg(stamp: Time, frame: str, child: str, pose: Pose2) -> TransformStamped:
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, frame, child
    t.transform.translation.x, t.transform.translation.y = pose[0], pose[1]
    q = t.transform.rotation
    q.x, q.y, q.z, q.w = yaw_quaternion(pose[2])
    return t


def ir_scan_msg(stamp: Time, frame: str, distances_m: Sequence[float], period_s: float) -> LaserScan:
    s = LaserScan()
    s.header.stamp, s.header.frame_id = stamp, frame
    s.angle_increment = 2.0 * math.pi / N_DISTANCE_SENSORS
    s.angle_min, s.angle_max = 0.0, s.angle_increment * (N_DISTANCE_SENSORS - 1)
    s.scan_time = float(period_s)
    s.range_min, s.range_max = IR_RANGE_M
    s.ranges = [float(d) for d in distances_m]
    return s


def battery_msg(stamp: Time, frame: str, p: PowerReading) -> BatteryState:
    b = BatteryState()
    b.header.stamp, b.header.frame_id = stamp, frame
    b.voltage, b.current = p.voltage, p.current
    b.charge = b.capacity = b.design_capacity = b.percentage = float("nan")
    b.temperature = float("nan")
    b.power_supply_status = (BatteryState.POWER_SUPPLY_STATUS_CHARGING if p.ext_power
                             else BatteryState.POWER_SUPPLY_STATUS_DISCHARGING)
    b.power_supply_technology = (BatteryState.POWER_SUPPLY_TECHNOLOGY_NIMH if p.battery_type == "NiMH"
                                 else BatteryState.POWER_SUPPLY_TECHNOLOGY_UNKNOWN)
    b.present = True
    return b


def twist_stamped(stamp: Time, frame: str, twist: Sequence[float]) -> TwistStamped:
    m = TwistStamped()
    m.header.stamp, m.header.frame_id = stamp, frame
    m.twist.linear.x, m.twist.linear.y, m.twist.angular.z = (float(v) for v in twist)
    return m


ERROR_TEXT = {"network": "robot unreachable", "timeout": "request deadline exceeded (slow or stuck server)",
              "rejected": "command rejected by the robot (HTTP 400)", "login": "login refused: set sid",
              "http": "HTTP error", "body": "unusable answer"}
REST_KEYS = ("connected", "omnidrive_sent", "errors", "consecutive_errors", "rejected", "reconnects",
             "stale_zeroed", "idle", "last_error")


def diagnostics_level(snap: Optional[dict[str, Any]], reason: str) -> int:
    """ERROR while REST requests fail (``snap``: RestStats snapshot), WARN while stopped by estop/bumper."""
    if snap is not None and snap["consecutive_errors"] > 0:
        return DiagnosticStatus.ERROR
    return DiagnosticStatus.WARN if reason in ("estop", "bumper") else DiagnosticStatus.OK


def diagnostics_msg(stamp: Time, name: str, hardware_id: str, values: dict[str, Any],
                    snap: Optional[dict[str, Any]]) -> DiagnosticArray:
    """One DiagnosticStatus of the bridge's state ``values`` and REST counters ``snap`` (None: topic backend)."""
    st = DiagnosticStatus(name=name, hardware_id=hardware_id, message="ok")
    st.level = diagnostics_level(snap, values["reason"])
    values = dict(values)
    if snap is not None:
        values.update({k: snap[k] for k in REST_KEYS})
        values.update({f"read_{k}": n for k, n in snap["reads"].items()})
        if st.level == DiagnosticStatus.ERROR:
            st.message = f"{ERROR_TEXT.get(snap['last_error_kind'], 'error')}: {snap['last_error']}"
    if st.level == DiagnosticStatus.WARN:
        st.message = f"stopped by {values['reason']}"
    st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    arr = DiagnosticArray(status=[st])
    arr.header.stamp = stamp
    return arr
