"""The graph across hosts (issue #12): the host split, run_host.sh, partial access, and the faults on a
test bed of network namespaces (one per host, veth pairs on a bridge, DDS over UDP only).

The bed tests need root and network namespaces; where they cannot run they skip with the one-line
reason of ``testbed.netns.can_run``. They share three combined realtime runs of Sec. 7.1 Case 2 across
1 + 3 hosts (``testbed.campaign``: ``links``, every link fault, Task 2 32 s; ``restart``, 30 s;
``partial_cut``, 16 s), run one at a time (figures and costs in docs/multihost.md): they assert what
the robots did (commands zero once the leader sample is older than leader_hold_s, errors back under
a bound, what each recorder holds, exit statuses), never how long anything took.
"""
from __future__ import annotations

import json
import math
import random
import subprocess

import numpy as np
import pytest
import yaml

from graph_util import REPO, SCRIPTS

from uav_ugv_formation.core.errors import ScenarioError
from uav_ugv_formation.core.leader_relay import (LeaderSample, freshest, hops, jerk_bounds, predict,
                                                 prediction_bound)
from uav_ugv_formation.core.scenario import load_scenario

CASE2 = REPO / "config" / "sim_case2.yaml"
HOLD_S = 0.5           # the controllers' leader_hold_s
MARGIN_S = 0.1         # the ages are taken from the robot's own recorder's receive times, not the controller's
NAMES = ["ugv1", "ugv2", "ugv3"]


# ----------------------------------------------------------------------------- the split, without a network
def test_plant_of_one_robot_steps_exactly_its_row_of_the_full_plant():
    from uav_ugv_formation.core.sim import friction_models, make_plant

    sc = load_scenario(CASE2, deployment_field=False)
    models = friction_models(sc)
    full = make_plant(sc, models)
    one = make_plant(sc, [models[1]], [1])
    rng = np.random.default_rng(3)
    for _ in range(200):
        tau = rng.normal(0.0, 2.0, (3, 2))
        full.step(tau, sc.dt)
        one.step(tau[1:2], sc.dt)
    assert one.state.shape == (1, 5)
    assert np.array_equal(one.state[0], full.state[1])      # bit for bit: rows of (11)-(13) are independent
    assert not np.allclose(full.state[0], full.state[1])


def _opts(host: str, **kw):
    from uav_ugv_formation.cli.run_host import parse_args

    return parse_args([host, str(CASE2), *kw.pop("argv", [])])


def test_host_plans_split_the_graph(tmp_path):
    from uav_ugv_formation.supervisor.hosts import ground_topics, make_host_plan, robot_topics

    sc = load_scenario(CASE2, deployment_field=False)
    g = make_host_plan(_opts("ground", argv=["--serve-discovery", "10.1.0.1:11811"]), sc, tmp_path / "g")
    assert [p.role for p in g.procs] == ["discovery", "recorder", "graph"]
    assert set(g.procs[2].nodes) == {"/quadrotor_leader", "/efd_shape_broadcaster"}
    assert [w.topic for w in g.watched] == ["/leader/state", "/formation/shape"]
    assert set(g.writers) == {"/leader/state", "/formation/shape", "/formation/phase"}
    assert g.estop_robots == tuple(NAMES) and g.wall_stamps and g.summary == tmp_path / "g" / "summary.json"
    rec = ground_topics(sc)
    assert "/clock" not in rec and {"/ugv2/odom", "/ugv2/wheel_torques", "/ugv3/estop"} <= set(rec)
    leader_argv = " ".join(g.procs[2].argv)
    assert "wait_for_recorder_topics" in leader_argv and "/ugv3/wheel_torques" in leader_argv

    u = make_host_plan(_opts("ugv2", argv=["--compose", "none"]), sc, tmp_path / "u")
    assert [p.role for p in u.procs] == ["recorder", "graph", "graph", "graph"]
    assert [p.nodes[0] for p in u.procs] == ["/ugv2/recorder", "/ugv2/ugv_plant", "/ugv2/formation_controller",
                                             "/ugv2/torque_controller"]
    plant = " ".join(u.procs[1].argv)
    for param in ("robots:=['ugv2']", "publish_clock:=false", "stamps:=wall", "resume:=false",
                  "/recorder/matched:=/ugv2/recorder/matched"):
        assert param in plant
    assert [w.topic for w in u.watched] == ["/ugv2/cmd_vel", "/ugv2/odom", "/ugv2/wheel_torques"]
    assert u.writers["/ugv2/odom"] == "/ugv2/ugv_plant" and u.summary is None and u.estop_robots == ("ugv2",)
    assert u.own_nodes == {"/ugv2/recorder", "/ugv2/ugv_plant", "/ugv2/formation_controller",
                           "/ugv2/torque_controller"}
    assert set(robot_topics(sc, "ugv2")) == {"/leader/state", "/formation/phase", "/ugv2/odom", "/ugv2/cmd_vel",
                                             "/ugv2/tracking", "/ugv2/wheel_torques", "/ugv2/estop"}
    assert u.dupe_persist_s > 4.0        # beyond the discovery lease of config/fastdds_net.xml
    assert all(p.rt_priority == 0 for p in [*g.procs, *u.procs])
    n = make_host_plan(_opts("ugv2", argv=["--control-rt-priority", "10"]), sc, tmp_path / "n")
    assert [(p.role, p.rt_priority) for p in n.procs] == [("recorder", 0), ("graph", 10)]
    ng = make_host_plan(_opts("ground", argv=["--control-rt-priority", "3"]), sc, tmp_path / "ng")
    assert [(p.role, p.rt_priority) for p in ng.procs] == [("recorder", 0), ("graph", 3)]


