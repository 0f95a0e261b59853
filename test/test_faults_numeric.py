"""Numeric safety, limits, leader loss and return, stale commands: the core's rules, then the graph under faults.

Core rows (no ROS): saturation and the re-entry ramp against their closed
forms, the plant's command gate rule by rule, a leader outage emulated in the
batch loop with the graph's lockstep semantics, the divergence bound.

Graph rows (real processes over Fast DDS, a probe node recording every topic,
faults injected through real publishers and signals): 2 s of NaN odometry on
ugv1 (lockstep and realtime), the leader paused 3 s with SIGSTOP/SIGCONT
(both modes), a rogue torque publisher spinning the plant until it diverges
(exit 6), stale / future / non-finite / conflicting commands at the plant.
No timing is asserted; waits are on conditions with generous timeouts.
"""
from __future__ import annotations

import copy
import functools
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from uav_ugv_formation.core.status import ExitStatus

from graph_util import REPO, executable, graph_env, require_graph, require_sched_fifo, stop, wait_for
from uav_ugv_formation.core.command_gate import (CONFLICT, FUTURE, LATE_DUPLICATE, NONFINITE, OUT_OF_ORDER, STALE,
                                                 CommandGate, latency_summary)
from uav_ugv_formation.core.formation import PHASE_DONE, PHASE_TVF, ShapeBroadcasterCore
from uav_ugv_formation.core.limits import (RobotLimits, acceleration_capability, ramp, reentry_time,
                                           saturate_command, saturate_torques)
from uav_ugv_formation.core.scenario import load_scenario
from uav_ugv_formation.core.sim import leader_planar, next_task_time, sim_parts, simulate

CONFIG = REPO / "config"
BASE = yaml.safe_load((CONFIG / "sim_case2.yaml").read_text())


# ============================================================================ core: limits
def test_saturation_closed_forms():
    lim = RobotLimits(v_max=2.0, w_max=3.0, tau_max=10.0)
    assert saturate_command(1.0, -2.0, lim) == (1.0, -2.0, False)
    assert saturate_command(-5.0, 7.0, lim) == (-2.0, 3.0, True)          # each channel clipped, sign kept
    tau, sat = saturate_torques(np.array([20.0, -5.0]), lim)
    assert sat and tau == pytest.approx([10.0, -2.5])                     # scaled together: ratio kept
    tau, sat = saturate_torques(np.array([3.0, -4.0]), lim)
    assert not sat and tau.tolist() == [3.0, -4.0]
    # never one ulp above the limit (the scaled peak rounds above tau_max in 1.6 % of random cases), ratio kept
    rng = np.random.default_rng(3)
    for raw in rng.normal(0.0, 50.0, (20000, 2)):
        tau, sat = saturate_torques(raw, RobotLimits(tau_max=20.0))
        assert np.max(np.abs(tau)) <= 20.0
        if sat:
            assert tau[0] * raw[1] == pytest.approx(tau[1] * raw[0], rel=1e-12, abs=1e-12)


def test_reentry_time_is_derived_from_the_wheels():
    sc = load_scenario(BASE)
    a_max, alpha_max = acceleration_capability(sc.ugv, sc.limits)
    # M = diag(m + 2 I_w/R_w^2, I + 2 L_w^2 I_w/R_w^2) = diag(15.5, 0.7612)
    assert a_max == pytest.approx(2 * 20.0 / (0.1 * 15.5))
    assert alpha_max == pytest.approx(2 * 0.32 * 20.0 / (0.1 * (0.71 + 2 * 0.32 ** 2 * 0.0025 / 0.01)))
    t_re = reentry_time(sc.ugv, sc.limits)
    assert t_re == pytest.approx(15 / 8 * 20.0 / a_max) and 1.4 < t_re < 1.5
    # the ramp is the quintic smoothstep: peak rate 15/8 at u = 1/2, zero rate at both ends
    u = np.linspace(0, 1, 2001)
    s = np.array([ramp(x) for x in u])
    rate = np.gradient(s, u)
    assert s[0] == 0.0 and s[-1] == 1.0 and rate.max() == pytest.approx(15 / 8, rel=1e-4)
    assert abs(rate[0]) < 1e-3 and abs(rate[-1]) < 1e-3


def test_limits_do_not_bind_on_sec71():
    """Table 2 is unchanged by the defaults: no command and no torque saturates on the happy path."""
    for case in (1, 2):
        res = simulate(load_scenario(CONFIG / "sim_case2.yaml", case=case))
        lim = res.scenario.limits
        for n in res.scenario.robot_names:
            assert np.abs(res.column(n, "v_c")).max() < lim.v_max
            assert np.abs(res.column(n, "w_c")).max() < lim.w_max
            assert np.abs(np.r_[res.column(n, "tau_r"), res.column(n, "tau_l")]).max() < lim.tau_max
        assert res.summary()["diverged"] is None


