"""Torque loop (45)/(46) with the corrected sign, and the Case 1 servo, on the plant (11)-(13)."""
import math

import numpy as np
import pytest

from uav_ugv_formation.core.limits import RobotLimits
from uav_ugv_formation.core.torque import RobustTorqueController, TorqueGains, VelocityServo, switch
from uav_ugv_formation.core.ugv import FrictionDisturbance, UGVParams, UGVPlant

P = UGVParams()


def run(loop_factory, gamma=(1.15, 0.435), t_end=8.0, dt=0.02):
    model = FrictionDisturbance(0.6)
    plant = UGVPlant([P], [model], np.zeros((1, 5)))
    loop = loop_factory(model, gamma)
    errs, energy = [], []
    for k in range(int(t_end / dt)):
        t = k * dt
        v_c = np.array([1.0 + 0.5 * math.sin(0.8 * t), 0.4 * math.cos(0.5 * t)])
        s = plant.state[0]
        tau = loop.torques(v_c, s[3:5], dt)
        e_v = v_c - s[3:5]
        errs.append(e_v)
        energy.append(0.5 * e_v @ P.M @ e_v)
        plant.step(tau[None, :], dt)
    return np.array(errs), np.array(energy)


def robust(model, gamma):
    return RobustTorqueController(P, model, TorqueGains(gamma=gamma))


def test_robust_loop_drives_velocity_error_to_a_small_bound_under_disturbance():
    errs, energy = run(robust)
    # Ultimately bounded (Theorem 6.1): the discrete switch chatters within about γ_i dt / M_ii.
    band = 2 * np.array([1.15, 0.435]) * 0.02 / np.diag(P.M)
    assert np.all(np.max(np.abs(errs[-200:]), axis=0) < band)
    assert energy[-1] < 1e-3 * energy[0]


def test_printed_sign_of_45_is_destabilising():
    # (45) as printed (-γ·sign) puts +γ·sign(e_v) into (46): the error is pushed away from 0.
    good, _ = run(robust)
    bad, _ = run(robust, gamma=(-1.15, -0.435))
    assert np.mean(np.abs(bad[-200:])) > 5 * np.mean(np.abs(good[-200:]))


def test_case1_servo_lags_where_the_robust_loop_does_not():
    servo_errs, _ = run(lambda model, g: VelocityServo(P, (1.5, 1.5)))
    robust_errs, _ = run(robust)
    assert np.mean(np.abs(servo_errs[-200:, 0])) > 10 * np.mean(np.abs(robust_errs[-200:, 0]))


def test_v_m_is_skew_symmetric_and_plant_matches_kinematics():
    x = np.array([0.3, -1.7])
    assert abs(x @ P.V_m(0.9) @ x) < 1e-15
    plant = UGVPlant([P], [FrictionDisturbance(0.0, disturbance=False)], np.array([[1.0, 2.0, 0.4, 1.2, 0.3]]))
    s0 = plant.state[0].copy()
    plant.step(np.zeros((1, 2)), 1e-4, substeps=1)
    q_dot = (plant.state[0][:3] - s0[:3]) / 1e-4
    want = [1.2 * math.cos(0.4) - P.d * 0.3 * math.sin(0.4), 1.2 * math.sin(0.4) + P.d * 0.3 * math.cos(0.4), 0.3]
    np.testing.assert_allclose(q_dot, want, rtol=1e-3)


# ---------------------------------------------------------------- (41), (45), (46) against closed forms
# The Sec. 7.1 robot written out (core/ugv.py: m_c = 13 kg and I_w = 0.0025 kg m² assumed):
# M̄ = diag(m + 2 I_w/R_w², I + 2 L_w² I_w/R_w²), V̄_m(w) = [[0, −m_c d w], [m_c d w, 0]],
# B̄ = (1/R_w) [[1, 1], [L_w, −L_w]], so τ_R = (R_w/2)(f₁ + f₂/L_w), τ_L = (R_w/2)(f₁ − f₂/L_w).
M1, M2 = 15.0 + 2 * 0.0025 / 0.1 ** 2, 0.71 + 2 * 0.32 ** 2 * 0.0025 / 0.1 ** 2
MCD, R_W, L_W = 13.0 * 0.05, 0.1, 0.32


def torques_from_generalised_force(f1, f2):
    return R_W / 2 * (f1 + f2 / L_W), R_W / 2 * (f1 - f2 / L_W)


