"""Festo Robotino omni-drive kinematics: eq. (53), its inverse, the robot models (Sec. 7.2).

In the experiments the Robotino (three omni-wheels) is driven as a unicycle:
the formation controller's (v, w) become (v_x, v_y = 0, w) and (53) gives the
wheel speeds

    [phid_1, phid_2, phid_3]^T = (1/R_w) M^{-1} [v_x, v_y, w]^T,       (53)

    M = [[-2cos(pi/6)/3, 0,     2cos(pi/6)/3],
         [ 2sin(pi/6)/3, -2/3,  2sin(pi/6)/3],
         [ 1/(3L),        1/(3L), 1/(3L)   ]].

M maps the wheel rim speeds R_w phid_i to the body twist (forward
kinematics, :func:`wheel_speeds_to_body`).  Its inverse is, row i,
``R_w phid_i = -sin(a_i) v_x + cos(a_i) v_y + L w``: wheel i sits at angle a_i
from the body x axis (forward) and drives tangentially (counter-clockwise
positive).  Solving for the a_i that reproduce the printed M gives
a = (60 deg, 180 deg, 300 deg): rows (-sqrt3/2, 1/2, L), (0, -1, L),
(sqrt3/2, 1/2, L), i.e. wheel 2 is the rear wheel.  These are exactly the
projection vectors of the robot's own drive daemon (``projectVelocity`` in
controld3's ``DriveSystem.cpp``: v0 = (-sqrt3/2, 1/2), v1 = (0, -1),
v2 = (sqrt3/2, 1/2), then ``* 60 gear / (2 pi rw)`` to motor rpm) and of the
api2 ``OmniDriveModel::project``, so (53) is the stock Robotino kinematics.

Robot models (:data:`ROBOT_MODELS`; the paper gives no numbers):

* ``robotino3`` and ``robotino4``: rb = L = 0.175 m, rw = R_w = 0.060 m,
  gear 32, the ``[DriveLayout]`` section of the robot's ``controld3.conf``
  (robotino-daemons; the same values in 2.0.17, issue #11).
* ``api2_default``: 0.132 m / 0.040 m / 16, the defaults of the api2 class
  ``rec::robotino::api2::OmniDriveModel`` (``_rb(0.132)``, ``_rw(0.040)``,
  ``_gear(16.0)`` in ``OmniDriveModel.h``): a class default, not a robot.

Drive limits of the robot (:class:`DriveLimits`, used by the bridge, the
emulator and the stopping-distance figures):

* per axis |v_x|, |v_y| <= 0.75 m/s and |w| <= 1.18 rad/s at
  ``[omnidrive] speed=normal`` (robotino-daemons 2.0.17, issue #11); the robot
  clips each axis on its own (``inrange`` per axis in controld3's
  ``IOCom::set_omnidrive``), which changes the curvature;
* acceleration 0.4 m/s^2 and 180 deg/s^2 (``velocityaccel``,
  ``velocitydeaccel``, ``rotaccel``, ``rotdeaccel`` in ``controld3.conf``),
  applied per axis every 1/50 s (``TRANSMIT_FREQ 50`` in ``IOCom.cpp``),
  speeding up and slowing down; controld3 converts deg with 0.0175, so the
  rotational ramp is 3.15 rad/s^2;
* motor speed clipped per motor at ``Motor<i>/maxrpm``, 3000 rpm by default
  (``IOCom.cpp``); with the robotino4 model this caps straight driving at
  3000 * 2 pi / 60 / 32 * 0.060 / cos(30 deg) = 0.680 m/s;
* the REST server answers HTTP 400 and sets the robot to 0 for
  |v_x|, |v_y| > 2 m/s or |w| > 3 rad/s (issue #11).

:func:`saturate_twist` is our addition: one common factor on (v_x, v_y, w),
so the curvature w/v (the path) is kept while every bound holds; the robot's
own per-axis clipping then never acts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

DEFAULT_WHEEL_ANGLES_DEG = (60.0, 180.0, 300.0)  # reproduce the matrix of (53)

# The REST server's own bounds: beyond them HTTP 400 and the robot is set to 0 (issue #11).
REST_MAX_LINEAR = 2.0     # m/s, |v_x| and |v_y|
REST_MAX_ANGULAR = 3.0    # rad/s, |w|


@dataclass(frozen=True)
class RobotModel:
    """Drive geometry of one Robotino variant: R_w [m], L [m], gear (motor : wheel), source."""

    name: str
    wheel_radius: float
    center_to_wheel: float
    gear_ratio: float
    source: str


ROBOT_MODELS: dict[str, RobotModel] = {
    "robotino3": RobotModel("robotino3", 0.060, 0.175, 32.0, "controld3.conf [DriveLayout] rb, rw, gear"),
    "robotino4": RobotModel("robotino4", 0.060, 0.175, 32.0, "controld3.conf [DriveLayout] rb, rw, gear"),
    "api2_default": RobotModel("api2_default", 0.040, 0.132, 16.0,
                               "api2 OmniDriveModel.h defaults _rw(0.040), _rb(0.132), _gear(16.0)"),
}
DEFAULT_MODEL = "robotino4"
DEFAULT_WHEEL_RADIUS = ROBOT_MODELS[DEFAULT_MODEL].wheel_radius      # m
DEFAULT_CENTER_TO_WHEEL = ROBOT_MODELS[DEFAULT_MODEL].center_to_wheel  # m
DEFAULT_GEAR_RATIO = ROBOT_MODELS[DEFAULT_MODEL].gear_ratio


@dataclass(frozen=True)
class DriveLimits:
    """The robot's own drive limits (module docstring has the sources).

    Speeds per axis [m/s, rad/s], accelerations per axis [m/s^2, rad/s^2],
    motor speed [rpm], the firmware's ramp rate [Hz] and its motor timeout [s].
    """

    max_linear: float = 0.75
    max_angular: float = 1.18
    linear_accel: float = 0.4
    angular_accel: float = 0.0175 * 180.0
    max_motor_rpm: float = 3000.0
    ramp_rate_hz: float = 50.0
    motor_timeout_s: float = 0.5


ROBOT_LIMITS = DriveLimits()


@dataclass(frozen=True)
class RobotinoGeometry:
    """Wheel radius R_w [m], centre-to-wheel L [m] and wheel positions [deg] of (53)."""

    wheel_radius: float = DEFAULT_WHEEL_RADIUS
    center_to_wheel: float = DEFAULT_CENTER_TO_WHEEL
    wheel_angles_deg: tuple[float, float, float] = DEFAULT_WHEEL_ANGLES_DEG

    def __post_init__(self) -> None:
        if not (self.wheel_radius > 0 and math.isfinite(self.wheel_radius)):
            raise ValueError("wheel_radius must be > 0")
        if not (self.center_to_wheel > 0 and math.isfinite(self.center_to_wheel)):
            raise ValueError("center_to_wheel must be > 0")
        if len(self.wheel_angles_deg) != 3:
            raise ValueError("wheel_angles_deg needs three angles")
        if abs(np.linalg.det(self.inverse_kinematics_matrix())) < 1e-9:
            raise ValueError("wheel angles give a singular drive (two wheels parallel)")

    @classmethod
    def of(cls, model: RobotModel, wheel_angles_deg: Sequence[float] = DEFAULT_WHEEL_ANGLES_DEG
           ) -> "RobotinoGeometry":
        return cls(model.wheel_radius, model.center_to_wheel, tuple(float(a) for a in wheel_angles_deg))

    def inverse_kinematics_matrix(self) -> np.ndarray:
        """A (3, 3) with rim speeds R_w phid = A (v_x, v_y, w); A = M^{-1} of (53)."""
        a = np.radians(np.asarray(self.wheel_angles_deg, dtype=float))
        return np.column_stack([-np.sin(a), np.cos(a), np.full(3, self.center_to_wheel)])

    def forward_kinematics_matrix(self) -> np.ndarray:
        """M (3, 3) of (53): (v_x, v_y, w) = M (R_w phid)."""
        return np.linalg.inv(self.inverse_kinematics_matrix())


def resolve_model(name: str, wheel_radius: float = 0.0, center_to_wheel: float = 0.0,
                  gear_ratio: float = 0.0) -> RobotModel:
    """A preset of :data:`ROBOT_MODELS` with explicit overrides (> 0 overrides; 0 keeps the preset)."""
    if name not in ROBOT_MODELS:
        raise ValueError(f"robot_model must be one of {sorted(ROBOT_MODELS)}, not {name!r}")
    base = ROBOT_MODELS[name]
    for key, value in (("wheel_radius", wheel_radius), ("center_to_wheel", center_to_wheel),
                       ("gear_ratio", gear_ratio)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{key} must be >= 0 (0: the robot_model's value), not {value!r}")
    src = base.source if not (wheel_radius or center_to_wheel or gear_ratio) else base.source + " + overrides"
    return RobotModel(name, wheel_radius or base.wheel_radius, center_to_wheel or base.center_to_wheel,
                      gear_ratio or base.gear_ratio, src)


def printed_matrix(center_to_wheel: float) -> np.ndarray:
    """The matrix M (3, 3) of (53) exactly as printed, for a given ``center_to_wheel`` L [m]."""
    c, s, L = math.cos(math.pi / 6), math.sin(math.pi / 6), center_to_wheel
    return np.array([[-2 * c / 3, 0.0, 2 * c / 3],
                     [2 * s / 3, -2.0 / 3.0, 2 * s / 3],
                     [1 / (3 * L), 1 / (3 * L), 1 / (3 * L)]])


def body_to_wheel_speeds(vx: float, vy: float, w: float,
                         geom: RobotinoGeometry = RobotinoGeometry()) -> np.ndarray:
    """Eq. (53): wheel angular speeds (3,) [rad/s] for a body twist (``vx`` [m/s], ``vy`` [m/s], ``w`` [rad/s]); ``geom`` the wheels' radius, distance and angles."""
    return geom.inverse_kinematics_matrix() @ np.array([vx, vy, w], dtype=float) / geom.wheel_radius


