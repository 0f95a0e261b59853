"""Tracking error (23), its dynamics (29), the kinematic laws (24)/(31) and Lyapunov (34).

Error (23). The printed matrix [[cos θ, −sin θ], [sin θ, cos θ]] rotates a
robot-frame vector into the world; applied to a world difference it does not
give the robot-frame error the rest of the paper uses (e^x along the heading).
We use the rotation into the robot frame (Kanayama et al., the paper's [28]):

    e^x =  cos θ Δx + sin θ Δy,  e^y = −sin θ Δx + cos θ Δy,  e^θ = θ_r − θ,

with Δ = p_r − p. With (11) (tracked point at distance d ahead of the axle):

    ė^x =  w e^y − v + u^r_x,   ė^y = −w e^x − d w + u^r_y,   ė^θ = θ̇_r − w,

where u^r = R(θ)^T ṗ_r is the reference velocity in the robot frame. This is
(29) written once for every reference: for the TVF reference (25)
ṗ_r = ṗ_q + ψ̇_q R(ψ_q) J EFDs + R(ψ_q) d/dt EFDs, and expanding u^r gives the
v_q cos(θ − ρ_q), ψ̇_q and EFD-rate terms of (29) (with sin(ρ_q − θ), i.e. the
opposite sign of the printed v_q sin(θ − ρ_q), and −d w rather than +d w).

Because θ_r = atan2(ẏ_r, ẋ_r) (both tasks), u^r = v_r (cos e^θ, sin e^θ) with
v_r = |ṗ_r|: the TVF feed-forward v_q cos(θ − ρ_q) + ξ_v of (31)-(32) is
exactly v_r cos e^θ, the term of (24). So one law serves both tasks:

    v_c = v_r cos e^θ + K_x e^x                                  (24), (31)-(32)
    w_c = w_r + (v_r + K_v) K_y e^y + (v_r + K_v) K_θ sin e^θ + ξ_w

where w_r = θ̇_r and, in Task 2, v_r replaces the printed v_q in the gain
(v_r = v_q when the shape neither turns nor deforms). ξ_w is 0, or the
printed (33) (``xi_w="paper"``). (33) is ≤ 0 for every state: a one-sided yaw
bias, which comes from a sign slip between (35) and (36) (−ξ_w(sin e^θ/K_y +
d e^y) is bounded above by −ξ_w(1/K_y + d|e^y|), not by +ξ_w(...)). We keep it
only to reproduce the printed law; the default is 0.

Lyapunov function (34) V = ½(e^x² + e^y²) + (1 − cos e^θ)/K_y. Along the
closed loop (perfect velocity tracking, v = v_c, w = w_c):

    V̇ = −K_x e^x² − (v_r + K_v)(K_θ/K_y) sin² e^θ  +  R,
    R = −K_v e^y sin e^θ − d w e^y − ξ_w sin e^θ / K_y.

Theorem 5.1 claims V̇ <= 0; that holds only for K_v = 0, d = 0, ξ_w = 0. The
K_v added to (24) breaks Kanayama's cancellation of the e^y sin e^θ cross
term, and the offset d adds −d w e^y; both are sign-indefinite, so V can rise
(it does, briefly, where |e^y| is large and e^θ small, e.g. after the task
switch). ``lyapunov_rate_terms`` returns the two parts so tests can check that
every rise of V is explained by R. The errors still converge in simulation
(the indefinite terms are small next to the definite ones near the origin
whenever e^y and e^θ are small together).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .enums import XiW
from .schema import key


def wrap_angle(a: float) -> float:
    """Wrap an angle to [−π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class KinematicGains:
    """Gains of (24) / (31): K_x [1/s], K_y [rad/m²], K_θ [rad/m], K_v [m/s]."""

    K_x: float = key(unit="1/s", doc="K_x", positive=True)
    K_y: float = key(unit="rad/m²", doc="K_y", positive=True)
    K_theta: float = key(unit="rad/m", doc="K_θ", positive=True)
    K_v: float = key(unit="m/s", doc="K_v", positive=True)
    xi_w: XiW = key(XiW.OFF, "", "off, or paper (eq. 33 as printed)")


@dataclass(frozen=True)
class Reference:
    """A reference for one robot: position, its first two derivatives, heading."""

    p: np.ndarray          # (x_r, y_r) [m]
    p_dot: np.ndarray      # (ẋ_r, ẏ_r) [m/s]
    theta: float           # θ_r [rad]
    w: float               # θ̇_r [rad/s]

    @property
    def v(self) -> float:
        """v_r of (18): ẋ_r cos θ_r + ẏ_r sin θ_r."""
        return float(self.p_dot[0] * math.cos(self.theta) + self.p_dot[1] * math.sin(self.theta))


def heading_from_velocity(p_dot: np.ndarray, p_ddot: np.ndarray, theta_prev: float,
                          v_eps: float = 1e-3) -> tuple[float, float]:
    """θ_r = atan2(ẏ_r, ẋ_r) and θ̇_r = (ẋ ÿ − ẏ ẍ)/|ṗ|² of (18), held below ``v_eps``.

    (18) inverts the reference unicycle (17). ``p_dot`` ṗ_r (2,) [m/s], ``p_ddot`` p̈_r (2,) [m/s²],
    ``theta_prev`` the last heading [rad] (the result is unwrapped next to it), ``v_eps`` [m/s].
    Returns (θ_r [rad], w_r [rad/s]). (18) prints tan⁻¹(ẏ/ẋ); the quadrant-correct atan2 is meant.
    Where the reference is (nearly) at rest the heading is undefined: keep the last one.
    """
    speed2 = float(p_dot @ p_dot)
    if speed2 < v_eps * v_eps:
        return theta_prev, 0.0
    theta = math.atan2(p_dot[1], p_dot[0])
    # Unwrap relative to the previous heading so θ_r is continuous.
    theta = theta_prev + float(wrap_angle(theta - theta_prev))
    return theta, float((p_dot[0] * p_ddot[1] - p_dot[1] * p_ddot[0]) / speed2)


def tracking_error(q: np.ndarray, ref: Reference) -> np.ndarray:
    """(e^x, e^y, e^θ) of (23) (rotation into the robot frame), e^θ wrapped; (3,) [m, m, rad].

    ``q`` the robot's posture (x, y, θ) (3,) [m, m, rad]; ``ref`` the reference (p_r [m], θ_r [rad]).
    """
    c, s = math.cos(q[2]), math.sin(q[2])
    dx, dy = ref.p[0] - q[0], ref.p[1] - q[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, float(wrap_angle(ref.theta - q[2]))])


