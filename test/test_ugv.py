"""The UGV plant (core/ugv.py) against the paper's expressions, written out by hand here.

* (11): ẋ = v cos θ − d w sin θ, ẏ = v sin θ + d w cos θ, θ̇ = w;
* (13): (m + 2I_w/R_w²) v̇ − m_c d w² + F̄₁ + τ̄_d,1 = (τ_R + τ_L)/R_w,
        (I + 2L_w² I_w/R_w²) ẇ + m_c d v w + F̄₂ + τ̄_d,2 = L_w (τ_R − τ_L)/R_w;
* Sec. 7.1: τ̄_d = [0.7 e^{−0.5t} + δ 0.3 cos 2t, 0.3 e^{−0.3δt} + 0.12 sin 3t],
  F̄ = [δ 0.1 v, (1 − δ) 0.12 w], δ per robot.

The plant's RK4 is checked against scipy's adaptive integrator (rtol 1e-12) on the hand-written (13),
so the stage times of τ̄_d(t) and the RK4 weights are checked too.
"""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from uav_ugv_formation.core.ugv import FrictionDisturbance, UGVParams, UGVPlant, kinematics

# Sec. 7.1 robot, and the two parameters the paper does not give (module docstring of core/ugv.py)
m, I, R_w, L_w, d, m_c, I_w = 15.0, 0.71, 0.1, 0.32, 0.05, 13.0, 0.0025
DELTAS = (0.25, 0.9)


def tau_d_paper(t: float, delta: float) -> tuple[float, float]:
    """τ̄_d of Sec. 7.1, typed from the paper."""
    return (0.7 * math.exp(-0.5 * t) + delta * 0.3 * math.cos(2 * t),
            0.3 * math.exp(-0.3 * delta * t) + 0.12 * math.sin(3 * t))


def friction_paper(v: float, w: float, delta: float) -> tuple[float, float]:
    """F̄ of Sec. 7.1."""
    return delta * 0.1 * v, (1 - delta) * 0.12 * w


def rhs_13(t: float, s: np.ndarray, tau_r: float, tau_l: float, delta: float, disturbed: bool = True) -> np.ndarray:
    """(11) and (13) solved for v̇, ẇ, written out term by term."""
    x, y, th, v, w = s
    f1, f2 = friction_paper(v, w, delta)
    d1, d2 = tau_d_paper(t, delta) if disturbed else (0.0, 0.0)
    v_dot = ((tau_r + tau_l) / R_w + m_c * d * w ** 2 - f1 - d1) / (m + 2 * I_w / R_w ** 2)
    w_dot = (L_w * (tau_r - tau_l) / R_w - m_c * d * v * w - f2 - d2) / (I + 2 * L_w ** 2 * I_w / R_w ** 2)
    return np.array([v * math.cos(th) - d * w * math.sin(th), v * math.sin(th) + d * w * math.cos(th), w,
                     v_dot, w_dot])


def plant(state, disturbed=True):
    return UGVPlant([UGVParams()] * len(DELTAS), [FrictionDisturbance(dl, disturbance=disturbed) for dl in DELTAS],
                    np.array(state, dtype=float))


def test_matrices_of_12_from_13():
    p = UGVParams()
    np.testing.assert_allclose(p.M, np.diag([m + 2 * I_w / R_w ** 2, I + 2 * L_w ** 2 * I_w / R_w ** 2]), rtol=1e-15)
    assert p.M[0, 0] == pytest.approx(15.5) and p.M[1, 1] == pytest.approx(0.7612)
    np.testing.assert_allclose(p.B, [[1 / R_w, 1 / R_w], [L_w / R_w, -L_w / R_w]], rtol=1e-15)
    np.testing.assert_allclose(p.B_inv @ p.B, np.eye(2), atol=1e-15)
    np.testing.assert_allclose(p.V_m(0.6), [[0.0, -m_c * d * 0.6], [m_c * d * 0.6, 0.0]], rtol=1e-15)


