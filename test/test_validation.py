"""Scenarios that used to pass validation and then fail: each is refused at load, exit 2, one line naming the key.

Every row runs through the batch CLI (``uav-ugv-sim``) and through a node
(``formation_controller``, a real process that loads the scenario as every
node does). The bounds themselves are tested against their derivations
(``core/bounds.py``); the ROS name rule against rclpy's validators and rcl's
own argument parser.
"""
from __future__ import annotations

import copy
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from graph_util import REPO, executable, graph_env, require_graph
from uav_ugv_formation.core import bounds
from uav_ugv_formation.core.errors import ScenarioError
from uav_ugv_formation.core.expr import MAX_DEPTH, Expression
from uav_ugv_formation.core.scenario import load_scenario

BASE = yaml.safe_load((REPO / "config" / "sim_case2.yaml").read_text())


def _mutate(fn):
    cfg = copy.deepcopy(BASE)
    fn(cfg)
    return cfg


def _names(names):
    def f(c):
        c["robots"]["names"] = names
    return f


def _pose(i, pose):
    def f(c):
        c["robots"]["initial_poses"][i] = pose
    return f


# row: (mutation, key named, words of the reason)
ROWS = {
    "dt 1.0": (lambda c: c.update(dt=1.0), "dt", "too coarse"),
    "dt 1e-10": (lambda c: c.update(dt=1e-10), "dt", "must be >= 0.001"),
    "dt not whole microseconds": (lambda c: c.update(dt=0.0200001), "dt", "microseconds"),
    "tvf.duration_s 1e9": (lambda c: c["tvf"].update(duration_s=1e9), "tvf.duration_s", "steps, more than"),
    "name ugv__1": (_names(["ugv__1", "ugv2", "ugv3"]), "robots.names[0]", "'__'"),
    "name ügv1": (_names(["ugv1", "ügv1", "ugv3"]), "robots.names[1]", "ASCII"),
    "name 1ugv": (_names(["ugv1", "ugv2", "1ugv"]), "robots.names[2]", "digit"),
    "two robots at the same pose": (_pose(1, [-5.4, 15.96, 0.0]), "robots.initial_poses[1]", "footprints"),
    "a pose at x = 2e6": (_pose(2, [2e6, 7.36, 1.58]), "robots.initial_poses[2]", "farther than Task 1"),
    # fail only on (1.9, 2.1) s and (2.1, 2.3) s: between the points the old checks sampled
    "leader expression failing at t > 1 s": (
        lambda c: c["leader"]["reference"]["pieces"][0].update(x="10 + 5*t + sqrt(abs(t - 2) - 0.1) - sqrt(1.9)"),
        "leader.reference.pieces[0].x", "fails at t=1.9"),
    "time_variation failing at t > 1 s": (
        lambda c: c["shape"]["time_variation"].update(C=["-sin(0.05*pi*t)", "sqrt(abs(t - 2.2) - 0.1) - sqrt(2.1)"]),
        "shape.time_variation.C[1]", "fails at t=2.1"),
    "time_variation overflowing": (
        lambda c: c["shape"]["time_variation"].update(C=["-sin(0.05*pi*t)", "1e-300*10**(20*t)"]),
        "shape.time_variation.C[1]", ""),
    "expression nested 3000 deep": (
        lambda c: c["shape"]["time_variation"].update(C=["-" * 3000 + "t", "0"]),
        "shape.time_variation.C[0]", "nested"),
    "expression 3000 terms": (
        lambda c: c["shape"]["time_variation"].update(C=["+".join(["0*t"] * 1000), "0"]),
        "shape.time_variation.C[0]", "nested"),
    "limit above the odometry range": (lambda c: c["robots"].update(limits={"v_max": 150.0}),
                                       "robots.limits.v_max", "< 100"),
    "negative error bound": (lambda c: c["tvf"].update(max_error_m=-1.0), "tvf.max_error_m", "> 0"),
}


def _write(tmp_path, cfg) -> Path:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(cfg, allow_unicode=True))
    return path


def _one_line(stderr: str) -> str:
    lines = [line for line in stderr.strip().splitlines() if line.strip()]
    assert len(lines) == 1, stderr[-2000:]
    assert "Traceback" not in stderr
    assert len(lines[0]) < 400, lines[0]
    return lines[0]