def error_dynamics(q: np.ndarray, v: float, w: float, ref: Reference, d: float) -> np.ndarray:
    """ė of (23) for robot velocity (``v`` [m/s], ``w`` [rad/s]): the exact form of (29); (3,) [m/s, m/s, rad/s].

    ``q`` posture (3,) [m, m, rad]; ``ref`` the reference with ṗ_r [m/s] and w_r [rad/s]; ``d`` the
    offset of the tracked point [m].
    """
    e = tracking_error(q, ref)
    c, s = math.cos(q[2]), math.sin(q[2])
    ur_x = c * ref.p_dot[0] + s * ref.p_dot[1]
    ur_y = -s * ref.p_dot[0] + c * ref.p_dot[1]
    return np.array([w * e[1] - v + ur_x, -w * e[0] - d * w + ur_y, ref.w - w])


def xi_w_paper(e: np.ndarray, v_r: float, psi_dot: float, offset_norm: float,
               offset_rate_norm: float, gains: KinematicGains, d: float) -> float:
    """ξ_w of (33) as printed [rad/s] (always <= 0; see the module docstring).

    ``e`` (3,) [m, m, rad]; ``v_r`` [m/s]; ``psi_dot`` ψ̇_q [rad/s]; ``offset_norm`` |EFDs| [m];
    ``offset_rate_norm`` |d EFDs/dt| [m/s]; ``gains`` K_y, K_θ, K_v; ``d`` [m].
    """
    ey = abs(float(e[1]))
    bracket = (psi_dot * (d + offset_norm) + (v_r + gains.K_v) * gains.K_theta * d
               + math.sqrt(offset_rate_norm ** 2 + gains.K_v))
    return -ey / (1.0 / gains.K_y + ey * d) * bracket


