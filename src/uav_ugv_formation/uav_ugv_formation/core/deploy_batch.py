"""Task 1 for many robots at once: the deployment of :func:`sim.simulate`, vectorised over robots.

Robots do not interact in Task 1 (each has its own particle (16)-(22), filter
and law (24)), so N robots started from N poses evolve exactly as N separate
runs would: :func:`deploy_batch` steps them together, each step one numpy
call per stage instead of N Python calls. Per period dt, in the order of
:func:`sim.simulate` and :class:`formation.FormationControllerCore`:

1. reference from the particle/filter state S_k = (p_j, p_r, ṗ_r): θ_r by
   atan2 of ṗ_r (held below 1e-3 m/s), w_r = (ẋ ÿ − ẏ ẍ)/|ṗ|², p̈_r from the
   filter ((18), :func:`kinematic.heading_from_velocity`);
2. error (23) and the law (24) with the deployment gains;
3. the velocity loop: Case 2 the robust torque law (45) with v̇_c by backward
   difference (zero on the first step) clipped to ``vc_dot_max``; Case 1 the
   velocity servo (:mod:`torque`);
4. the plant (11)-(13) (:class:`ugv.UGVPlant`, already vectorised) and the
   particle/filter RK4 advance by dt.

``test_deploy_batch.py`` checks it against :func:`sim.simulate` robot by robot
(positions equal to 1e-9 m over Task 1). It records each robot's true
distance to the curve (:mod:`projection`) every step, so arrival, success and
separations come from the same numbers the broadcaster's switch uses.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np

from .deployment import gradient_scale, virtual_forces
from .efd import EFD
from .integrate import rk4_step
from .projection import CurveProjector
from .scenario import Scenario
from .ugv import FrictionDisturbance, UGVPlant

V_EPS = 1e-3          # heading hold below this reference speed [m/s] (kinematic.heading_from_velocity)


@dataclass
class BatchDeployment:
    """Task 1 of N robots: times (K+1,), positions (K+1, N, 2) [m], true distances (K+1, N) [m];
    ``reference_distance`` (N,): true distance of each robot's reference p_r at the end [m]."""

    t: np.ndarray
    positions: np.ndarray
    distance: np.ndarray
    tolerance_m: float
    reference_distance: np.ndarray

    def arrival_s(self) -> np.ndarray:
        """Per robot, the first time its true distance is below the tolerance (NaN: never), as the switch tests it."""
        below = self.distance < self.tolerance_m
        out = np.full(below.shape[1], math.nan)
        ok = below.any(axis=0)
        out[ok] = self.t[np.argmax(below[:, ok], axis=0)]
        return out

    def min_separation(self, groups: np.ndarray) -> np.ndarray:
        """Per group of robots (``groups``: group id per robot), the smallest distance between two of them [m]."""
        out = []
        for g in np.unique(groups):
            p = self.positions[:, groups == g, :]
            if p.shape[1] < 2:
                out.append(math.inf)
                continue
            d = np.linalg.norm(p[:, :, None, :] - p[:, None, :, :], axis=-1)
            iu = np.triu_indices(p.shape[1], 1)
            out.append(float(d[:, iu[0], iu[1]].min()))
        return np.array(out)


