"""Nonholonomic UGV: kinematics (11), dynamics (12)-(13), Sec. 7.1 friction and disturbance.

State of robot j: (x, y, θ, v, w), where (x, y) is the point c at distance d
ahead of the wheel axle (Fig. 3), so (11) reads
ẋ = v cos θ − d w sin θ,  ẏ = v sin θ + d w cos θ,  θ̇ = w.

Dynamics (13) in the form (12): M̄ v̇ + V̄_m v + F̄ + τ̄_d = B̄ τ, with
M̄ = diag(m + 2 I_w/R_w², I + 2 L_w² I_w/R_w²),
V̄_m = [[0, −m_c d θ̇], [m_c d θ̇, 0]],  B̄ = (1/R_w)[[1, 1], [L_w, −L_w]],
τ = (τ_R, τ_L). V̄_m is skew-symmetric, so X^T V̄_m X = 0 (Remark 2.1).

Sec. 7.1 gives m = 15 kg, I = 0.71 kg m², R_w = 0.1 m, L_w = 0.32 m, d = 0.05 m
but neither m_c nor I_w. We take m_c = 13 kg (two 1 kg drive units) and
I_w = 0.0025 kg m² (a 1 kg, 0.1 m wheel-and-rotor); both are parameters.

Friction and disturbance of Sec. 7.1, with δ_j ~ U(0, 1) drawn per robot from
the scenario seed:  F̄ = [δ 0.1 v, (1 − δ) 0.12 w],
τ̄_d(t) = [0.7 e^{−0.5t} + 0.3 δ cos 2t,  0.3 e^{−0.3 δ t} + 0.12 sin 3t]
(t the simulation time), so |τ̄_d| <= (1.0, 0.42) < γ = (1.15, 0.435).

The plant integrates all N robots at once (vectorised) with classical RK4 and
zero-order-hold torques over ``substeps`` sub-steps of the control period.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .integrate import rk4_step
from .schema import key

if TYPE_CHECKING:
    from .scenario import Scenario


@dataclass(frozen=True)
class UGVParams:
    """Mechanical parameters of one robot (SI)."""

    m: float = key(15.0, "kg", "total mass m = m_c + 2 m_w", positive=True)
    I: float = key(0.71, "kg m²", "total equivalent inertia", positive=True)
    R_w: float = key(0.1, "m", "wheel radius", positive=True)
    L_w: float = key(0.32, "m", "half axle length", positive=True)
    d: float = key(0.05, "m", "axle-to-centre-of-mass distance", nonneg=True)
    m_c: float = key(13.0, "kg", "mass without drive units (assumed)", positive=True)
    I_w: float = key(0.0025, "kg m²", "wheel + rotor inertia about the axle (assumed)", positive=True)

    @property
    def M(self) -> np.ndarray:
        """M̄ of (12)."""
        return np.diag([self.m + 2.0 * self.I_w / self.R_w ** 2,
                        self.I + 2.0 * self.L_w ** 2 * self.I_w / self.R_w ** 2])

    @property
    def B(self) -> np.ndarray:
        """B̄ of (12): generalised force (N, N m) = B̄ (τ_R, τ_L)."""
        return np.array([[1.0, 1.0], [self.L_w, -self.L_w]]) / self.R_w

    @property
    def B_inv(self) -> np.ndarray:
        return np.linalg.inv(self.B)

    def V_m(self, w: float) -> np.ndarray:
        """V̄_m(θ̇) of (12), (2, 2) [kg m/s, kg m²/s terms], for the turn rate ``w`` [rad/s]."""
        k = self.m_c * self.d * w
        return np.array([[0.0, -k], [k, 0.0]])


@dataclass(frozen=True)
class FrictionDisturbance:
    """Sec. 7.1 friction F̄ and disturbance settings for one robot, given δ_j.

    τ̄_d(t) itself is evaluated, for all robots at once, by :meth:`UGVPlant.disturbances`.
    """

    delta: float
    friction_v: float = 0.1
    friction_w: float = 0.12
    disturbance: bool = True

    def friction(self, v: np.ndarray | float, w: np.ndarray | float) -> np.ndarray:
        """F̄ of Sec. 7.1, (δ 0.1 v, (1 − δ) 0.12 w) [N, N m], for ``v`` [m/s] and ``w`` [rad/s] (scalars or arrays of one shape); shape (2,) or (2, ...)."""
        return np.array([self.delta * self.friction_v * v, (1.0 - self.delta) * self.friction_w * w])


def kinematics(q: np.ndarray, v: np.ndarray, w: np.ndarray, d: np.ndarray,
               out: np.ndarray | None = None) -> np.ndarray:
    """q̇ of (11) for N robots: q (N, >= 3), v, w, d (N,); written into out[:, :3] if given (returns out)."""
    c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
    out = np.empty((len(v), 3)) if out is None else out
    dw = d * w
    out[:, 0] = v * c - dw * s
    out[:, 1] = v * s + dw * c
    out[:, 2] = w
    return out


@dataclass
class UGVPlant:
    """N robots' dynamics (11)-(13); ``state`` rows are (x, y, θ, v, w): the posture q_j of (10) [m, m, rad] and v_j [m/s, rad/s]."""

    params: list[UGVParams]
    effects: list[FrictionDisturbance]
    state: np.ndarray
    t: float = 0.0
    _M: np.ndarray = field(init=False, repr=False)
    _B: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.state = np.array(self.state, dtype=float).reshape(len(self.params), 5)
        self._M = np.array([np.diag(p.M) for p in self.params])          # (N, 2)
        self._B = np.array([p.B for p in self.params])                    # (N, 2, 2)
        self._mcd = np.array([p.m_c * p.d for p in self.params])
        self._d = np.array([p.d for p in self.params])
        self._delta = np.array([e.delta for e in self.effects])
        self._fv = np.array([e.friction_v for e in self.effects])
        self._fw = np.array([e.friction_w for e in self.effects])
        self._dist = np.array([1.0 if e.disturbance else 0.0 for e in self.effects])
        self._kv = self._delta * self._fv                 # friction F̄ = (k_v v, k_w w)
        self._kw = (1.0 - self._delta) * self._fw

    @property
    def n(self) -> int:
        return len(self.params)

    def disturbances(self, times: np.ndarray) -> np.ndarray:
        """τ̄_d of Sec. 7.1 [N, N m] at ``times`` (T,) [s] for all robots, (T, N, 2) (one vectorised evaluation)."""
        t = np.asarray(times, dtype=float)[:, None]
        dl = self._delta[None, :]
        out = np.empty((t.shape[0], self.n, 2))
        out[:, :, 0] = 0.7 * np.exp(-0.5 * t) + 0.3 * dl * np.cos(2.0 * t)
        out[:, :, 1] = 0.3 * np.exp(-0.3 * dl * t) + 0.12 * np.sin(3.0 * t)
        return out * self._dist[None, :, None]

    def derivatives(self, state: np.ndarray, force: np.ndarray, tau_d: np.ndarray) -> np.ndarray:
        """ṡ by (11) and (13) for all robots; returns (N, 5).

        ``state`` (N, 5) rows (x, y, θ, v, w) [m, m, rad, m/s, rad/s]; ``force`` the generalised force B̄τ
        (N, 2) [N, N m]; ``tau_d`` τ̄_d (N, 2) [N, N m] at that time.
        """
        v, w = state[:, 3], state[:, 4]
        out = kinematics(state, v, w, self._d, np.empty_like(state))   # (11)
        # (12): M̄ v̇ = B̄τ − V̄_m v − F̄ − τ̄_d, V̄_m v = (−m_c d w², m_c d v w)
        out[:, 3] = (force[:, 0] + self._mcd * w * w - self._kv * v - tau_d[:, 0]) / self._M[:, 0]
        out[:, 4] = (force[:, 1] - self._mcd * v * w - self._kw * w - tau_d[:, 1]) / self._M[:, 1]
        return out

    def step(self, tau: np.ndarray, dt: float, substeps: int = 4) -> np.ndarray:
        """Advance (13) by ``dt`` [s] with wheel torques ``tau`` (N, 2) = (τ_R, τ_L) [N m] per robot held constant, in ``substeps`` RK4 sub-steps; returns ``state`` (N, 5)."""
        force = np.einsum("nij,nj->ni", self._B, np.asarray(tau, dtype=float).reshape(self.n, 2))
        h = dt / substeps
        s, t = self.state, self.t
        times = []                                          # RK4 stage times: start, midpoint, end
        for _ in range(substeps):
            times += [t, t + 0.5 * h, t + h]
            t += h
        td = self.disturbances(np.array(times))             # τ̄_d for every stage at once
        for i in range(substeps):
            stage = td[3 * i:3 * i + 3]                     # τ̄_d at the nodes c = 0, 1/2, 1
            s = rk4_step(lambda x, c, stage=stage: self.derivatives(x, force, stage[int(2 * c)]), s, h)
        self.state, self.t = s, self.t + dt
        return s


def friction_models(sc: "Scenario") -> list[FrictionDisturbance]:
    """Per-robot friction/disturbance models of scenario ``sc``, δ_j ~ U(0, 1) drawn from its seed (robot order).

    The plant, the torque loops and the batch simulator all take them from here, so each robot's F̄ and τ̄_d
    are the same in every process.
    """
    rng = np.random.default_rng(sc.seed)
    deltas = rng.uniform(0.0, 1.0, sc.n_robots)
    return [FrictionDisturbance(float(d), sc.friction[0], sc.friction[1], sc.disturbance) for d in deltas]
