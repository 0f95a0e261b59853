"""The quadrotor model (core/quadrotor.py) against (6)-(9) re-derived here, and the PID (48) by hand.

(6): M χ̈ = −M g e_z + u_z R e_z and I ω̇ = −ω × I ω + G_a + τ_q, with the rotors' gyroscopic torque
G_a = −J_r Ω_r (ω × e_z) (the body turning the rotors' angular momentum J_r Ω_r e_z), so
G_a = (−J_r q Ω_r, +J_r p Ω_r, 0) for ω = (p, q, r). (9) is (6) with the Euler rates for the body rates
(the small-angle approximation the paper prints); R is the Z-Y-X rotation, taken here from scipy.
Ω_r = −Ω₁ + Ω₂ − Ω₃ + Ω₄ with the input map printed after (9).
"""
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from uav_ugv_formation.core.quadrotor import (Pid, PidGains, QuadrotorParams, rk4_step, rotor_speed_mix,
                                              state_derivative, thrust_direction)

# distinct inertias, so a swapped index shows
P = replace(QuadrotorParams(), Ix=7.5e-3, Iy=8.1e-3, Iz=1.3e-2)
ROTORS = np.array([400.0, 420.0, 380.0, 410.0])          # Ω₁..Ω₄ [rad/s]
OMEGA_R = -ROTORS[0] + ROTORS[1] - ROTORS[2] + ROTORS[3]  # 50 rad/s


def inputs_of(rotors: np.ndarray, p: QuadrotorParams = P) -> np.ndarray:
    """(u_z, u_φ, u_θ, u_ψ) of the input map after (9)."""
    sq = rotors ** 2
    return np.array([p.b * sq.sum(), p.b * p.l * (sq[2] - sq[3]), p.b * p.l * (sq[0] - sq[1]),
                     p.sigma * (sq[0] + sq[1] - sq[2] - sq[3])])


STATE = np.array([1.0, -2.0, 5.0, 0.3, -0.1, 0.2, 0.1, -0.2, 0.7, 0.8, -1.1, 0.5])


def rhs_6(s: np.ndarray, u: np.ndarray, omega_r: float, p: QuadrotorParams = P) -> np.ndarray:
    """(6) with ω = η̇: translational and rotational accelerations by rotation matrix and cross products."""
    phi, theta, psi = s[6:9]
    w = s[9:12]
    re_z = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix() @ np.array([0.0, 0.0, 1.0])
    acc = -p.g * np.array([0.0, 0.0, 1.0]) + u[0] * re_z / p.mass
    inertia = np.diag([p.Ix, p.Iy, p.Iz])
    gyro = -p.Jr * omega_r * np.cross(w, [0.0, 0.0, 1.0])
    w_dot = np.linalg.solve(inertia, -np.cross(w, inertia @ w) + gyro + u[1:4])
    return np.concatenate([s[3:6], acc, w, w_dot])


def test_rotor_speed_mix_of_chosen_rotor_speeds():
    assert rotor_speed_mix(inputs_of(ROTORS), P) == pytest.approx(OMEGA_R, abs=1e-9)
    assert rotor_speed_mix(inputs_of(ROTORS[::-1]), P) == pytest.approx(-OMEGA_R, abs=1e-9)
    # a demand outside the envelope: Σ O² = 4e4, O₁² − O₂² = 1e5, u_φ = u_ψ = 0 give O₁² = 6e4,
    # O₂² = −4e4 (clipped to 0), O₃² = O₄² = 1e4: Ω_r = −√6e4 + 0 − 100 + 100
    u = np.array([P.b * 4e4, 0.0, P.b * P.l * 1e5, 0.0])
    assert rotor_speed_mix(u, P) == pytest.approx(-math.sqrt(6e4), abs=1e-9)


def test_gyroscopic_term_by_hand():
    # Two states that differ only by the rotor mix: the difference of the angular accelerations is
    # G_a / I = (−J_r q ΔΩ_r / I_x, +J_r p ΔΩ_r / I_y, 0).
    u = inputs_of(ROTORS)
    a = state_derivative(STATE, u, OMEGA_R, P)[9:12]
    b = state_derivative(STATE, u, 0.0, P)[9:12]
    p_rate, q_rate = STATE[9], STATE[10]
    np.testing.assert_allclose(a - b, [-P.Jr * q_rate * OMEGA_R / P.Ix, P.Jr * p_rate * OMEGA_R / P.Iy, 0.0],
                               rtol=1e-12, atol=1e-15)
    assert (a - b)[0] > 0.0        # q = −1.1 rad/s, Ω_r = +50 rad/s: −J_r q Ω_r > 0


def test_angular_dynamics_9_as_printed():
    u = inputs_of(ROTORS)
    phid, thetad, psid = STATE[9:12]
    want = [thetad * psid * (P.Iy - P.Iz) / P.Ix - P.Jr * thetad * OMEGA_R / P.Ix + u[1] / P.Ix,
            phid * psid * (P.Iz - P.Ix) / P.Iy + P.Jr * phid * OMEGA_R / P.Iy + u[2] / P.Iy,
            phid * thetad * (P.Ix - P.Iy) / P.Iz + u[3] / P.Iz]
    np.testing.assert_allclose(state_derivative(STATE, u, OMEGA_R, P)[9:12], want, rtol=1e-12)


def test_9_is_6_with_euler_rates_for_body_rates_and_8_is_6():
    u = inputs_of(ROTORS)
    np.testing.assert_allclose(state_derivative(STATE, u, OMEGA_R, P), rhs_6(STATE, u, OMEGA_R), rtol=1e-12,
                               atol=1e-14)


