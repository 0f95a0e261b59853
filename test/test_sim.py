"""Batch simulator on Sec. 7.1: deployment ends on the curve, Case 2 beats Case 1, JSON layout."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uav_ugv_formation.core.scenario import load_scenario
from uav_ugv_formation.core.sim import simulate

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config"


@pytest.fixture(scope="module")
def results():
    return {c: simulate(load_scenario(CONFIG / f"sim_case{c}.yaml")) for c in (1, 2)}


def test_deployment_ends_with_every_robot_on_the_curve(results):
    for res in results.values():
        sc = res.scenario
        assert res.switched_by == "tolerance"
        assert 0 < res.switch_time_s < sc.time_limit_s
        for name in sc.robot_names:
            assert res.final_distance_m[name] < sc.tolerance_m          # true distance to the curve
            h = res.column(name, "h")
            phase = res.robots[name][:, 1]
            assert abs(h[phase == 1][-1]) < abs(h[0]) * 0.05            # H decayed during deployment


def test_case2_tracks_better_than_case1(results):
    t1, t2 = results[1].table2(), results[2].table2()
    for r1, r2 in zip(t1, t2):
        assert r2["mean_abs_ex"] < r1["mean_abs_ex"]
        assert r2["mean_abs_ey"] < r1["mean_abs_ey"]
        assert abs(r2["overshoot_ex"]) < abs(r1["overshoot_ex"])
    # Case 2 errors stay small over the whole TVF task.
    assert max(r["mean_abs_ex"] for r in t2) < 0.1


def test_task2_lasts_its_duration_and_follows_the_leader(results):
    res = results[2]
    mask = res.tvf_mask()
    t = res.t[mask]
    assert t[-1] - t[0] == pytest.approx(res.scenario.tvf_duration_s, abs=res.scenario.dt)
    # Robots stay on the moving formation: every robot within 0.5 m of its reference at the end.
    for name in res.scenario.robot_names:
        e = np.hypot(res.column(name, "e_x"), res.column(name, "e_y"))[mask]
        assert e[-50:].max() < 0.5


def test_cli_writes_the_summary_json(tmp_path):
    out = tmp_path / "case2.json"
    env = dict(os.environ, PYTHONPATH=str(REPO / "src" / "uav_ugv_formation") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-m", "uav_ugv_formation.cli.simulate", str(CONFIG / "sim_case2.yaml"),
                           "--json", str(out)], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "overshoot_ex" in proc.stdout and "paper" in proc.stdout
    data = json.loads(out.read_text())
    assert data["case"] == 2 and data["config"].endswith("sim_case2.yaml")
    assert data["ipf"]["degree"] == 4 and data["ipf"]["max_curve_distance_m"] < 0.01
    assert all(len(t) == 3 and t[0] + t[1] <= 4 for t in data["ipf"]["terms"])
    assert data["deployment"]["switch_time_s"] > 0
    assert set(data["deployment"]["final_distance_m"]) == {"ugv1", "ugv2", "ugv3"}
    for name in ("ugv1", "ugv2", "ugv3"):
        cell = data["tvf"][name]
        assert {"overshoot_ex", "overshoot_ey", "mean_abs_ex", "mean_abs_ey", "paper"} <= set(cell)
        assert cell["paper"]["mean_abs_ex"] in (0.14, 0.11, 0.16)
    assert data["paper_table2"]["mean_abs_ex"] == [0.14, 0.11, 0.16]


@pytest.mark.parametrize("name", ["robotino_exp1", "robotino_exp2"])
def test_robotino_experiments_deploy_and_track(name):
    res = simulate(load_scenario(CONFIG / f"{name}.yaml"))
    sc = res.scenario
    assert res.switched_by == "tolerance"
    # The switch uses the first-order estimate |H|/|∇H|, a few % below the true distance off a circle.
    assert max(res.final_distance_m.values()) < 1.1 * sc.tolerance_m
    summary = res.summary()
    assert summary["paper_table2"] is None          # Table 2 is for Sec. 7.1 only
    if sc.tvf_duration_s > 0:
        assert max(r["mean_abs_ex"] for r in res.table2()) < 0.05
        assert max(r["mean_abs_ey"] for r in res.table2()) < 0.05


# ---------------------------------------------------------------- pose-to-torque latency (realtime, emulated)
def test_seen_step_is_the_latest_odometry_never_older_than_before():
    from uav_ugv_formation.core.sim import seen_step
    assert seen_step(10, 5, 0) == 10          # no latency: this step
    assert seen_step(10, 5, 3) == 7           # 3 steps old
    assert seen_step(10, 8, 3) == 8           # never older than the one acted on before
    assert seen_step(2, -1, 5) == 0           # not before step 0
    assert seen_step(10, 5, -2) == 10         # a negative latency is none


def test_zero_latency_is_the_lockstep_run_exactly(results):
    sc = load_scenario(CONFIG / "sim_case2.yaml")
    res = simulate(sc, latency=lambda k: 0)
    for n in sc.robot_names:
        assert np.array_equal(res.robots[n], results[2].robots[n]), n


@pytest.fixture(scope="module")
def latency_runs():
    sc = load_scenario(CONFIG / "sim_case2.yaml")
    runs = {L: simulate(sc, latency=lambda k, L=L: L) for L in (2, 5)}
    runs["5 compensated"] = simulate(sc, latency=lambda k: 5, horizon=lambda k, lat: 5.0)
    return sc, runs


def _settles(sc, res, level=0.1, last_s=5.0):
    m = res.tvf_mask()
    n_last = int(round(last_s / sc.dt))
    return {n: float(np.hypot(res.column(n, "e_x"), res.column(n, "e_y"))[m][-n_last:].max()) for n in sc.robot_names}


def test_case2_tracks_through_40_ms_of_latency(latency_runs):
    """40 ms (2 steps) odometry-to-torque: Sec. 7.1 Case 2 stays bounded (bench/latency.py: up to 80 ms),
    with a lag of about speed x latency (5 m/s x 40 ms = 0.2 m; measured 0.22-0.25 m over the last 5 s)."""
    sc, runs = latency_runs
    assert runs[2].summary()["diverged"] is None
    worst = _settles(sc, runs[2])
    assert max(worst.values()) < 0.5, worst


def test_case2_diverges_at_100_ms_of_latency_and_says_so(latency_runs):
    """100 ms (5 steps): the Case-2 cascade (kinematic law with K_v = 5 over the K4 = 1.5 torque loop)
    falls into a saturated oscillation; the summary names every robot beyond tvf.max_error_m (exit 6)."""
    sc, runs = latency_runs
    s = runs[5].summary()
    assert s["diverged"], s["diverged"]
    assert all("exceeds tvf.max_error_m" in line for line in s["diverged"])
    named = {line.split(":")[0] for line in s["diverged"]}
    assert named and named <= set(sc.robot_names)


def test_predicting_the_pose_by_the_latency_restores_the_loop(latency_runs):
    """The same 100 ms, the controllers acting on the pose predicted 100 ms ahead (predict_pose): bounded
    again (measured 0.20-0.27 m over the last 5 s; the torque loop still acts on 100 ms old velocities)."""
    sc, runs = latency_runs
    res = runs["5 compensated"]
    assert res.summary()["diverged"] is None
    worst = _settles(sc, res)
    assert max(worst.values()) < 0.5, worst