def test_a_process_starts_under_its_realtime_priority(tmp_path):
    """Proc.rt_priority: the started process (and what it execs) runs under SCHED_FIFO at that priority; 0
    leaves the normal policy. Needs the right to (root here, else skipped)."""
    import os
    import sys

    from graph_util import require_sched_fifo
    from uav_ugv_formation.supervisor.procs import Proc

    require_sched_fifo(7)
    probe = "import os; print(os.sched_getscheduler(0) == os.SCHED_FIFO, os.sched_getparam(0).sched_priority)"
    for prio, expect in ((7, "True 7"), (0, "False 0")):
        log = tmp_path / f"probe{prio}.log"
        p = Proc("probe", ["bash", "-c", f"exec {sys.executable} -c '{probe}'"], log, (), rt_priority=prio)
        p.start(dict(os.environ))
        assert p.popen.wait(60) == 0
        assert log.read_text().strip() == expect, log.read_text()


def test_network_environment_of_a_host():
    from uav_ugv_formation.cli.run_host import network_env

    env = network_env(_opts("ugv1", argv=["--discovery", "10.1.0.1:11811", "--domain-id", "42"]),
                      {"ROS_LOCALHOST_ONLY": "1"})
    assert env["ROS_DISCOVERY_SERVER"] == "10.1.0.1:11811" and env["ROS_DOMAIN_ID"] == "42"
    assert env["ROS_LOCALHOST_ONLY"] is None and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"].endswith("config/fastdds_net.xml")
    mine = network_env(_opts("ground"), {"FASTRTPS_DEFAULT_PROFILES_FILE": "/x.xml"})
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in mine and mine["ROS_DISCOVERY_SERVER"] is None
    # scripts/_common.sh's own default (UAV_FASTDDS_PROFILE names it) is not the user's: replaced
    default = str(REPO / "config" / "fastdds_default.xml")
    ours = network_env(_opts("ugv1"), {"FASTRTPS_DEFAULT_PROFILES_FILE": default, "UAV_FASTDDS_PROFILE": default})
    assert ours["FASTRTPS_DEFAULT_PROFILES_FILE"].endswith("config/fastdds_net.xml")
    assert ours["UAV_FASTDDS_PROFILE"] == ours["FASTRTPS_DEFAULT_PROFILES_FILE"]
    given = network_env(_opts("ugv1", argv=["--fastdds-profile", default]), {})
    assert given["FASTRTPS_DEFAULT_PROFILES_FILE"] == default
    xml = (REPO / "config" / "fastdds_net.xml").read_text()
    assert "<useBuiltinTransports>false</useBuiltinTransports>" in xml and "SHM" not in xml