# ============================================================================ core: command gate
def test_command_gate_lockstep_rules():
    dt = 20_000_000
    g = CommandGate(2, dt, lockstep=True)
    now = 10 * dt
    assert g.offer(0, now, np.array([1.0, 2.0]), now) is None
    assert g.offer(0, now, np.array([1.0, 2.0]), now) is None                  # the same again: fine
    assert g.offer(0, now, np.array([1.0, 3.0]), now) == CONFLICT              # a second publisher
    assert g.offer(1, now - dt, np.array([5.0, 5.0]), now) == LATE_DUPLICATE
    # the last step's command again, before this step's: still a late duplicate (it was once counted as this
    # step's command, so the plant stepped with the previous torques: graph != batch)
    g2 = CommandGate(1, dt, lockstep=True)
    assert g2.offer(0, now - dt, np.array([1.0, 1.0]), now - dt) is None
    assert g2.offer(0, now - dt, np.array([1.0, 1.0]), now) == LATE_DUPLICATE
    assert g.offer(1, now - 2 * dt, np.array([5.0, 5.0]), now) == STALE
    assert g.offer(1, now + dt, np.array([5.0, 5.0]), now) == FUTURE
    assert g.offer(1, now, np.array([math.nan, 0.0]), now) == NONFINITE
    assert g.applied(now).tolist() == [[1.0, 2.0], [0.0, 0.0]]                 # ugv2 never commanded: zero
    # no renewal for more than max_age: zero
    assert g.applied(now + g.max_age_ns).tolist() == [[1.0, 2.0], [0.0, 0.0]]
    assert g.applied(now + g.max_age_ns + 1).tolist() == [[0.0, 0.0], [0.0, 0.0]]


def test_latency_summary_percentiles_of_counted_ticks():
    """50 ticks at 0 steps, 45 at 1, 5 at 5 (dt 0.02 s): p50 0 s, p95 0.02 s (the 95th tick), max 0.1 s."""
    s = latency_summary({0: 50, 1: 45, 5: 5}, 0.02)
    assert s == {"p50_s": 0.0, "p95_s": pytest.approx(0.02), "max_s": pytest.approx(0.1), "ticks": 100}
    s = latency_summary({3: 1}, 0.02)
    assert s["p50_s"] == s["p95_s"] == s["max_s"] == pytest.approx(0.06) and s["ticks"] == 1
    assert latency_summary({}, 0.02) == {"p50_s": 0.0, "p95_s": 0.0, "max_s": 0.0, "ticks": 0}


def test_command_gate_realtime_rules():
    g = CommandGate(1, 20_000_000, lockstep=False)
    now = 3600 * 10 ** 9
    assert g.offer(0, now - 3600 * 10 ** 9, np.array([1.0, 1.0]), now) == STALE       # 1 h old
    assert g.offer(0, 0, np.array([1.0, 1.0]), now) == STALE                          # stamp 0
    assert g.offer(0, now + 365 * 86400 * 10 ** 9, np.array([1.0, 1.0]), now) == FUTURE   # 1 year ahead
    assert g.offer(0, now + 200_000_000, np.array([1.0, 1.0]), now) == FUTURE           # 0.2 s > 0.1 s
    assert g.offer(0, now + 50_000_000, np.array([1.0, 1.0]), now) is None               # 0.05 s: clocks differ
    assert g.offer(0, now - 400_000_000, np.array([2.0, 1.0]), now) == OUT_OF_ORDER      # older than the one in use
    assert g.offer(0, now - 600_000_000, np.array([2.0, 1.0]), now) == STALE
    assert g.applied(now).tolist() == [[1.0, 1.0]]
    assert sum(g.refused.values()) == 6


# ============================================================================ core: leader outage, batch emulation
def outage(config_or_raw, task_time: float, steps: int, hold_s: float = 0.5, case=None):
    """The batch loop with the leader lost for ``steps`` steps from Task-2 time ``task_time``, with the
    graph's lockstep semantics: the nodes use the last leader state (the controllers extrapolated to the
    step); once it is older than ``hold_s`` the
    broadcaster holds the mission clock and the controllers hold zero; the leader does not step while lost
    and goes on from the state it had. Returns the scenario, per-robot rows and the return time."""
    sc = load_scenario(config_or_raw, case=case)
    p = sim_parts(sc)
    dt = sc.dt
    lost_from, lost_steps, last, last_k = None, 0, p.leader.state, 0
    rows: dict[int, list] = {j: [] for j in range(sc.n_robots)}
    for k in range(p.max_steps + steps + 10):
        lost = lost_from is not None and lost_steps < steps
        if not lost:
            last, last_k = p.leader.state, k
        fresh = (k - last_k) * dt <= hold_s + 1e-12
        lp = leader_planar(last)
        shape = p.broadcaster.step(k * dt, [s[:2] for s in p.plant.state], lp.p, lp.psi, leader_fresh=fresh)
        lp = lp.extrapolated((k - last_k) * dt)           # the controllers carry a silent leader on
        if shape.phase == PHASE_DONE:
            break
        if lost_from is None and shape.phase == PHASE_TVF and shape.task_time >= task_time:
            lost_from = k
        taus = np.zeros((sc.n_robots, 2))
        for j, c in enumerate(p.controllers):
            s = p.plant.state[j]
            out = c.step(s[:3], lp if fresh else None, shape)
            taus[j] = p.loops[j].torques(np.array([out.v_c, out.w_c]), s[3:5], dt)
            rows[j].append((k * dt, shape.phase, out.e[0], out.e[1], out.v_c, out.w_c, out.leader_stale,
                            out.reentry_scale, *taus[j]))
            c.advance(dt)
        p.plant.step(taus, dt)
        if lost:
            lost_steps += 1
        else:
            p.leader.step(next_task_time(shape, dt))
    return sc, {j: np.array(r) for j, r in rows.items()}, (lost_from + steps) * dt, p.broadcaster


