"""Error (23), its dynamics (29), laws (24)/(31)-(33) and the Lyapunov function (34)."""
import math

import numpy as np
import pytest

from uav_ugv_formation.core.efd import EFD, DynamicEFD
from uav_ugv_formation.core.expr import Expression
from uav_ugv_formation.core.kinematic import (KinematicGains, Reference, control_law, error_dynamics,
                                              heading_from_velocity, lyapunov, lyapunov_rate_terms,
                                              tracking_error, xi_w_paper)
from uav_ugv_formation.core.tvf import LeaderPlanar, to_reference, tvf_reference
from uav_ugv_formation.core.ugv import kinematics

D = 0.05
GAINS = KinematicGains(K_x=1.2, K_y=1.2, K_theta=1.5, K_v=5.0)


def lissajous(t):
    """An analytic reference p_r(t) with its two derivatives."""
    p = np.array([3 * math.cos(0.4 * t) + 0.5 * t, 2 * math.sin(0.3 * t)])
    pd = np.array([-1.2 * math.sin(0.4 * t) + 0.5, 0.6 * math.cos(0.3 * t)])
    pdd = np.array([-0.48 * math.cos(0.4 * t), -0.18 * math.sin(0.3 * t)])
    return p, pd, pdd


def ref_at(t, theta_prev=0.0):
    p, pd, pdd = lissajous(t)
    theta, w = heading_from_velocity(pd, pdd, theta_prev)
    return Reference(p, pd, theta, w)


def move(q, v, w, h, d=D):
    """Exact-enough kinematics (11) over a tiny step (RK4 with constant v, w)."""
    f = lambda s: kinematics(s[None, :], np.array([v]), np.array([w]), np.array([d]))[0]
    k1 = f(q); k2 = f(q + h / 2 * k1); k3 = f(q + h / 2 * k2); k4 = f(q + h * k3)
    return q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize("v,w", [(0.7, -0.3), (-0.2, 1.1), (1.5, 0.0)])
def test_error_dynamics_match_finite_differences_of_23(v, w):
    q, t, h = np.array([0.4, -0.8, 0.9]), 2.0, 1e-5
    ref = ref_at(t)
    e_plus = tracking_error(move(q, v, w, h), ref_at(t + h, ref.theta))
    e_minus = tracking_error(move(q, v, w, -h), ref_at(t - h, ref.theta))
    np.testing.assert_allclose(error_dynamics(q, v, w, ref, D), (e_plus - e_minus) / (2 * h), atol=1e-6)


def test_closed_loop_24_error_dynamics_match_finite_differences():
    q, t, h = np.array([1.0, 0.5, -0.4]), 3.0, 1e-5
    ref = ref_at(t)
    v, w = control_law(tracking_error(q, ref), ref, GAINS)
    fd = (tracking_error(move(q, v, w, h), ref_at(t + h, ref.theta))
          - tracking_error(move(q, v, w, -h), ref_at(t - h, ref.theta))) / (2 * h)
    np.testing.assert_allclose(error_dynamics(q, v, w, ref, D), fd, atol=1e-6)


def _leader(t):
    """An analytic leader: circle with turning yaw."""
    om = 0.25
    p = np.array([5 + 10 * math.cos(om * t), 3 + 10 * math.sin(om * t)])
    pd = 10 * om * np.array([-math.sin(om * t), math.cos(om * t)])
    pdd = -10 * om * om * np.array([math.cos(om * t), math.sin(om * t)])
    return LeaderPlanar(p, pd, pdd, 0.3 + om * t, om, 0.0)


SHAPE = DynamicEFD(EFD(0, 0, np.array([7.0, 0.5]), np.array([3.0, 0.0]), np.array([1.0, 0.2]), np.array([7.0, 1.0])),
                   {"B": [Expression("-3*sin(0.05*pi*t)")] * 2, "C": [Expression("-sin(0.05*pi*t)")] * 2})


