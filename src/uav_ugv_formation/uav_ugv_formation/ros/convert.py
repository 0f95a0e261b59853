"""Conversions between ROS messages and the core's dataclasses (no maths here).

Time: a step k of period dt is stamped t_k = k·dt in integer nanoseconds, and the
step of a stamp is round(ns / dt_ns), so every node agrees on step indices
without accumulating floating-point time.
"""
from __future__ import annotations

import array
from typing import Optional, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from uav_ugv_msgs.msg import FormationShape, IpfTerm, LeaderState as LeaderStateMsg, TrackingState, WheelTorques

from ..core.field import FieldDescriptor
from ..core.formation import ControlOutput, ShapeSample
from ..core.quadrotor import LeaderState
from ..core.rotation import euler_quaternion, quaternion_yaw, yaw_quaternion
from ..core.stamps import split_ns, stamp_ns
from ..core.tvf import LeaderPlanar


# ----------------------------------------------------------------------------- time
def time_msg(ns: int) -> Time:
    """builtin_interfaces/Time of ``ns`` nanoseconds."""
    sec, nanosec = split_ns(ns)
    return Time(sec=sec, nanosec=nanosec)


class StepClock:
    """Step index <-> stamp for period dt."""

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self.dt_ns = int(round(dt * 1e9))

    def ns(self, k: int) -> int:
        return k * self.dt_ns

    def stamp(self, k: int) -> Time:
        return time_msg(self.ns(k))

    def step_of(self, stamp: Time) -> int:
        return int(round(stamp_ns(stamp) / self.dt_ns))

    def t(self, k: int) -> float:
        return k * self.dt


# ----------------------------------------------------------------------------- odometry
def odometry(stamp: Time, robot: str, state: np.ndarray, d: float) -> Odometry:
    """Odometry of the tracked point c (REP 103/105, per-robot frames ``<robot>/odom`` -> ``<robot>/base_link``).

    In simulation every ``<robot>/odom`` frame coincides with the shared world frame.
    twist is in the child frame: the point c moves at (v, d·w) there; angular.z = w.
    """
    x, y, theta, v, w = (float(s) for s in state)
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = f"{robot}/odom"
    msg.child_frame_id = f"{robot}/base_link"
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
    q = yaw_quaternion(theta)
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = q
    msg.twist.twist.linear.x = v
    msg.twist.twist.linear.y = d * w
    msg.twist.twist.angular.z = w
    return msg


def odometry_state(msg: Odometry) -> tuple[np.ndarray, np.ndarray]:
    """(q = (x, y, θ), velocity = (v, w)) from an Odometry message."""
    p = msg.pose.pose.position
    q = np.array([p.x, p.y, quaternion_yaw(msg.pose.pose.orientation)])
    return q, np.array([msg.twist.twist.linear.x, msg.twist.twist.angular.z])


# ----------------------------------------------------------------------------- leader
def leader_msg(stamp: Time, frame: str, s: LeaderState) -> LeaderStateMsg:
    msg = LeaderStateMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    p = msg.pose.position
    p.x, p.y, p.z = (float(v) for v in s.position)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = euler_quaternion(*(float(v) for v in s.euler))
    msg.euler.x, msg.euler.y, msg.euler.z = (float(v) for v in s.euler)
    lin, ang = msg.twist.linear, msg.twist.angular
    lin.x, lin.y, lin.z = (float(v) for v in s.velocity)
    ang.x, ang.y, ang.z = (float(v) for v in s.euler_rate)
    la, aa = msg.accel.linear, msg.accel.angular
    la.x, la.y, la.z = (float(v) for v in s.acceleration)
    aa.x, aa.y, aa.z = (float(v) for v in s.euler_acc)
    msg.yaw_rate = float(s.euler_rate[2])
    msg.yaw_acceleration = float(s.euler_acc[2])
    msg.u_z, msg.u_phi, msg.u_theta, msg.u_psi = (float(v) for v in s.inputs)
    r = msg.reference_position
    r.x, r.y, r.z = (float(v) for v in s.reference_position)
    msg.reference_yaw = float(s.reference_psi)
    return msg


def leader_planar(msg: LeaderStateMsg) -> LeaderPlanar:
    """The planar leader state (25)-(27) need, from a LeaderState message."""
    return LeaderPlanar(np.array([msg.pose.position.x, msg.pose.position.y]),
                        np.array([msg.twist.linear.x, msg.twist.linear.y]),
                        np.array([msg.accel.linear.x, msg.accel.linear.y]),
                        float(msg.euler.z), float(msg.yaw_rate), float(msg.yaw_acceleration))


# ----------------------------------------------------------------------------- shape
def ipf_term_msgs(terms: Sequence[tuple[int, int, float]]) -> list[IpfTerm]:
    """IpfTerm messages of (i, j, a_ij): build once per IPF, not per shape message."""
    return [IpfTerm(i=int(i), j=int(j), a_ij=float(a)) for i, j, a in terms]


