"""Leader reference (Table 1, blended) and quadrotor leader (6)-(9), (47)-(48)."""
import copy
import math

import numpy as np
import pytest

from uav_ugv_formation.core.errors import ScenarioError
from uav_ugv_formation.core.leader_reference import TABLE1_CONFIG, LeaderReference, smoothstep5
from uav_ugv_formation.core.quadrotor import (
    LeaderState, QuadrotorGains, QuadrotorLeader, QuadrotorParams, VirtualLeader,
    leader_from_config, rotor_speed_mix, wrap_angle)

DT = 0.02


@pytest.fixture(scope="module")
def ref() -> LeaderReference:
    return LeaderReference.from_config(TABLE1_CONFIG)


@pytest.fixture(scope="module")
def table1_run(ref):
    leader = QuadrotorLeader(ref, dt=DT)
    states = [leader.state]
    for k in range(1, int(round(20.0 / DT)) + 1):
        states.append(leader.step(k * DT))
    return states


# --------------------------------------------------------------- reference
def test_smoothstep_ends():
    assert smoothstep5(0.0) == (0.0, 0.0, 0.0)
    assert smoothstep5(1.0) == (1.0, 0.0, 0.0)
    assert smoothstep5(0.5)[0] == pytest.approx(0.5)


def test_table1_pieces_join_exactly(ref):
    """With the corrected constants the printed pieces meet in position and yaw."""
    for k, T in enumerate(ref.joins()[:-1]):
        a, b = ref.piece_sample(k, T), ref.piece_sample(k + 1, T)
        np.testing.assert_allclose(a.position[:2], b.position[:2], atol=1e-9)
        assert a.psi == pytest.approx(b.psi, abs=1e-9)
    np.testing.assert_allclose(ref.piece_sample(1, 4.0).position, [30.0, 20.0, 7.0], atol=1e-9)
    np.testing.assert_allclose(ref.piece_sample(1, 16.0).position, [30.0, 50.0, 7.0], atol=1e-9)
    assert ref.piece_sample(1, 16.0).psi == pytest.approx(math.pi, abs=1e-12)


def _edges(ref):
    b, bs, bh = ref.blend_s, ref.start_blend_s, ref.hold_blend_s
    T = ref.joins()
    edges = [0.0, bs]
    for t in T[:-1]:
        edges += [t - b / 2, t, t + b / 2]
    edges += [T[-1] - bh / 2, T[-1], T[-1] + bh / 2]
    return edges


def test_reference_is_c1_across_every_join_and_at_zero(ref):
    eps = 1e-9
    for t in _edges(ref):
        lo, hi = ref.sample(t - eps), ref.sample(t + eps)
        np.testing.assert_allclose(lo.position, hi.position, atol=1e-6, err_msg=f"t={t}")
        np.testing.assert_allclose(lo.velocity, hi.velocity, atol=1e-6, err_msg=f"t={t}")
        assert lo.psi == pytest.approx(hi.psi, abs=1e-6)
        assert lo.psi_dot == pytest.approx(hi.psi_dot, abs=1e-6)
        # C2 too (smoothstep has zero 1st/2nd derivative at the window ends)
        np.testing.assert_allclose(lo.acceleration, hi.acceleration, atol=1e-4, err_msg=f"t={t}")


def test_reference_velocity_is_derivative_of_position(ref):
    h = 1e-5
    for t in np.linspace(0.01, 22.0, 157):
        fd = (ref.sample(t + h).position - ref.sample(t - h).position) / (2 * h)
        np.testing.assert_allclose(ref.sample(t).velocity, fd, atol=1e-5, err_msg=f"t={t}")
        fda = (ref.sample(t + h).velocity - ref.sample(t - h).velocity) / (2 * h)
        np.testing.assert_allclose(ref.sample(t).acceleration, fda, atol=2e-4, err_msg=f"t={t}")