@pytest.mark.parametrize("steps", [150, 500])       # 3 s, and 10 s (what a 3 s pause costs a fast lockstep graph)
def test_leader_outage_batch_emulation_recovers(steps):
    sc, rows, t_ret, bc = outage(BASE, 5.0, steps)
    assert bc.held_s == pytest.approx(steps * sc.dt - 0.5, abs=1.5 * sc.dt)     # held once 0.5 s stale
    lim = sc.limits
    for j, r in rows.items():
        t, e, v, w, stale, scale = r[:, 0], np.hypot(r[:, 2], r[:, 3]), r[:, 4], r[:, 5], r[:, 6] > 0, r[:, 7]
        assert np.all(np.abs(v) <= lim.v_max) and np.all(np.abs(w) <= lim.w_max)
        assert np.all(np.abs(r[:, 8:10]) <= lim.tau_max + 1e-12)
        assert stale.any() and np.all(v[stale] == 0.0) and np.all(w[stale] == 0.0)
        back = np.flatnonzero(~stale & (t >= t_ret - sc.dt))[0]
        assert scale[back] == 0.0 and v[back] == 0.0 and w[back] == 0.0    # re-entry starts from the held zero
        ramping = scale[back:back + int(reentry_time(sc.ugv, lim) / sc.dt) + 2]
        assert np.all(np.diff(ramping) >= 0.0) and ramping[-1] == 1.0
        # errors back under 0.1 m within 5 s of the return, and stay there for the next 3 s
        window = (t >= t_ret + 5.0) & (t <= t_ret + 8.0)
        assert window.sum() > 100 and e[window].max() < 0.1, (j, e[window].max())


def test_broadcaster_holds_the_mission_clock_while_the_leader_is_lost():
    sc = load_scenario(BASE)
    bc = ShapeBroadcasterCore(sc, np.array([10.0, 20.0]), 0.0)
    far = [np.array([100.0, 100.0])] * 3
    dt = sc.dt
    k = 0
    while bc.phase != PHASE_TVF:                       # the time limit forces the switch at 30 s
        bc.step(k * dt, far, np.array([10.0, 20.0]), 0.0)
        k += 1
    times = []
    for i in range(100):
        fresh = not 20 <= i < 60
        times.append(bc.step(k * dt, far, np.array([10.0, 20.0]), 0.0, leader_fresh=fresh).task_time)
        k += 1
    times = np.array(times)
    assert np.allclose(np.diff(times[:20]), dt) and np.all(np.diff(times[20:60]) == 0.0)
    assert np.allclose(np.diff(times[60:]), dt)
    assert bc.held_s == pytest.approx(40 * dt)


# ============================================================================ core: divergence bound
def _cli(tmp_path, cfg, *args):
    path = tmp_path / "sc.yaml"
    path.write_text(yaml.safe_dump(cfg))
    env = dict(os.environ, PYTHONPATH=str(REPO / "src" / "uav_ugv_formation") + os.pathsep
               + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "uav_ugv_formation.cli.simulate", str(path), "--quiet",
                           "--json", str(tmp_path / "s.json"), *args], capture_output=True, text=True, env=env,
                          timeout=600)


def test_errors_beyond_the_bound_fail_as_diverged(tmp_path):
    cfg = copy.deepcopy(BASE)
    cfg["tvf"]["max_error_m"] = 0.1            # Case 2's largest error is 0.225 m (ugv3)
    p = _cli(tmp_path, cfg)
    assert p.returncode == 6, p.stderr
    assert "overshoot" not in p.stdout and "diverged: no Table 2" in p.stdout
    lines = p.stderr.strip().splitlines()
    assert lines == ["uav-ugv-sim: diverged: ugv2: Task-2 error 0.144 m exceeds tvf.max_error_m = 0.1 m",
                     "uav-ugv-sim: diverged: ugv3: Task-2 error 0.225 m exceeds tvf.max_error_m = 0.1 m"], lines
    s = json.loads((tmp_path / "s.json").read_text())
    assert len(s["diverged"]) == 2 and s["max_error_m"] == 0.1


def test_case1_passes_the_default_bound(tmp_path):
    p = _cli(tmp_path, BASE, "--case", "1")
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["diverged"] is None and 3.29 < s["tvf"]["ugv3"]["overshoot_ex"] < s["max_error_m"]


# ============================================================================ graph rows
def _scenario(tmp_path, duration=16.0, **robots) -> Path:
    cfg = copy.deepcopy(BASE)
    cfg["deployment"]["tolerance_m"] = 0.5           # Task 2 from 7.4 s
    cfg["tvf"]["duration_s"] = duration
    cfg["robots"].update(robots)
    path = tmp_path / "sc.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def _ns(m) -> int:
    return m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec


