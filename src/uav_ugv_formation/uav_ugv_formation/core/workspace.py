"""The workspace W of the deployment certificate (:mod:`certify`): a disc or a box in metres, and the curve's reach.

``Workspace.around`` is the default W of a scenario (the curve and the starts with a margin);
``curve_reach`` is the curve's reach (the largest tube about it in which the nearest point is unique,
bounded by the radius of curvature and by half the narrowest neck), which sets the band of (C2).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .efd import EFD, TWO_PI


@dataclass(frozen=True)
class Workspace:
    """The region robots deploy in, world metres (the Task-1 frame): a disc or an axis-aligned box.

    ``kind`` "disc": centre (cx, cy) and ``radius``; "box": [x0, x1] × [y0, y1].
    """

    kind: str
    cx: float
    cy: float
    radius: float = 0.0
    x0: float = 0.0
    x1: float = 0.0
    y0: float = 0.0
    y1: float = 0.0

    @classmethod
    def disc(cls, center: np.ndarray, radius: float) -> "Workspace":
        return cls("disc", float(center[0]), float(center[1]), float(radius))

    @classmethod
    def box(cls, x0: float, x1: float, y0: float, y1: float) -> "Workspace":
        return cls("box", 0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0, float(x0), float(x1), float(y0), float(y1))

    @property
    def center(self) -> np.ndarray:
        return np.array([self.cx, self.cy])

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Bounding box (x0, x1, y0, y1)."""
        if self.kind == "disc":
            r = self.radius
            return self.cx - r, self.cx + r, self.cy - r, self.cy + r
        return self.x0, self.x1, self.y0, self.y1

    @property
    def half_size(self) -> float:
        x0, x1, y0, y1 = self.bounds
        return 0.5 * max(x1 - x0, y1 - y0)

    def contains(self, p: np.ndarray) -> np.ndarray:
        p = np.array(p, dtype=float, ndmin=2)
        if self.kind == "disc":
            return np.hypot(p[:, 0] - self.cx, p[:, 1] - self.cy) <= self.radius
        return (p[:, 0] >= self.x0) & (p[:, 0] <= self.x1) & (p[:, 1] >= self.y0) & (p[:, 1] <= self.y1)

    def classify_boxes(self, x0: np.ndarray, y0: np.ndarray, wx: np.ndarray,
                       wy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(meets W, lies entirely in W) for boxes [x0, x0 + wx] × [y0, y0 + wy]."""
        if self.kind == "box":
            tol = 1e-9 * self.half_size
            inside = ((x0 >= self.x0 - tol) & (x0 + wx <= self.x1 + tol)
                      & (y0 >= self.y0 - tol) & (y0 + wy <= self.y1 + tol))
            meets = (x0 < self.x1) & (x0 + wx > self.x0) & (y0 < self.y1) & (y0 + wy > self.y0)
            return meets, inside
        nx = np.clip(self.cx, x0, x0 + wx) - self.cx
        ny = np.clip(self.cy, y0, y0 + wy) - self.cy
        fx = np.maximum(np.abs(x0 - self.cx), np.abs(x0 + wx - self.cx))
        fy = np.maximum(np.abs(y0 - self.cy), np.abs(y0 + wy - self.cy))
        return np.hypot(nx, ny) < self.radius, np.hypot(fx, fy) <= self.radius

    def as_dict(self) -> dict:
        if self.kind == "disc":
            return {"center": [self.cx, self.cy], "radius": self.radius}
        return {"x": [self.x0, self.x1], "y": [self.y0, self.y1]}

    def describe(self) -> str:
        if self.kind == "disc":
            return f"disc centre ({self.cx:.2f}, {self.cy:.2f}) radius {self.radius:.2f} m"
        return f"box x [{self.x0:.2f}, {self.x1:.2f}] y [{self.y0:.2f}, {self.y1:.2f}] m"

    @classmethod
    def around(cls, curve: EFD, starts: np.ndarray, margin_m: Optional[float] = None) -> "Workspace":
        """Default workspace: the disc about the curve centre c of radius ρ + (R − r) + m.

        ρ = the largest |p₀ − c| over the starts and the curve, R and r the
        curve's largest and smallest radius about c, m = ``margin_m`` (default
        max(1 m, 0.25 R)). A start at distance d₀ from the curve has a
        distance sublevel set reaching at most R + d₀ ≤ R + ρ − r from c, so a
        distance-like H keeps every descending orbit inside (C4).
        """
        c = np.array([curve.a0, curve.c0])
        radii = np.linalg.norm(curve.sample(512) - c, axis=1)
        R, r = float(np.max(radii)), float(np.min(radii))
        st = np.array(starts, dtype=float, ndmin=2).reshape(-1, 2)
        rho = max(R, float(np.max(np.linalg.norm(st - c, axis=1)))) if st.size else R
        m = max(1.0, 0.25 * R) if margin_m is None else float(margin_m)
        return cls.disc(c, rho + (R - r) + m)


def curve_reach(curve: EFD, samples: int = 1024) -> float:
    """Lower estimate of the curve's reach [m]: min(smallest curvature radius, half the narrowest neck).

    A neck is a pair of samples whose chord is shorter than half the arc between them.
    """
    d = TWO_PI * np.arange(samples) / samples
    pts = curve.point(d).T
    t1 = curve.tangent(d).T
    eps = 1e-4
    t2 = (curve.tangent(d + eps).T - curve.tangent(d - eps).T) / (2 * eps)
    speed = np.linalg.norm(t1, axis=1)
    kappa = np.abs(t1[:, 0] * t2[:, 1] - t1[:, 1] * t2[:, 0]) / np.maximum(speed ** 3, 1e-300)
    rad = 1.0 / max(float(np.max(kappa)), 1e-300)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1))])
    length = arc[-1]
    arc = arc[:-1]
    chord = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
    a = np.abs(arc[:, None] - arc[None, :])
    a = np.minimum(a, length - a)
    neck = chord[chord < 0.5 * a]
    return float(min(rad, 0.5 * float(neck.min())) if neck.size else rad)


__all__ = ["Workspace", "curve_reach"]
