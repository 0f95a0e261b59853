"""Task 1, deployment: IPF potential (16)-(22), low-pass filter, reference (17)-(18).

Per robot j (Fig. 5):

1. A particle p_j starts at the robot's initial position and moves with the
   virtual force (22), ṗ_j = F(p_j) = −λ₁ H ∇H / |∇H|², so that
   dH/dt = −λ₁ H along it (19)-(21): H decays exponentially.
2. A critically damped second-order low-pass filter smooths the particle
   path: p̈_r = ω²(p_j − p_r) − 2ζω ṗ_r. Its state gives ṗ_r and p̈_r
   exactly, which (18) needs (the paper does not say which filter; a first
   order one would give a discontinuous ṗ_r at t = 0).
3. (18) gives v_r, θ_r = atan2(ẏ_r, ẋ_r), w_r = (ẋ ÿ − ẏ ẍ)/|ṗ|² (held at
   rest, see ``kinematic.heading_from_velocity``).

Bounded force. (22) divides by |∇H|², which vanishes at the IPF's critical
points (there is always one inside a closed curve). We use the regularised
pseudo-inverse F = −λ₁ H ∇H / (|∇H|² + ε²) and then clip |F| to ``force_max``.
Away from critical points (|∇H| ≫ ε) this is (22); near one the force stays
bounded. ε is relative to the smallest gradient on the curve
(``grad_eps`` · min |∇H| over the curve), so on and near the curve the
regularisation changes the decay rate of (19) by less than grad_eps²
everywhere (high-degree IPFs have |∇H| varying by orders of magnitude along
the curve; a median-based ε slowed the decay where |∇H| is small).

The particle and the filter are integrated with RK4 at the control period.

H is whatever deployment field :mod:`field` chose and certified for the
curve (the exact IPF, a faithful fitted IPF, or the signed distance to the
curve); anything with ``value_and_gradient`` (one point) and vectorised
``value``/``gradient`` serves. :func:`virtual_forces` and
:func:`integrate_particles` are the same law for many particles at once (the
certificate's orbit check, :mod:`deploy_batch`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .efd import EFD
from .integrate import rk4_step
from .ipf import IPF
from .kinematic import Reference, heading_from_velocity


@dataclass(frozen=True)
class DeploymentParams:
    """λ₁ of (19) [1/s]; filter ω [rad/s], ζ; force bound [m/s]; ε factor."""

    lambda1: float = 0.5
    filter_omega: float = 3.0
    filter_zeta: float = 1.0
    force_max: float = 5.0
    grad_eps: float = 0.05


def gradient_scale(ipf: IPF, curve: EFD, samples: int = 400) -> float:
    """Smallest |∇H| on the curve (1/m in H units)."""
    return float(np.min(np.linalg.norm(ipf.gradient(curve.sample(samples)), axis=1)))


def virtual_force(ipf: IPF, p: np.ndarray, lambda1: float, eps: float, force_max: float) -> np.ndarray:
    """Bounded virtual force (22) at ``p`` (2,) [m]: (2,) [m/s].

    It gives dH/dt = −λ₁ H along the particle (19)-(20), i.e. (21) ∇H·F = −λ₁ H, while |∇H| ≫ ``eps``.
    ``ipf`` the field H (value_and_gradient); ``lambda1`` λ₁ [1/s]; ``eps`` the regularisation ε of |∇H|
    (∇H's unit); ``force_max`` the bound on |F| [m/s].
    """
    h, g = ipf.value_and_gradient(p)
    f = -lambda1 * h * g / (float(g @ g) + eps * eps)
    n = float(np.linalg.norm(f))
    return f * (force_max / n) if n > force_max else f


@dataclass
class DeploymentReference:
    """Reference generator of one robot for Task 1 (state: particle and filter)."""

    ipf: IPF
    params: DeploymentParams
    eps: float
    particle: np.ndarray
    theta_r: float
    p_r: np.ndarray = field(default=None)  # type: ignore[assignment]
    p_r_dot: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        self.particle = np.array(self.particle, dtype=float)
        self.p_r = self.particle.copy() if self.p_r is None else np.array(self.p_r, dtype=float)

    @classmethod
    def start(cls, ipf: IPF, curve: EFD, params: DeploymentParams, q0: np.ndarray) -> "DeploymentReference":
        eps = params.grad_eps * gradient_scale(ipf, curve)
        return cls(ipf, params, eps, np.array(q0[:2], dtype=float), float(q0[2]))

    def _rhs(self, s: np.ndarray) -> np.ndarray:
        part, pr, prd = s[0:2], s[2:4], s[4:6]
        w, z = self.params.filter_omega, self.params.filter_zeta
        f = virtual_force(self.ipf, part, self.params.lambda1, self.eps, self.params.force_max)
        return np.concatenate([f, prd, w * w * (part - pr) - 2.0 * z * w * prd])

    def reference(self) -> Reference:
        s = np.concatenate([self.particle, self.p_r, self.p_r_dot])
        p_ddot = self._rhs(s)[4:6]
        theta, w_r = heading_from_velocity(self.p_r_dot, p_ddot, self.theta_r)
        return Reference(self.p_r.copy(), self.p_r_dot.copy(), theta, w_r)

    def step(self, dt: float) -> Reference:
        """Advance particle and filter by dt; return the new reference."""
        s = np.concatenate([self.particle, self.p_r, self.p_r_dot])
        s = rk4_step(lambda x, c: self._rhs(x), s, dt)
        self.particle, self.p_r, self.p_r_dot = s[0:2], s[2:4], s[4:6]
        ref = self.reference()
        self.theta_r = ref.theta
        return ref


def virtual_forces(field, p: np.ndarray, lambda1: float, eps: float, force_max: float) -> np.ndarray:
    """The bounded force (22) at N points ``p`` (N, 2) [m] at once: (N, 2) [m/s]; (21) holds where not bounded.

    ``field`` has vectorised value/gradient; ``lambda1`` λ₁ [1/s]; ``eps`` ε (∇H's unit); ``force_max`` [m/s].
    """
    h = np.asarray(field.value(p), dtype=float)
    g = np.asarray(field.gradient(p), dtype=float)
    f = (-lambda1 * h / (np.sum(g * g, axis=1) + eps * eps))[:, None] * g
    n = np.hypot(f[:, 0], f[:, 1])
    over = n > force_max
    f[over] *= (force_max / n[over])[:, None]
    return f


def integrate_particles(field, starts: np.ndarray, lambda1: float, eps: float, force_max: float, dt: float,
                        steps: int) -> np.ndarray:
    """Particles of (22) from ``starts`` (N, 2) [m], RK4 at period ``dt`` [s] for ``steps`` steps: positions (steps + 1, N, 2) [m].

    ``field``, ``lambda1`` [1/s], ``eps``, ``force_max`` [m/s] as in :func:`virtual_forces`.
    The particle part of :meth:`DeploymentReference.step` for many particles at once (the
    filter does not feed back into the particle, so the particle path is a function of the
    start alone).
    """
    p = np.array(starts, dtype=float).reshape(-1, 2)
    out = np.empty((steps + 1, len(p), 2))
    out[0] = p
    for k in range(steps):
        p = rk4_step(lambda x, c: virtual_forces(field, x, lambda1, eps, force_max), p, dt)
        out[k + 1] = p
    return out


__all__ = ["DeploymentParams", "DeploymentReference", "virtual_force", "virtual_forces", "integrate_particles",
           "gradient_scale"]
