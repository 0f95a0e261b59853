"""Implicit polynomial (IPF) of an EFD curve: eq. (5), H(x, y) = Σ a_ij x^i y^j.

The paper implicitises with the method of its ref. [25] and prints, for the
Sec. 7.1 shape, an IPF rounded to one or two significant digits: evaluated on
the curve it is far from zero (metres off), so it cannot be used as is. We
compute our own from the EFDs:

* degree d_p = 2 n_h (an EFD curve of n_h harmonics is a trigonometric curve
  whose exact implicit equation has that degree);
* centred and scaled monomials u = (x - x_c)/s, v = (y - y_c)/s with s the
  curve's largest radius, so |u|, |v| <= 1 on the curve and the least-squares
  matrix is well conditioned up to degree ~10;
* exact implicitisation by linear algebra: on M curve samples p_i the
  monomial matrix V (V_il = m_l(p_i)) has a null space exactly when a
  polynomial of that degree vanishes on the whole curve (always so at degree
  2 n_h). Within the null space we pick the member closest to "gradient one"
  (least squares of ∇H(p_i)·n_i = 1, ∇H(p_i)·t_i = 0 with outward unit normal
  n_i and tangent t_i), which fixes scale and sign: H ≈ signed distance/s
  near the curve, positive outside, negative inside (the sign convention
  stated under (16)). With an empty null space (a degree below 2 n_h asked
  for) it falls back to weighted gradient-one least squares (3L-like).

Quality figure: ``max_curve_distance`` = largest distance from dense curve
samples to the zero set (Newton projection along ∇H).

Exact is not enough for free-form shapes: every polynomial vanishing on the
whole curve is a multiple of the exact implicit polynomial and keeps its real
branches off the curve, which strand robots. :mod:`ipf_fit` fits a faithful
IPF instead, :mod:`certify` checks a candidate over the workspace, and
:mod:`field` chooses (this exact IPF where it is certified). ``terms()`` gives the
a_ij of (5) in world metres for reporting; evaluation uses the scaled form.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from math import comb

import numpy as np

from .efd import EFD, TWO_PI


def monomial_exponents(degree: int) -> list[tuple[int, int]]:
    """(i, j) with i + j <= degree, ordered by total degree then i descending."""
    return [(i, n - i) for n in range(degree + 1) for i in range(n, -1, -1)]


def exponent_arrays(exponents) -> tuple[np.ndarray, np.ndarray]:
    """(i, j) pairs as two integer arrays (L,): the exponents of u and of v."""
    return np.array([e[0] for e in exponents]), np.array([e[1] for e in exponents])


def powers(u: np.ndarray, v: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """u^k and v^k for k = 0..degree at N points: two (N, degree + 1) arrays (u, v dimensionless, scaled)."""
    k = np.arange(degree + 1)[None, :]
    return u[:, None] ** k, v[:, None] ** k


def monomials(pu: np.ndarray, pv: np.ndarray, ei: np.ndarray, ej: np.ndarray) -> np.ndarray:
    """The monomials m_l = u^i_l v^j_l of (5) from :func:`powers`: (N, L)."""
    return pu[:, ei] * pv[:, ej]


def monomial_derivatives(pu: np.ndarray, pv: np.ndarray, ei: np.ndarray,
                         ej: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """∂m_l/∂u = i u^(i−1) v^j and ∂m_l/∂v = j u^i v^(j−1) (zero where the exponent is 0): two (N, L).

    In the scaled coordinates; divide by the scale s for the world-metre derivatives.
    """
    du = np.where(ei > 0, ei * pu[:, np.maximum(ei - 1, 0)], 0.0) * pv[:, ej]
    dv = pu[:, ei] * np.where(ej > 0, ej * pv[:, np.maximum(ej - 1, 0)], 0.0)
    return du, dv


@dataclass(frozen=True)
class IPF:
    """H(x, y) in centred/scaled monomials; call ``value``, ``gradient``, ``distance``."""

    degree: int
    center: np.ndarray
    scale: float
    coeffs: np.ndarray
    exponents: tuple[tuple[int, int], ...]
    max_curve_distance: float = float("nan")
    _ei: np.ndarray = field(init=False, repr=False, compare=False)
    _ej: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        ei, ej = exponent_arrays(self.exponents)
        c = np.asarray(self.coeffs, dtype=float)
        object.__setattr__(self, "_ei", ei)
        object.__setattr__(self, "_ej", ej)
        # single-point fast path (value_and_gradient): d/du of u^i is i u^(i-1)
        object.__setattr__(self, "_ar", np.arange(self.degree + 1, dtype=float))
        object.__setattr__(self, "_eim1", np.maximum(ei - 1, 0))
        object.__setattr__(self, "_ejm1", np.maximum(ej - 1, 0))
        object.__setattr__(self, "_cdi", c * ei / self.scale)
        object.__setattr__(self, "_cdj", c * ej / self.scale)
        object.__setattr__(self, "_cx", float(self.center[0]))
        object.__setattr__(self, "_cy", float(self.center[1]))

    def _uv(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = np.asarray(xy, dtype=float)
        uv = (p - self.center) / self.scale if p.ndim == 1 else (p - self.center[None, :]) / self.scale
        return np.atleast_1d(uv[..., 0]), np.atleast_1d(uv[..., 1])

    def value(self, xy: np.ndarray) -> np.ndarray | float:
        """H of (5) (the formation error e_Form of (16)) at one point ``xy`` (2,) or many (N, 2) [m]: float or (N,), in H's unit."""
        u, v = self._uv(xy)
        pu, pv = powers(u, v, self.degree)
        h = monomials(pu, pv, self._ei, self._ej) @ self.coeffs
        return float(h[0]) if np.ndim(xy) == 1 else h

    def gradient(self, xy: np.ndarray) -> np.ndarray:
        """∇H of (5) in world units (1/m times H's unit) at ``xy`` (2,) or (N, 2) [m], shape (2,) or (N, 2)."""
        u, v = self._uv(xy)
        du, dv = monomial_derivatives(*powers(u, v, self.degree), self._ei, self._ej)
        hx = du @ self.coeffs / self.scale
        hy = dv @ self.coeffs / self.scale
        g = np.column_stack([hx, hy])
        return g[0] if np.ndim(xy) == 1 else g

    def value_and_gradient(self, xy: np.ndarray) -> tuple[float, np.ndarray]:
        """H and ∇H at one point (2,), sharing the monomials (the controllers' per-step call)."""
        u = (float(xy[0]) - self._cx) / self.scale
        v = (float(xy[1]) - self._cy) / self.scale
        pu, pv = u ** self._ar, v ** self._ar
        mu, mv = pu[self._ei], pv[self._ej]
        h = float(self.coeffs @ (mu * mv))
        return h, np.array([self._cdi @ (pu[self._eim1] * mv), self._cdj @ (mu * pv[self._ejm1])])

    @staticmethod
    def distance_from(h: float, grad: np.ndarray) -> float:
        """|H| / |∇H| (metres) from H and ∇H at one point (as :meth:`value_and_gradient` gives them)."""
        return abs(h) / max(math.hypot(grad[0], grad[1]), 1e-300)

    def distance(self, xy: np.ndarray) -> np.ndarray | float:
        """First-order distance estimate |H| / |∇H| (metres)."""
        if np.ndim(xy) == 1:
            return self.distance_from(*self.value_and_gradient(xy))
        h = self.value(xy)
        g = np.linalg.norm(self.gradient(xy), axis=-1)
        return np.abs(h) / np.maximum(g, 1e-300)

    def project(self, xy: np.ndarray, iterations: int = 20) -> np.ndarray:
        """Newton projection p <- p - H ∇H / |∇H|² onto the zero set, (N, 2)."""
        p = np.array(xy, dtype=float, ndmin=2)
        for _ in range(iterations):
            h = self.value(p)
            g = self.gradient(p)
            gg = np.maximum(np.sum(g * g, axis=1), 1e-300)
            p = p - (h / gg)[:, None] * g
        return p

    def terms(self) -> list[tuple[int, int, float]]:
        """[(i, j, a_ij)] of (5): H = Σ a_ij x^i y^j with x, y in world metres."""
        cx, cy = float(self.center[0]), float(self.center[1])
        s = self.scale
        world: dict[tuple[int, int], float] = {}
        for (i, j), c in zip(self.exponents, self.coeffs):
            if c == 0.0:
                continue
            k = c / s ** (i + j)
            for a in range(i + 1):
                ca = comb(i, a) * (-cx) ** (i - a)
                for b in range(j + 1):
                    world[(a, b)] = world.get((a, b), 0.0) + k * ca * comb(j, b) * (-cy) ** (j - b)
        return [(a, b, world[(a, b)]) for (a, b) in monomial_exponents(self.degree) if (a, b) in world]