def shape_msg(stamp: Time, frame: str, s: ShapeSample, ipf_terms: Sequence[IpfTerm] | Sequence[tuple[int, int, float]],
              ipf_degree: int, ipf_quality: float, robot_names: Sequence[str]) -> FormationShape:
    """FormationShape of a sample; ``ipf_terms`` prebuilt by :func:`ipf_term_msgs` (shared, never modified)."""
    msg = FormationShape()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.phase = int(s.phase)
    msg.task_time = float(s.task_time)
    msg.n_h = len(s.vectors[0][0])
    msg.a0, msg.c0 = float(s.center[0]), float(s.center[1])
    msg.psi = float(s.psi)
    for suffix, vecs in zip(("", "_dot", "_ddot"), s.vectors):
        for letter, v in zip("abcd", vecs):
            setattr(msg, letter + suffix, [float(x) for x in v])
    msg.ipf_degree = int(ipf_degree)
    terms = list(ipf_terms)
    msg.ipf_terms = terms if not terms or isinstance(terms[0], IpfTerm) else ipf_term_msgs(terms)
    msg.ipf_max_curve_distance = float(ipf_quality)
    msg.robot_names = list(robot_names)
    msg.delta = [float(d) for d in s.deltas]
    if s.field is not None:
        msg.field_kind = s.field.kind
        msg.ipf_frame = list(s.field.frame) if s.field.kind == "ipf" else []
        msg.ipf_coeffs = list(s.field.coeffs)
    return msg


def _floats(seq) -> np.ndarray:
    """A float64 sequence field (array.array('d') when deserialised) as a new numpy array."""
    if isinstance(seq, array.array) and seq.typecode == "d":
        return np.frombuffer(seq, dtype=float).copy()
    return np.array(seq, dtype=float)


def field_descriptor(msg: FormationShape) -> Optional[FieldDescriptor]:
    """The deployment field a shape message names (None when it names none: an older broadcaster)."""
    kind = str(msg.field_kind)
    if not kind:
        return None
    if kind == "ipf":
        frame = tuple(float(x) for x in msg.ipf_frame)
        return FieldDescriptor("ipf", int(msg.ipf_degree), frame, tuple(float(x) for x in msg.ipf_coeffs))  # type: ignore[arg-type]
    return FieldDescriptor(kind)


def shape_sample(msg: FormationShape) -> ShapeSample:
    vectors = tuple(tuple(_floats(getattr(msg, letter + suffix)) for letter in "abcd")
                    for suffix in ("", "_dot", "_ddot"))
    return ShapeSample(int(msg.phase), float(msg.task_time), np.array([msg.a0, msg.c0]), float(msg.psi),
                       vectors, tuple(float(d) for d in msg.delta), field_descriptor(msg))  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- commands
def cmd_vel(stamp: Time, frame: str, v: float, w: float, stamped: bool = True):
    twist = Twist()
    twist.linear.x, twist.angular.z = float(v), float(w)
    if not stamped:
        return twist
    msg = TwistStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.twist = twist
    return msg


def tracking_msg(stamp: Time, frame: str, robot: str, phase: int, q: np.ndarray, vel: np.ndarray,
                 out: ControlOutput, odom_invalid: bool = False) -> TrackingState:
    msg = TrackingState()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.robot_name = robot
    msg.phase = int(phase)
    msg.reference_pose.x, msg.reference_pose.y = float(out.ref.p[0]), float(out.ref.p[1])
    msg.reference_pose.theta = float(out.ref.theta)
    msg.reference_v, msg.reference_w = float(out.ref.v), float(out.ref.w)
    msg.pose.x, msg.pose.y, msg.pose.theta = (float(v) for v in q)
    msg.e_x, msg.e_y, msg.e_theta = (float(v) for v in out.e)
    msg.v_c, msg.w_c = float(out.v_c), float(out.w_c)
    msg.e_v, msg.e_w = float(out.v_c - vel[0]), float(out.w_c - vel[1])
    msg.h_value = float(out.h)
    msg.curve_distance = float(out.curve_distance)
    msg.ipf_distance = float(out.ipf_distance)
    msg.delta = float(out.delta)
    msg.lyapunov = float(out.lyapunov)
    msg.leader_stale = bool(out.leader_stale)
    msg.saturated = bool(out.saturated)
    msg.v_c_unsat, msg.w_c_unsat = float(out.v_c_unsat), float(out.w_c_unsat)
    msg.reentry_scale = float(out.reentry_scale)
    msg.odom_invalid = bool(odom_invalid)
    return msg


def wheel_torques_msg(stamp: Time, frame: str, tau: np.ndarray, force: np.ndarray,
                      saturated: bool = False) -> WheelTorques:
    msg = WheelTorques()
    msg.saturated = bool(saturated)
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.tau_right, msg.tau_left = float(tau[0]), float(tau[1])
    msg.tau_v, msg.tau_w = float(force[0]), float(force[1])
    return msg


def robot_from_namespace(namespace: str, given: Optional[str] = None) -> str:
    """The robot name: the ``robot`` parameter, else the last namespace element."""
    if given:
        return given
    name = namespace.rstrip("/").rsplit("/", 1)[-1]
    return name
