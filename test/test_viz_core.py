"""core/viz.py against closed forms: curve points, IPF zero set, error vectors, leader path."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from uav_ugv_formation.core import viz
from uav_ugv_formation.core.efd import EFD
from uav_ugv_formation.core.formation import ShapeBroadcasterCore
from uav_ugv_formation.core.leader import build_leader
from uav_ugv_formation.core.scenario import load_scenario

CONFIG = Path(__file__).resolve().parents[1] / "config"


def circle_terms(cx: float, cy: float, r: float) -> list[tuple[int, int, float]]:
    """(x - cx)² + (y - cy)² - r² in world-metre monomials."""
    return [(2, 0, 1.0), (0, 2, 1.0), (1, 0, -2 * cx), (0, 1, -2 * cy), (0, 0, cx * cx + cy * cy - r * r)]


def test_curve_points_of_a_rotated_translated_circle():
    r, psi = 3.0, 0.7
    curve = EFD(0.0, 0.0, np.array([r]), np.array([0.0]), np.array([0.0]), np.array([r])).rotated(psi).translated(5, -2)
    pts = viz.curve_points(curve, n=64, z=0.25)
    assert pts.shape == (65, 3)
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 5, pts[:, 1] + 2), r, atol=1e-12)
    np.testing.assert_array_equal(pts[0], pts[-1])
    assert np.all(pts[:, 2] == 0.25)
    # δ = 0 of the rotated circle is R(ψ)(r, 0) about the centre
    np.testing.assert_allclose(pts[0, :2], [5 + r * math.cos(psi), -2 + r * math.sin(psi)], atol=1e-12)


def test_grid_evaluation_equals_the_polynomial():
    terms = [(0, 0, 0.5), (1, 0, -1.5), (2, 1, 0.25), (0, 3, -0.125), (4, 0, 1e-3)]
    xs, ys = np.linspace(-3, 4, 7), np.linspace(1, 9, 5)
    grid = viz.evaluate_terms_grid(terms, xs, ys)
    for iy, y in enumerate(ys):
        for ix, x in enumerate(xs):
            assert grid[iy, ix] == pytest.approx(sum(a * x ** i * y ** j for i, j, a in terms), rel=1e-13, abs=1e-12)


@pytest.mark.parametrize("cells", [24, 96])
def test_zero_set_of_a_circle(cells):
    cx, cy, r = 10.0, 20.0, 4.0
    box = (cx - 6, cx + 6, cy - 6, cy + 6)
    seg = viz.ipf_zero_set(circle_terms(cx, cy, r), box, cells=cells)
    h = 12.0 / cells
    radii = np.hypot(seg[..., 0] - cx, seg[..., 1] - cy)
    # linear interpolation of a quadratic along an edge of length h: error <= h²/(8r)-ish
    assert np.max(np.abs(radii - r)) < h * h / r
    length = float(np.sum(np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)))
    assert length == pytest.approx(2 * math.pi * r, rel=0.01)
    assert length < 2 * math.pi * r      # chords of a convex curve are shorter than the arc


def test_zero_set_saddle_gives_two_lines():
    # H = x·y: zero set is the two axes; a cell centred on the origin is a saddle
    seg = viz.marching_squares(np.outer([-1.0, 1.0], [-1.0, 1.0]), np.array([-1.0, 1.0]), np.array([-1.0, 1.0]))
    # corners (-1,-1), (1,1) positive like the centre (mean 0 counts as positive): they connect,
    # so the two segments cut off the negative corners (1,-1) and (-1,1) at the edge midpoints
    got = sorted(tuple(sorted(map(tuple, np.round(s, 12) + 0.0))) for s in seg)
    assert got == [((-1.0, 0.0), (0.0, 1.0)), ((0.0, -1.0), (1.0, 0.0))]


def test_no_sign_change_no_segments():
    xs = ys = np.linspace(0, 1, 5)
    assert viz.ipf_zero_set([(0, 0, 1.0)], (0, 1, 0, 1)).shape == (0, 2, 2)
    assert viz.marching_squares(np.ones((5, 5)), xs, ys).shape == (0, 2, 2)


def test_zero_set_of_the_sec71_deployment_ipf_lies_on_the_curve():
    """The world-metre terms /formation/shape carries draw the deployment curve (Sec. 7.1)."""
    sc = load_scenario(CONFIG / "sim_case2.yaml")
    l0 = build_leader(sc.leader, sc.dt).state
    core = ShapeBroadcasterCore(sc, np.array([l0.x, l0.y]), float(l0.psi))
    box = viz.curve_box(core.curve, margin=0.05)
    seg = viz.ipf_zero_set(core.ipf.terms(), box, cells=96)
    pts = seg.reshape(-1, 2)
    dense = core.curve.sample(4000)
    dist = np.min(np.linalg.norm(pts[:, None, :] - dense[None, :, :], axis=2), axis=1)
    h = max(box[1] - box[0], box[3] - box[2]) / 96
    # every drawn point near the curve (IPF fit <= 1 cm + interpolation), and the curve fully drawn
    assert np.max(dist) < core.ipf.max_curve_distance + 0.05 * h + 0.02
    length = float(np.sum(np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)))
    arc = float(np.sum(np.linalg.norm(np.diff(np.vstack([dense, dense[:1]]), axis=0), axis=1)))
    assert length == pytest.approx(arc, rel=0.01)


def test_error_vector_is_the_robot_frame_error_rotated_to_the_world():
    theta = 0.9
    pose, ref = (1.0, 2.0, theta), (1.5, 3.0)
    ev = viz.error_vector(pose, ref)
    # (28): [e_x, e_y] = R(θ)ᵀ (p_r − p)
    e_robot = np.array([[math.cos(theta), math.sin(theta)], [-math.sin(theta), math.cos(theta)]]) @ ev
    np.testing.assert_allclose(np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
                               @ e_robot, [0.5, 1.0], atol=1e-15)
    np.testing.assert_allclose(ev, [0.5, 1.0], atol=1e-15)


def test_leader_reference_path_of_table1():
    sc = load_scenario(CONFIG / "sim_case2.yaml")
    path = viz.leader_reference_path(sc.leader.reference, sc.tvf_duration_s, step_s=0.1)
    assert path.shape == (201, 3)
    t = np.linspace(0, 20, 201)
    # middle of the circle piece (no blending at t = 10): (30 + 15 cos(10π/12 − 5π/6), 35 + 15 sin(0), 7)
    np.testing.assert_allclose(path[100], [45.0, 35.0, 7.0], atol=1e-9)
    # inside the first piece, after the 3 s start window: x = 10 + 5t, y = 20, z = 5
    i = int(np.argmin(np.abs(t - 3.2)))
    np.testing.assert_allclose(path[i], [10 + 5 * 3.2, 20.0, 5.0], atol=1e-9)
    np.testing.assert_allclose(path[0], [10.0, 20.0, 5.0], atol=1e-12)       # the hover point
    np.testing.assert_allclose(path[-1], [30 - 5 * 4, 50.0, 6.0], atol=1e-9)  # the final hold


def test_static_frames_and_labels():
    frames = viz.static_frames(["ugv1", "ugv2"])
    assert [(f.parent, f.child) for f in frames] == [("map", "ugv1/odom"), ("map", "ugv2/odom")]
    assert all(f.translation == (0.0, 0.0, 0.0) and f.rotation == (0.0, 0.0, 0.0, 1.0) for f in frames)
    assert viz.robot_label("ugv2", 2) == "ugv2 · TVF"
    assert viz.robot_label("ugv1", 1) == "ugv1 · deployment"
    assert viz.robot_colour(0) == viz.robot_colour(len(viz.ROBOT_COLOURS))