def control_law(e: np.ndarray, ref: Reference, gains: KinematicGains, xi_w: float = 0.0) -> tuple[float, float]:
    """Pseudo-velocity command (v_c [m/s], w_c [rad/s]) of (24) / (31)-(33).

    (32)'s ξ_v is folded into v_r cos e^θ (module docstring). ``e`` (3,) [m, m, rad] of (23); ``ref`` the
    reference (v_r [m/s], w_r [rad/s]); ``gains`` K_x, K_y, K_θ, K_v; ``xi_w`` [rad/s] (0, or (33)).
    """
    v_r = ref.v
    kv = v_r + gains.K_v
    v_c = v_r * math.cos(e[2]) + gains.K_x * e[0]
    w_c = ref.w + kv * gains.K_y * e[1] + kv * gains.K_theta * math.sin(e[2]) + xi_w
    return v_c, w_c


def predict_pose(q: np.ndarray, v: float, w: float, tau: float, d: float) -> np.ndarray:
    """The pose of (11) ``tau`` [s] ahead at constant (``v`` [m/s], ``w`` [rad/s]): exact, (3,) [m, m, rad].

    (11) moves the point P = C + d (cos θ, sin θ) at distance ``d`` [m] ahead of the axle centre C,
    and C moves on an arc: C' = C + (v/w)(sin θ' − sin θ, cos θ − cos θ'), θ' = θ + w τ (a straight
    line v τ (cos θ, sin θ) as w → 0, by the series of the same form). ``q`` = (x, y, θ) of P.
    Latency compensation: a command computed from odometry that is ``tau`` old when it acts, acts on
    the predicted pose (bench/latency.py).
    """
    x, y, th = float(q[0]), float(q[1]), float(q[2])
    th2 = th + w * tau
    a = w * tau
    if abs(a) > 1e-6:
        dcx, dcy = (v / w) * (math.sin(th2) - math.sin(th)), (v / w) * (math.cos(th) - math.cos(th2))
    else:                       # sin(θ + a) − sin θ = a cos θ − a²/2 sin θ + O(a³), times v τ / a
        dcx = v * tau * (math.cos(th) - 0.5 * a * math.sin(th))
        dcy = v * tau * (math.sin(th) + 0.5 * a * math.cos(th))
    return np.array([x + dcx + d * (math.cos(th2) - math.cos(th)), y + dcy + d * (math.sin(th2) - math.sin(th)), th2])


def lyapunov(e: np.ndarray, gains: KinematicGains) -> float:
    """Q_j of (34) [m²] for the error ``e`` (3,) [m, m, rad] and ``gains`` (K_y [1/m])."""
    return float(0.5 * (e[0] ** 2 + e[1] ** 2) + (1.0 - math.cos(e[2])) / gains.K_y)


def lyapunov_rate_terms(e: np.ndarray, ref: Reference, w: float, gains: KinematicGains,
                        d: float, xi_w: float = 0.0) -> tuple[float, float]:
    """(definite part ≤ 0, residual R) of V̇ (35) under v = v_c, w = w_c [m²/s] (module docstring).

    The definite part is the Π of (38). ``e`` (3,) [m, m, rad]; ``ref`` the reference (v_r [m/s]);
    ``w`` the robot's turn rate [rad/s]; ``gains`` K_x, K_y, K_θ, K_v; ``d`` [m]; ``xi_w`` [rad/s].
    """
    kv = ref.v + gains.K_v
    definite = -gains.K_x * e[0] ** 2 - kv * gains.K_theta / gains.K_y * math.sin(e[2]) ** 2
    residual = -gains.K_v * e[1] * math.sin(e[2]) - d * w * e[1] - xi_w * math.sin(e[2]) / gains.K_y
    return float(definite), float(residual)