def wheel_speeds_to_body(phidot: Sequence[float],
                         geom: RobotinoGeometry = RobotinoGeometry()) -> tuple[float, float, float]:
    """Forward kinematics, the inverse of (53): (v_x, v_y, w) [m/s, m/s, rad/s] = M R_w phid, ``phidot`` (3,) [rad/s]; ``geom`` as in :func:`body_to_wheel_speeds`."""
    twist = geom.forward_kinematics_matrix() @ (geom.wheel_radius * np.asarray(phidot, dtype=float))
    return float(twist[0]), float(twist[1]), float(twist[2])


def unicycle_to_wheel_speeds(v: float, w: float,
                             geom: RobotinoGeometry = RobotinoGeometry()) -> np.ndarray:
    """(53) with v_y = 0: the Robotino driven as a nonholonomic robot; (3,) [rad/s]."""
    return body_to_wheel_speeds(v, 0.0, w, geom)


def rad_s_to_motor_rpm(phidot: np.ndarray | Sequence[float] | float,
                       gear_ratio: float = DEFAULT_GEAR_RATIO) -> np.ndarray:
    """Wheel speed [rad/s] -> motor speed [rpm] through the gearbox (any shape)."""
    return np.asarray(phidot, dtype=float) * gear_ratio * 60.0 / (2.0 * math.pi)


