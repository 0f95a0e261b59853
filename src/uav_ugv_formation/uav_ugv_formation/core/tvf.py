"""Task 2, time-varying formation (TVF) reference: eqs. (25)-(27), δ_j of Fig. 8.

p_jr(t) = p_q(t) + R(ψ_q) EFDs(δ_j, t)                                  (25)-(26)

with EFDs of (27) from the dynamical EFD vectors (3). Differentiating, with
Ṙ = ψ̇ R J, J = [[0, −1], [1, 0]] and J² = −I:

ṗ_jr = ṗ_q + ψ̇_q R J o + R ȯ
p̈_jr = p̈_q + ψ̈_q R J o − ψ̇_q² R o + 2 ψ̇_q R J ȯ + R ö

(o = EFDs(δ_j, t)). θ_jr = atan2(ẏ_jr, ẋ_jr) (stated after (25)) and
θ̇_jr from ṗ_jr, p̈_jr: this is why the leader broadcasts its acceleration and
yaw acceleration (Sec. 6, (42)-(43)). The kinematic law applied to this
reference is in :mod:`kinematic` ((31)-(32) reduce to (24) there).

δ_j: at the task switch each robot gets the curve parameter of the curve
point nearest to it, in the leader frame (Fig. 8).

A leader state older (or newer) than the robot's step by τ is carried to the
step's time before (25) is evaluated (:meth:`LeaderPlanar.extrapolated`,
constant acceleration and yaw acceleration). In lockstep τ = 0 (the state is
used as it is, bit for bit) except while the leader is silent and not yet
stale (τ <= ``leader_hold_s``); in realtime the leader's and the robot's
messages are never of the same instant. Without it, a silent leader's frozen
position with its 5.7 m/s velocity made a reference that stood still while
claiming to move: the robots overran it, turned round (a yaw rate of 4.5 rad/s
when the hold began) and came back from the hold facing 2 rad off, which the
saturated law in realtime did not recover from (errors of 44 m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .efd import EFD, nearest_parameter
from .kinematic import Reference, heading_from_velocity

J = np.array([[0.0, -1.0], [1.0, 0.0]])


def rot(psi: float) -> np.ndarray:
    """The planar part of R_q^w of (26): rotation (2, 2) by the leader's yaw ``psi`` [rad]."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class LeaderPlanar:
    """The planar part of the leader state the followers need (Assumption 2)."""

    p: np.ndarray          # (x_q, y_q) [m]
    p_dot: np.ndarray      # [m/s]
    p_ddot: np.ndarray     # [m/s²]
    psi: float             # ψ_q [rad]
    psi_dot: float         # [rad/s]
    psi_ddot: float        # [rad/s²]

    def extrapolated(self, tau: float) -> "LeaderPlanar":
        """The state tau [s] later (earlier if negative) at constant p̈ and ψ̈; tau = 0 returns self."""
        if tau == 0.0:
            return self
        return LeaderPlanar(self.p + self.p_dot * tau + 0.5 * self.p_ddot * tau * tau,
                            self.p_dot + self.p_ddot * tau, self.p_ddot,
                            self.psi + self.psi_dot * tau + 0.5 * self.psi_ddot * tau * tau,
                            self.psi_dot + self.psi_ddot * tau, self.psi_ddot)


@dataclass(frozen=True)
class TvfReference:
    """(25) and its derivatives for one robot, plus the offset norms used by (33)."""

    p: np.ndarray
    p_dot: np.ndarray
    p_ddot: np.ndarray
    offset_norm: float
    offset_rate_norm: float


def tvf_reference(leader: LeaderPlanar, o: np.ndarray, o_dot: np.ndarray, o_ddot: np.ndarray) -> TvfReference:
    """p_jr, ṗ_jr, p̈_jr of (25) from the offset EFDs(δ_j, t) of (27) and its time derivatives.

    ``leader`` the leader's planar state (p_q [m], ψ_q [rad] and derivatives); ``o``, ``o_dot``,
    ``o_ddot`` (2,) [m, m/s, m/s²]: use ``DynamicEFD.offset_derivatives(δ_j, t)`` (or a broadcast
    shape sample). Returns positions, velocities and accelerations [m, m/s, m/s²], each (2,).
    """
    r = rot(leader.psi)
    rj = r @ J
    p = leader.p + r @ o
    p_dot = leader.p_dot + leader.psi_dot * (rj @ o) + r @ o_dot
    p_ddot = (leader.p_ddot + leader.psi_ddot * (rj @ o) - leader.psi_dot ** 2 * (r @ o)
              + 2.0 * leader.psi_dot * (rj @ o_dot) + r @ o_ddot)
    return TvfReference(p, p_dot, p_ddot, float(np.linalg.norm(o)), float(np.linalg.norm(o_dot)))


def to_reference(ref: TvfReference, theta_prev: float) -> Reference:
    """Heading and turn rate of the TVF reference (θ_jr after (25)), by (18).

    ``ref`` from :func:`tvf_reference`; ``theta_prev`` the last heading [rad].
    """
    theta, w = heading_from_velocity(ref.p_dot, ref.p_ddot, theta_prev)
    return Reference(ref.p, ref.p_dot, theta, w)


def assign_delta(leader_p: np.ndarray, leader_psi: float, shape_at_start: EFD, robot_p: np.ndarray) -> float:
    """δ_j of the curve point nearest to the robot, in the leader frame (Fig. 8)."""
    local = rot(leader_psi).T @ (np.asarray(robot_p, dtype=float) - np.asarray(leader_p, dtype=float))
    return nearest_parameter(shape_at_start.translated(0.0, 0.0), local)