@pytest.mark.parametrize("t", [0.0, 0.37, 1.0, 3.1, 10.0])
def test_disturbance_is_the_papers_expression_for_each_delta(t):
    got = plant(np.zeros((2, 5))).disturbances(np.array([t]))[0]
    for j, delta in enumerate(DELTAS):
        np.testing.assert_allclose(got[j], tau_d_paper(t, delta), rtol=1e-14, atol=1e-15)
    # the two robots differ through δ only
    assert abs(got[0, 0] - got[1, 0]) == pytest.approx(0.3 * abs(DELTAS[0] - DELTAS[1]) * abs(math.cos(2 * t)),
                                                       abs=1e-15)
    np.testing.assert_array_equal(plant(np.zeros((2, 5)), disturbed=False).disturbances(np.array([t])), 0.0)


def test_disturbance_stays_below_gamma():
    # |τ̄_d| <= (1.0, 0.42) < γ = (1.15, 0.435) (Assumption 5, Theorem 6.1)
    t = np.linspace(0.0, 40.0, 40001)
    dist = plant(np.zeros((2, 5))).disturbances(t)
    assert np.max(np.abs(dist[..., 0])) <= 1.0 + 1e-12
    assert np.max(np.abs(dist[..., 1])) <= 0.42 + 1e-12
    assert np.max(np.abs(dist[..., 0])) == pytest.approx(0.7 + 0.3 * max(DELTAS), abs=1e-12)    # at t = 0


def test_friction_is_the_papers_expression():
    for delta in DELTAS:
        np.testing.assert_allclose(FrictionDisturbance(delta).friction(1.3, -0.7), friction_paper(1.3, -0.7, delta),
                                   rtol=1e-15)


def test_kinematics_11_closed_form():
    q = np.array([[1.0, 2.0, 0.4], [-3.0, 0.5, -2.2]])
    v, w, dd = np.array([1.2, -0.3]), np.array([0.3, 0.9]), np.array([0.05, 0.2])
    got = kinematics(q, v, w, dd)
    for j in range(2):
        th = q[j, 2]
        want = [v[j] * math.cos(th) - dd[j] * w[j] * math.sin(th), v[j] * math.sin(th) + dd[j] * w[j] * math.cos(th),
                w[j]]
        np.testing.assert_allclose(got[j], want, rtol=1e-15)


def test_derivatives_are_13_term_by_term():
    state = np.array([[1.0, 2.0, 0.4, 1.2, 0.3], [0.0, -1.0, -2.0, -0.4, -0.8]])
    tau = np.array([[0.9, -0.2], [-0.3, 0.5]])
    pl = plant(state)
    t = 1.7
    force = np.array([[(tr + tl) / R_w, L_w * (tr - tl) / R_w] for tr, tl in tau])
    got = pl.derivatives(state, force, pl.disturbances(np.array([t]))[0])
    for j, delta in enumerate(DELTAS):
        np.testing.assert_allclose(got[j], rhs_13(t, state[j], *tau[j], delta), rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("disturbed", [True, False])
def test_rk4_step_equals_an_adaptive_integration_of_13(disturbed):
    s0 = np.array([[1.0, 2.0, 0.4, 1.2, 0.3], [0.0, -1.0, -2.0, -0.4, -0.8]])
    tau = np.array([[0.9, -0.2], [-0.3, 0.5]])
    pl = plant(s0, disturbed)
    pl.t = 0.6
    dt, steps = 0.02, 25
    for _ in range(steps):
        pl.step(tau, dt)
    assert pl.t == pytest.approx(0.6 + steps * dt, abs=1e-12)
    for j, delta in enumerate(DELTAS):
        ref = solve_ivp(rhs_13, (0.6, 0.6 + steps * dt), s0[j], args=(*tau[j], delta, disturbed), method="DOP853",
                        rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(pl.state[j], ref.y[:, -1], rtol=0, atol=1e-10)


def test_step_default_is_four_rk4_substeps():
    # the default the simulator and the graph share (Table 2 depends on it): four RK4 sub-steps per dt
    s0 = np.array([[1.0, 2.0, 0.4, 1.2, 0.3], [0.0, -1.0, -2.0, -0.4, -0.8]])
    tau = np.array([[0.9, -0.2], [-0.3, 0.5]])
    a, b, c = plant(s0), plant(s0), plant(s0)
    a.step(tau, 0.05)
    b.step(tau, 0.05, substeps=4)
    c.step(tau, 0.05, substeps=5)
    np.testing.assert_array_equal(a.state, b.state)
    assert np.max(np.abs(a.state - c.state)) > 0.0
