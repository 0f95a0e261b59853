"""Robot limits (scenario ``robots.limits``): command and torque saturation, and the re-entry ramp.

The paper gives no motor data for the Sec. 7.1 robot (m = 15 kg, R_w = 0.1 m,
L_w = 0.32 m). The defaults below are the smallest round figures that never
bind on the Sec. 7.1 runs (Case 1 and Case 2, disturbance seeds 7-11), the
only data the paper fixes; they are not a motor's datasheet:

===========  =======  ====================================================================
key          default  Sec. 7.1 happy-path peak it must clear (measured, seed 7)
===========  =======  ====================================================================
``v_max``    20 m/s   |v_c| 13.8 m/s (Case 1, ugv3, after the switch); |v| 11.1 m/s
``w_max``    20 rad/s |w_c| 15.8 rad/s (Case 2, ugv1, at the switch); |w| 4.1 rad/s
``tau_max``  20 N m   |tau| 10.6 N m per wheel (Case 2); 7.8 N m in Case 1
===========  =======  ====================================================================

What they mean for the plant (11)-(13) with M̄ = diag(m + 2 I_w/R_w², I + 2 L_w² I_w/R_w²)
= diag(15.5 kg, 0.761 kg m²): tau_max = 20 N m per wheel gives at most
a_max = 2 tau_max/(R_w M̄₁₁) = 25.8 m/s² and alpha_max = 2 L_w tau_max/(R_w M̄₂₂) = 168 rad/s²,
and a generalised force (400 N, 128 N m) far above the disturbance bound
|τ̄_d| <= (1.0 N, 0.42 N m) that γ of (45) must dominate.

Saturation (:func:`saturate_command`): v_c and w_c are clipped independently
to ±v_max, ±w_max (the saturated Kanayama law: each channel keeps its sign, so
V̇ of (34) keeps the sign of its definite part whenever the clip binds on one
channel only). Wheel torques (:func:`saturate_torques`) are scaled together,
τ·min(1, tau_max/max|τ_i|), which keeps the direction of the generalised force
B̄τ (the ratio of force to yaw torque the loop (45) asked for).

Re-entry after a leader loss (:func:`reentry_time`): the command, held at zero
while the leader was stale, is ramped back in as s(τ)·u with the quintic
smoothstep s (s(0) = 0, s(1) = 1, s' = s'' = 0 at both ends, peak
s' = 15/8) over T_re, so it starts from the held zero without a jump. u is
bounded by the limits, so the ramp's rate is at most (15/8)·v_max/T_re in v
and (15/8)·w_max/T_re in w; requiring these within the wheels' a_max and
alpha_max gives T_re = (15/8)·max(v_max/a_max, w_max/alpha_max): 1.45 s for
the Sec. 7.1 robot with the defaults.
"""
from __future__ import annotations

from dataclasses import dataclass
import numpy as np

from .schema import key
from .ugv import UGVParams

#: Above this the odometry of a robot is refused as out of range (ros.convert.odometry_problem):
#: a limit beyond it would command speeds no odometry could confirm.
MAX_SPEED = 100.0
SMOOTHSTEP5_PEAK_RATE = 15.0 / 8.0
_ODOMETRY_RANGE = f"must be < {MAX_SPEED:g} (odometry beyond it is refused as out of range)"


@dataclass(frozen=True)
class RobotLimits:
    """Saturation limits of one robot: |v_c| <= v_max [m/s], |w_c| <= w_max [rad/s], |τ_i| <= tau_max [N m]."""

    v_max: float = key(20.0, "m/s", "clip of |v_c|", positive=True, hi=MAX_SPEED, hi_open=True,
                       message=_ODOMETRY_RANGE)
    w_max: float = key(20.0, "rad/s", "clip of |w_c|", positive=True, hi=MAX_SPEED, hi_open=True,
                       message=_ODOMETRY_RANGE)
    tau_max: float = key(20.0, "N m", "clip of each wheel torque", positive=True)


def saturate_command(v: float, w: float, limits: RobotLimits) -> tuple[float, float, bool]:
    """(v_c, w_c) clipped to ±v_max [m/s], ±w_max [rad/s]; True when a clip bound."""
    vs = min(max(v, -limits.v_max), limits.v_max)
    ws = min(max(w, -limits.w_max), limits.w_max)
    return vs, ws, (vs != v or ws != w)


def saturate_torques(tau: np.ndarray, limits: RobotLimits) -> tuple[np.ndarray, bool]:
    """Wheel torques (τ_R, τ_L) [N m], shape (2,), scaled together so max |τ_i| <= tau_max; True when scaled."""
    tau = np.asarray(tau, dtype=float)
    peak = float(np.max(np.abs(tau)))
    if peak <= limits.tau_max:
        return tau, False
    # the scaled peak can round to tau_max (1 + 2^-52) (1.6 % of random cases): clip that last ulp
    return np.clip(tau * (limits.tau_max / peak), -limits.tau_max, limits.tau_max), True


def acceleration_capability(ugv: UGVParams, limits: RobotLimits) -> tuple[float, float]:
    """(a_max [m/s²], alpha_max [rad/s²]) both wheels at tau_max can give, from B̄ and M̄ of (12)."""
    M = np.diag(ugv.M)
    return (2.0 * limits.tau_max / (ugv.R_w * M[0]), 2.0 * ugv.L_w * limits.tau_max / (ugv.R_w * M[1]))


def reentry_time(ugv: UGVParams, limits: RobotLimits) -> float:
    """T_re [s]: the smoothstep ramp of the command after a leader loss never outpaces the wheels (module doc)."""
    a_max, alpha_max = acceleration_capability(ugv, limits)
    return SMOOTHSTEP5_PEAK_RATE * max(limits.v_max / a_max, limits.w_max / alpha_max)


def ramp(u: float) -> float:
    """Quintic smoothstep s(u) on [0, 1] (clipped), the re-entry factor."""
    u = min(max(u, 0.0), 1.0)
    return u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u)


__all__ = ["RobotLimits", "saturate_command", "saturate_torques", "acceleration_capability", "reentry_time", "ramp",
           "MAX_SPEED"]
