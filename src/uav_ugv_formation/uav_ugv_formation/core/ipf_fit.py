"""A faithful IPF (5): weighted least squares to the signed distance over the workspace.

Why not the exact implicit polynomial. The exact implicit equation f of an EFD
curve of n_h harmonics has degree 2 n_h, and every polynomial vanishing on the
whole curve is a multiple f·g: it keeps f's real zero-set branches away from
the curve (for free-form shapes they run through the workspace, and (16)-(22)
drives robots onto whichever branch is nearest). A zero set faithful to the
curve must therefore not vanish exactly on it; we fit instead, as the
fitting literature does (3L of Blane et al. 2000, gradient-one of Tasdizen et
al. 2000), and check the result with :mod:`certify`.

The fit. With u = (x − x_c)/S, v = (y − y_c)/S (centre and half-size S of the
workspace W, so |u|, |v| ≤ 1 on W) and the monomials m_l(u, v) of total degree
≤ d, minimise over the coefficients a (H in metres)

    Σ_i w_c² H(c_i)²                                  curve pinned (M_c samples c_i)
  + Σ_i [(∇H(c_i)·n_i − 1)² + (∇H(c_i)·t_i)²]         gradient one on the curve (n_i outward, t_i tangent)
  + Σ_g w(g)² [(H(g) − T(g))² + |∇H(g) − ∇T(g)|²]     a target field T over a grid of 1.25 W
  + ρ² |a|²                                          ridge (columns scaled to unit norm)

with the target T = s inside the curve and T = s + s²/(2L) outside (L = R/2,
R the curve's largest radius), s the signed distance (:mod:`projection`), and
w(g) = 1/(1 + |T(g)|/R), three times that inside. Why this target: ∇T is a
positive multiple of ∇s, so T has no stationary point that s does not have, and
T = s to first order at the curve (a unit-gradient, sign-correct field, so
|H|/|∇H| stays a distance); but outside it grows like the paraboloid |p|²/R
rather than the cone |p|, which a polynomial follows without the ripples (and
spurious zeros and stationary points near the edge of W) that a fit to s over a
disc of radius 4R leaves. The weights make the error relative to |T|; the grid
reaches 25 % beyond W so that W's edge is not the fit's edge. w_c trades the
zero-set deviation (it shrinks roughly as 1/w_c) against approaching the
exact family f·g with its spurious branches: :mod:`field` tries a short list
of (d, w_c) and keeps the first certified fit.
"""
from __future__ import annotations

import math

import numpy as np

from .certify import Workspace
from .efd import EFD, TWO_PI
from .ipf import IPF, exponent_arrays, monomial_derivatives, monomial_exponents, monomials, powers
from .projection import CurveProjector


def _design(deg: int, exps: tuple[tuple[int, int], ...], center: np.ndarray, scale: float,
            p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Monomials and their x, y derivatives (world units) at points p (N, 2): three (N, L) matrices."""
    ei, ej = exponent_arrays(exps)
    pu, pv = powers((p[:, 0] - center[0]) / scale, (p[:, 1] - center[1]) / scale, deg)
    du, dv = monomial_derivatives(pu, pv, ei, ej)
    return monomials(pu, pv, ei, ej), du / scale, dv / scale


def fit_ipf_distance(efd: EFD, degree: int, workspace: Workspace, projector: CurveProjector | None = None,
                     curve_weight: float = 1.0e4, grid: int = 90, ridge: float = 1.0e-3, inside_weight: float = 3.0,
                     extend: float = 1.25, curve_samples: int | None = None, quality_samples: int = 1000) -> IPF:
    """IPF of ``degree`` fitted over ``workspace`` to the target of the module docstring (H in metres).

    ``curve_weight`` w_c, ``ridge`` ρ, ``inside_weight`` (factor on w inside),
    ``extend`` (the fit grid covers ``extend`` × W), ``grid`` points per side.
    The result's ``max_curve_distance`` is the Newton distance from curve samples to its zero set [m].
    """
    pr = projector if projector is not None else CurveProjector(efd)
    deg = int(degree)
    exps = tuple(monomial_exponents(deg))
    center = workspace.center
    scale = workspace.half_size
    m_c = int(curve_samples or max(800, 100 * efd.n_h))
    delta = TWO_PI * np.arange(m_c) / m_c
    cp = efd.point(delta).T
    tan = efd.tangent(delta).T
    tan /= np.maximum(np.linalg.norm(tan, axis=1), 1e-300)[:, None]
    normal = efd.orientation * np.column_stack([tan[:, 1], -tan[:, 0]])
    mc, duc, dvc = _design(deg, exps, center, scale, cp)
    x0, x1, y0, y1 = workspace.bounds
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    hx, hy = 0.5 * extend * (x1 - x0), 0.5 * extend * (y1 - y0)
    X, Y = np.meshgrid(np.linspace(cx - hx, cx + hx, grid), np.linspace(cy - hy, cy + hy, grid))
    g = np.column_stack([X.ravel(), Y.ravel()])
    if workspace.kind == "disc":
        g = g[np.hypot(g[:, 0] - cx, g[:, 1] - cy) <= extend * workspace.radius]
    sd, gs = pr.signed_distance_and_gradient(g)
    radius = float(np.max(np.linalg.norm(cp - np.array([efd.a0, efd.c0]), axis=1)))
    target, gtarget = sd.copy(), gs.copy()
    out = sd > 0.0
    ell = 0.5 * radius
    target[out] = sd[out] + sd[out] ** 2 / (2.0 * ell)
    gtarget[out] = gs[out] * (1.0 + sd[out] / ell)[:, None]
    w = 1.0 / (1.0 + np.abs(target) / radius)
    w[~out] *= inside_weight
    mg, dug, dvg = _design(deg, exps, center, scale, g)
    a = np.vstack([curve_weight * mc,
                   duc * normal[:, :1] + dvc * normal[:, 1:],
                   duc * tan[:, :1] + dvc * tan[:, 1:],
                   w[:, None] * mg, w[:, None] * dug, w[:, None] * dvg])
    rhs = np.concatenate([np.zeros(m_c), np.ones(m_c), np.zeros(m_c),
                          w * target, w * gtarget[:, 0], w * gtarget[:, 1]])
    norms = np.sqrt(np.sum(a * a, axis=0))
    norms[norms == 0.0] = 1.0
    a = np.vstack([a / norms, ridge * np.eye(len(exps))])
    rhs = np.concatenate([rhs, np.zeros(len(exps))])
    coeffs, *_ = np.linalg.lstsq(a, rhs, rcond=None)
    coeffs = coeffs / norms
    ipf = IPF(deg, center.copy(), float(scale), coeffs, exps)
    chk = efd.point(TWO_PI * (np.arange(quality_samples) + 0.5) / quality_samples).T
    quality = float(np.max(np.linalg.norm(ipf.project(chk) - chk, axis=1)))
    return IPF(deg, center.copy(), float(scale), coeffs, exps, quality if math.isfinite(quality) else math.inf)


__all__ = ["fit_ipf_distance"]