@pytest.mark.parametrize("euler", [(0.0, 0.0, 0.0), (0.1, -0.2, 0.7), (-0.4, 0.3, -2.5), (0.6, 0.5, 3.0)])
def test_thrust_direction_is_the_zyx_rotation_of_e_z(euler):
    phi, theta, psi = euler
    want = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()[:, 2]
    np.testing.assert_allclose(thrust_direction(np.array(euler)), want, atol=1e-15)


def test_rk4_step_equals_an_adaptive_integration_of_6():
    p = QuadrotorParams()
    rotors = np.array([300.0, 310.0, 290.0, 305.0])
    u = inputs_of(rotors, p)
    om = rotor_speed_mix(u, p)
    s = STATE.copy()
    h, steps = 0.004, 125
    for _ in range(steps):
        s = rk4_step(s, u, p, h)
    ref = solve_ivp(lambda t, y: rhs_6(y, u, om, p), (0.0, h * steps), STATE, method="DOP853", rtol=1e-12,
                    atol=1e-12)
    np.testing.assert_allclose(s, ref.y[:, -1], rtol=0, atol=1e-8)
    # the rotor mix given explicitly is the one used
    np.testing.assert_array_equal(rk4_step(STATE, u, p, h, om), rk4_step(STATE, u, p, h))


def test_pid_48_by_hand():
    # u_k = K_p [e_k + (1/T_i) Σ e dt + T_d ė_k], with the integral term K_p/T_i ∫e clamped to ±i_limit
    pid = Pid(PidGains(kp=2.0, ti=4.0, td=0.5, i_limit=0.3))
    dt = 0.1
    assert pid.update(1.0, -0.2, dt) == pytest.approx(2.0 * (1.0 + 0.5 * -0.2) + 2.0 / 4.0 * 0.1)
    assert pid.update(2.0, 0.4, dt) == pytest.approx(2.0 * (2.0 + 0.5 * 0.4) + 2.0 / 4.0 * 0.3)
    for _ in range(20):
        out = pid.update(2.0, 0.0, dt)
    assert out == pytest.approx(2.0 * 2.0 + 0.3)                 # integral term at its clamp
    assert pid.integral == pytest.approx(0.3 * 4.0 / 2.0)
    for _ in range(40):
        out = pid.update(-2.0, 0.0, dt)
    assert out == pytest.approx(-2.0 * 2.0 - 0.3)
    pid.reset()
    assert pid.update(1.0, 0.0, dt) == pytest.approx(2.0 + 2.0 / 4.0 * 0.1)
    # T_i = inf: no integral at all
    p_only = Pid(PidGains(kp=3.0, td=0.2))
    for _ in range(5):
        assert p_only.update(1.5, -1.0, dt) == pytest.approx(3.0 * (1.5 - 0.2))
    assert p_only.integral == 0.0


@pytest.mark.parametrize("psi", [0.0, 0.8, -2.6])
def test_attitude_reference_47_tilts_the_thrust_onto_u_x_u_y(psi):
    # (47) inverts (8): with (φ_r, θ_r) the horizontal part of R e_z is (u_x, u_y) = M a / u_z. Position PIDs
    # off (k_p = 0), so a is the reference acceleration; a tilt large enough that φ_r is far from 0, where
    # the 1/cos φ_r of (47) matters, and inside max_tilt.
    from uav_ugv_formation.core.leader_reference import TABLE1_CONFIG, LeaderReference, ReferenceSample
    from uav_ugv_formation.core.quadrotor import QuadrotorGains, QuadrotorLeader
    gains = QuadrotorGains(x=PidGains(kp=0.0), y=PidGains(kp=0.0), max_tilt=1.2)
    leader = QuadrotorLeader(LeaderReference.from_config(TABLE1_CONFIG), QuadrotorParams(), gains)
    leader._s[8] = psi
    p = leader.params
    u_z = p.mass * p.g * 1.3
    acc = np.array([4.0, -6.0, 0.0])
    sample = ReferenceSample(0.0, leader._s[0:3].copy(), np.zeros(3), acc, psi, 0.0, 0.0)
    phi_r, theta_r = leader._attitude_reference(sample, u_z, np.zeros(2))
    assert abs(phi_r) > 0.3
    ux, uy, _ = thrust_direction(np.array([phi_r, theta_r, psi]))
    np.testing.assert_allclose([ux, uy], p.mass * acc[:2] / u_z, rtol=1e-12, atol=1e-14)


def test_rk4_step_uses_the_rotor_mix_it_is_given():
    u = inputs_of(ROTORS, QuadrotorParams())
    s = STATE.copy()
    s[9:11] = [2.0, -3.0]                              # body rates large enough for the gyroscopic term
    p = QuadrotorParams()
    given = rk4_step(s, u, p, 0.01, 0.0)
    assert np.max(np.abs(given - rk4_step(s, u, p, 0.01))) > 1e-9
    np.testing.assert_array_equal(given, rk4_step(s, u, replace(p, Jr=0.0), 0.01))


def test_pid_48_gain_below_one_and_zero_gain():
    pid = Pid(PidGains(kp=0.5, ti=2.0, i_limit=10.0))
    pid.update(1.0, 0.0, 0.1)
    assert pid.update(1.0, 0.0, 0.1) == pytest.approx(0.5 * 1.0 + 0.5 / 2.0 * 0.2)
    # k_p = 0: no output and no integral (the bound i_limit T_i / k_p would divide by zero)
    off = Pid(PidGains(kp=0.0, ti=2.0, i_limit=1.0))
    assert off.update(1.0, 1.0, 0.1) == 0.0 and off.integral == 0.0