@pytest.mark.parametrize("args, names", [
    (["sky", str(CASE2)], "HOST"),
    (["ugv1", str(CASE2), "--serve-discovery", "10.0.0.1:11811"], "--serve-discovery"),
    (["ground", str(CASE2), "--resume", "/nonexistent.json"], "--resume"),
    (["ugv1", str(CASE2), "--resume", "/nonexistent.json"], "--resume"),
    (["ugv1", str(CASE2), "--discovery", "server"], "--discovery"),
    (["ugv1", str(CASE2), "--domain-id", "300"], "--domain-id"),
    (["ugv1", "/nonexistent.yaml"], "CONFIG"),
    (["ugv1", str(CASE2), "--control-rt-priority", "100"], "--control-rt-priority"),
    (["ugv1", str(CASE2), "--control-rt-priority", "fast"], "--control-rt-priority"),
])
def test_run_host_refuses_bad_input_in_one_line(args, names, tmp_path):
    proc = subprocess.run([str(SCRIPTS / "run_host.sh"), *args, "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0], proc.stderr


def test_plant_refuses_bad_host_parameters():
    """The plant's own parameters, through the real node (exit 2, one line naming the parameter)."""
    from graph_util import require_graph

    require_graph()
    for param, named in (("robots:=['ugv9']", "robots"), ("stamps:=gps", "stamps"), ("stamps:=wall", "stamps")):
        proc = subprocess.run([str(SCRIPTS / "run_ugv_plant.sh"), "--scenario", str(CASE2), "-p", param],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2 and named in proc.stderr, (param, proc.stderr)


def test_a_supervisor_whose_ros_teardown_hangs_exits_with_its_verdict(tmp_path):
    """close_bounded: the verdict is written first; a teardown that never returns (here: a close() stuck in C
    with the GIL held, as Fast DDS's participant deletion is, eProsima/Fast-DDS#6513) ends the process with that
    verdict's status, one line naming it, and run.json saying so. A close() that returns leaves the verdict file
    as it was."""
    import os
    import sys

    code = (
        "import ctypes, json, sys\n"
        "from pathlib import Path\n"
        "from uav_ugv_formation.supervisor.run import close_bounded\n"
        "class Sup:\n"
        "    def __init__(self, hang): self.hang = hang\n"
        "    def close(self):\n"
        "        if self.hang: ctypes.PyDLL(None).sleep(3600)\n"
        "v = Path(sys.argv[1]); v.write_text(json.dumps({'status': 4}))\n"
        "close_bounded(Sup(sys.argv[2] == 'hang'), 4, v, limit_s=0.5)\n"
        "print('closed'); sys.exit(0)\n")
    env = dict(os.environ)
    hung = subprocess.run([sys.executable, "-c", code, str(tmp_path / "hung.json"), "hang"], capture_output=True,
                          text=True, timeout=120, env=env)
    assert hung.returncode == 4 and "closed" not in hung.stdout, (hung.stdout, hung.stderr)
    assert sum("DDS teardown did not finish within 0.5 s" in ln
               for ln in (hung.stdout + hung.stderr).splitlines()) == 1, (hung.stdout, hung.stderr)
    assert "did not shut down" in json.loads((tmp_path / "hung.json").read_text())["teardown"]
    ok = subprocess.run([sys.executable, "-c", code, str(tmp_path / "ok.json"), "fine"], capture_output=True,
                        text=True, timeout=120, env=env)
    assert ok.returncode == 0 and "closed" in ok.stdout, ok.stderr
    assert json.loads((tmp_path / "ok.json").read_text()) == {"status": 4}


# ----------------------------------------------------------------------------- a robot host's end without phase DONE
def test_ground_gone_after_task_2_is_the_end_of_the_run():
    """Still gone once tvf.duration_s has passed since this host heard phase TVF: the end (a line, no fault)."""
    from uav_ugv_formation.supervisor.ground import GroundWatch

    g = GroundWatch(task2_s=14.0, lost_s=10.0)
    assert g.update(100.0, 1, False) is None            # nobody there yet: the start-up rules' business
    assert g.update(101.0, 1, True) is None
    assert g.update(110.0, 2, True) is None and g.tvf_unix_s == 110.0
    assert g.update(111.0, 2, True) is None             # TVF heard again: its first arrival counts
    assert g.update(121.0, 2, False) is None            # gone 11 s into Task 2: waited for
    assert g.update(123.9, 2, False) is None
    end = g.update(124.0, 2, False)                     # 14 s: Task 2 is over here, 3 s gone (< lost_s)
    assert isinstance(end, str) and "gone since 11.0 s into Task 2" in end and "run is over" in end
    late = GroundWatch(task2_s=14.0)                    # goodbye lost: gone only when the 4 s lease ended
    late.update(0.0, 2, True)
    assert "gone since 18.0 s" in late.update(18.0, 2, False)
    done = GroundWatch(task2_s=14.0)                    # phase DONE heard: the usual rule, not this one
    done.update(0.0, 2, True)
    assert done.update(30.0, 3, False) is None


def test_ground_gone_mid_run_is_a_node_failure_after_ground_lost_s():
    from uav_ugv_formation.core.status import ExitStatus
    from uav_ugv_formation.supervisor.ground import GROUND_NODES, GroundWatch
    from uav_ugv_formation.supervisor.watch import Fault

    g = GroundWatch(task2_s=60.0, lost_s=10.0)
    g.update(0.0, 2, True)
    assert g.update(5.0, 2, False) is None              # 5 s into Task 2: gone, waited for
    assert g.update(14.9, 2, False) is None             # 9.9 s gone: the robot holds zero, still waiting
    assert g.update(15.0, 2, True) is None and g.gone_unix_s is None     # back (a long cut of this robot's link)
    assert g.update(20.0, 2, False) is None
    f = g.update(30.0, 2, False)                        # gone since 20 s for 10 s
    assert isinstance(f, Fault) and f.status == ExitStatus.NODE_FAILURE and f.node == GROUND_NODES
    assert "mid-run (20.0 s into Task 2 (of 60 s))" in f.why and "gone for 10.0 s" in f.why
    t1 = GroundWatch(task2_s=14.0, lost_s=10.0)
    t1.update(0.0, 1, True)                             # Task 1: phase DEPLOYMENT only
    assert t1.update(3.0, 1, False) is None
    f1 = t1.update(13.0, 1, False)
    assert isinstance(f1, Fault) and "during Task 1" in f1.why and "--ground-lost-s 10 s" in f1.why
    mid = GroundWatch(task2_s=14.0, lost_s=10.0)        # the boundary: gone lost_s before the end of Task 2
    mid.update(0.0, 2, True)
    assert mid.update(3.9, 2, False) is None
    fm = mid.update(13.9, 2, False)
    assert isinstance(fm, Fault) and "3.9 s into Task 2 (of 14 s)" in fm.why
    end = GroundWatch(task2_s=14.0, lost_s=10.0)
    end.update(0.0, 2, True)
    assert end.update(4.1, 2, False) is None and isinstance(end.update(14.0, 2, False), str)


def test_a_restarted_host_counts_task_2_from_the_switch_its_dead_run_heard(tmp_path):
    from uav_ugv_formation.supervisor import ground
    from uav_ugv_formation.supervisor.hosts import make_host_plan

    first = ground.GroundWatch(task2_s=14.0)
    first.update(1000.0, 2, True)
    ground.save(tmp_path / "ground.json", first)
    assert ground.load(tmp_path / "ground.json") == 1000.0
    assert ground.load(tmp_path / "none.json") is None
    again = ground.GroundWatch(task2_s=14.0, tvf_unix_s=ground.load(tmp_path / "ground.json"))
    again.update(1008.0, 2, True)                       # restarted 8 s into Task 2, hears the latched TVF
    assert again.tvf_unix_s == 1000.0
    assert isinstance(again.update(1014.0, 2, False), str)     # 14 s after the real switch: the end
    plan = make_host_plan(_opts("ugv2", argv=["--ground-lost-s", "7"]), load_scenario(CASE2), tmp_path)
    assert plan.ground.lost_s == 7.0 and plan.ground.task2_s == load_scenario(CASE2).tvf_duration_s
    assert plan.ground_file == tmp_path / "ground.json" and make_host_plan(
        _opts("ground"), load_scenario(CASE2), tmp_path).ground is None


# ----------------------------------------------------------------------------- partial access (core)
def _with_network(network) -> dict:
    raw = yaml.safe_load(CASE2.read_text())
    raw["network"] = network
    return raw


def test_partial_access_scenario_keys():
    sc = load_scenario(_with_network({"leader_access": ["ugv1"]}), deployment_field=False)
    assert sc.network.partial and sc.network.direct == ("ugv1",)
    assert hops(sc.network, NAMES) == {"ugv1": 0, "ugv2": 1, "ugv3": 1}
    chain = load_scenario(_with_network({"leader_access": ["ugv1"], "neighbours": {"ugv2": ["ugv1"],
                                                                                 "ugv3": ["ugv2"]}}),
                          deployment_field=False).network
    assert hops(chain, NAMES) == {"ugv1": 0, "ugv2": 1, "ugv3": 2}
    assert not load_scenario(CASE2, deployment_field=False).network.partial
    for network, key in (({"leader_access": ["ugv7"]}, "network.leader_access"),
                         ({"leader_access": []}, "network.leader_access"),
                         ({"leader_access": ["ugv1"], "neighbours": {"ugv2": [], "ugv3": ["ugv2"]}},
                          "network.neighbours"),
                         ({"leader_access": ["ugv1"], "neighbours": {"ugv2": ["ugv2"]}}, "network.neighbours.ugv2"),
                         ({"leaders": "all"}, "network")):
        with pytest.raises(ScenarioError) as err:
            load_scenario(_with_network(network), deployment_field=False)
        assert err.value.key.startswith(key), (network, err.value)


def test_freshest_sample_wins_whatever_the_order():
    from uav_ugv_formation.core.tvf import LeaderPlanar

    st = LeaderPlanar(np.zeros(2), np.zeros(2), np.zeros(2), 0.0, 0.0, 0.0)
    samples = [LeaderSample(s, st, f"n{s}") for s in (5, 9, 2, 9, 7)]
    for _ in range(5):
        random.shuffle(samples)
        assert freshest(samples).stamp_ns == 9
    assert freshest([None, None]) is None


def test_relay_judges_samples_by_validity_clock_and_freshness():
    """Max-consensus on the stamp with the input policy's validity first and no sample from the future."""
    from uav_ugv_formation.core.leader_relay import FUTURE, OLDER, TAKE, UNUSABLE, judge_sample

    hold, now = 500_000_000, 10_000_000_000
    assert judge_sample(now - 20_000_000, now, now - 40_000_000, hold, True) == TAKE
    assert judge_sample(now - 40_000_000, now, now - 40_000_000, hold, True) == OLDER     # the same sample again
    assert judge_sample(now - 60_000_000, now, now - 40_000_000, hold, True) == OLDER     # came the long way round
    assert judge_sample(now - 20_000_000, now, now - 40_000_000, hold, False) == UNUSABLE  # never relayed
    assert judge_sample(now + hold, now, -1, hold, True) == TAKE                         # a clock offset within hold
    assert judge_sample(now + hold + 1, now, -1, hold, True) == FUTURE
    assert judge_sample(now - 3 * hold, now, -1, hold, True) == TAKE     # stale, but the freshest: the step holds zero
    taken, order = -1, [5, 9, 2, 9, 7, 12]                               # a stream: only increasing stamps are taken
    kept = []
    for t in order:
        if judge_sample(t, 100, taken, hold, True) == TAKE:
            taken = t
            kept.append(t)
    assert kept == [5, 9, 12]


def _leader_task2(sc):
    """The Sec. 7.1 leader flown over Task 2 (its own dynamics, as the batch simulator flies it)."""
    from uav_ugv_formation.core.leader import build_leader
    from uav_ugv_formation.core.tvf import LeaderPlanar

    leader = build_leader(sc.leader, sc.dt)
    out = []
    n = int(round(sc.tvf_duration_s / sc.dt))
    for k in range(n):
        s = leader.step((k + 1) * sc.dt, None)
        out.append(LeaderPlanar(np.array(s.position[:2]), np.array(s.velocity[:2]), np.array(s.acceleration[:2]),
                                s.psi, float(s.euler_rate[2]), float(s.euler_acc[2])))
    return out


def test_prediction_against_closed_forms():
    """Constant acceleration: exact. Constant jerk j: the error is the Taylor remainder j tau^3 / 6 itself."""
    from uav_ugv_formation.core.tvf import LeaderPlanar

    a, j, yj = np.array([0.4, -0.3]), np.array([0.8, 0.6]), 0.2            # |j| = 1 m/s^3
    def at(t, jerk, yaw_jerk):
        return LeaderPlanar(np.array([1.0, 2.0]) + np.array([5.0, 1.0]) * t + a * t * t / 2 + jerk * t ** 3 / 6,
                            np.array([5.0, 1.0]) + a * t + jerk * t * t / 2, a + jerk * t,
                            0.3 + 0.5 * t + 0.1 * t * t / 2 + yaw_jerk * t ** 3 / 6, 0.5 + 0.1 * t + yaw_jerk * t * t / 2,
                            0.1 + yaw_jerk * t)
    for tau in (0.02, 0.1, 0.5):
        p = predict(LeaderSample(0, at(0.0, 0 * j, 0.0), "leader"), int(round(tau * 1e9)))
        assert np.allclose(p.p, at(tau, 0 * j, 0.0).p, atol=1e-12) and abs(p.psi - at(tau, 0 * j, 0.0).psi) < 1e-12
        p = predict(LeaderSample(0, at(0.0, j, yj), "leader"), int(round(tau * 1e9)))
        b = prediction_bound(1.0, yj, tau)
        exact = at(tau, j, yj)
        assert math.isclose(np.linalg.norm(exact.p - p.p), b["position_m"], rel_tol=1e-9)
        assert math.isclose(np.linalg.norm(exact.p_dot - p.p_dot), b["velocity_m_s"], rel_tol=1e-9)
        assert math.isclose(abs(exact.psi - p.psi), b["yaw_rad"], rel_tol=1e-9)


def test_prediction_on_the_sec71_leader():
    """The flown Sec. 7.1 quadrotor (its tilt loop makes its acceleration jerky): errors as measured."""
    sc = load_scenario(CASE2, deployment_field=False)
    states = _leader_task2(sc)
    t = np.arange(len(states)) * sc.dt
    J, _ = jerk_bounds(t, np.array([s.p_ddot for s in states]), np.array([s.psi_ddot for s in states]))
    assert 10.0 < J < 200.0                       # 69 m/s^3 at the joins of Table 1's pieces
    worst = {}
    for lag in (1, 25):                           # one period (a relay hop), leader_hold_s
        worst[lag] = max(float(np.linalg.norm(predict(LeaderSample(0, states[i], "l"), int(round(lag * sc.dt * 1e9))).p
                                              - states[i + lag].p)) for i in range(len(states) - lag))
    assert worst[1] < 1e-3 and worst[25] < 1.0, worst   # measured 0.29 mm and 0.41 m
    assert worst[25] > 10 * worst[1]


def test_lost_in_window_is_what_the_robot_holds_and_the_ground_does_not(monkeypatch, tmp_path):
    """testbed.analysis.lost_in_window on closed cases: a set difference of stamps within the window, over the
    robot host's runs; messages only the ground holds (a killed run's unwritten tail) are not lost, nor negative."""
    from uav_ugv_formation.testbed import analysis

    ns = analysis.NS
    bags = {str(tmp_path / "ground" / "bag"): {"/ugv2/odom": np.array([1, 2, 5, 6, 7]) * ns},
            str(tmp_path / "ugv2" / "bag"): {"/ugv2/odom": np.array([1, 2, 3, 4]) * ns},      # killed at 4: 5 unwritten
            str(tmp_path / "ugv2_1" / "bag"): {"/ugv2/odom": np.array([6, 7, 8]) * ns}}       # restarted
    monkeypatch.setattr(analysis, "_header_stamps", lambda bag, prefix: bags[bag])
    dirs = [tmp_path / "ugv2", tmp_path / "ugv2_1"]
    assert analysis.lost_in_window(tmp_path / "ground", dirs, "ugv2", 1.0, 8.0) == {"/ugv2/odom": 3}   # 3, 4, 8
    assert analysis.lost_in_window(tmp_path / "ground", dirs, "ugv2", 4.5, 7.0) == {"/ugv2/odom": 0}   # 5: ground's only
    assert analysis.lost_in_window(tmp_path / "ground", dirs, "ugv2", 2.5, 3.5) == {"/ugv2/odom": 1}


# ----------------------------------------------------------------------------- the test bed
def _bed_or_skip():
    from uav_ugv_formation.testbed.netns import can_run

    why = can_run()
    if why:
        pytest.skip(why)
    from graph_util import require_graph

    require_graph()


_RUNS: dict = {}


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """One combined run per kind, shared by the tests of this module (the bed is taken down after each run)."""
    from uav_ugv_formation.testbed.netns import leftovers

    _bed_or_skip()
    before = set(leftovers())

    def run(kind: str):
        from uav_ugv_formation.testbed.campaign import run_campaign

        if kind not in _RUNS:
            _RUNS[kind] = run_campaign(kind, tmp_path_factory.mktemp(kind), CASE2, random.randint(150, 230))
            print(json.dumps({"kind": kind, "faults": _RUNS[kind]["faults"], "errors": _RUNS[kind].get("errors")},
                             default=str))
        assert set(leftovers()) <= before, "the test bed left network namespaces behind"
        return _RUNS[kind]

    yield run


def _hosts_ok(f: dict, allow: tuple[str, ...] = ()) -> None:
    for out, h in f["hosts"].items():
        if out in allow:
            continue
        assert h["status"] == 0 and h["exit"] == 0, (out, h["reasons"])
        assert all(p["status"] == 0 for p in h["processes"].values()), (out, h["processes"])


def _no_stale_command(fault: dict, observer: bool = True) -> None:
    """No non-zero command on a leader sample older than leader_hold_s: by the controller's own stale flag, and
    (``observer``) by the ages the robot's recorder saw. The observer is exact while the link is down (nothing
    reaches any reader of the host); on a starved link its reader misses samples the controller's got (seen:
    a 1.5e-4 m/s ramp-in command on a sample the recorder had not received)."""
    for r, x in fault["robots"].items():
        c = x["commands"]
        assert c["flagged_nonzero"] == 0, (r, c)
        if not observer:
            continue
        assert c["stale_nonzero"] == 0 and c["stale_max_abs_v"] == 0.0 and c["stale_max_abs_w"] == 0.0, (r, c)
        assert c["max_age_nonzero_s"] <= HOLD_S + MARGIN_S, (r, c)     # moved only on a sample this fresh


def _zero_on_the_hold_rule(f: dict, c: dict, robot: str) -> None:
    """The robot's first zero command of the outage came no earlier than the hold rule allows: the sample the
    robot's recorder had then was at least leader_hold_s - MARGIN_S old. Judged when every plant kept real time:
    on a host too starved to tick its plant (realtime factor < REALTIME_MIN) the controller's reader lags its
    recorder's, whose freshest sample is then ahead of what the controller held (seen: 0.35 s at 0.57 of real
    time, load 19). No stale non-zero command is asserted in every case (_no_stale_command)."""
    if all(x is not None and x >= REALTIME_MIN for x in f["realtime_factor"].values()):
        assert c["age_at_zero_s"] >= HOLD_S - MARGIN_S, (robot, c, f["realtime_factor"])


def _own_record_complete(f: dict, robots=NAMES) -> None:
    for topic, c in f["counts"].items():
        if topic.split("/")[1] in robots:
            assert c["recorded_local"] == c["published"], (topic, c)


def _latency_on_the_host_clock(f: dict) -> None:
    """Each robot host's plant measured its loop latency on the wall clock its stamps are on (it compared wall
    stamps with k*dt once: -1.8e9 s, clamped to 0 by the controllers, which then never predicted), within the
    commands' age limit (0.5 s), and its controller predicted by no more than the plant published."""
    for r in NAMES:
        plant, ctrl = f["latency"][r]["plant"], f["latency"][r]["controller"]
        assert plant["ticks"] > 0 and 0.0 <= plant["p50_s"] <= plant["p95_s"] <= plant["max_s"] <= 0.5, (r, plant)
        assert ctrl["steps"] > 0 and 0.0 <= ctrl["mean"] <= ctrl["max"] <= plant["max_s"] + 1e-9, (r, ctrl, plant)


REALTIME_MIN = 0.8     # below it the host could not tick its plant every dt: the robot lags the wall clock


def _recovered(f: dict, bound_m: float = 1.0) -> None:
    """Every robot's formation error back under ``bound_m`` over 2 s (``settled_2s_max_m``: the last of Task 2, or
    the 2 s before the 256 kbit/s limit of ``links``) after the faults. Judged only when every
    plant ran in real time: on a host too loaded to tick every dt the simulated robot runs slower than the leader
    flies (measured at normal priority: 0.6-0.8 of real time at load 9-20 on 2 cores, metres of error), and the
    error then measures the CPU, not the network. The bed runs the control loops under SCHED_FIFO
    (``run_host.sh --control-rt-priority``, testbed.campaign): 0.99-1.00 at load 8-16, so this is judged."""
    slow = {r: x for r, x in f["realtime_factor"].items() if x is None or x < REALTIME_MIN}
    if slow:
        pytest.skip(f"plants below {REALTIME_MIN} of real time ({slow}; load {f.get('load')}): recovery not judged")
    for r in NAMES:
        assert f["errors"][r]["settled_2s_max_m"] < bound_m, (r, f["errors"][r])


def _ground_diverged_by(f: dict, robots: tuple[str, ...], must: tuple[str, ...] = ()) -> None:
    """The ground station's verdict after outages that left robots standing while the leader flew on (~5 m/s):
    exit 6 (DIVERGED) naming each robot whose Task-2 error went beyond tvf.max_error_m, only robots of ``robots``,
    every one of ``must``; or 0 when none did."""
    g = f["hosts"]["ground"]
    named = {ln.split(":")[1].strip() for ln in g["reasons"]}
    assert all("exceeds tvf.max_error_m" in ln for ln in g["reasons"]), g["reasons"]
    assert g["status"] == (6 if named else 0) and g["exit"] == g["status"], g
    assert named <= set(robots) and set(must) <= named, g["reasons"]


LINK_FAULTS = ["ground link down 2 s", "ugv1 link down 0.5 s", "ugv2 link down 2 s", "ugv3 link down 5 s",
               "ground link 256 kbit/s", "ground link down at the end (phase DONE lost)"]


def test_links_down_robots_predict_then_hold_zero_then_take_the_leader_up_again(campaign):
    """The ground station's link down 2 s, then each robot's for 0.5, 2 and 5 s, one after the other."""
    f = campaign("links")
    _hosts_ok(f, allow=("ground",))
    # ugv3 stood 4.5 s (5 s cut less leader_hold_s): ~20 m behind, beyond tvf.max_error_m (6.86 m)
    _ground_diverged_by(f, tuple(NAMES), must=("ugv3",))
    assert [x["name"] for x in f["faults"]] == LINK_FAULTS
    down, *robot_cuts = f["faults"][:4]
    _no_stale_command(down)
    for r, x in down["robots"].items():  # every robot lost the leader: held zero, then took it up again
        assert x["commands"]["held"] > 0 and x["recovery"]["leader_back_s"] is not None, (r, x)
        _zero_on_the_hold_rule(f, x["commands"], r)
    back_at = {}           # robot -> wall time its leader came back after its own cut (the cuts follow a fixed schedule)
    for fault in robot_cuts:
        _no_stale_command(fault)
        cut = fault["robots"][fault["host"]]
        if fault["host"] != "ugv1":      # 2 s and 5 s: beyond leader_hold_s, the robot held zero
            assert cut["commands"]["held"] > 0 and cut["commands"]["zero_from_s"] is not None
            _zero_on_the_hold_rule(f, cut["commands"], fault["host"])    # not before its sample was that old
        assert cut["recovery"]["leader_back_s"] is not None  # the leader's state reached it again
        for r, x in fault["robots"].items():
            if r == fault["host"]:
                continue
            if back_at.get(r, -math.inf) > fault["t_down"]:
                # the tail of its own cut (its leader came back inside this window, a loaded bed): no stale
                # non-zero command, the hold rule, and nothing more is asked of it here
                assert x["commands"]["max_age_nonzero_s"] < 0.5, (r, x["commands"])
            else:                        # the others never lost the leader
                assert x["commands"]["max_age_s"] < 0.5 and x["commands"]["held"] == 0, (r, x["commands"])
        back_at[fault["host"]] = fault["t_up"] + cut["recovery"]["leader_back_s"]
    _own_record_complete(f)
    _latency_on_the_host_clock(f)
    lost = {t: c["lost_at_ground"] for t, c in f["counts"].items()}
    # cuts under the 4 s lease are repaired from the writers' 1000-step history; ugv3's 5 s cut outlived it (the
    # ground dropped ugv3's participant and its unacknowledged samples): lost for good, ~250 beyond the others'
    # (all three lost the 256 kbit/s and the final cut alike)
    assert lost["/ugv3/odom"] > lost["/ugv1/odom"] + 100, lost
    assert all(c["recorded_ground"] > 0 for c in f["counts"].values() if c["published"] > 0)   # estop: none sent


def test_links_formation_recovers(campaign):
    _recovered(campaign("links"))       # over the 2 s before the 256 kbit/s limit, 12.5 s after the last cut


def test_ground_limited_to_256_kbit_no_stale_command(campaign):
    limited = campaign("links")["faults"][4]
    assert limited["name"] == "ground link 256 kbit/s"
    _no_stale_command(limited, observer=False)      # moved only on samples under leader_hold_s old


def test_robot_hosts_end_on_their_own_when_phase_done_is_lost(campaign):
    """The ground station's link down from 2 s before the end: its phase DONE reaches no robot host, which
    ends (exit 0) on the ground station leaving after Task 2, holding zero until then."""
    f = campaign("links")
    final = f["faults"][5]
    for r in NAMES:
        h = f["hosts"][r]
        assert h["status"] == 0 and h["exit"] == 0 and h["ended_by"] == "ground_left", (r, h)
    _no_stale_command(final)
    for r, x in final["robots"].items():
        assert x["commands"]["held"] > 0, (r, x["commands"])
        _zero_on_the_hold_rule(f, x["commands"], r)


def test_robot_host_killed_and_restarted_rejoins(campaign):
    f = campaign("restart")
    fault = f["faults"][0]
    assert fault["rejoined"] and fault["killed_pids"]
    _hosts_ok(f, allow=("ugv2", "ground"))     # the killed run of ugv2 has no verdict; its restart (ugv2_1) has
    _ground_diverged_by(f, tuple(NAMES))      # ugv2 stood while its host restarted (~5-17 s: the load)
    _no_stale_command(fault)
    _own_record_complete(f)              # ugv2: the killed run's bag counts as what it published
    assert f["realtime_factor"]["ugv2"] is not None       # the restarted plant stepped: odometry in its own bag
    assert f["counts"]["/ugv2/odom"]["recorded_ground"] > 0


def test_partial_access_ugv1_cut_others_predict_then_hold(campaign):
    f = campaign("partial_cut")
    _hosts_ok(f, allow=("ground",))
    _ground_diverged_by(f, tuple(NAMES))     # all three stood: ugv1 cut, the others behind its relay
    fault = f["faults"][0]
    _no_stale_command(fault)
    for r in ("ugv2", "ugv3"):           # through ugv1 only: a bounded prediction, then zero at leader_hold_s
        c = fault["robots"][r]["commands"]
        assert c["held"] > 0 and c["age_at_zero_s"] is not None, (r, c)
        _zero_on_the_hold_rule(f, c, r)
        assert math.isfinite(c["max_abs_v"])
    for r, x in fault["robots"].items():    # ugv1 directly, the others through its relay: the leader back at each
        assert x["recovery"]["leader_back_s"] is not None, (r, x["recovery"])
    counts = f["counts"]
    assert counts["/ugv2/leader_relay"]["published"] > 0 and counts["/ugv1/leader_relay"]["published"] > 0
    _own_record_complete(f)
    _latency_on_the_host_clock(f)


def test_partial_access_formation_recovers(campaign):
    _recovered(campaign("partial_cut"))


def test_robot_hosts_stop_naming_the_ground_station_killed_mid_run(campaign):
    """The ground station SIGKILLed 1 s into Task 2: each robot host holds zero, then, the ground still gone
    after --ground-lost-s (3 s here), stops with 4 (NODE_FAILURE) naming the ground station and when it left."""
    f = campaign("ground_killed")
    fault = f["faults"][0]
    assert fault["killed_pids"]
    for r in NAMES:
        h = f["hosts"][r]
        assert h["status"] == 4 and h["exit"] == 4 and h["ended_by"] is None, (r, h)
        assert len(h["reasons"]) == 1 and "(the ground station): the ground station left mid-run (" in h["reasons"][0]
        assert "s into Task 2 (of 20 s)" in h["reasons"][0], h["reasons"]
        c = fault["commands"][r]
        assert c["n"] > 0 and c["held"] > 0, (r, c)             # it held zero until its supervisor stopped it
        assert c["stale_nonzero"] == 0 and c["held_max_abs_v"] == 0.0 and c["held_max_abs_w"] == 0.0, (r, c)
        assert c["max_age_nonzero_s"] <= HOLD_S + MARGIN_S, (r, c)