def test_reference_hover_and_hold(ref):
    for t in (-3.0, 0.0):
        s = ref.sample(t)
        np.testing.assert_array_equal(s.position, [10.0, 20.0, 5.0])
        np.testing.assert_array_equal(s.velocity, [0.0, 0.0, 0.0])
        assert s.psi == 0.0 and s.psi_dot == 0.0
    assert ref.duration == 20.0
    for t in (21.5, 30.0):
        s = ref.sample(t)
        np.testing.assert_allclose(s.position, [10.0, 50.0, 6.0], atol=1e-12)
        np.testing.assert_array_equal(s.velocity, [0.0, 0.0, 0.0])
        assert s.psi == pytest.approx(math.pi)


@pytest.mark.parametrize("t,piece", [(3.0, 0), (3.5 - 1e-9, 0), (3.2, 0), (4.5, 1), (10.0, 1), (15.5 - 1e-9, 1),
                                     (16.5, 2), (18.0, 2), (18.5 - 1e-9, 2)])
def test_reference_equals_pieces_outside_windows(ref, t, piece):
    s, p = ref.sample(t), ref.piece_sample(piece, t)
    np.testing.assert_array_equal(s.position, p.position)
    np.testing.assert_array_equal(s.velocity, p.velocity)
    np.testing.assert_array_equal(s.acceleration, p.acceleration)
    assert (s.psi, s.psi_dot, s.psi_ddot) == (p.psi, p.psi_dot, p.psi_ddot)


def test_reference_exact_table1_values(ref):
    s = ref.sample(10.0)  # quarter circle: (30 + 15, 35), heading pi/2
    np.testing.assert_allclose(s.position, [45.0, 35.0, 7.0], atol=1e-9)
    np.testing.assert_allclose(s.velocity, [0.0, 15 * math.pi / 12, 0.0], atol=1e-6)
    assert s.psi == pytest.approx(math.pi / 2, abs=1e-12)
    np.testing.assert_allclose(ref.sample(3.25).position, [26.25, 20.0, 5.0], atol=1e-12)


def test_default_blend_widths():
    cfg = {"pieces": [{"until": 5.0, "x": "t", "y": 0, "z": 1, "psi": 0}]}
    r = LeaderReference.from_config(cfg)
    assert (r.blend_s, r.start_blend_s, r.hold_blend_s) == (1.0, 1.0, 1.0)
    assert r.sample(2.0).position[0] == 2.0


def _bad(mutator):
    cfg = copy.deepcopy(TABLE1_CONFIG)
    mutator(cfg)
    return cfg


@pytest.mark.parametrize("mutator,key", [
    (lambda c: c.update(speed=3), "leader.reference.speed"),
    (lambda c: c.pop("pieces"), "leader.reference.pieces"),
    (lambda c: c.update(pieces=[]), "leader.reference.pieces"),
    (lambda c: c["pieces"][1].update(w=1), "leader.reference.pieces[1].w"),
    (lambda c: c["pieces"][1].pop("x"), "leader.reference.pieces[1].x"),
    (lambda c: c["pieces"][1].update(x="30 + foo(t)"), "leader.reference.pieces[1].x"),
    (lambda c: c["pieces"][2].update(until=16.0), "leader.reference.pieces[2].until"),
    (lambda c: c["pieces"][2].update(until=12.0), "leader.reference.pieces[2].until"),
    (lambda c: c["pieces"][0].update(until=float("nan")), "leader.reference.pieces[0].until"),
    (lambda c: c["pieces"][0].update(z=float("inf")), "leader.reference.pieces[0].z"),
    (lambda c: c["pieces"][2].update(y="log(t-30)"), "leader.reference.pieces[2].y"),
    (lambda c: c.update(blend_s=0), "leader.reference.blend_s"),
    (lambda c: c.update(blend_s="wide"), "leader.reference.blend_s"),
    (lambda c: c.update(start_blend_s=3.6), "leader.reference.pieces[0].until"),
    (lambda c: c.update(hold_blend_s=-1.0), "leader.reference.hold_blend_s"),
])
def test_bad_reference_config_names_the_key(mutator, key):
    with pytest.raises(ScenarioError) as exc:
        LeaderReference.from_config(_bad(mutator))
    assert exc.value.key == key


