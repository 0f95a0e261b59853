"""run_scenario.sh with a ``ros2`` CLI on PATH (issue #13, item 9): the stop path must not depend on the wrapper.

``test/ros2_standin/ros2`` behaves as ros2run's ``run_executable`` (the node
is the wrapper's child, in its process group; SIGINT to the wrapper is
swallowed, SIGTERM kills only the wrapper). Before the supervisor, with the
real CLI: "recorded 0/24076 ... MISMATCH", exit 0, the recorder left running.
"""
from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import pytest

from graph_util import REPO, graph_env, processes_matching, require_graph, wait_for
from test_faults_process import ROBOTS, Run, group_alive, trimmed

# UAV_TEST_ROS2_BIN: a folder with another `ros2` (e.g. the real ros2cli) to run these tests against
STANDIN = Path(os.environ.get("UAV_TEST_ROS2_BIN") or REPO / "test" / "ros2_standin")


@pytest.fixture(autouse=True)
def _graph():
    require_graph()


def standin_env() -> dict:
    env = graph_env()
    env["PATH"] = f"{STANDIN}{os.pathsep}{env['PATH']}"
    return env


def wrapped_nodes() -> list[str]:
    return [c for c in processes_matching(" run uav_ugv_formation ") if "pgrep" not in c]


def assert_nothing_left(run: Run) -> None:
    for pid in run.pids():
        assert wait_for(lambda pid=pid: not group_alive(pid), 30), pid
    assert wait_for(lambda: not processes_matching(str(run.out)), 30), processes_matching(str(run.out))


def test_complete_run_through_ros2_run_records_everything(tmp_path):
    run = Run(trimmed(tmp_path, duration=1.0), tmp_path / "run", env=standin_env())
    try:
        assert wait_for(lambda: len(wrapped_nodes()) >= 10, 120), wrapped_nodes()   # recorder + 9 nodes, wrapped
        rc = run.wait()
    finally:
        if run.proc.poll() is None:
            run.proc.kill()
    assert rc == 0, run.text[-3000:]
    counts = json.loads((run.out / "counts.json").read_text())
    # 16 topics of the control loop and the 3-D view's four (ros.topics.VIZ_TOPICS: --viz all by default)
    assert len(counts) == 20 and all(c["published"] == c["recorded"] > 0 for c in counts.values()), counts
    assert "MISMATCH" not in run.text and (run.out / "bag" / "metadata.yaml").is_file()
    assert_nothing_left(run)


def test_ctrl_c_through_ros2_run_stops_every_node_and_closes_the_bag(tmp_path):
    run = Run(trimmed(tmp_path), tmp_path / "run", env=standin_env())
    try:
        run.mid_run(2.0)
        run.proc.send_signal(signal.SIGINT)
        rc = run.wait()
    finally:
        if run.proc.poll() is None:
            run.proc.kill()
    assert rc == 130, run.text[-3000:]
    assert (run.out / "bag" / "metadata.yaml").is_file()
    rec = json.loads((run.out / "bag" / "recording_summary.json").read_text())
    assert rec["complete"] and rec["written"] > 0
    assert_nothing_left(run)


def test_a_node_killed_behind_ros2_run_is_named(tmp_path):
    run = Run(trimmed(tmp_path), tmp_path / "run", "--mode", "lockstep", env=standin_env())
    try:
        wrapper = run.pid_of("ugv2/torque_controller")
        run.mid_run(1.0)
        from uav_ugv_formation.supervisor.procs import group_members
        node = [p for p in group_members(wrapper) if p != wrapper]
        assert len(node) == 1, group_members(wrapper)
        fault = time.time()
        os.kill(node[0], signal.SIGKILL)              # the node itself; its wrapper exits 256 - 9
        rc = run.wait()
    finally:
        if run.proc.poll() is None:
            run.proc.kill()
    assert rc == 4, run.text[-3000:]
    v = run.verdict()
    assert v["faults"][0]["node"] == "/ugv2/torque_controller" and "through ros2 run" in v["faults"][0]["why"], v
    assert sorted(v["estop"]["zero_velocity_seen"]) == list(ROBOTS)
    print(f"\n[measure] node killed behind ros2 run: fault -> verdict {v['faults'][0]['detected_unix_s'] - fault:.2f} s")
    assert_nothing_left(run)
