"""core/integrate.py rk4_step against closed forms."""
from __future__ import annotations

import numpy as np

from uav_ugv_formation.core.integrate import rk4_step


def test_linear_system_gets_the_fourth_order_taylor_polynomial_of_the_exponential():
    """ẋ = A x: one RK4 step is exactly (I + hA + (hA)²/2 + (hA)³/6 + (hA)⁴/24) x."""
    A = np.array([[-0.3, 1.2], [-0.7, 0.1]])
    x, h = np.array([0.4, -1.1]), 0.25
    M = h * A
    step = np.eye(2) + M + M @ M / 2 + M @ M @ M / 6 + M @ M @ M @ M / 24
    np.testing.assert_allclose(rk4_step(lambda s, c: A @ s, x, h), step @ x, rtol=0, atol=1e-15)


def test_stage_nodes_are_0_half_1_so_a_cubic_in_time_is_integrated_exactly():
    """ẋ = 3 t² (the input read at the node t0 + c h): RK4 is Simpson's rule, exact for cubics: x + (t0+h)³ − t0³."""
    t0, h, x = 1.3, 0.4, np.array([2.0])
    nodes = []

    def f(s, c):
        nodes.append(c)
        return np.array([3.0 * (t0 + c * h) ** 2])
    got = rk4_step(f, x, h)
    assert nodes == [0.0, 0.5, 0.5, 1.0]
    np.testing.assert_allclose(got, x + (t0 + h) ** 3 - t0 ** 3, rtol=0, atol=1e-14)


def test_the_error_falls_as_h_to_the_fourth():
    """Global error of ẋ = −x over [0, 1]: halving h divides it by ≈ 16."""
    def err(n):
        x, h = np.array([1.0]), 1.0 / n
        for _ in range(n):
            x = rk4_step(lambda s, c: -s, x, h)
        return abs(x[0] - np.exp(-1.0))
    ratio = err(10) / err(20)
    assert 15.0 < ratio < 17.0, ratio