@dataclass(frozen=True)
class SpeedBounds:
    """Bounds of one command: per-axis speeds [m/s, rad/s], motor speed [rpm] through ``gear_ratio``.

    A bound <= 0 or inf means "none" for ``max_motor_rpm`` only; ``max_linear``
    and ``max_angular`` must lie in (0, REST bound] (checked here), so no
    configuration can send a command the robot answers with HTTP 400.
    """

    max_linear: float
    max_angular: float
    max_motor_rpm: float
    gear_ratio: float

    def __post_init__(self) -> None:
        if not (0 < self.max_linear <= REST_MAX_LINEAR):
            raise ValueError(f"max_linear_speed must be in (0, {REST_MAX_LINEAR}] m/s "
                             f"(the robot answers HTTP 400 and stops above), not {self.max_linear!r}")
        if not (0 < self.max_angular <= REST_MAX_ANGULAR):
            raise ValueError(f"max_angular_speed must be in (0, {REST_MAX_ANGULAR}] rad/s "
                             f"(the robot answers HTTP 400 and stops above), not {self.max_angular!r}")


@dataclass(frozen=True)
class Saturation:
    """A saturated command: twist (v_x, v_y, w), the factor applied and the bound that set it."""

    vx: float
    vy: float
    w: float
    scale: float          # in (0, 1]; 1: unchanged
    binding: str          # "" | "linear" | "angular" | "motor_rpm"

    @property
    def ratio(self) -> float:
        """How many times the robot's capability was asked for (1 / scale)."""
        return 1.0 / self.scale


def saturate_twist(vx: float, vy: float, w: float, geom: RobotinoGeometry, bounds: SpeedBounds) -> Saturation:
    """Scale (v_x, v_y, w) by one factor in (0, 1] so every bound of ``bounds`` holds.

    Per axis |v_x|, |v_y| <= max_linear [m/s], |w| <= max_angular [rad/s], every
    motor |rpm| <= max_motor_rpm; the curvature w/v (and v_y/v_x) is unchanged,
    so the robot's per-axis clipping never bends the path.
    """
    scale, binding = 1.0, ""
    candidates = [(abs(vx), bounds.max_linear, "linear"), (abs(vy), bounds.max_linear, "linear"),
                  (abs(w), bounds.max_angular, "angular")]
    if bounds.max_motor_rpm > 0 and math.isfinite(bounds.max_motor_rpm) and bounds.gear_ratio > 0:
        rpm = rad_s_to_motor_rpm(body_to_wheel_speeds(vx, vy, w, geom), bounds.gear_ratio)
        candidates.append((float(np.max(np.abs(rpm))), bounds.max_motor_rpm, "motor_rpm"))
    for value, bound, name in candidates:
        if value > bound and bound / value < scale:
            scale, binding = bound / value, name
    return Saturation(vx * scale, vy * scale, w * scale, scale, binding)


def saturate_unicycle(v: float, w: float, geom: RobotinoGeometry, max_motor_rpm: float,
                      gear_ratio: float, v_max: float, w_max: float) -> tuple[float, float, float]:
    """:func:`saturate_twist` with v_y = 0: returns (v_s [m/s], w_s [rad/s], scale)."""
    s = saturate_twist(v, 0.0, w, geom, SpeedBounds(v_max, w_max, max_motor_rpm, gear_ratio))
    return s.vx, s.w, s.scale


def ramp_stop(v0: float, decel: float) -> tuple[float, float]:
    """Time [s] and distance [m] to stand still from speed v0 [m/s] at a constant deceleration [m/s^2].

    t = v0 / a, d = v0^2 / (2 a): e.g. 0.5 m/s at 0.4 m/s^2 -> 1.25 s, 0.3125 m.
    """
    return abs(v0) / decel, v0 * v0 / (2.0 * decel)
