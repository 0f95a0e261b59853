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
