"""Parameters of the Robotino bridge: defaults, their sources, and one validated config (no rclpy).

Every default and its source is in ``config/robotino_bridge.yaml`` and the
README ("Driving a real Robotino"); :func:`bridge_config` turns the parameter
values into typed parts and raises ``ValueError`` naming the parameter.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core.robotino import (DEFAULT_MODEL, DEFAULT_WHEEL_ANGLES_DEG, ROBOT_LIMITS, RobotinoGeometry,
                             RobotModel, SpeedBounds, resolve_model)
from ..core.robotino_command import Admission, Ramp
from ..drivers.robotino_payloads import MIN_SEND_RATE_HZ

DEFAULTS: dict[str, Any] = {
    "robot_model": DEFAULT_MODEL,                    # robotino3 | robotino4 | api2_default
    "wheel_radius": 0.0,                             # m; 0: the robot_model's
    "center_to_wheel": 0.0,                          # m; 0: the robot_model's
    "gear_ratio": 0.0,                               # motor : wheel; 0: the robot_model's
    "wheel_angles_deg": list(DEFAULT_WHEEL_ANGLES_DEG),
    "max_motor_rpm": ROBOT_LIMITS.max_motor_rpm,     # controld3 IOCom.cpp Motor<i>/maxrpm default
    "max_linear_speed": ROBOT_LIMITS.max_linear,     # m/s per axis, the robot's own at speed=normal
    "max_angular_speed": ROBOT_LIMITS.max_angular,   # rad/s, the robot's own at speed=normal
    "max_linear_accel": ROBOT_LIMITS.linear_accel,   # m/s^2, controld3.conf velocityaccel
    "max_angular_accel": 3.14,                       # rad/s^2, controld3.conf rotaccel 180 deg/s^2
    "holonomic": False,                              # true: Twist linear.y reaches /data/omnidrive
    "watchdog_timeout": 0.2,                         # s without an admitted cmd_vel -> zero
    "startup_hold_s": 1.0,                           # s of zero after start (a latched estop's sample arrives)
    "cmd_vel_stamped": True,                         # TwistStamped (false: Twist, needs allow_unstamped)
    "allow_unstamped": False,                        # explicit opt-in for Twist input (no stamp checks)
    "cmd_max_age_s": 0.5,                            # refuse commands stamped longer ago
    "cmd_max_future_s": 0.2,                         # refuse commands stamped further ahead
    "backend": "topic",                              # topic | rest
    "host": "172.26.1.1",                            # the robot's own access point (SSID Robotino3AP)
    "port": 80,
    "sid": "",                                       # session id for robots with web passwords
    "sid_file": "",                                  # or a file holding it (kept out of the process list)
    "send_rate_hz": 20.0,                            # omnidrive re-send rate, >= 10
    "idle_zero_posts": 20,                           # zero POSTs before the bridge goes quiet; 0: never
    "stop_zero_posts": 3,                            # ... on a safety stop: the motor timeout cuts the motors
    "odom_rate_hz": 20.0,
    "bumper_rate_hz": 50.0,
    "ir_rate_hz": 10.0,
    "battery_rate_hz": 1.0,
    "ir_unit": "volts",                              # volts | metres (what /data/distancesensorarray gives)
    "request_timeout": 0.2,                          # s, one deadline per request (connect, send, receive)
    "backoff_initial": 0.05,
    "backoff_max": 1.0,
    "initial_pose": [0.0, 0.0, 0.0],                 # x, y, theta of the robot at bridge start, in odom_frame
    "odom_origin_at_start": True,                    # the robot's reading at start is the origin
    "odom_pose_covariance_diagonal": [1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-2],
    "odom_twist_covariance_diagonal": [1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-2],
    "publish_tf": True,                              # odom -> base_link on /tf (needs tf2_msgs)
    "odom_frame": "",                                # "" -> "<ns>/odom"
    "base_frame": "",                                # "" -> "<ns>/base_link"
    "diagnostics_rate_hz": 1.0,
    # under run_scenario.sh's supervisor (ros/recorder_gate.py)
    "stats_dir": "",                                 # write the published counts here at exit
    "wait_for_recorder_topics": [""],                # publish nothing until the recorder records these
    "wait_for_recorder_s": 30.0,                     # ... or this long after start
    "match_settle_s": 0.5,                           # ... plus this long (the writers' side of the matches)
}


@dataclass(frozen=True)
class BridgeConfig:
    model: RobotModel
    geom: RobotinoGeometry
    bounds: SpeedBounds
    ramp: Ramp
    admission: Admission
    stamped: bool
    sid: str
    initial_pose: tuple[float, float, float]


def _positive(p: dict[str, Any], key: str, allow_zero: bool = False) -> float:
    value = float(p[key])
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise ValueError(f"{key} must be {'>= 0' if allow_zero else '> 0'}, not {p[key]!r}")
    return value


def bridge_config(p: dict[str, Any]) -> BridgeConfig:
    """Validate the parameter values ``p`` (keys of :data:`DEFAULTS`); ValueError names the parameter."""
    if p["backend"] not in ("topic", "rest"):
        raise ValueError(f"backend must be 'topic' or 'rest', not {p['backend']!r}")
    if not float(p["send_rate_hz"]) >= MIN_SEND_RATE_HZ:
        raise ValueError(f"send_rate_hz must be >= {MIN_SEND_RATE_HZ:g} (the robot stops without commands)")
    if p["ir_unit"] not in ("volts", "metres"):
        raise ValueError(f"ir_unit must be 'volts' or 'metres', not {p['ir_unit']!r}")
    for key in ("watchdog_timeout", "request_timeout", "wait_for_recorder_s"):
        _positive(p, key)
    for key in ("startup_hold_s", "match_settle_s"):
        _positive(p, key, allow_zero=True)
    for key in ("odom_rate_hz", "bumper_rate_hz", "ir_rate_hz", "battery_rate_hz", "diagnostics_rate_hz"):
        _positive(p, key, allow_zero=True)
    stamped = bool(p["cmd_vel_stamped"])
    if not stamped and not bool(p["allow_unstamped"]):
        raise ValueError("cmd_vel_stamped: false needs allow_unstamped: true (a Twist has no stamp, so stale "
                         "or replayed commands cannot be refused)")
    model = resolve_model(str(p["robot_model"]), float(p["wheel_radius"]), float(p["center_to_wheel"]),
                          float(p["gear_ratio"]))
    geom = RobotinoGeometry.of(model, [float(a) for a in p["wheel_angles_deg"]])
    bounds = SpeedBounds(float(p["max_linear_speed"]), float(p["max_angular_speed"]),
                         _positive(p, "max_motor_rpm", allow_zero=True), model.gear_ratio)
    ramp = Ramp(_positive(p, "max_linear_accel", True), _positive(p, "max_angular_accel", True))
    admission = Admission(float(p["cmd_max_age_s"]), float(p["cmd_max_future_s"]))
    pose = [float(x) for x in p["initial_pose"]]
    if len(pose) != 3 or not all(math.isfinite(x) for x in pose):
        raise ValueError(f"initial_pose must be [x, y, theta], not {p['initial_pose']!r}")
    for key in ("odom_pose_covariance_diagonal", "odom_twist_covariance_diagonal"):
        if len(p[key]) != 6 or not all(math.isfinite(float(v)) and float(v) >= 0 for v in p[key]):
            raise ValueError(f"{key} must be 6 numbers >= 0 (x y z roll pitch yaw)")
    sid = str(p["sid"])
    if p["sid_file"]:
        try:
            sid = Path(str(p["sid_file"])).read_text().strip()
        except OSError as exc:
            raise ValueError(f"sid_file: {exc}") from None
    return BridgeConfig(model, geom, bounds, ramp, admission, stamped, sid, (pose[0], pose[1], pose[2]))
