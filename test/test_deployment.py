"""Deployment (16)-(22): exponential decay of H along the particle, bounded force."""
import math

import numpy as np
import pytest
from scipy.optimize import minimize

from uav_ugv_formation.core.deployment import DeploymentParams, DeploymentReference, virtual_force
from uav_ugv_formation.core.efd import EFD
from uav_ugv_formation.core.ipf import fit_ipf

SEC71 = EFD(10.0, 20.0, np.array([7.0, 0.5]), np.array([3.0, 0.0]), np.array([1.0, 0.2]), np.array([7.0, 1.0]))
IPF = fit_ipf(SEC71)


@pytest.mark.parametrize("start", [(-5.4, 15.96), (4.76, 30.71), (11.52, 7.36), (10.0, 21.0)])
def test_h_decays_exponentially_along_the_particle(start):
    params = DeploymentParams(lambda1=0.5, force_max=1e9, grad_eps=1e-4)
    ref = DeploymentReference.start(IPF, SEC71, params, np.array([*start, 0.0]))
    dt, h0 = 0.01, IPF.value(ref.particle)
    for k in range(1, 801):
        ref.step(dt)
        if k % 200 == 0:
            want = h0 * math.exp(-0.5 * k * dt)
            assert IPF.value(ref.particle) == pytest.approx(want, rel=2e-3, abs=1e-9)   # (19)-(20)


def test_force_is_bounded_at_the_critical_point_inside():
    # |∇H| vanishes somewhere inside the curve: (22) would divide by zero there.
    res = minimize(lambda p: float(np.sum(IPF.gradient(p) ** 2)), np.array([10.0, 20.0]), tol=1e-14)
    crit = res.x
    assert np.linalg.norm(IPF.gradient(crit)) < 1e-5
    assert IPF.value(crit) < 0
    for offset in ([0, 0], [1e-6, 0], [0, -1e-5]):
        f = virtual_force(IPF, crit + np.array(offset), lambda1=0.5, eps=0.05 * 0.1, force_max=5.0)
        assert np.all(np.isfinite(f)) and np.linalg.norm(f) <= 5.0 + 1e-12


def test_filtered_reference_is_smooth_and_ends_on_the_curve():
    ref = DeploymentReference.start(IPF, SEC71, DeploymentParams(), np.array([-5.4, 15.96, 0.0]))
    speeds = []
    for _ in range(1500):
        r = ref.step(0.02)
        speeds.append(np.linalg.norm(r.p_dot))
    assert IPF.distance(ref.p_r) < 1e-3
    assert max(np.abs(np.diff(speeds))) < 0.05     # no jumps in the reference speed


class _Circle:
    """H = x² + y² − R², the IPF (5) of a circle of radius R about the origin."""

    R = 2.0

    def value(self, p):
        p = np.asarray(p, dtype=float)
        return np.sum(p * p, axis=-1) - self.R ** 2

    def gradient(self, p):
        return 2.0 * np.asarray(p, dtype=float)

    def value_and_gradient(self, p):
        return float(self.value(p)), self.gradient(p)


def test_force_21_22_closed_form():
    from uav_ugv_formation.core.deployment import virtual_forces
    # at (3, 4): H = 21, ∇H = (6, 8), |∇H|² = 100; (22) F = −λ₁ H ∇H / |∇H|² = (−0.63, −0.84) for λ₁ = 0.5
    field, p = _Circle(), np.array([3.0, 4.0])
    f = virtual_force(field, p, lambda1=0.5, eps=0.0, force_max=1e9)
    np.testing.assert_allclose(f, [-0.63, -0.84], rtol=1e-14)
    assert float(field.gradient(p) @ f) == pytest.approx(-0.5 * 21.0, rel=1e-14)        # (21)
    # regularised: |∇H|² + ε² = 101; bounded: |F| = 1.05 clipped to 0.5 along the same direction
    np.testing.assert_allclose(virtual_force(field, p, 0.5, 1.0, 1e9), -10.5 * np.array([6.0, 8.0]) / 101.0,
                               rtol=1e-14)
    np.testing.assert_allclose(virtual_force(field, p, 0.5, 0.0, 0.5), [-0.3, -0.4], rtol=1e-14)
    # inside (H < 0) the force points outwards; on the curve it is zero; the vectorised law agrees
    pts = np.array([[3.0, 4.0], [0.0, 1.0], [2.0, 0.0]])
    many = virtual_forces(field, pts, 0.5, 0.0, 1e9)
    np.testing.assert_allclose(many[0], [-0.63, -0.84], rtol=1e-14)
    np.testing.assert_allclose(many[1], [0.0, -0.5 * -3.0 * 2.0 / 4.0], rtol=1e-14)        # (0, +0.75)
    np.testing.assert_array_equal(many[2], [0.0, 0.0])