class NanOdometry:
    """Publishes NaN odometry on /ugv1/odom for ``duration_s`` of simulated time, on every /clock, once the
    Task-2 time of /formation/shape reaches ``from_task_s``; stamped with that /clock.

    With ``count``, it stops after ``count`` messages instead: the lockstep graph does not wait for this (test)
    process, so a test process stalled for a second under load would miss a simulated-time window whole
    (40 of 100 sent once, in CI), but it answers ``count`` of the clocks that follow."""

    def __init__(self, node, from_task_s: float = 3.0, duration_s: float = 2.0, count: int | None = None) -> None:
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from uav_ugv_msgs.msg import FormationShape
        from uav_ugv_formation.ros.qos import CLOCK_QOS, CONTROL_QOS, RECORDED_QOS
        # the graph's own writer depth: a starved test process that publishes a burst must not overwrite
        # samples the controller has not acknowledged yet (CONTROL_QOS keeps 10: one of 97 was lost so once)
        self.pub = node.create_publisher(Odometry, "/ugv1/odom", RECORDED_QOS)
        self.Odometry = Odometry
        self.start_ns = None
        self.duration_ns = int(duration_s * 1e9)
        self.from_task = from_task_s
        self.count = count
        self.sent: list[int] = []
        node.create_subscription(FormationShape, "/formation/shape", self.on_shape, CONTROL_QOS)
        node.create_subscription(Clock, "/clock", self.on_clock, CLOCK_QOS)
        self.armed = False

    def on_shape(self, m) -> None:
        if m.phase == PHASE_TVF and m.task_time >= self.from_task:
            self.armed = True

    def on_clock(self, m) -> None:
        now = m.clock.sec * 10 ** 9 + m.clock.nanosec
        if not self.armed:
            return
        if self.count is not None and len(self.sent) >= self.count:
            return
        if self.count is None and self.start_ns is not None and now - self.start_ns > self.duration_ns:
            return
        self.start_ns = now if self.start_ns is None else self.start_ns
        o = self.Odometry()
        o.header.stamp = m.clock
        o.header.frame_id = "ugv1/odom"
        o.child_frame_id = INJECTED
        o.pose.pose.position.x = o.pose.pose.position.y = math.nan
        o.pose.pose.orientation.w = 1.0
        o.twist.twist.linear.x = o.twist.twist.angular.z = math.nan
        self.pub.publish(o)
        self.sent.append(now)


from fault_util import INJECTED, Probe, graph, nonfinite_messages, pause, pid_of, resume   # noqa: E402


def _run_with_probe(tmp_path, config, mode, inject=None, during=None, timeout=900, extra=()):
    """The graph of ``config`` in ``mode`` with a probe (and an injector); ``during(proc, lines, probe)`` runs
    while it goes. Returns (exit status, output, probe, injector)."""
    require_graph()
    env = graph_env()
    robots = load_scenario(config).robot_names
    box = {}
    probe = Probe(env, list(robots), extra=(lambda node: box.setdefault("inj", inject(node))) if inject else None)
    try:
        # the injector is a second publisher on a graph topic: named to the supervisor, so it is no fault
        allow = ("--allow-publisher", "/fault_probe") if inject else ()
        with graph(config, tmp_path / "run", env, "--mode", mode, *allow, *extra) as (proc, lines):
            if during is not None:
                during(proc, lines, probe)
            proc.wait(timeout)
            rc = proc.returncode
        wait_for(lambda: False, 1.0)                         # let the last messages reach the probe
    finally:
        probe.close()
    return rc, "".join(lines), probe, box.get("inj")


def _log(tmp_path, name) -> str:
    return (tmp_path / "run" / "logs" / f"{name}.log").read_text()


def _latency(tmp_path) -> dict:
    return json.loads((tmp_path / "run" / "stats" / "ugv_plant.json").read_text()).get("actuation_latency_s")


def _summary(tmp_path) -> dict:
    return json.loads((tmp_path / "run" / "summary.json").read_text())


def test_nan_odometry_lockstep_is_filtered_and_the_run_equals_the_batch(tmp_path):
    config = _scenario(tmp_path, duration=8.0)
    rc, out, probe, inj = _run_with_probe(tmp_path, config, "lockstep", inject=functools.partial(NanOdometry, count=100))
    assert rc == 0, out[-3000:]
    # 100 NaN messages (2 s of steps at dt = 0.02 s), one per /clock the injector receives from Task-2 time 3 s on;
    # the run goes 5 s (250 steps) past that, so all 100 are sent unless this process starves for most of them
    assert len(inj.sent) == 100, inj.sent
    assert nonfinite_messages(probe) == []
    # every NaN odometry was refused; the plant's own (usable) odometry of each step was used: batch numbers
    batch = simulate(load_scenario(config)).summary()
    g = _summary(tmp_path)
    for n in batch["robots"]:
        for cell in ("overshoot_ex", "overshoot_ey", "mean_abs_ex", "mean_abs_ey"):
            assert g["tvf"][n][cell] == pytest.approx(batch["tvf"][n][cell], abs=1e-6), (n, cell)
        assert g["tvf"][n]["held_samples"] == 0
    log = _log(tmp_path, "ugv1_formation_controller")
    assert "/ugv1/odom: step" in log and "unusable message (twist.twist.linear.x is not finite" in log \
        or "pose.pose.position.x is not finite" in log, log[-2000:]
    stats = json.loads((tmp_path / "run" / "stats" / "ugv1__formation_controller.json").read_text())
    # every NaN the controller received was refused; a burst from this (busy) test process can overflow the
    # controller's 10-deep reader history before it reads them (98 of 99 once): the graph's own odometry comes one
    # per step, a burst never
    assert len(inj.sent) - 5 <= stats["rejected_inputs"]["odom: unusable"] <= len(inj.sent), (stats, len(inj.sent))
    # the visualizer (nobody waits for it: keep-last inputs, it may miss some under load) drops the NaN
    # odometry on input: none reached its /tf publisher to be refused there
    viz = json.loads((tmp_path / "run" / "stats" / "formation_visualizer.json").read_text())
    assert 0 < viz["rejected_inputs"]["ugv1/odom: unusable"] <= len(inj.sent), viz
    assert "refused_nonfinite" not in viz, viz