# --------------------------------------------------------------- quadrotor
def test_rotor_mix_hover_and_inverse():
    p = QuadrotorParams()
    assert rotor_speed_mix(np.array([p.mass * p.g, 0, 0, 0]), p) == pytest.approx(0.0, abs=1e-9)
    om = np.array([300.0, 310.0, 290.0, 305.0])
    sq = om ** 2
    u = np.array([p.b * sq.sum(), p.b * p.l * (sq[2] - sq[3]), p.b * p.l * (sq[0] - sq[1]),
                  p.sigma * (sq[0] + sq[1] - sq[2] - sq[3])])
    assert rotor_speed_mix(u, p) == pytest.approx(-om[0] + om[1] - om[2] + om[3], abs=1e-6)


def test_quadrotor_starts_in_hover_and_stays(ref):
    leader = QuadrotorLeader(ref, dt=DT)
    s0 = leader.state
    p = leader.params
    np.testing.assert_array_equal(s0.position, [10.0, 20.0, 5.0])
    np.testing.assert_array_equal(s0.inputs, [p.mass * p.g, 0.0, 0.0, 0.0])
    for _ in range(int(5.0 / DT)):
        s = leader.step(0.0)
    np.testing.assert_allclose(s.position, [10.0, 20.0, 5.0], atol=1e-6)
    np.testing.assert_allclose(s.velocity, 0.0, atol=1e-6)
    np.testing.assert_allclose(s.euler, 0.0, atol=1e-6)
    np.testing.assert_allclose(s.acceleration, 0.0, atol=1e-6)
    assert s.t == 0.0


def test_quadrotor_tracks_blended_table1(table1_run):
    eh = max(np.hypot(*(s.position[:2] - s.reference_position[:2])) for s in table1_run)
    eyaw = max(abs(wrap_angle(s.reference_psi - s.psi)) for s in table1_run)
    tilt = max(np.max(np.abs(s.euler[:2])) for s in table1_run)
    ez = max(abs(s.position[2] - s.reference_position[2]) for s in table1_run)
    assert eh < 0.5
    assert eyaw < 0.1
    assert tilt < 0.7
    assert ez < 0.2
    assert table1_run[-1].t == pytest.approx(20.0)


def test_leader_state_helpers(table1_run):
    s = table1_run[500]
    assert isinstance(s, LeaderState)
    assert (s.x, s.y, s.psi) == (s.position[0], s.position[1], s.euler[2])
    np.testing.assert_array_equal(s.xy_velocity, s.velocity[:2])
    np.testing.assert_array_equal(s.xy_acceleration, s.acceleration[:2])
    assert (s.psi_dot, s.psi_ddot) == (s.euler_rate[2], s.euler_acc[2])
    assert s.speed == pytest.approx(15 * math.pi / 12, abs=0.05)  # on the circle


def _fd_error(states, dt, windows):
    V = np.array([s.velocity for s in states])
    A = np.array([s.acceleration for s in states])
    Wr = np.array([s.euler_rate[2] for s in states])
    Wa = np.array([s.euler_acc[2] for s in states])
    t = np.arange(1, len(states) - 1) * dt
    keep = np.ones_like(t, dtype=bool)
    for a, b in windows:
        keep &= ~((t >= a) & (t <= b))
    ev = np.abs((V[2:] - V[:-2]) / (2 * dt) - A[1:-1]).max(axis=1)[keep].max()
    ew = np.abs((Wr[2:] - Wr[:-2]) / (2 * dt) - Wa[1:-1])[keep].max()
    return ev, ew


