"""EFD fit (2) and evaluation (1)/(3)/(27)."""
import math

import numpy as np
import pytest

from uav_ugv_formation.core.efd import (EFD, DynamicEFD, distance_to_curve, fit_efd, nearest_parameter,
                                        read_contour_csv, resample_arclength, self_intersection,
                                        validate_contour)
from uav_ugv_formation.core.errors import ScenarioError
from uav_ugv_formation.core.expr import Expression

SEC71 = EFD(10.0, 20.0, np.array([7.0, 0.5]), np.array([3.0, 0.0]), np.array([1.0, 0.2]), np.array([7.0, 1.0]))


def test_exact_ellipse_is_recovered():
    # x = 2 + 5 cos δ, y = -1 + 3 sin δ sampled at δ_i = 2πi/M: A1 = 5, D1 = 3, rest 0.
    m = 50
    d = 2 * math.pi * np.arange(1, m + 1) / m
    pts = np.column_stack([2 + 5 * np.cos(d), -1 + 3 * np.sin(d)])
    efd = fit_efd(pts, 3, parametrisation="index")
    assert (efd.a0, efd.c0) == pytest.approx((2.0, -1.0), abs=1e-12)
    np.testing.assert_allclose(efd.A, [5, 0, 0], atol=1e-12)
    np.testing.assert_allclose(efd.D, [3, 0, 0], atol=1e-12)
    np.testing.assert_allclose(efd.B, 0, atol=1e-12)
    np.testing.assert_allclose(efd.C, 0, atol=1e-12)


def test_circle_comes_back_with_its_radius_not_half_of_it():
    # The printed (1/M_s) Σ x_i cos kδ_i of (2) gives R/2 for a circle of radius R; (2/M_s) gives R.
    m, r = 64, 4.0
    d = 2 * math.pi * np.arange(1, m + 1) / m
    efd = fit_efd(np.column_stack([3.0 + r * np.cos(d), -1.0 + r * np.sin(d)]), 1, parametrisation="index")
    assert (efd.A[0], efd.B[0], efd.C[0], efd.D[0]) == pytest.approx((r, 0.0, 0.0, r), abs=1e-12)
    assert (efd.a0, efd.c0) == pytest.approx((3.0, -1.0), abs=1e-12)       # 1/M_s for the centre


def test_points_sampled_from_a_known_efd_recover_it():
    m = 200
    d = 2 * math.pi * np.arange(1, m + 1) / m
    efd = fit_efd(SEC71.point(d).T, 2, parametrisation="index")
    for got, want in zip((efd.A, efd.B, efd.C, efd.D), (SEC71.A, SEC71.B, SEC71.C, SEC71.D)):
        np.testing.assert_allclose(got, want, atol=1e-12)
    assert (efd.a0, efd.c0) == pytest.approx((10.0, 20.0))


def test_uneven_points_resampled_by_arc_length_give_the_same_curve():
    rng = np.random.default_rng(3)
    # Unevenly spaced samples of a circle (crowded on one side): the index fit is distorted,
    # the arc-length fit is the circle.
    d = np.sort(rng.uniform(0, 2 * math.pi, 120) ** 1.5 / (2 * math.pi) ** 0.5)
    pts = np.column_stack([1 + 3 * np.cos(d), 2 + 3 * np.sin(d)])
    good = fit_efd(pts, 4, m_s=400)
    bad = fit_efd(pts, 4, parametrisation="index")
    dense = good.sample(500)
    radius = np.linalg.norm(dense - [1, 2], axis=1)
    assert np.max(np.abs(radius - 3)) < 2e-3
    assert np.max(np.abs(np.linalg.norm(bad.sample(500) - [1, 2], axis=1) - 3)) > 0.05


def test_arclength_fit_of_sec71_shape_is_geometrically_close():
    pts = SEC71.sample(90)
    fitted = fit_efd(pts, 16, m_s=512)
    worst = max(distance_to_curve(SEC71, p) for p in fitted.sample(100))
    assert worst < 2e-3


def test_resample_is_evenly_spaced():
    pts = np.array([[0, 0], [4, 0], [4, 1], [0, 1]], dtype=float)
    out = resample_arclength(pts, 40)
    seg = np.linalg.norm(np.diff(np.vstack([out, out[:1]]), axis=0), axis=1)
    assert seg.std() / seg.mean() < 0.05


def test_dynamic_efd_derivatives_match_finite_differences():
    dyn = DynamicEFD(SEC71, {"B": [Expression("-3*sin(0.05*pi*t)"), Expression("-3*sin(0.05*pi*t)")],
                             "C": [Expression("-sin(0.05*pi*t)"), Expression("-sin(0.05*pi*t)")]})
    t, h, delta = 6.3, 1e-4, 1.1
    o, o_dot, o_ddot = dyn.offset_derivatives(delta, t)
    op, _, _ = dyn.offset_derivatives(delta, t + h)
    om, _, _ = dyn.offset_derivatives(delta, t - h)
    np.testing.assert_allclose(o_dot, (op - om) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(o_ddot, (op - 2 * o + om) / h ** 2, atol=1e-5)
    np.testing.assert_allclose(dyn.at(0.0).B, SEC71.B)


def test_nearest_parameter_and_distance():
    d0 = 2.0
    p = SEC71.point(d0)
    normal = np.array([SEC71.tangent(d0)[1], -SEC71.tangent(d0)[0]])
    normal /= np.linalg.norm(normal)
    assert nearest_parameter(SEC71, p) == pytest.approx(d0, abs=1e-6)
    assert distance_to_curve(SEC71, p + 0.3 * normal) == pytest.approx(0.3, abs=1e-6)


def test_csv_contour_and_validation(tmp_path):
    f = tmp_path / "blob.csv"
    pts = SEC71.sample(60)
    f.write_text("x,y\n" + "\n".join(f"{x},{y}" for x, y in pts))
    got = read_contour_csv(f)
    np.testing.assert_allclose(got, pts)
    validate_contour(got, "shape.points_file")
    with pytest.raises(ScenarioError, match="not closed"):
        validate_contour(got[:40], "shape.points_file")
    bow = np.array([[0, 0], [1, 1], [2, 0], [2, 1], [1, 0.0], [0, 1]], dtype=float)
    assert self_intersection(bow) is not None
    with pytest.raises(ScenarioError, match="self-intersecting"):
        validate_contour(bow, "shape.points_file")
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2\n3,oops\n")
    with pytest.raises(ScenarioError, match="line 2"):
        read_contour_csv(bad)