def test_nan_odometry_realtime_commands_zero_through_the_fault(tmp_path):
    config = _scenario(tmp_path, duration=12.0)
    rc, out, probe, inj = _run_with_probe(tmp_path, config, "realtime", inject=NanOdometry)
    # the injector answers the /clock it receives: under load it misses some, so the fault is judged by its
    # span (2 s of stamps) and its gaps (below invalid_hold_s = 0.5 s: the controller distrusts ugv1's odometry
    # throughout), not by a count
    t0, t1 = inj.sent[0], inj.sent[-1]
    assert len(inj.sent) >= 10 and t1 - t0 >= 1_000_000_000 and max(np.diff(inj.sent)) < 500_000_000, inj.sent
    assert nonfinite_messages(probe) == []                 # no NaN anywhere but in the injected odometry
    # The fault begins where the controller got its first NaN (a usable odometry stamped after t0 can reach it
    # first: two publishers). From there, in publication order, every step stamped up to t1 holds zero.
    track_all, cmds_all = probe.on("/ugv1/tracking"), probe.on("/ugv1/cmd_vel")
    assert len(track_all) == len(cmds_all)                 # published together, one pair per step
    i0 = next(i for i, m in enumerate(track_all) if m.odom_invalid)
    steps = int(0.9 * (t1 - _ns(track_all[i0])) / 20_000_000)    # 90 % of the 20 ms steps of the fault window
    pairs = [(m, c) for m, c in zip(track_all[i0:], cmds_all[i0:]) if _ns(m) <= t1]
    assert len(pairs) >= steps and all(_ns(m) == _ns(c) for m, c in pairs)
    assert all(m.odom_invalid and m.v_c == 0.0 and m.w_c == 0.0 for m, _ in pairs)
    assert all(c.twist.linear.x == 0.0 and c.twist.angular.z == 0.0 for _, c in pairs)
    assert _ns(track_all[i0]) - t0 <= 100_000_000          # within 5 steps of the first NaN's stamp
    torques = [m for m in probe.on("/ugv1/wheel_torques") if _ns(track_all[i0]) < _ns(m) <= t1]
    assert len(torques) >= steps - 5
    # the torque loop: zero torque while its own odometry is unusable; a usable one that reached it first
    # meets a zero command and brakes (within the limits)
    zero = sum(m.tau_right == 0.0 and m.tau_left == 0.0 for m in torques)
    assert zero >= len(torques) // 2, (zero, len(torques))
    lim = load_scenario(config).limits
    assert all(abs(m.tau_right) <= lim.tau_max and abs(m.tau_left) <= lim.tau_max for m in torques)
    assert any(not m.odom_invalid for m in probe.on("/ugv1/tracking") if _ns(m) > t1 + 10 ** 9)   # control is back
    for node in ("ugv1_formation_controller", "ugv1_torque_controller"):
        log = _log(tmp_path, node)
        assert "/ugv1/odom: unusable message" in log and "since the last report" in log, (node, log[-2000:])
    # the outcome: the run completes; ugv1's held steps are left out of its Table 2 row and counted. Realtime
    # latency beyond what the controllers' prediction covers (bench/latency.py) can still make a Case-2 robot
    # diverge; the run must then say so (exit 6 naming the robot)
    if rc == ExitStatus.DIVERGED:
        assert "Task-2 error" in out and "exceeds tvf.max_error_m" in out and _summary(tmp_path)["diverged"], out
        print(f"\nNaN odometry, realtime: the run diverged (latency: {_latency(tmp_path)}), told as exit 6")
        return
    assert rc == 0, out[-3000:]
    row = _summary(tmp_path)["tvf"]["ugv1"]
    assert row["held_samples"] >= steps
    print(f"\nNaN odometry, realtime: {len(inj.sent)} NaN messages; ugv1 held {row['held_samples']} steps; "
          f"{zero}/{len(torques)} torques zero in the window; "
          f"ugv1 row {row['overshoot_ex']:.3f} {row['overshoot_ey']:.3f} {row['mean_abs_ex']:.3f} "
          f"{row['mean_abs_ey']:.3f}; summary diverged: {_summary(tmp_path)['diverged']}")


def _pause_leader(seconds: float, from_task_s: float = 3.0):
    def during(proc, lines, probe):
        pid = pid_of(lines, "quadrotor_leader")
        # Task 2 at from_task_s, or the run's end (it cannot come then: the output says why)
        came = lambda: any(m.phase == PHASE_TVF and m.task_time >= from_task_s      # noqa: E731
                           for m in probe.on("/formation/shape")[-5:])
        wait_for(lambda: came() or proc.poll() is not None, 600)
        if not came():
            shapes = probe.on("/formation/shape")
            last = (shapes[-1].phase, round(shapes[-1].task_time, 2)) if shapes else None
            raise AssertionError(f"Task 2 at {from_task_s} s never came: the run's exit status {proc.poll()}, the "
                                 f"probe got {probe.count()} messages, {len(shapes)} shapes (last phase, task "
                                 f"time: {last}); the run's output:\n" + "".join(lines)[-4000:])
        pause(pid)
        try:
            time.sleep(seconds)         # the length of the fault itself, not a wait for a condition
        finally:
            resume(pid)
    return during