@pytest.mark.parametrize("row", sorted(ROWS))
def test_batch_cli_refuses_at_load(tmp_path, row):
    fn, key, reason = ROWS[row]
    path = _write(tmp_path, _mutate(fn))
    env = dict(os.environ, PYTHONPATH=str(REPO / "src" / "uav_ugv_formation") + os.pathsep
               + os.environ.get("PYTHONPATH", ""))
    p = subprocess.run([sys.executable, "-m", "uav_ugv_formation.cli.simulate", str(path), "--quiet"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 2, (p.stdout[-500:], p.stderr[-2000:])
    line = _one_line(p.stderr)
    assert f"{key}:" in line and reason in line, line
    assert p.stdout == ""                    # refused before simulating anything


NODE_ROWS = ["dt 1.0", "dt 1e-10", "tvf.duration_s 1e9", "name ugv__1", "name ügv1", "two robots at the same pose",
             "a pose at x = 2e6", "time_variation failing at t > 1 s", "expression nested 3000 deep"]


@pytest.mark.parametrize("row", NODE_ROWS)
def test_node_refuses_at_load(tmp_path, row):
    require_graph()
    fn, key, reason = ROWS[row]
    path = _write(tmp_path, _mutate(fn))
    p = subprocess.run([str(executable("formation_controller")), "--ros-args", "-r", "__ns:=/ugv3",
                        "-p", f"scenario:={path}"], capture_output=True, text=True, timeout=300, env=graph_env())
    assert p.returncode == 2, (p.stdout[-500:], p.stderr[-2000:])
    line = _one_line(p.stderr)
    assert "bad scenario" in line and f"{key}:" in line and reason in line, line


@pytest.mark.parametrize("param, value", [("mode", "foo"), ("case", "7"), ("invalid_wait_s", "-1.0")])
def test_node_refuses_a_bad_parameter_before_loading_the_scenario(tmp_path, param, value):
    """The scenario path does not exist: the message names the parameter, so it was checked first."""
    require_graph()
    for exe in ("ugv_plant", "quadrotor_leader", "efd_shape_broadcaster", "formation_controller", "torque_controller"):
        p = subprocess.run([str(executable(exe)), "--ros-args", "-r", "__ns:=/ugv1", "-p", f"{param}:={value}",
                            "-p", f"scenario:={tmp_path / 'missing.yaml'}"],
                           capture_output=True, text=True, timeout=120, env=graph_env())
        assert p.returncode == 2, (exe, p.stderr[-1000:])
        line = _one_line(p.stderr)
        assert "bad parameter" in line and f"{param}:" in line and "missing.yaml" not in line, (exe, line)


# ----------------------------------------------------------------------------- the rules themselves
NAMES = ["ugv1", "ugv__1", "ügv1", "ugv_", "_ugv", "1ugv", "u", "robotino_3", "a" * 64, "a" * 65, "ugv-1", "ugv 1",
         "UGV1", "x__", "__x", "ugv.1", "ugv/1", "", "ugv\t1", "ü", "robot_01_a"]


@pytest.mark.parametrize("name", NAMES)
def test_name_rule_is_ros_own(name):
    """Our rule refuses exactly what rclpy's validators or rcl's argument parser refuse (up to our 64-char cap)."""
    require_graph()
    from rclpy.utilities import remove_ros_args
    from rclpy.validate_full_topic_name import validate_full_topic_name
    from rclpy.validate_namespace import validate_namespace
    ours = bounds.ros_name_problem(name) is None
    try:
        validate_namespace(f"/{name}")
        validate_full_topic_name(f"/{name}/wheel_torques")
        # rcl prints one warning line for a rejected remap rule on stderr; the result is what counts
        remove_ros_args(["x", "--ros-args", "-r", f"__ns:=/{name}"])
        ros = bool(name)
    except Exception:
        ros = False
    assert ours == (ros and len(name) <= bounds.MAX_NAME_LENGTH), (name, ours, ros)


def test_dt_bound_is_the_fastest_loop_of_sec71():
    sc = load_scenario(REPO / "config" / "sim_case2.yaml")
    v = bounds.reference_speed(sc)
    rates = bounds.loop_rates(sc, v)
    # the leader's roll/pitch PID: kp = 400 (omega_n = 20), kp td = 32 = 2 zeta omega_n with zeta 0.8
    assert rates["leader PID phi (48)"] == pytest.approx(20.0)
    # the Task-2 lateral loop of (24): s^2 + k K_th s + v k K_y, k = v + K_v: complex roots, |lambda| = sqrt(v k K_y)
    g = sc.tvf_gains
    assert rates[next(r for r in rates if r.startswith("tvf lateral"))] == pytest.approx(
        math.sqrt(v * (v + g.K_v) * g.K_y))
    # the reference speed bound is above what the robots actually reach (10.0 m/s, Case 2)
    assert 10.0 < v < 12.0
    assert max(rates.values()) * 0.05 == pytest.approx(1.0)      # so dt <= 0.05 s
    for dt, ok in ((0.05, True), (0.051, False)):
        cfg = copy.deepcopy(BASE)
        cfg["dt"] = dt
        if ok:
            load_scenario(cfg)
        else:
            with pytest.raises(ScenarioError, match="dt: .*dt <= 0.05 s"):
                load_scenario(cfg)


def test_step_limit_and_footprint_and_reach_at_their_edges():
    cfg = copy.deepcopy(BASE)
    cfg["tvf"]["duration_s"] = bounds.MAX_STEPS * 0.02 - 30.0 + 0.1     # 5 steps above the limit
    with pytest.raises(ScenarioError, match=r"tvf.duration_s: .*200005 steps"):
        load_scenario(cfg)
    sc = load_scenario(BASE)
    assert sc.footprint_radius_m == pytest.approx(math.hypot(0.32, 0.1))
    d = sc.ugv.d
    # two robots with axles exactly 2 r apart pass, a millimetre closer fails
    for gap, ok in ((2 * sc.footprint_radius_m + 1e-3, True), (2 * sc.footprint_radius_m - 1e-3, False)):
        cfg = copy.deepcopy(BASE)
        x0, y0, th = cfg["robots"]["initial_poses"][0]
        cfg["robots"]["initial_poses"][1] = [x0, y0 + gap, th]            # same heading: axles differ by gap too
        if ok:
            load_scenario(cfg)
        else:
            with pytest.raises(ScenarioError, match=r"robots.initial_poses\[1\]"):
                load_scenario(cfg)
    assert d == 0.05
    reach = sc.deployment.force_max * sc.time_limit_s
    assert reach == 150.0
    cfg = copy.deepcopy(BASE)
    cfg["robots"]["initial_poses"][2] = [11.52 + 160.0, 7.36, 1.58]       # > 150 m from the curve
    with pytest.raises(ScenarioError, match=r"robots.initial_poses\[2\]: .*150 m"):
        load_scenario(cfg)
    cfg["robots"]["initial_poses"][2] = [11.52 + 100.0, 7.36, 1.58]       # far, but reachable
    load_scenario(cfg)


def test_error_bound_is_the_equivalent_radius():
    sc = load_scenario(BASE)
    # the t = 0 curve of Sec. 7.1: area of the EFD curve, pi * sum_k k (A_k D_k - B_k C_k)
    A, B, C, D = (np.array(BASE["shape"]["efd"][k]) for k in "ABCD")
    area = math.pi * sum((k + 1) * (A[k] * D[k] - B[k] * C[k]) for k in range(2))
    assert sc.max_error_m == pytest.approx(math.sqrt(abs(area) / math.pi), rel=1e-3)
    assert 3.3 < sc.max_error_m          # Case 1's largest error passes


def test_expression_limits():
    assert Expression("-" * MAX_DEPTH + "t")           # a chain within the limit is fine
    with pytest.raises(ScenarioError, match="nested"):
        Expression("-" * (MAX_DEPTH + 1) + "t")
    e = Expression("log(2 - t)", "k")
    e.check_range(np.linspace(0, 1.5, 76))
    with pytest.raises(ScenarioError, match=r"k: expression 'log\(2 - t\)' fails at t=2"):
        e.check_range(np.linspace(0, 3, 151))
    with pytest.raises(ScenarioError, match="not finite"):
        Expression("1e308*10*t", "k")(1.0)


def test_leader_refuses_a_task_time_rate_below_one():
    """task_time_max_rate < 1 could never catch up with the mission clock (core.task_clock): exit 2, named."""
    require_graph()
    p = subprocess.run([str(executable("quadrotor_leader")), "--ros-args", "-p", "task_time_max_rate:=0.5",
                        "-p", f"scenario:={REPO / 'config' / 'sim_case2.yaml'}"],
                       capture_output=True, text=True, timeout=120, env=graph_env())
    assert p.returncode == 2, p.stderr[-1000:]
    assert "task_time_max_rate" in _one_line(p.stderr), p.stderr[-1000:]