def law_45_by_hand(v_c, v, vc_dot, delta, k4=(1.5, 1.5), gamma=(1.15, 0.435)):
    """(45) with (41): τ = B̄⁻¹[M̄ K₄ e_v + M̄ v̇_c + V̄_m(w) v_c + F̄(v) + γ sign(e_v)], scalar by scalar."""
    (vc, wc), (vv, ww) = v_c, v
    ev, ew = vc - vv, wc - ww
    sign = lambda x: (x > 0) - (x < 0)  # noqa: E731
    fric1, fric2 = delta * 0.1 * vv, (1 - delta) * 0.12 * ww          # F̄(v) of Sec. 7.1
    f1 = M1 * k4[0] * ev + M1 * vc_dot[0] + (-MCD * ww * wc) + fric1 + gamma[0] * sign(ev)
    f2 = M2 * k4[1] * ew + M2 * vc_dot[1] + (MCD * ww * vc) + fric2 + gamma[1] * sign(ew)
    return torques_from_generalised_force(f1, f2)


def test_45_with_the_feed_forward_41_by_hand():
    delta, dt = 0.4, 0.02
    # the law itself, unsaturated (robots.limits' tau_max = 20 N m would clip the third command's 21.7 N m:
    # saturation has its own tests in test_faults_numeric.py)
    ctrl = RobustTorqueController(P, FrictionDisturbance(delta), TorqueGains(), RobotLimits(tau_max=1e6))
    # first command: v̇_c = 0 (nothing received before)
    np.testing.assert_allclose(ctrl.torques(np.array([1.0, 0.5]), np.array([0.8, 0.6]), dt),
                               law_45_by_hand((1.0, 0.5), (0.8, 0.6), (0.0, 0.0), delta), rtol=1e-13)
    # second: v̇_c = (v_c,k − v_c,k−1)/dt = (5, −10), inside the clip (20, 40)
    np.testing.assert_allclose(ctrl.torques(np.array([1.1, 0.3]), np.array([0.9, 0.1]), dt),
                               law_45_by_hand((1.1, 0.3), (0.9, 0.1), (5.0, -10.0), delta), rtol=1e-13)
    # a jump: (45, −55) is clipped to (20, −40) (vc_dot_max)
    np.testing.assert_allclose(ctrl.torques(np.array([2.0, -0.8]), np.array([1.0, -0.2]), dt),
                               law_45_by_hand((2.0, -0.8), (1.0, -0.2), (20.0, -40.0), delta), rtol=1e-13)
    # a zero or negative dt gives v̇_c = 0 (and restarts the difference from this command)
    np.testing.assert_allclose(ctrl.torques(np.array([2.0, -0.8]), np.array([1.0, -0.2]), 0.0),
                               law_45_by_hand((2.0, -0.8), (1.0, -0.2), (0.0, 0.0), delta), rtol=1e-13)


def test_feed_forward_alone_is_b_inverse_of_the_friction():
    # v_c = v and w = 0 on the first command: e_v = 0, sign(0) = 0, V̄_m = 0, v̇_c = 0, so τ = B̄⁻¹ F̄(v)
    # with F̄(v) = (δ 0.1 v, 0): τ_R = τ_L = R_w δ 0.1 v / 2 = 0.1 · 0.4 · 0.1 · 2.5 / 2 = 5 mN m.
    ctrl = RobustTorqueController(P, FrictionDisturbance(0.4), TorqueGains())
    np.testing.assert_allclose(ctrl.torques(np.array([2.5, 0.0]), np.array([2.5, 0.0]), 0.02), [5e-3, 5e-3],
                               rtol=1e-12)