@pytest.mark.parametrize("mode", ["lockstep", "realtime", "realtime-fifo"])
def test_leader_paused_3s_robots_hold_then_reengage(tmp_path, mode):
    """realtime-fifo: realtime with the control loop under SCHED_FIFO (``--control-rt-priority 10``, the
    setting docs/graph.md recommends on a loaded host): it must not diverge."""
    fifo = mode == "realtime-fifo"
    if fifo:
        require_sched_fifo(10)
        mode = "realtime"
    config = _scenario(tmp_path, duration=14.0)
    rc, out, probe, _ = _run_with_probe(tmp_path, config, mode, during=_pause_leader(3.0),
                                        extra=("--control-rt-priority", "10") if fifo else ())
    # Realtime on a loaded host at normal priority: the plant misses ticks and the Case-2 loop diverges beyond
    # ~0.1 s of odometry-to-torque latency unless the pose is predicted by it (bench/latency.py); the
    # controllers do, by the latency the plant measured. A run whose latency outgrows that must fail as
    # diverged, naming the robot; the hold, the ramp's start and the limits are checked either way. Under
    # SCHED_FIFO the loop keeps its ticks: no divergence is allowed.
    diverged = mode == "realtime" and not fifo and rc == ExitStatus.DIVERGED
    if diverged:
        assert "Task-2 error" in out and "exceeds tvf.max_error_m" in out, out[-3000:]
    else:
        assert rc == 0, out[-3000:]
    assert nonfinite_messages(probe) == []
    sc = load_scenario(config)
    if mode == "realtime":           # the plant counted how old each applied command was, and the run says it
        lat = json.loads((tmp_path / "run" / "stats" / "ugv_plant.json").read_text())["actuation_latency_s"]
        assert set(lat) == set(sc.robot_names)
        assert all(v["ticks"] > 0 and 0.0 <= v["p50_s"] <= v["p95_s"] <= v["max_s"] for v in lat.values()), lat
        assert "pose-to-torque latency at the plant" in out
        for n in sc.robot_names:     # each controller predicted its pose by the latency the plant published
            h = json.loads((tmp_path / "run" / "stats" / f"{n}__formation_controller.json").read_text())
            h = h["latency_compensation_s"]
            assert h["steps"] > 0 and 0.0 <= h["mean"] <= h["max"] <= 0.5, (n, h)
    lim = sc.limits
    report = []
    for n in sc.robot_names:
        cmds = probe.on(f"/{n}/cmd_vel")
        assert all(abs(m.twist.linear.x) <= lim.v_max and abs(m.twist.angular.z) <= lim.w_max for m in cmds)
        assert all(abs(m.tau_right) <= lim.tau_max and abs(m.tau_left) <= lim.tau_max
                   for m in probe.on(f"/{n}/wheel_torques"))
        track = sorted(probe.on(f"/{n}/tracking"), key=_ns)
        stale = [i for i, m in enumerate(track) if m.leader_stale]
        assert stale, f"{n}: never saw the leader stale"
        assert all(track[i].v_c == 0.0 and track[i].w_c == 0.0 for i in stale)          # zero while stale
        back = next(i for i in range(stale[0], len(track)) if not track[i].leader_stale)
        assert track[back].reentry_scale == 0.0 and track[back].v_c == 0.0 and track[back].w_c == 0.0
        if diverged:
            continue
        t_ret = _ns(track[back]) * 1e-9
        t = np.array([_ns(m) * 1e-9 for m in track])
        e = np.array([math.hypot(m.e_x, m.e_y) for m in track])
        fresh = np.array([not m.leader_stale for m in track])
        after = (t >= t_ret) & fresh
        # "back under 0.1 m" (lockstep): the first 0.5 s (25 steps) after the return with every error below it.
        # Realtime tracks worse than that even without a fault: there the level is the run's own before the
        # pause (95th percentile from 2 s into Task 2), see below.
        t_sw = min(_ns(m) for m in track if m.phase == PHASE_TVF) * 1e-9
        pre = e[(t >= t_sw + 2.0) & (t < t[stale[0]] - 0.5)]
        assert pre.size >= 20, pre.size
        if mode == "lockstep":
            level, hold = 0.1, 25
            below = (e < level) & after
            run = np.convolve(below.astype(float), np.ones(hold), mode="valid") == hold
        else:
            # realtime tracks with spikes even on a quiet machine (p95 0.1-0.9 m before the pause, 0.3 m spikes
            # every few seconds): the median over 1 s (50 steps) back under max(0.3 m, twice the run's own p95)
            level, hold = max(0.3, 2.0 * float(np.percentile(pre, 95))), 50
            ea = np.where(after, e, np.inf)
            med = np.median(np.lib.stride_tricks.sliding_window_view(ea, hold), axis=1)
            run = med < level
        assert run.any(), f"{n}: errors never back under {level:.3f} m over {hold} steps after the return"
        t_back = t[int(np.argmax(run))] - t_ret
        report.append(f"{n}: stale {len(stale)} steps, max |e| after return {e[after].max():.2f} m, back under "
                      f"{level:.2f} m {t_back:.2f} s after return (before the pause: p95 {np.percentile(pre, 95):.3f} m), "
                      f"max |v_c| {max(abs(m.twist.linear.x) for m in cmds):.2f}, "
                      f"|w_c| {max(abs(m.twist.angular.z) for m in cmds):.2f}")
        # lockstep: within 5 s (measured 1.0-2.5 s); realtime on a loaded machine: 8 s (measured 0.9-7.1 s)
        assert t_back <= (5.0 if mode == "lockstep" else 8.0), report[-1]
        if mode == "lockstep":        # and it stays there (realtime on this loaded machine has 0.3 m spikes anyway)
            window = (t >= t_ret + 5.0) & (t <= t_ret + 8.0) & fresh
            assert window.sum() >= 100 and e[window].max() < 0.1, (report[-1], e[window].max())
    s = _summary(tmp_path)
    if diverged:
        assert s["tvf"]["held_s"] > 0.0 and s["diverged"], s.get("diverged")
        print(f"\nleader paused 3 s, realtime: the run diverged after the return (latency: {_latency(tmp_path)}), "
              f"told as exit 6")
        return
    assert s["tvf"]["held_s"] > 0.0 and s["diverged"] is None
    assert all(s["tvf"][n]["held_samples"] > 0 for n in sc.robot_names)
    if mode == "lockstep":            # the report from the bag leaves the held steps out as the summary does
        r = subprocess.run([str(executable("report")), str(tmp_path / "run" / "bag"), "--out",
                            str(tmp_path / "report"), "--no-plots"], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        rep = json.loads((tmp_path / "report" / "report.json").read_text())
        for n in sc.robot_names:
            for cell in ("overshoot_ex", "overshoot_ey", "mean_abs_ex", "mean_abs_ey"):
                assert rep["table2"][n][cell] == pytest.approx(s["tvf"][n][cell], abs=1e-9), (n, cell)
    print(f"\nleader paused 3 s, {mode}: mission held {s['tvf']['held_s']:.2f} s\n  " + "\n  ".join(report))


# ============================================================================ the plant alone
class TorqueDriver:
    """Stands in for the torque controllers: on each /<r>/odom, publishes wheel torques ``torque(robot, k_ns)``
    (None: nothing) stamped ``stamp(robot, k_ns)``."""

    def __init__(self, node, robots, torque, stamp=lambda r, ns: ns) -> None:
        from nav_msgs.msg import Odometry
        from uav_ugv_msgs.msg import WheelTorques
        from uav_ugv_formation.ros.qos import CONTROL_QOS
        self.WheelTorques = WheelTorques
        self.torque, self.stamp = torque, stamp
        self.pubs = {r: node.create_publisher(WheelTorques, f"/{r}/wheel_torques", CONTROL_QOS) for r in robots}
        # the rest of the graph's topics get a (silent) publisher too, so the plant starts once it sees them
        import importlib
        from uav_ugv_formation.ros import topics
        from uav_ugv_formation.ros.qos import PHASE_QOS
        self.silent = []
        for topic, typ in topics.graph_topics(list(robots)).items():
            if topic == topics.CLOCK or topic.endswith(("/odom", "/wheel_torques")):
                continue
            pkg, _, name = typ.split("/")
            cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
            self.silent.append(node.create_publisher(cls, topic, PHASE_QOS if topic == topics.FORMATION_PHASE
                                                     else CONTROL_QOS))
        self.odom: dict[str, list] = {r: [] for r in robots}
        for r in robots:
            node.create_subscription(Odometry, f"/{r}/odom", lambda m, r=r: self.on_odom(r, m), CONTROL_QOS)

    def on_odom(self, robot, m) -> None:
        self.odom[robot].append(m)
        ns = _ns(m)
        tau = self.torque(robot, ns)
        if tau is None:
            return
        w = self.WheelTorques()
        s = self.stamp(robot, ns)
        w.header.stamp.sec, w.header.stamp.nanosec = int(s // 10 ** 9), int(s % 10 ** 9)
        w.tau_right, w.tau_left = tau
        self.pubs[robot].publish(w)


def _plant(tmp_path, config, mode, driver_factory, until, timeout=300.0, params=()):
    """ugv_plant alone (a real process) driven by a TorqueDriver in a probe; runs until ``until(driver)``
    or the plant exits; returns (exit status or None if still running when stopped, log, driver, stats)."""
    require_graph()
    env = graph_env()
    robots = list(load_scenario(config).robot_names)
    box = {}
    probe = Probe(env, robots, extra=lambda node: box.setdefault("d", driver_factory(node, robots)))
    log_path = tmp_path / "plant.log"
    stats = tmp_path / "stats"
    try:
        with open(log_path, "w") as log:
            proc = subprocess.Popen([str(executable("ugv_plant")), "--ros-args", "-p", f"scenario:={config}",
                                     "-p", f"mode:={mode}", "-p", "wait_for_graph_s:=60.0",
                                     "-p", f"stats_dir:={stats}", *params],
                                    stdout=log, stderr=subprocess.STDOUT, env=env)
            try:
                wait_for(lambda: proc.poll() is not None or until(box.get("d")), timeout)
                rc = proc.poll()
            finally:
                stop(proc, 30)
    finally:
        probe.close()
    files = list(stats.glob("*.json"))
    return rc, log_path.read_text(), box["d"], json.loads(files[0].read_text()) if files else {}


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_plant_turning_nonfinite_exits_6_naming_the_robot(tmp_path, mode):
    """A rogue publisher drives ugv1 at full torque, on and on: once its state leaves the range odometry can
    have (|v| >= 100 m/s), the plant stops publishing and exits 6 (diverged), naming ugv1 and only ugv1."""
    config = _scenario(tmp_path)
    push = lambda r, ns: (1e3, 1e3) if r == "ugv1" else (0.0, 0.0)        # noqa: E731 (saturated to 20 N m)
    rc, log, d, stats = _plant(tmp_path, config, mode, lambda n, rs: TorqueDriver(n, rs, push), lambda d: False)
    assert rc == 6, log[-3000:]
    lines = [line for line in log.splitlines() if "diverged" in line]
    assert len(lines) == 1 and "ugv1: the simulation diverged at t = " in lines[0], log[-3000:]
    v = [o.twist.twist.linear.x for o in d.odom["ugv1"]]
    assert all(math.isfinite(x) for x in v) and 95.0 < v[-1] < 100.0          # the last one published was valid
    # 2 tau_max / (R_w M11) = 25.8 m/s^2 from rest (friction and disturbance are small): 100 m/s after ~3.9 s
    t_div = float(lines[0].split("at t = ")[1].split(" s")[0])
    # realtime: a command the driver sends late (a loaded machine) is refused or zeroed, so later
    assert 3.8 < t_div < 4.1 if mode == "lockstep" else t_div > 3.8, lines[0]
    assert "starting without" not in log
    print(f"\nplant divergence, {mode}: {lines[0].split(']: ', 1)[-1]}")


BAD_STAMPS = {
    "1 h old": lambda ns: ns - 3600 * 10 ** 9,
    "stamp 0": lambda ns: 0,
    "1 year ahead": lambda ns: ns + 365 * 86400 * 10 ** 9,
}


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_plant_refuses_stale_future_and_nonfinite_commands(tmp_path, mode):
    """By the plant's clock: until 1 s ugv1 gets zero torque; from 1 s to 1.3 s full torque with bad stamps
    (1 h old, 0, 1 year ahead) and NaN commands: it never moves while ugv2, ugv3 get zero; from 1.3 s to
    2.1 s good commands: it moves; after that none: zero after command_max_age_s."""
    config = _scenario(tmp_path, disturbance=False)       # zero torque then means exactly zero speed
    kinds = list(BAD_STAMPS) + ["nan"]
    S = 10 ** 9

    def torque(robot, ns):
        if robot != "ugv1" or ns < S:
            return (0.0, 0.0)
        if ns < 1.3 * S:
            return (math.nan, 5.0) if (ns // 20_000_000) % 4 == 3 else (20.0, 20.0)
        return (5.0, 5.0) if ns < 2.1 * S else None

    def stamp(robot, ns):
        if robot != "ugv1" or not S <= ns < 1.3 * S:
            return ns
        kind = kinds[(ns // 20_000_000) % 4]
        return ns if kind == "nan" else BAD_STAMPS[kind](ns)

    def until(d):
        return d is not None and any(_ns(o) >= 3.5 * S for o in d.odom["ugv1"][-3:])

    params = ("-p", "step_timeout_s:=0.3")
    rc, log, d, stats = _plant(tmp_path, config, mode, lambda n, rs: TorqueDriver(n, rs, torque, stamp), until,
                               params=params)
    assert rc is None or rc in (0, 130), log[-3000:]
    t = np.array([_ns(o) for o in d.odom["ugv1"]]) / S
    v = np.array([o.twist.twist.linear.x for o in d.odom["ugv1"]])
    assert (t <= 1.3).sum() >= 60 and np.all(v[t <= 1.3] == 0.0)          # never moved on a bad command
    assert v[(t > 1.3) & (t <= 2.1)].max() > 0.1                           # good commands move it
    assert "ugv1: no command within command_max_age_s (0.5 s): zero torques" in log, log[-3000:]
    for reason in ("stale", "future", "non-finite"):
        assert f"/ugv1/wheel_torques: {reason} command refused" in log, (reason, log[-3000:])
        assert stats["rejected_commands"].get(f"ugv1: {reason}", 0) >= 1, stats
    # ugv2, ugv3 only ever get good commands: none refused for its content (a command that came after the
    # plant's 0.3 s step timeout on a loaded machine is refused as late or stale: that is the gate's job)
    assert not any(k.startswith(("ugv2", "ugv3")) and k.endswith(("future", "non-finite", "conflict"))
                   for k in stats["rejected_commands"]), stats
    print(f"\nstale commands, {mode}: refused {stats['rejected_commands']}")


def test_graph_run_beyond_the_error_bound_fails_as_diverged(tmp_path):
    """The broadcaster's summary carries ``diverged``; run_scenario.sh (the supervisor) prints the reasons, no
    Table 2, exit 6."""
    require_graph()
    cfg = copy.deepcopy(BASE)
    cfg["deployment"]["tolerance_m"] = 0.5
    cfg["tvf"].update(duration_s=3.0, max_error_m=0.3)      # the first second of Task 2 has errors of ~0.5 m
    path = tmp_path / "sc.yaml"
    path.write_text(yaml.safe_dump(cfg))
    from graph_util import run_scenario
    p = run_scenario(path, tmp_path / "run")
    assert p.returncode == 6, p.stdout[-2000:] + p.stderr[-2000:]
    assert "overshoot_ex" not in p.stdout
    batch = simulate(load_scenario(path)).summary()
    assert batch["diverged"] and _summary(tmp_path)["diverged"] == batch["diverged"]
    assert "diverged: no Table 2" in p.stdout, p.stdout[-2000:]
    # the supervisor's verdict: one line per reason (core.status.summary_verdict), in the summary's order
    lines = [line for line in p.stderr.splitlines() if line.startswith("[run] DIVERGED (exit 6): diverged: ")]
    assert lines == [f"[run] DIVERGED (exit 6): diverged: {r}" for r in batch["diverged"]], p.stderr[-2000:]
