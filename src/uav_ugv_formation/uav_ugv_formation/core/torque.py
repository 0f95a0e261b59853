"""Velocity loops from (v_c, w_c) to wheel torques: Case 2 robust loop (14), (39)-(46); Case 1.

Case 2. With e_v = v_c − v (39) and the plant (12)
M̄ v̇ + V̄_m v + F̄ + τ̄_d = B̄ τ, the law

    τ = B̄⁻¹ [ M̄ K₄ e_v + f + γ·sign(e_v) ],   f = M̄ v̇_c + V̄_m v_c + F̄(v)   (45), (41)

gives the closed loop M̄ ė_v = −(M̄ K₄ + V̄_m) e_v + τ̄_d − γ·sign(e_v)   (46).
The paper prints (45) with −γ·sign(e_v); substituting that into (12) gives
+γ·sign(e_v) in (46), which pushes e_v away from 0 (it would need γ < 0). The
sign of (46) is the one its proof (51)-(52) uses, so (45) takes +γ·sign(e_v).
(With τ̄_d entering (12) on the left, M̄ ė_v carries +τ̄_d, as in (46).)
Since V̄_m is skew-symmetric, ½ e_vᵀ M̄ e_v decreases whenever
γ_i > |τ̄_d,i|: |e_v| reaches 0 in finite time up to the chattering of the
discrete switch (Theorem 6.1's ultimate bound).

v̇_c (42)-(43) is built from what the robot receives: the backward difference
of successive commands, (v_c,k − v_c,k−1)/dt (zero on the first step),
clipped to ``vc_dot_max`` so a reference jump at the task switch does not ask
for an impulse. F̄ in f uses the robot's own friction model (the paper's (41)
uses F̄_j(v_j)); the unknown part is τ̄_d, which the switching term absorbs.
``switching="sat"`` replaces sign by a saturation with boundary layer φ (the
variant the paper mentions after Theorem 6.1; its stability is not claimed).

Case 1 (no torque loop: "perfect velocity tracking assumed"). The kinematic
commands are designed as if v = v_c, but the simulated robots keep their
dynamics, friction and disturbance. The commands reach the plant through a
model-free proportional wheel-velocity servo, as a motor driver given a speed
set-point would: τ = B̄⁻¹ M̄ K_s (v_c − v), with K_s = K₄ by default so both
cases share the same linear bandwidth and differ only by the model-based
feed-forward f and the switching term.

Both loops saturate their wheel torques to ``robots.limits.tau_max``
(:func:`limits.saturate_torques`: scaled together, so B̄τ keeps its direction);
:meth:`RobustTorqueController.command` also returns whether the limit bound.
The loop's v̇_c memory is reset by :meth:`RobustTorqueController.reset` (a held
or invalid step), so a command that comes back after a gap is not
differentiated across it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .enums import Switching
from .limits import RobotLimits, saturate_torques
from .schema import key
from .ugv import FrictionDisturbance, UGVParams


@dataclass(frozen=True)
class TorqueGains:
    """K₄ [1/s] (diagonal), γ (N, N m), switching mode, boundary φ, v̇_c clip."""

    K4: tuple[float, float] = key((1.5, 1.5), "1/s", "K₄ of (44)", positive=True)
    gamma: tuple[float, float] = key((1.15, 0.435), "N, N m", "γ of (45), must exceed the disturbance bound",
                                     positive=True)
    switching: Switching = key(Switching.SIGN, "", "sign (paper) or sat (boundary layer)")
    boundary: tuple[float, float] = key((0.02, 0.02), "m/s, rad/s", "boundary layer φ for sat", positive=True)
    vc_dot_max: tuple[float, float] = key((20.0, 40.0), "m/s², rad/s²", "clip of the finite-difference v̇_c",
                                          positive=True)


def switch(e_v: np.ndarray, gains: TorqueGains) -> np.ndarray:
    """s(e_v) of (45): sign(e_v), or sat(e_v/φ) with ``gains.switching == "sat"``.

    ``e_v`` (2,) [m/s, rad/s]; ``gains`` the loop's gains (switching mode, boundary φ). Returns (2,), unitless.
    """
    if gains.switching == Switching.SAT:
        return np.clip(e_v / np.asarray(gains.boundary), -1.0, 1.0)
    return np.sign(e_v)


@dataclass
class RobustTorqueController:
    """Case 2 torque loop (45) for one robot; keeps v_c of the last step for v̇_c.

    Applied to the plant (12) it gives the closed loop (46). Its proof (Theorem 6.1): Q̃ = Q + ½ e_vᵀ M̄ e_v
    (49), whose derivative (50) is, by (46) and the skew symmetry of V̄_m, (51)
    Q̇ − e_vᵀ M̄ K₄ e_v + e_vᵀ τ̄_d − e_vᵀ γ·sign(e_v), bounded (52) by Q̇ − e_vᵀ M̄ K₄ e_v
    when γ_i > |τ̄_d,i| (the sign of γ is the one this proof needs; module docstring).
    """

    params: UGVParams
    model: FrictionDisturbance
    gains: TorqueGains
    limits: RobotLimits = field(default_factory=RobotLimits)
    _last_vc: Optional[np.ndarray] = field(default=None, repr=False)

    def reset(self) -> None:
        """Forget the last command (v̇_c restarts from zero at the next one)."""
        self._last_vc = None

    def vc_dot(self, v_c: np.ndarray, dt: float) -> np.ndarray:
        """v̇_c of (42)-(43) as the robot can know it: the backward difference of the commands.

        ``v_c`` (2,) [m/s, rad/s], ``dt`` [s] since the last command. Returns (v_c − v_c,prev)/dt (2,)
        [m/s², rad/s²], clipped to ``vc_dot_max``; zero on the first call or for dt <= 0.
        """
        if self._last_vc is None or dt <= 0.0:
            rate = np.zeros(2)
        else:
            lim = np.asarray(self.gains.vc_dot_max)
            rate = np.clip((v_c - self._last_vc) / dt, -lim, lim)
        self._last_vc = np.array(v_c, dtype=float)
        return rate

    def generalized_force(self, v_c: np.ndarray, v: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(B̄τ, e_v) of (45) for command ``v_c`` = (v_c, w_c) and measured ``v`` = (v, w), each (2,) [m/s, rad/s].

        e_v = v_c − v (39); f = M̄ v̇_c + V̄_m v_c + F̄(v) (41); the auxiliary input u = v̇_c + K₄ e_v (44)
        enters as in the computed torque (14): B̄τ = M̄ u + V̄_m v_c + F̄(v) + γ·s(e_v). ``dt`` [s] since the
        last command (for v̇_c). Returns B̄τ (2,) [N, N m] and e_v (2,).
        """
        v_c = np.asarray(v_c, dtype=float)
        v = np.asarray(v, dtype=float)
        M = self.params.M
        e_v = v_c - v
        f = M @ self.vc_dot(v_c, dt) + self.params.V_m(v[1]) @ v_c + self.model.friction(v[0], v[1])
        force = M @ (np.asarray(self.gains.K4) * e_v) + f + np.asarray(self.gains.gamma) * switch(e_v, self.gains)
        return force, e_v

    def command(self, v_c: np.ndarray, v: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, bool]:
        """(τ, B̄τ, saturated?) of (45) for command ``v_c`` and measured ``v`` (2,) [m/s, rad/s], ``dt`` [s]
        since the last command: wheel torques τ = (τ_R, τ_L) (2,) [N m] saturated to tau_max, the generalised
        force (2,) [N, N m] they give, and whether they were scaled down."""
        force, _ = self.generalized_force(v_c, v, dt)
        tau, saturated = saturate_torques(self.params.B_inv @ force, self.limits)
        return tau, (self.params.B @ tau if saturated else force), saturated

    def torques(self, v_c: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        """Wheel torques (τ_R, τ_L) (2,) [N m] of (45) for command ``v_c`` and measured ``v`` (2,) [m/s, rad/s],
        ``dt`` [s] since the last command, saturated to tau_max."""
        return self.command(v_c, v, dt)[0]


@dataclass
class VelocityServo:
    """Case 1: model-free P wheel-velocity servo τ = B̄⁻¹ M̄ K_s (v_c − v), saturated to tau_max."""

    params: UGVParams
    K_s: tuple[float, float] = (1.5, 1.5)
    limits: RobotLimits = field(default_factory=RobotLimits)

    def generalized_force(self, v_c: np.ndarray, v: np.ndarray, dt: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(B̄τ, e_v) of Case 1: (14) with u = K_s e_v and no model terms, B̄τ = M̄ K_s (v_c − v).

        ``v_c``, ``v`` (2,) [m/s, rad/s]; ``dt`` unused (same signature as the Case 2 loop). Returns (2,) [N, N m], (2,).
        """
        e_v = np.asarray(v_c, dtype=float) - np.asarray(v, dtype=float)
        return self.params.M @ (np.asarray(self.K_s) * e_v), e_v

    def torques(self, v_c: np.ndarray, v: np.ndarray, dt: float = 0.0) -> np.ndarray:
        force, _ = self.generalized_force(v_c, v, dt)
        return saturate_torques(self.params.B_inv @ force, self.limits)[0]
