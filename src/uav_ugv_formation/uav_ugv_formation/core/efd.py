"""Elliptic Fourier Descriptors: eqs. (1)-(4) and (27).

A closed planar curve with ``n_h`` harmonics::

    x(δ) = a0 + Σ_k A_k cos kδ + B_k sin kδ          (1)
    y(δ) = c0 + Σ_k C_k cos kδ + D_k sin kδ

and its dynamical version (3) where A, B, C, D depend on time. The offset of a
curve point from the centre, ``EFDs(δ, t)`` of (4)/(27), is what the TVF
reference (25) rotates by the leader yaw.

Departures from the printed paper:

* Eq. (2) prints ``A_k = (1/M_s) Σ x_i cos kδ_i``. The Fourier coefficient of a
  uniformly sampled periodic signal is ``(2/M_s) Σ x_i cos kδ_i`` (the 1/M_s
  form halves every harmonic: the circle of radius R_c would come back with
  radius R_c/2). We use 2/M_s; a0, c0 keep 1/M_s.
* Eq. (2) assumes the points are evenly spaced along the curve. Real contours
  (clicked, traced from an image) are not, so ``fit_efd`` resamples a closed
  polygon by arc length to ``M_s`` points before the transform
  (``parametrisation="arclength"``, the default). ``"index"`` uses δ_i = 2πi/M_s
  on the points as given, which recovers an EFD sampled at those δ exactly.
* Eq. (2) gives no direction: the orientation of the curve is whatever the
  points give. ``EFD.orientation`` (+1 counter-clockwise) lets the IPF fit pick
  the outward normal.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Optional, Sequence

import numpy as np

from .errors import ScenarioError
from .expr import Expression

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class EFD:
    """A static EFD curve: centre (a0, c0) and harmonic vectors A, B, C, D (metres)."""

    a0: float
    c0: float
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @property
    def n_h(self) -> int:
        return int(len(self.A))

    def offset(self, delta: np.ndarray | float) -> np.ndarray:
        """EFDs(δ) of (4)/(27): offsets from the centre [m] at ``delta`` [rad], scalar or (N,); shape (2,) or (2, N)."""
        return efd_offset(self.A, self.B, self.C, self.D, delta)

    def point(self, delta: np.ndarray | float) -> np.ndarray:
        """Curve points of (1) at parameter(s) ``delta`` [rad], scalar or (N,): shape (2,) or (2, N) [m]."""
        off = self.offset(delta)
        centre = np.array([self.a0, self.c0])
        return off + (centre if off.ndim == 1 else centre[:, None])

    def sample(self, m: int = 400) -> np.ndarray:
        """``m`` points at δ = 2πi/m, shape (m, 2)."""
        return self.point(TWO_PI * np.arange(m) / m).T

    def tangent(self, delta: np.ndarray | float) -> np.ndarray:
        """d/dδ of (1), shape (2,) or (2, N)."""
        k = np.arange(1, self.n_h + 1, dtype=float)
        d = np.atleast_1d(np.asarray(delta, dtype=float))
        kd = np.outer(k, d)
        dx = (-self.A[:, None] * k[:, None] * np.sin(kd) + self.B[:, None] * k[:, None] * np.cos(kd)).sum(0)
        dy = (-self.C[:, None] * k[:, None] * np.sin(kd) + self.D[:, None] * k[:, None] * np.cos(kd)).sum(0)
        out = np.vstack([dx, dy])
        return out[:, 0] if np.ndim(delta) == 0 else out

    @property
    def orientation(self) -> int:
        """+1 if δ runs counter-clockwise (positive signed area), -1 otherwise."""
        area = 0.5 * math.pi * float(np.sum(np.arange(1, self.n_h + 1) * (self.A * self.D - self.B * self.C)))
        return 1 if area >= 0.0 else -1

    def translated(self, a0: float, c0: float) -> "EFD":
        return EFD(float(a0), float(c0), self.A.copy(), self.B.copy(), self.C.copy(), self.D.copy())

    def rotated(self, psi: float) -> "EFD":
        """The curve rotated by ψ about its centre (R(ψ)·EFDs, as in (25))."""
        c, s = math.cos(psi), math.sin(psi)
        return EFD(self.a0, self.c0, c * self.A - s * self.C, c * self.B - s * self.D,
                   s * self.A + c * self.C, s * self.B + c * self.D)


def efd_offset(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
               delta: np.ndarray | float) -> np.ndarray:
    """Σ_k (A_k cos kδ + B_k sin kδ, C_k cos kδ + D_k sin kδ): eq. (27).

    ``A``, ``B``, ``C``, ``D``: the harmonics' coefficients, each (n_h,) [m]; ``delta``: curve parameter(s)
    [rad], scalar or (N,). Returns the offsets from the centre [m], shape (2,) or (2, N).
    """
    k = np.arange(1, len(A) + 1, dtype=float)
    d = np.atleast_1d(np.asarray(delta, dtype=float))
    kd = np.outer(k, d)
    cos, sin = np.cos(kd), np.sin(kd)
    x = A @ cos + B @ sin
    y = C @ cos + D @ sin
    out = np.vstack([x, y])
    return out[:, 0] if np.ndim(delta) == 0 else out


def resample_arclength(points: np.ndarray, m: int, oversample: int = 16) -> np.ndarray:
    """``m`` points evenly spaced by arc length along the closed contour ``points``.

    The contour is interpolated by a periodic cubic spline in chord length (so a
    coarse polygon of a smooth shape is not shrunk to its chords), densified
    ``oversample`` times, and the dense polyline is cut at equal arc lengths.
    """
    from scipy.interpolate import CubicSpline

    closed = np.vstack([points, points[:1]])
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))])
    spline = CubicSpline(chord, closed, bc_type="periodic")
    dense = spline(np.linspace(0.0, chord[-1], oversample * max(m, len(points)) + 1))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    targets = s[-1] * np.arange(m) / m
    return np.column_stack([np.interp(targets, s, dense[:, 0]), np.interp(targets, s, dense[:, 1])])


def fit_efd(points: np.ndarray, n_h: int, m_s: Optional[int] = None,
            parametrisation: str = "arclength") -> EFD:
    """Eq. (2) with the 2/M_s normalisation, on arc-length-resampled points.

    ``points`` (M, 2) [m] is a closed contour without the first point repeated; ``n_h`` the number of
    harmonics. ``m_s`` is the number of samples of the transform (default max(M, 8 n_h)).
    ``parametrisation``: "arclength" (resample evenly by arc length, δ_i = 2πi/M_s) or "index"
    (δ_i = 2πi/M on the points as given, the paper's printed (2)). Returns the EFD [m].
    """
    pts = np.asarray(points, dtype=float)
    if parametrisation == "arclength":
        m = int(m_s or max(len(pts), 8 * n_h, 64))
        pts = resample_arclength(pts, m)
        # δ_i = 2π i / M_s with i = 0..M_s-1 starting at the first given point.
        delta = TWO_PI * np.arange(m) / m
    elif parametrisation == "index":
        m = len(pts)
        delta = TWO_PI * np.arange(1, m + 1) / m
    else:
        raise ValueError(f"unknown parametrisation {parametrisation!r}")
    if n_h < 1 or 2 * n_h >= m:
        raise ValueError(f"n_h={n_h} needs at least {2 * n_h + 1} samples, got {m}")
    k = np.arange(1, n_h + 1)
    kd = np.outer(k, delta)
    cos, sin = np.cos(kd), np.sin(kd)
    x, y = pts[:, 0], pts[:, 1]
    return EFD(float(x.mean()), float(y.mean()),
               2.0 / m * cos @ x, 2.0 / m * sin @ x, 2.0 / m * cos @ y, 2.0 / m * sin @ y)


def read_contour_csv(path: str | Path, key: str = "shape.points_file") -> np.ndarray:
    """Read ``x,y`` rows (metres; an optional header line is skipped) into (M, 2)."""
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(key, f"no such file: {p}")
    rows: list[tuple[float, float]] = []
    header_seen = False
    with p.open(newline="") as fh:
        for lineno, row in enumerate(csv.reader(fh), start=1):
            cells = [c.strip() for c in row if c.strip() != ""]
            if not cells or cells[0].startswith("#"):
                continue
            try:
                x, y = float(cells[0]), float(cells[1])
            except (ValueError, IndexError):
                if not rows and not header_seen:
                    header_seen = True
                    continue  # one header line before the data
                raise ScenarioError(key, f"{p.name} line {lineno}: expected 'x,y' numbers") from None
            if not (math.isfinite(x) and math.isfinite(y)):
                raise ScenarioError(key, f"{p.name} line {lineno}: non-finite coordinate")
            rows.append((x, y))
    pts = np.array(rows, dtype=float).reshape(-1, 2)
    if len(pts) >= 2 and np.linalg.norm(pts[0] - pts[-1]) < 1e-12:
        pts = pts[:-1]  # the first point repeated at the end
    return pts


def _segments_intersect(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> bool:
    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))
    d1, d2 = cross(q1, q2, p1), cross(q1, q2, p2)
    d3, d4 = cross(p1, p2, q1), cross(p1, p2, q2)
    return (d1 * d2 < 0.0) and (d3 * d4 < 0.0)


def self_intersection(points: np.ndarray) -> Optional[tuple[int, int]]:
    """Indices (i, j) of two crossing edges of the closed polygon, or None."""
    pts = np.asarray(points, dtype=float)
    n = len(pts)
    nxt = np.roll(pts, -1, axis=0)
    lo, hi = np.minimum(pts, nxt), np.maximum(pts, nxt)
    for i in range(n):
        # bounding-box prefilter, then the exact test on candidates
        cand = np.nonzero((lo[:, 0] <= hi[i, 0]) & (hi[:, 0] >= lo[i, 0])
                          & (lo[:, 1] <= hi[i, 1]) & (hi[:, 1] >= lo[i, 1]))[0]
        for j in cand:
            if j <= i + 1 or (i == 0 and j == n - 1):
                continue
            if _segments_intersect(pts[i], nxt[i], pts[j], nxt[j]):
                return int(i), int(j)
    return None


def validate_contour(points: np.ndarray, key: str, closure_factor: float = 5.0) -> None:
    """Reject contours too short, not closed, or self-intersecting (ScenarioError)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 5:
        raise ScenarioError(key, f"a contour needs at least 5 points (x,y), got {len(pts)}")
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    gap = float(np.linalg.norm(pts[-1] - pts[0]))
    med = float(np.median(seg))
    if med <= 0.0:
        raise ScenarioError(key, "contour has repeated points only")
    if gap > closure_factor * med:
        raise ScenarioError(key, f"contour is not closed: last point is {gap:.3g} m from the first "
                                 f"(median spacing {med:.3g} m)")
    hit = self_intersection(pts)
    if hit is not None:
        raise ScenarioError(key, f"contour is self-intersecting (edges {hit[0]} and {hit[1]})")


class DynamicEFD:
    """Time-varying EFD vectors (3): base vectors plus expressions of Task-2 time.

    ``variation`` maps "A"/"B"/"C"/"D" to ``n_h`` expressions added to the base
    vector (a missing letter means constant). Derivatives (orders 1, 2) of the
    vectors feed (29)/(33) and the reference acceleration.
    """

    LETTERS = ("A", "B", "C", "D")

    def __init__(self, base: EFD, variation: Optional[Mapping[str, Sequence[Expression]]] = None) -> None:
        self.base = base
        self.variation = {k: list(v) for k, v in (variation or {}).items()}
        for k, exprs in self.variation.items():
            if k not in self.LETTERS or len(exprs) != base.n_h:
                raise ValueError(f"variation {k} must have {base.n_h} expressions")

    @property
    def n_h(self) -> int:
        return self.base.n_h

    @property
    def static(self) -> bool:
        return all(e.constant for exprs in self.variation.values() for e in exprs)

    def vectors(self, t: float, order: int = 0) -> tuple[np.ndarray, ...]:
        """(A, B, C, D) of (3) at time ``t`` [s], each (n_h,) [m], or their ``order``-th time derivative [m/s^order]."""
        out = []
        for letter in self.LETTERS:
            base = getattr(self.base, letter) if order == 0 else np.zeros(self.n_h)
            exprs = self.variation.get(letter)
            if exprs:
                base = base + np.array([e.derivative(t, order) for e in exprs])
            out.append(np.asarray(base, dtype=float))
        return tuple(out)

    def at(self, t: float) -> EFD:
        """The static EFD of (3) frozen at time ``t`` [s] (the centre of the base shape)."""
        A, B, C, D = self.vectors(t)
        return EFD(self.base.a0, self.base.c0, A, B, C, D)

    def offset_derivatives(self, delta: float, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """EFDs(δ, t) of (27) [m] and its first and second time derivatives [m/s, m/s²], each (2,), at curve parameter ``delta`` [rad] and time ``t`` [s]."""
        return tuple(efd_offset(*self.vectors(t, order), delta) for order in (0, 1, 2))  # type: ignore[return-value]


def nearest_parameter(efd: EFD, point: np.ndarray, samples: int = 2048) -> float:
    """δ in [0, 2π) of the curve point nearest to ``point`` (dense search + Newton)."""
    delta = TWO_PI * np.arange(samples) / samples
    pts = efd.point(delta)
    i = int(np.argmin(np.sum((pts - np.asarray(point)[:, None]) ** 2, axis=0)))
    d = float(delta[i])
    for _ in range(8):  # Newton on f(δ) = (x(δ) - p)·x'(δ)
        h = 1e-5
        f0 = float(np.dot(efd.point(d) - point, efd.tangent(d)))
        f1 = float(np.dot(efd.point(d + h) - point, efd.tangent(d + h)))
        df = (f1 - f0) / h
        if df <= 0.0:
            break
        step = f0 / df
        d -= float(np.clip(step, -TWO_PI / samples, TWO_PI / samples))
    return d % TWO_PI


def distance_to_curve(efd: EFD, point: np.ndarray) -> float:
    """Euclidean distance from ``point`` to the curve (metres)."""
    d = nearest_parameter(efd, np.asarray(point, dtype=float))
    return float(np.linalg.norm(efd.point(d) - point))