def test_acceleration_is_derivative_of_velocity(ref, table1_run):
    """LeaderState.acceleration and psi_ddot match finite differences of the rates.

    The inputs are held for dt (ZOH), so the reported acceleration is the
    left limit and the central difference agrees to O(dt): checked at dt and
    dt/4 away from the altitude-step joins (where the thrust changes fastest).
    (Roll/pitch accelerations are not checked: the inner-loop torques jump
    at every control update, e.g. when phi_r hits the tilt clip.)
    """
    joins = [(3.4, 4.6), (15.4, 16.6)]
    ev, ew = _fd_error(table1_run, DT, joins)
    assert ev < 0.15    # m/s^2, accelerations up to ~6.7 m/s^2
    small = QuadrotorLeader(ref, dt=DT / 4)
    states = [small.state] + [small.step(k * DT / 4) for k in range(1, int(20 / (DT / 4)) + 1)]
    ev4, ew4 = _fd_error(states, DT / 4, joins)
    assert ev4 < 0.35 * ev and ev4 < 0.04
    assert ew < 0.05 and ew4 < 0.35 * ew


def test_formation_feedback_is_off_by_default_and_shifts_when_enabled(ref):
    plain = QuadrotorLeader(ref, dt=DT)
    fed = QuadrotorLeader(ref, dt=DT)
    for _ in range(50):
        a = plain.step(0.0)
        b = fed.step(0.0, formation_feedback=(5.0, -5.0))
    np.testing.assert_array_equal(a.position, b.position)
    on = QuadrotorLeader(ref, dt=DT, feedback_gain=0.1, max_correction=0.3)
    for _ in range(250):
        c = on.step(0.0, formation_feedback=(1.0, -1.0))
    # e_x = x_r - x - k xi_x -> settles at x = x_r - 0.1, y = y_r + 0.1
    np.testing.assert_allclose(c.position[:2], [10.0 - 0.1, 20.0 + 0.1], atol=0.02)


def test_virtual_leader_is_the_reference(ref):
    v = VirtualLeader(ref, DT)
    s = v.step(10.0)
    r = ref.sample(10.0)
    np.testing.assert_array_equal(s.position, r.position)
    np.testing.assert_array_equal(s.acceleration, r.acceleration)
    assert (s.psi, s.psi_dot, s.psi_ddot) == (r.psi, r.psi_dot, r.psi_ddot)
    np.testing.assert_array_equal(s.inputs, np.zeros(4))
    assert s.t == 10.0


def test_leader_from_config():
    q = leader_from_config({"model": "quadrotor", "reference": TABLE1_CONFIG,
                            "params": {"mass": 1.2}, "gains": {"x": {"kp": 5.0}, "max_tilt": 0.5},
                            "remark_6_2": {"enabled": True, "gain": 0.2}}, DT)
    assert isinstance(q, QuadrotorLeader)
    assert q.params.mass == 1.2 and q.params.Ix == QuadrotorParams().Ix
    assert q.gains.x.kp == 5.0 and q.gains.x.td == QuadrotorGains().x.td and q.gains.max_tilt == 0.5
    assert q.feedback_gain == 0.2
    off = leader_from_config({"reference": TABLE1_CONFIG, "remark_6_2": {"enabled": False, "gain": 0.2}}, DT)
    assert isinstance(off, QuadrotorLeader) and off.feedback_gain == 0.0
    v = leader_from_config({"model": "virtual", "reference": TABLE1_CONFIG}, DT)
    assert isinstance(v, VirtualLeader)


@pytest.mark.parametrize("cfg,key", [
    ({"model": "blimp", "reference": TABLE1_CONFIG}, "leader.model"),
    ({"model": "quadrotor"}, "leader.reference"),
    ({"reference": TABLE1_CONFIG, "colour": "red"}, "leader.colour"),
    ({"reference": TABLE1_CONFIG, "params": {"mass": -1}}, "leader.params.mass"),
    ({"reference": TABLE1_CONFIG, "params": {"masss": 1}}, "leader.params.masss"),
    ({"reference": TABLE1_CONFIG, "gains": {"x": {"kd": 1}}}, "leader.gains.x.kd"),
    ({"reference": TABLE1_CONFIG, "gains": {"yaw": {"kp": 1}}}, "leader.gains.yaw"),
    ({"reference": TABLE1_CONFIG, "gains": {"z": {"ti": 0}}}, "leader.gains.z.ti"),
    ({"reference": TABLE1_CONFIG, "gains": {"max_tilt": 2.0}}, "leader.gains.max_tilt"),
    ({"reference": TABLE1_CONFIG, "remark_6_2": {"enabled": "yes"}}, "leader.remark_6_2.enabled"),
    ({"reference": TABLE1_CONFIG, "remark_6_2": {"gain": float("nan")}}, "leader.remark_6_2.gain"),
    ({"reference": TABLE1_CONFIG, "remark_6_2": {"k": 1}}, "leader.remark_6_2.k"),
    ({"model": "virtual", "reference": TABLE1_CONFIG, "gains": {}}, "leader.gains"),
    ({"reference": {"pieces": [{"until": 4, "x": 0, "y": 0, "z": 0}]}}, "leader.reference.pieces[0].psi"),
])
def test_bad_leader_config_names_the_key(cfg, key):
    with pytest.raises(ScenarioError) as exc:
        leader_from_config(cfg, DT)
    assert exc.value.key == key