def evaluate_terms(terms: list[tuple[int, int, float]], xy: np.ndarray) -> np.ndarray:
    """H from world-metre terms (for checking ``IPF.terms`` and the paper's printed IPF)."""
    p = np.array(xy, dtype=float, ndmin=2)
    return sum(a * p[:, 0] ** i * p[:, 1] ** j for i, j, a in terms)


def fit_ipf(efd: EFD, degree: int | None = None, samples: int = 400,
            zero_weight: float = 1.0e3, quality_samples: int = 1000,
            null_tol: float = 1.0e-10) -> IPF:
    """Gradient-one least-squares IPF (5) of degree 2 n_h (default) for ``efd``.

    ``degree``: the polynomial degree d_p (default 2 n_h); ``samples``: curve points fitted; ``zero_weight``:
    weight of H = 0 on the curve against |∇H| = 1; ``quality_samples``: curve points on which the fit's
    distance error is measured; ``null_tol``: relative singular value below which a direction is null.
    """
    deg = int(degree if degree is not None else 2 * efd.n_h)
    delta = TWO_PI * np.arange(samples) / samples
    pts = efd.point(delta).T
    tan = efd.tangent(delta).T
    tan /= np.maximum(np.linalg.norm(tan, axis=1), 1e-300)[:, None]
    # Outward normal: right of the direction of travel for a counter-clockwise curve.
    normal = efd.orientation * np.column_stack([tan[:, 1], -tan[:, 0]])
    center = np.array([efd.a0, efd.c0], dtype=float)
    scale = float(np.max(np.linalg.norm(pts - center, axis=1)))
    if not math.isfinite(scale) or scale <= 0.0:
        raise ValueError("degenerate curve: zero size")
    exps = tuple(monomial_exponents(deg))
    ei, ej = exponent_arrays(exps)
    uv = (pts - center) / scale
    pu, pv = powers(uv[:, 0], uv[:, 1], deg)
    mono = monomials(pu, pv, ei, ej)
    du, dv = monomial_derivatives(pu, pv, ei, ej)
    rows_n = du * normal[:, :1] + dv * normal[:, 1:]
    rows_t = du * tan[:, :1] + dv * tan[:, 1:]
    grad_rows = np.vstack([rows_n, rows_t])
    grad_rhs = np.concatenate([np.ones(samples), np.zeros(samples)])
    _, sv, vt = np.linalg.svd(mono, full_matrices=False)
    null = vt[sv < null_tol * sv[0]].T
    if null.shape[1] > 0:
        # Exact implicitisation: the zero set contains the curve; the gradient
        # rows only choose scale and sign (and the member of the family when
        # the null space has more than one dimension, e.g. a circle at degree 4).
        y, *_ = np.linalg.lstsq(grad_rows @ null, grad_rhs, rcond=None)
        coeffs = null @ y
    else:
        a = np.vstack([zero_weight * mono, grad_rows])
        b = np.concatenate([np.zeros(samples), grad_rhs])
        coeffs, *_ = np.linalg.lstsq(a, b, rcond=None)
    ipf = IPF(deg, center, scale, coeffs, exps)
    check = efd.point(TWO_PI * (np.arange(quality_samples) + 0.5) / quality_samples).T
    proj = ipf.project(check)
    quality = float(np.max(np.linalg.norm(proj - check, axis=1)))
    return IPF(deg, center, scale, coeffs, exps, quality)
