"""The leader's cascaded PID of Fig. 10, (47)-(48): gains (scenario ``leader.gains``) and the PID.

PID form (48) ``u = Kp [e + (1/Ti) int e dt + Td de/dt]`` with gains given per
unit mass/inertia (the outputs above are accelerations), i.e. (48) with Kp
scaled by M or I.  de/dt is "derivative on measurement": the measured rate
enters with a minus sign and the reference rate is the analytic one from the
(C2) reference for x, y, z, psi and, for phi/theta, a backward difference of
phi_r/theta_r scaled by ``rate_feedforward`` (Fig. 10: phi_r, theta_r
"feed-forward" the roll/pitch blocks).  There is no set-point kick because
the reference is continuous.  Anti-windup: the integral term Kp/Ti int e is
clamped to +-``i_limit``.  Ti = inf disables the integral.  The thrust is
clipped to [0.1, ``max_thrust_ratio``] M g (our addition).

The cascade itself (steps 1-4 below) is :class:`leader.QuadrotorLeader`'s control.

Control (Sec. 6 end, Fig. 10).  Every ``dt`` (the paper's dt = 0.02 s):

1. altitude/yaw (fully actuated): PID (48) on e_z, e_psi (yaw error wrapped to
   (-pi, pi]) with reference feed-forward and gravity compensation
       u_z   = M (g + zdd_r + PID_z) / (C_phi C_theta),
       u_psi = Iz (psidd_r + PID_psi);
2. x, y (under-actuated): PID (48) on e_x, e_y with reference acceleration
   feed-forward gives the virtual inputs
       u_x = M (xdd_r + PID_x) / u_z,   u_y = M (ydd_r + PID_y) / u_z;
3. (47): phi_r = asin(u_x S_psi - u_y C_psi),
         theta_r = asin((u_x C_psi + u_y S_psi) / C_phi_r).
   With the u_x, u_y above, u_x S_psi - u_y C_psi = S_phi and
   u_x C_psi + u_y S_psi = S_theta C_phi exactly, so the printed signs of (47)
   are correct.  The asin arguments and the angles are clipped to
   ``max_tilt`` (default 0.6 rad; our addition);
4. roll/pitch: PID (48) u_phi = Ix PID_phi(phi_r - phi), same for theta.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .schema import key


@dataclass(frozen=True)
class PidGains:
    """Gains of (48): u = kp [e + (1/ti) int e + td de/dt]; |kp/ti int e| <= i_limit (per unit mass/inertia)."""

    kp: float = key(unit="1/s²", doc="proportional gain", nonneg=True)
    ti: float = key(math.inf, "s", "integral time (.inf: no integral)", allow_inf=True, lo=0.0, lo_open=True,
                    message="must be > 0 (use .inf to disable the integral)")
    td: float = key(0.0, "s", "derivative time", nonneg=True)
    i_limit: float = key(math.inf, "", "clamp of the integral term (output units)", nonneg=True, allow_inf=True)


PID_AXES = ("x", "y", "z", "psi", "phi", "theta")


@dataclass(frozen=True)
class QuadrotorGains:
    """Tuned cascaded-PID gains (per unit mass/inertia) and limits.

    Roll/pitch: omega_n = 20 rad/s, zeta = 0.8 (kp = omega_n^2, td = 2 zeta/omega_n);
    x/y: omega_n = 2 rad/s, zeta = 0.9; z: 3 rad/s; psi: 4 rad/s.  On the
    blended Table 1 (:data:`~.leader_reference.TABLE1_CONFIG`) at dt = 0.02 s
    with 5 RK4 substeps: max horizontal error 0.28 m, yaw error 0.006 rad,
    altitude error 0.11 m, max tilt 0.63 rad (tested in test/test_leader.py).
    """

    x: PidGains = key(factory=lambda: PidGains(kp=4.0, ti=8.0, td=0.9, i_limit=1.0), doc="x position PID")
    y: PidGains = key(factory=lambda: PidGains(kp=4.0, ti=8.0, td=0.9, i_limit=1.0), doc="y position PID")
    z: PidGains = key(factory=lambda: PidGains(kp=9.0, ti=6.0, td=0.6, i_limit=2.0), doc="altitude PID")
    psi: PidGains = key(factory=lambda: PidGains(kp=16.0, ti=8.0, td=0.45, i_limit=2.0), doc="yaw PID")
    phi: PidGains = key(factory=lambda: PidGains(kp=400.0, td=0.08), doc="roll PID")
    theta: PidGains = key(factory=lambda: PidGains(kp=400.0, td=0.08), doc="pitch PID")
    max_tilt: float = key(0.6, "rad", "clip of phi_r, theta_r", lo=0.0, lo_open=True, hi=1.5, hi_open=True,
                          message="must be in (0, 1.5) rad")
    rate_feedforward: float = key(0.5, "", "weight of d(phi_r)/dt in the roll/pitch derivative term", nonneg=True)
    max_thrust_ratio: float = key(3.0, "", "u_z <= ratio · M g", lo=1.0, lo_open=True,
                                  message="must be > 1 (the leader must be able to hover)")


class Pid:
    """Discrete PID (48), derivative supplied by the caller, clamped integral."""

    def __init__(self, gains: PidGains) -> None:
        self.gains = gains
        self.integral = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def update(self, error: float, error_rate: float, dt: float) -> float:
        """One step of the PID (48): K_p [e + (1/T_i) Σ e dt + T_d ė], the integral term clamped.

        ``error`` e_k (the controlled unit), ``error_rate`` ė_k (per s), ``dt`` [s]. Returns u_k.
        """
        g = self.gains
        out = g.kp * (error + g.td * error_rate)
        if math.isfinite(g.ti) and g.kp > 0.0:
            self.integral += error * dt
            bound = g.i_limit * g.ti / g.kp
            self.integral = min(max(self.integral, -bound), bound)
            out += g.kp / g.ti * self.integral
        return out