def test_start_window_peaks_as_documented(ref):
    """Start from hover (leader_reference docstring): speed peaks at 16/9 v at t = 2 b_s/3, acceleration at 4.62 v/b_s."""
    b_s, v = ref.start_blend_s, 5.0
    ts = np.linspace(0.0, b_s, 6001)
    speed = np.array([np.linalg.norm(ref.sample(t).velocity[:2]) for t in ts])
    acc = np.array([np.linalg.norm(ref.sample(t).acceleration[:2]) for t in ts])
    assert speed.max() == pytest.approx(16.0 / 9.0 * v, rel=1e-6)
    assert ts[speed.argmax()] == pytest.approx(2.0 * b_s / 3.0, abs=1e-3)
    assert acc.max() == pytest.approx(4.62 * v / b_s, rel=2e-3)


# ---------------------------------------------------------------- realtime leader's Task-2 time (core.task_clock)
def test_task_clock_follows_a_fresh_shape_carried_to_the_tick():
    from uav_ugv_formation.core.task_clock import track_task_time
    dt = 0.02
    assert track_task_time(None, 3.0, 0.1, dt) == pytest.approx(3.12)        # first Task-2 tick: the target
    assert track_task_time(None, 3.0, 2.6, dt) == pytest.approx(3.02)        # ... a stale one not carried
    assert track_task_time(3.10, 3.09, 0.01, dt) == pytest.approx(3.12)      # on time: τ_s + age + dt


def test_task_clock_runs_on_its_own_while_shapes_are_stale_and_never_jumps():
    from uav_ugv_formation.core.task_clock import track_task_time
    dt = 0.02
    # the leader comes back from a pause: its latest shape is 2.6 s old and held at 3.54 (mission clock held);
    # for 2.5 s (125 ticks) no fresh shape comes, then fresh shapes say the mission is at 6.1 s
    tau, taus = 3.06, []
    for _ in range(125):
        tau = track_task_time(tau, 3.54, 2.6, dt)
        taus.append(tau)
    assert taus[-1] == pytest.approx(3.06 + 125 * dt)                        # its own clock: dt per tick
    for k in range(200):
        tau = track_task_time(tau, 6.1 + k * dt, 0.0, dt)
        taus.append(tau)
    rises = np.diff(taus)
    assert rises.min() >= 0.0 and rises.max() == pytest.approx(1.5 * dt)      # monotone, at most 1.5 dt
    assert taus[-1] == pytest.approx(6.1 + 199 * dt + dt)                     # caught up with the mission
    # a held mission clock (fresh shapes, constant time) holds a leader that is ahead
    assert track_task_time(5.0, 4.0, 0.0, dt) == 5.0


def test_task_clock_is_the_lockstep_rule_when_on_time():
    """On time (age 0), τ_k+1 = τ_s + dt: sim.next_task_time's rule."""
    from uav_ugv_formation.core.task_clock import track_task_time
    dt, tau = 0.02, None
    for k in range(50):
        tau = track_task_time(tau, k * dt, 0.0, dt)
        assert tau == pytest.approx((k + 1) * dt, abs=1e-12)