@pytest.mark.parametrize("switching", ["sign", "sat"])
def test_closed_loop_is_46_on_the_plant(switching):
    # Applying (45) to (12): M̄ (v̇_c − v̇) = −(M̄ K₄ + V̄_m(w)) e_v + τ̄_d − γ·s(e_v)   (46),
    # s = sign, or sat(e_v/φ) with switching "sat"; v̇ from the plant's own (13), v̇_c the one the law used.
    delta, dt, t = 0.7, 0.02, 2.3
    gains = TorqueGains(switching=switching, boundary=(0.05, 0.5))
    ctrl = RobustTorqueController(P, FrictionDisturbance(delta), gains)
    plant = UGVPlant([P], [FrictionDisturbance(delta)], np.array([[0.0, 0.0, 0.3, 0.8, 0.6]]))
    ctrl.torques(np.array([1.0, 0.5]), np.array([0.8, 0.6]), dt)
    v_c, v = np.array([1.1, 0.3]), plant.state[0, 3:5]
    tau = ctrl.torques(v_c, v, dt)
    vc_dot = (v_c - np.array([1.0, 0.5])) / dt
    tau_d = plant.disturbances(np.array([t]))[0, 0]                    # robot 0 at time t
    v_dot = plant.derivatives(plant.state, (P.B @ tau)[None, :], tau_d[None, :])[0, 3:5]
    e_v = v_c - v
    s = np.sign(e_v) if switching == "sign" else np.clip(e_v / np.array([0.05, 0.5]), -1, 1)
    V_m = np.array([[0.0, -MCD * v[1]], [MCD * v[1], 0.0]])
    M = np.diag([M1, M2])
    rhs = -(M @ np.diag([1.5, 1.5]) + V_m) @ e_v + tau_d - np.array([1.15, 0.435]) * s
    np.testing.assert_allclose(M @ (vc_dot - v_dot), rhs, rtol=1e-12, atol=1e-13)


def test_switch_sign_and_saturation():
    e = np.array([0.01, -0.5])
    np.testing.assert_array_equal(switch(e, TorqueGains()), [1.0, -1.0])
    np.testing.assert_allclose(switch(e, TorqueGains(switching="sat", boundary=(0.02, 0.02))), [0.5, -1.0])
    np.testing.assert_array_equal(switch(np.zeros(2), TorqueGains()), [0.0, 0.0])


def test_case1_servo_by_hand():
    # τ = B̄⁻¹ M̄ K_s (v_c − v)
    servo = VelocityServo(P, (1.5, 2.0))
    got = servo.torques(np.array([1.0, 0.5]), np.array([0.8, 0.6]))
    np.testing.assert_allclose(got, torques_from_generalised_force(M1 * 1.5 * 0.2, M2 * 2.0 * -0.1), rtol=1e-13)
    force, e_v = servo.generalized_force(np.array([1.0, 0.5]), np.array([0.8, 0.6]))
    np.testing.assert_allclose(e_v, [0.2, -0.1], rtol=1e-13)
    np.testing.assert_allclose(force, [M1 * 1.5 * 0.2, M2 * 2.0 * -0.1], rtol=1e-13)


def test_velocity_error_energy_49_52_on_the_plant():
    # W = ½ e_vᵀ M̄ e_v, the part of Q̃ (49) the torque loop adds. By (50), (46) and V̄_m skew (51):
    # Ẇ = −e_vᵀ M̄ K₄ e_v + e_vᵀ τ̄_d − Σ γ_i |e_v,i|, and (52) Ẇ ≤ −e_vᵀ M̄ K₄ e_v − Σ |e_v,i| (γ_i − |τ̄_d,i|).
    # Ẇ is computed from the plant's own (13), not from the law.
    rng = np.random.default_rng(5)
    M, K4, gamma = np.diag([M1, M2]), np.diag([1.5, 1.5]), np.array([1.15, 0.435])
    dt = 0.02
    for trial in range(20):
        delta, t = rng.uniform(0.0, 1.0), rng.uniform(0.0, 20.0)
        ctrl = RobustTorqueController(P, FrictionDisturbance(delta), TorqueGains())
        v = rng.uniform([-1.0, -1.0], [1.5, 1.0])
        plant = UGVPlant([P], [FrictionDisturbance(delta)], np.array([[0.0, 0.0, 0.3, *v]]))
        vc_prev = v + rng.uniform(-0.3, 0.3, 2)
        v_c = vc_prev + rng.uniform(-0.05, 0.05, 2)
        ctrl.torques(vc_prev, v, dt)
        tau = ctrl.torques(v_c, v, dt)
        tau_d = plant.disturbances(np.array([t]))[0, 0]
        v_dot = plant.derivatives(plant.state, (P.B @ tau)[None, :], tau_d[None, :])[0, 3:5]
        e_v = v_c - v
        w_dot = e_v @ M @ ((v_c - vc_prev) / dt - v_dot)
        np.testing.assert_allclose(w_dot, -e_v @ M @ K4 @ e_v + e_v @ tau_d - gamma @ np.abs(e_v), rtol=1e-10,
                                   atol=1e-12, err_msg=f"trial {trial}")
        assert np.all(np.abs(tau_d) < gamma)
        assert w_dot <= -e_v @ M @ K4 @ e_v - np.abs(e_v) @ (gamma - np.abs(tau_d)) + 1e-12
        assert w_dot < 0.0
