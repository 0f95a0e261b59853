"""Geometry of the 3-D view: frames and marker shapes, as plain arrays (no ROS).

What ``formation_visualizer`` draws, each from what the graph publishes:

* the formation curve of the current step: eq. (1) with the EFD vectors of (3)
  rotated by ψ about the centre (a0, c0) as in (25) (:meth:`ShapeSample.curve`),
  sampled at ``n`` values of δ and closed (first point repeated);
* the IPF zero set H = 0 of eq. (5) from the world-metre terms a_ij x^i y^j that
  ``/formation/shape`` carries, by marching squares on a grid over the curve's
  bounding box: every zero crossing of H on a grid edge is found by linear
  interpolation, so a smooth zero set is met to O(h²) for grid step h; spurious
  branches of the polynomial inside the box show too (that is the point);
* each robot's reference point p_jr of (25) (TrackingState.reference_pose) and
  its error vector p_jr − p_j in the world frame (the robot-frame (e_x, e_y) of
  (28) rotated by θ_j: same vector);
* the leader's reference path: ξ_d(t) of Table 1 (``leader.reference``), t over
  Task 2, in metres at the reference altitude;
* labels: each robot's name and phase.

Frames follow REP 105 with the graph's per-robot prefix (``ros/topics.py``):
``map -> <r>/odom`` is static and the identity (the simulated plant's and the
Robotino bridge's odometry are both expressed in the scenario's world frame,
see ``ros.convert.odometry``), ``<r>/odom -> <r>/base_link`` is the odometry
pose, ``map -> leader/base_link`` the leader's pose (position ξ, attitude η).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from .efd import EFD
from .enums import Phase

if TYPE_CHECKING:
    from .leader_reference import LeaderReference

MAP = "map"
LEADER_FRAME = "leader/base_link"
PHASE_NAMES = {Phase.DEPLOYMENT: "deployment", Phase.TVF: "TVF", Phase.DONE: "done"}


def odom_frame(robot: str) -> str:
    return f"{robot}/odom"


def base_frame(robot: str) -> str:
    return f"{robot}/base_link"


@dataclass(frozen=True)
class Transform:
    """parent -> child: translation (m) and rotation quaternion (x, y, z, w)."""

    parent: str
    child: str
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)


def static_frames(robots: Sequence[str]) -> list[Transform]:
    """``map -> <r>/odom`` (identity) for every robot: the /tf_static content."""
    return [Transform(MAP, odom_frame(r)) for r in robots]


def curve_points(curve: EFD, n: int = 120, z: float = 0.0) -> np.ndarray:
    """``n`` points of the closed curve (1) at δ = 2πi/n, closed: shape (n + 1, 3), metres."""
    pts = curve.sample(n)
    pts = np.vstack([pts, pts[:1]])
    return np.column_stack([pts, np.full(len(pts), float(z))])


def evaluate_terms_grid(terms: Sequence[tuple[int, int, float]], xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """H(x, y) = Σ a_ij x^i y^j (5) on the grid xs × ys: shape (len(ys), len(xs)).

    ``terms`` are world-metre (i, j, a_ij). Powers are built once per axis, so the
    cost is one outer product per term.
    """
    xs = np.asarray(xs, dtype=float)
    ys = np.asarray(ys, dtype=float)
    if not terms:
        return np.zeros((len(ys), len(xs)))
    deg = max(max(i, j) for i, j, _ in terms)
    px = xs[None, :] ** np.arange(deg + 1)[:, None]      # (deg+1, nx)
    py = ys[None, :] ** np.arange(deg + 1)[:, None]      # (deg+1, ny)
    coef = np.zeros((deg + 1, deg + 1))                   # coef[j, i] = a_ij
    for i, j, a in terms:
        coef[j, i] += a
    return py.T @ coef @ px


def marching_squares(values: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Segments of the zero level of ``values[iy, ix]`` sampled at (xs[ix], ys[iy]).

    Returns shape (M, 2, 2): M segments, each two (x, y) end points (metres).
    Each cell with a sign change on its edges gives one segment (two for a
    saddle, split by the sign of the cell-centre mean, the usual asymptotic
    choice). A corner value of exactly 0 counts as positive.
    """
    v = np.asarray(values, dtype=float)
    xs = np.asarray(xs, dtype=float)
    ys = np.asarray(ys, dtype=float)
    pos = v >= 0.0
    # corners of each cell: 0 = (i, j), 1 = (i+1, j), 2 = (i+1, j+1), 3 = (i, j+1)  [x index i, y index j]
    c = [v[:-1, :-1], v[:-1, 1:], v[1:, 1:], v[1:, :-1]]
    p = [pos[:-1, :-1], pos[:-1, 1:], pos[1:, 1:], pos[1:, :-1]]
    X0, Y0 = np.meshgrid(xs[:-1], ys[:-1])
    X1, Y1 = np.meshgrid(xs[1:], ys[1:])
    corner_xy = [(X0, Y0), (X1, Y0), (X1, Y1), (X0, Y1)]

    def crossing(a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
        va, vb = c[a], c[b]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(va != vb, va / (va - vb), 0.5)
        (xa, ya), (xb, yb) = corner_xy[a], corner_xy[b]
        return xa + s * (xb - xa), ya + s * (yb - ya)

    edges = [(0, 1), (1, 2), (2, 3), (3, 0)]
    cut = [p[a] != p[b] for a, b in edges]
    pts = [crossing(a, b) for a, b in edges]
    n_cut = sum(k.astype(int) for k in cut)
    segments = []
    two = n_cut == 2
    if np.any(two):
        # the two cut edges, in edge order
        order = np.argsort(~np.stack(cut), axis=0, kind="stable")[:2]     # (2, ny-1, nx-1)
        sel = two
        for_first, for_second = order[0][sel], order[1][sel]
        ex = np.stack([pt[0][sel] for pt in pts])                          # (4, K)
        ey = np.stack([pt[1][sel] for pt in pts])
        k = np.arange(sel.sum())
        segments.append(np.stack([np.column_stack([ex[for_first, k], ey[for_first, k]]),
                                  np.column_stack([ex[for_second, k], ey[for_second, k]])], axis=1))
    four = n_cut == 4
    if np.any(four):
        centre_pos = (sum(c) / 4.0)[four] >= 0.0
        corner0_pos = p[0][four]
        ex = np.stack([pt[0][four] for pt in pts])
        ey = np.stack([pt[1][four] for pt in pts])
        # corner 0 and the centre of the same sign: corner 0 connects to the centre, so the
        # segments cut off corners 1 and 3; otherwise they cut off corners 0 and 2.
        join = corner0_pos == centre_pos
        pairs_a = np.where(join, 0, 3), np.where(join, 1, 0)      # edges around the cut-off corner
        pairs_b = np.where(join, 2, 1), np.where(join, 3, 2)
        k = np.arange(four.sum())
        for e1, e2 in (pairs_a, pairs_b):
            segments.append(np.stack([np.column_stack([ex[e1, k], ey[e1, k]]),
                                      np.column_stack([ex[e2, k], ey[e2, k]])], axis=1))
    if not segments:
        return np.zeros((0, 2, 2))
    return np.concatenate(segments, axis=0)


def curve_box(curve: EFD, margin: float = 0.5, n: int = 200) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) of the curve, grown by ``margin`` × its larger extent on each side."""
    pts = curve.sample(n)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = margin * float(max(hi - lo))
    return float(lo[0] - pad), float(hi[0] + pad), float(lo[1] - pad), float(hi[1] + pad)


def ipf_zero_set(terms: Sequence[tuple[int, int, float]], box: tuple[float, float, float, float],
                 cells: int = 96) -> np.ndarray:
    """Segments (M, 2, 2) of H = 0 (5) inside ``box`` on a ``cells`` × ``cells`` grid (metres)."""
    x0, x1, y0, y1 = box
    xs = np.linspace(x0, x1, cells + 1)
    ys = np.linspace(y0, y1, cells + 1)
    return marching_squares(evaluate_terms_grid(terms, xs, ys), xs, ys)


def error_vector(pose: Sequence[float], reference: Sequence[float]) -> np.ndarray:
    """p_jr − p_j in the world frame (m), shape (2,): (e_x, e_y) of (28) rotated back by θ_j."""
    return np.array([float(reference[0]) - float(pose[0]), float(reference[1]) - float(pose[1])])


def leader_reference_path(ref: "LeaderReference", duration_s: float, step_s: float = 0.1) -> np.ndarray:
    """ξ_d(t) of the leader reference ``ref`` for t in [0, duration_s] [s] every ``step_s`` [s]: shape (N, 3) [m]."""
    n = max(int(math.ceil(duration_s / step_s)), 1)
    return np.array([ref.sample(duration_s * i / n).position for i in range(n + 1)])


def robot_label(robot: str, phase: int) -> str:
    """'ugv1 · TVF': the robot's name and the phase it reports."""
    return f"{robot} · {PHASE_NAMES.get(int(phase), f'phase {int(phase)}')}"


# Colours (r, g, b, a), one per robot, cycling: the same in the markers and the layout's plots.
ROBOT_COLOURS = ((0.12, 0.47, 0.71, 1.0), (1.0, 0.50, 0.05, 1.0), (0.17, 0.63, 0.17, 1.0),
                 (0.84, 0.15, 0.16, 1.0), (0.58, 0.40, 0.74, 1.0), (0.55, 0.34, 0.29, 1.0))


def robot_colour(index: int) -> tuple[float, float, float, float]:
    return ROBOT_COLOURS[index % len(ROBOT_COLOURS)]


__all__ = ["MAP", "LEADER_FRAME", "Transform", "static_frames", "curve_points", "evaluate_terms_grid",
           "marching_squares", "curve_box", "ipf_zero_set", "error_vector", "leader_reference_path",
           "robot_label", "robot_colour", "odom_frame", "base_frame"]