def _heading(prd: np.ndarray, pdd: np.ndarray, theta_prev: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    speed2 = np.sum(prd * prd, axis=1)
    moving = speed2 >= V_EPS * V_EPS
    raw = np.arctan2(prd[:, 1], prd[:, 0])
    theta = theta_prev + ((raw - theta_prev + math.pi) % (2.0 * math.pi) - math.pi)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = (prd[:, 0] * pdd[:, 1] - prd[:, 1] * pdd[:, 0]) / speed2
    return np.where(moving, theta, theta_prev), np.where(moving, w, 0.0)


def deploy_batch(sc: Scenario, field: Any, curve: EFD, poses: np.ndarray, friction_deltas: np.ndarray,
                 time_limit_s: Optional[float] = None, projector: Optional[CurveProjector] = None,
                 progress: Optional[Callable[[int, int], None]] = None) -> BatchDeployment:
    """Deploy robots from ``poses`` (N, 3) [m, m, rad] on ``field`` for ``curve`` (Task 1 only).

    ``friction_deltas`` (N,): δ_j of the Sec. 7.1 friction/disturbance model per robot;
    robot parameters, gains, case and dt from ``sc``; runs ``time_limit_s`` (default the
    scenario's) without a task switch.
    """
    dt = sc.dt
    poses = np.array(poses, dtype=float).reshape(-1, 3)
    n = len(poses)
    steps = int(round((time_limit_s if time_limit_s is not None else sc.time_limit_s) / dt))
    dep, gains, ugv = sc.deployment, sc.deployment_gains, sc.ugv
    eps = dep.grad_eps * gradient_scale(field, curve)
    pr = projector or CurveProjector(curve)
    effects = [FrictionDisturbance(float(d), sc.friction[0], sc.friction[1], sc.disturbance) for d in friction_deltas]
    plant = UGVPlant([ugv] * n, effects, np.column_stack([poses, np.zeros((n, 2))]))
    Md = np.diag(ugv.M)                   # the diagonal of M̄ (12)
    B_inv = ugv.B_inv
    mcd = ugv.m_c * ugv.d
    kv = np.array([e.delta * e.friction_v for e in effects])
    kw = np.array([(1.0 - e.delta) * e.friction_w for e in effects])
    tq = sc.torque
    K4, gamma, lim = np.array(tq.K4), np.array(tq.gamma), np.array(tq.vc_dot_max)
    servo = np.array(sc.case1_servo)
    om, ze = dep.filter_omega, dep.filter_zeta

    def rhs(s: np.ndarray) -> np.ndarray:
        part, prp, prd = s[:, 0:2], s[:, 2:4], s[:, 4:6]
        f = virtual_forces(field, part, dep.lambda1, eps, dep.force_max)
        return np.hstack([f, prd, om * om * (part - prp) - 2.0 * ze * om * prd])

    S = np.hstack([poses[:, :2], poses[:, :2], np.zeros((n, 2))])
    theta_r = poses[:, 2].copy()
    last_vc: Optional[np.ndarray] = None
    t = np.arange(steps + 1) * dt
    positions = np.empty((steps + 1, n, 2))
    dist = np.empty((steps + 1, n))
    for k in range(steps + 1):
        q = plant.state
        positions[k] = q[:, :2]
        dist[k] = pr.distance(q[:, :2])
        if k == steps:
            break
        prp, prd = S[:, 2:4], S[:, 4:6]
        pdd = om * om * (S[:, 0:2] - prp) - 2.0 * ze * om * prd
        theta_r, w_r = _heading(prd, pdd, theta_r)
        c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
        dx, dy = prp[:, 0] - q[:, 0], prp[:, 1] - q[:, 1]
        ex, ey = c * dx + s * dy, -s * dx + c * dy
        eth = (theta_r - q[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
        v_r = prd[:, 0] * np.cos(theta_r) + prd[:, 1] * np.sin(theta_r)
        kvr = v_r + gains.K_v
        v_c = v_r * np.cos(eth) + gains.K_x * ex
        w_c = w_r + kvr * gains.K_y * ey + kvr * gains.K_theta * np.sin(eth)
        vc = np.column_stack([v_c, w_c])
        vel = q[:, 3:5]
        e_v = vc - vel
        if sc.case == 2:
            rate = np.zeros_like(vc) if last_vc is None else np.clip((vc - last_vc) / dt, -lim, lim)
            last_vc = vc
            w = vel[:, 1]
            f = rate * Md + np.column_stack([-mcd * w * w_c, mcd * w * v_c]) + np.column_stack(
                [kv * vel[:, 0], kw * w])
            sw = np.clip(e_v / np.array(tq.boundary), -1.0, 1.0) if tq.switching == "sat" else np.sign(e_v)
            force = Md * K4 * e_v + f + gamma * sw
        else:
            force = Md * servo * e_v
        plant.step(force @ B_inv.T, dt)
        S = rk4_step(lambda x, c: rhs(x), S, dt)
        if progress is not None and k % 50 == 0:
            progress(k, steps)
    return BatchDeployment(t, positions, dist, sc.tolerance_m, pr.distance(S[:, 2:4]))


__all__ = ["BatchDeployment", "deploy_batch"]