def test_tvf_reference_derivatives_match_finite_differences():
    t, h, delta = 4.0, 1e-4, 0.8
    r0 = tvf_reference(_leader(t), *SHAPE.offset_derivatives(delta, t))
    rp = tvf_reference(_leader(t + h), *SHAPE.offset_derivatives(delta, t + h))
    rm = tvf_reference(_leader(t - h), *SHAPE.offset_derivatives(delta, t - h))
    np.testing.assert_allclose(r0.p_dot, (rp.p - rm.p) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(r0.p_ddot, (rp.p_dot - rm.p_dot) / (2 * h), atol=1e-5)


def test_closed_loop_31_error_dynamics_match_finite_differences():
    t, h, delta = 4.0, 1e-5, 0.8
    ref = to_reference(tvf_reference(_leader(t), *SHAPE.offset_derivatives(delta, t)), 1.0)
    q = np.array([ref.p[0] - 0.4, ref.p[1] + 0.3, ref.theta + 0.2])
    e = tracking_error(q, ref)
    xi = xi_w_paper(e, ref.v, 0.25, 7.0, 0.5, GAINS, D)
    assert xi <= 0.0  # (33) as printed is one-sided
    v, w = control_law(e, ref, GAINS, xi)
    plus = to_reference(tvf_reference(_leader(t + h), *SHAPE.offset_derivatives(delta, t + h)), ref.theta)
    minus = to_reference(tvf_reference(_leader(t - h), *SHAPE.offset_derivatives(delta, t - h)), ref.theta)
    fd = (tracking_error(move(q, v, w, h), plus) - tracking_error(move(q, v, w, -h), minus)) / (2 * h)
    np.testing.assert_allclose(error_dynamics(q, v, w, ref, D), fd, atol=1e-5)


def test_error_23_is_in_the_robot_frame():
    # Robot at the origin heading +y; reference 1 m ahead along its heading: e^x must be +1 (the printed
    # matrix of (23), [[cos, −sin], [sin, cos]], would give −1: "behind").
    ref = Reference(np.array([0.0, 1.0]), np.array([0.0, 1.0]), math.pi / 2, 0.0)
    e = tracking_error(np.array([0.0, 0.0, math.pi / 2]), ref)
    np.testing.assert_allclose(e, [1.0, 0.0, 0.0], atol=1e-12)


def run_perfect_tracking(q0, d, t_end=30.0, dt=0.002):
    """Continuous closed loop q̇ = S(q)(v_c, w_c) (Assumption 4), integrated to 1e-10."""
    from scipy.integrate import solve_ivp

    def rhs(t, q):
        ref = ref_at(t, 0.0)
        v, w = control_law(tracking_error(q, ref), ref, GAINS)
        return kinematics(q[None, :], np.array([v]), np.array([w]), np.array([d]))[0]

    ts = np.arange(0.0, t_end, dt)
    sol = solve_ivp(rhs, (0.0, t_end), np.array(q0, float), t_eval=ts, rtol=1e-10, atol=1e-10)
    out = []
    for t, q in zip(sol.t, sol.y.T):
        ref = ref_at(t, 0.0)
        e = tracking_error(q, ref)
        v, w = control_law(e, ref, GAINS)
        out.append((t, e, lyapunov(e, GAINS), *lyapunov_rate_terms(e, ref, w, GAINS, d), ref.w))
    return out


@pytest.mark.parametrize("d", [0.0, D])
def test_perfect_velocity_tracking_converges_and_v_rises_only_through_the_residual(d):
    # Start 2 m to the side with a small heading error of the sign that makes -K_v e^y sin e^θ > 0.
    ref0 = ref_at(0.0)
    theta = ref0.theta + 0.3
    c, s = math.cos(theta), math.sin(theta)
    p = ref0.p - np.array([[c, -s], [s, c]]) @ np.array([0.0, 2.0])
    log = run_perfect_tracking([p[0], p[1], theta], d)
    np.testing.assert_allclose(log[0][1], [0.0, 2.0, -0.3], atol=1e-12)
    errs = np.array([r[1] for r in log])
    V = np.array([r[2] for r in log])
    definite = np.array([r[3] for r in log])
    residual = np.array([r[4] for r in log])
    w_r = np.array([r[5] for r in log])
    if d == 0.0:
        assert np.max(np.abs(errs[-500:])) < 1e-4               # asymptotic convergence
    else:
        # With the tracked point off the axle, θ_r = atan2(ṗ_r) cannot be held exactly while
        # turning (the point slides sideways at d·w): ultimately bounded, of order d·|w_r|.
        tail = np.max(np.abs(errs[-1500:]))
        assert 1e-4 < tail < 2 * d * np.max(np.abs(w_r))
    assert V[-1] < 1e-3 * V[0]
    vdot_fd = np.gradient(V, log[1][0] - log[0][0])
    # V̇ = definite + residual (checked where V varies smoothly; skip the ends).
    np.testing.assert_allclose(vdot_fd[5:-5], (definite + residual)[5:-5], rtol=1e-2, atol=1e-3)
    assert np.all(definite <= 1e-12)
    rises = vdot_fd[5:-5] > 1e-3
    assert rises.any()                                          # (34) does rise: Theorem 5.1's gap
    assert np.all(residual[5:-5][rises] > 0)                    # and every rise is the K_v / d residual


@pytest.mark.parametrize("omega", [0.4, -0.7])
def test_heading_17_18_of_a_circle_closed_form(omega):
    # p_r = c + R (cos Ωt, sin Ωt): (17)-(18) give v_r = R|Ω|, θ_r = Ωt ± π/2 (direction of travel), w_r = Ω.
    r, t = 2.5, 1.3
    ph = omega * t
    p_dot = r * omega * np.array([-math.sin(ph), math.cos(ph)])
    p_ddot = -r * omega ** 2 * np.array([math.cos(ph), math.sin(ph)])
    want_theta = ph + math.copysign(math.pi / 2, omega)
    theta, w = heading_from_velocity(p_dot, p_ddot, want_theta + 0.1)
    assert theta == pytest.approx(want_theta, abs=1e-12)
    assert w == pytest.approx(omega, abs=1e-12)
    assert Reference(np.zeros(2), p_dot, theta, w).v == pytest.approx(r * abs(omega), abs=1e-12)
    # unwrapped next to the previous heading (θ_r continuous), and held at rest
    assert heading_from_velocity(p_dot, p_ddot, want_theta + 2 * math.pi)[0] == pytest.approx(
        want_theta + 2 * math.pi, abs=1e-12)
    assert heading_from_velocity(np.array([1e-4, 0.0]), p_ddot, 0.77) == (0.77, 0.0)


# ---------------------------------------------------------------- latency compensation: (11) predicted
@pytest.mark.parametrize("v, w", [(1.5, 0.0), (2.0, 0.8), (-1.0, -2.5), (0.0, 3.0), (3.0, 1e-8)])
def test_predict_pose_is_the_exact_solution_of_11(v, w):
    """predict_pose against (11) integrated with small RK4 steps (constant v, w), d = 0.05 m, 0.1 s."""
    from uav_ugv_formation.core.kinematic import predict_pose
    d, tau, q0 = 0.05, 0.1, np.array([1.0, -2.0, 0.7])

    def f(q):
        return np.array([v * math.cos(q[2]) - d * w * math.sin(q[2]), v * math.sin(q[2]) + d * w * math.cos(q[2]), w])
    q, n = q0.copy(), 1000
    h = tau / n
    for _ in range(n):
        k1 = f(q); k2 = f(q + h / 2 * k1); k3 = f(q + h / 2 * k2); k4 = f(q + h * k3)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.allclose(predict_pose(q0, v, w, tau, d), q, atol=1e-10)
    assert np.allclose(predict_pose(q0, v, w, 0.0, d), q0, atol=0.0)
