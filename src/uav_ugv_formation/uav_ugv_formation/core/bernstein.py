"""Bernstein bounds of the IPF (5) and its derivatives over boxes, for the deployment certificate (:mod:`certify`).

``_coeff_matrices``: the power coefficients in the scaled (u, v) of H, H_u, H_v, the Laplacian and the
``N_DIRECTIONS`` directional second derivatives H_ss; ``_bernstein_bounds``: the min and max of the
Bernstein coefficients of each on every box (they bound the polynomial there).
"""
from __future__ import annotations

import math
from math import comb

import numpy as np

from .ipf import IPF

N_DIRECTIONS = 8


def _coeff_matrices(ipf: IPF) -> np.ndarray:
    """(K, d+1, d+1) power coefficients in (u, v) of H, H_u, H_v, the Laplacian and the 8 directional H_ss."""
    d = ipf.degree
    C = np.zeros((d + 1, d + 1))
    for (i, j), c in zip(ipf.exponents, ipf.coeffs):
        C[i, j] = c
    i = np.arange(d + 1)
    Cu = np.zeros_like(C)
    Cu[:-1, :] = (i[1:, None] * C[1:, :])
    Cv = np.zeros_like(C)
    Cv[:, :-1] = (i[None, 1:] * C[:, 1:])
    Cuu = np.zeros_like(C)
    Cuu[:-1, :] = i[1:, None] * Cu[1:, :]
    Cvv = np.zeros_like(C)
    Cvv[:, :-1] = i[None, 1:] * Cv[:, 1:]
    Cuv = np.zeros_like(C)
    Cuv[:, :-1] = i[None, 1:] * Cu[:, 1:]
    mats = [C, Cu, Cv, Cuu + Cvv]
    for k in range(N_DIRECTIONS):
        phi = math.pi * k / N_DIRECTIONS
        c, s = math.cos(phi), math.sin(phi)
        mats.append(c * c * Cuu + 2 * c * s * Cuv + s * s * Cvv)
    return np.array(mats)


def _bernstein_bounds(mats: np.ndarray, u0: np.ndarray, hu: np.ndarray, v0: np.ndarray,
                      hv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) of the Bernstein coefficients of every matrix on every box, each (N_boxes, K).

    Box n is [u0, u0 + hu] × [v0, v0 + hv]. With T[a, i] = C(i, a) x0^(i−a) h^a (the power
    coefficients of (x0 + h σ)^i in σ) and L[k, a] = C(k, a)/C(d, a) (power to Bernstein),
    the Bernstein coefficients of the matrix C are (L T_u) C (L T_v)ᵀ.
    """
    d = mats.shape[-1] - 1
    k = mats.shape[0]
    n = len(u0)
    a = np.arange(d + 1)
    binom = np.array([[comb(i, j) for i in range(d + 1)] for j in range(d + 1)], dtype=float)   # [a, i] = C(i, a)
    expo = a[None, :] - a[:, None]                                                              # i - a
    mask = (expo >= 0).astype(float)
    L = np.array([[comb(r, j) / comb(d, j) if j <= r else 0.0 for j in range(d + 1)] for r in range(d + 1)])

    def shift(x0: np.ndarray, h: np.ndarray) -> np.ndarray:
        pw = x0[:, None] ** a[None, :]                                    # (n, d+1)
        hp = h[:, None] ** a[None, :]
        t = pw[:, np.maximum(expo, 0)] * (mask * binom)[None] * hp[:, :, None]
        return L[None] @ t                                                # (n, d+1, d+1)

    mu, mv = shift(u0, hu), shift(v0, hv)
    stack = np.concatenate(list(mats), axis=1)                            # (d+1, k (d+1))
    x = (mu @ stack).reshape(n, d + 1, k, d + 1).transpose(0, 2, 1, 3).reshape(n, k * (d + 1), d + 1)
    bern = (x @ mv.transpose(0, 2, 1)).reshape(n, k, (d + 1) * (d + 1))
    return bern.min(axis=-1), bern.max(axis=-1)


__all__ = ["N_DIRECTIONS"]
