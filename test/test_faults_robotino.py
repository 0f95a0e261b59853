"""Process faults of a run through Robotino bridges (``run_scenario.sh --robots rest-emulator``).

Sec. 7.2 Experiment 2 (three bridges, three emulated robots, realtime); once the run is
observed mid-deployment (a progress line at t >= 4 s: every robot is driving), one fault
is injected and the unified supervisor's verdict is asserted: the exit status, the
one-line verdict naming the process, the estop (a probe node sees ``true`` latched on
every ``/<r>/estop``; each surviving bridge logged that it latched zero and its robot's
odometry showed zero velocity before the bridges were stopped), the emulated robots'
state at the end (read from the emulator's ``--stats`` file: each stands still, its
last omnidrive POST is zero, except the robot whose bridge was killed, which its own
500 ms motor timeout stopped), no process left, and a readable bag holding the estop.
No timing is asserted: the time from the fault to the verdict is printed (``-s``).
"""
from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

from graph_util import REPO, processes_matching, wait_for
from test_faults_process import EstopProbe, Run, _graph, group_alive  # noqa: F401 (_graph: the autouse fixture)

EXP2 = REPO / "config" / "robotino_exp2.yaml"
ROBOTS = ("robotino1", "robotino2", "robotino3")


def _emulated(out: Path, verdict: dict) -> dict[str, dict]:
    """Each robot's final state from the emulator's --stats file (robot name -> stats of its port)."""
    stats = json.loads((out / "emulator_stats.json").read_text())
    return {r: stats[str(port)] for r, (_host, port) in verdict["endpoints"].items()}


def _faulted_run(tmp_path, label: str, sig: int, *args: str) -> tuple[Run, int, float, EstopProbe]:
    run = Run(EXP2, tmp_path / "run", "--robots", "rest-emulator", *args)
    probe = EstopProbe(run.env, ROBOTS)
    try:
        pid = run.pid_of(label)
        assert wait_for(probe.matched, 120), "the probe never matched the supervisor's estop publishers"
        run.mid_run(4.0)
        fault_wall = time.time()
        os.killpg(pid, sig)
        rc = run.wait(300)
        assert wait_for(lambda: all(probe.got.get(r) is True for r in ROBOTS), 30), probe.got
        return run, rc, fault_wall, probe
    finally:
        probe.close()
        if run.proc.poll() is None:
            run.proc.kill()


def _judge(run: Run, rc: int, fault_wall: float, status: int, node: str, words: tuple[str, ...], row: str) -> dict:
    assert rc == status, run.text[-4000:]
    v = run.verdict()
    lines = [l for _, l in run.lines if l.startswith(f"[run] {v['status_name']} (exit {status}): ")]
    assert lines and lines[0].split(": ", 1)[1].startswith(node), run.text[-3000:]
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert v["faults"][0]["node"] == node and v["estop"] is not None, v
    # no process left
    for pid in run.pids():
        assert wait_for(lambda pid=pid: not group_alive(pid), 30), (pid, processes_matching(str(run.out)))
    assert wait_for(lambda: not processes_matching(str(run.out)), 30), processes_matching(str(run.out))
    # the bag is readable and holds the estop of every robot
    from uav_ugv_formation.bag.reader import open_bag

    bag = open_bag(run.out / "bag")
    for r in ROBOTS:
        assert bag.topics[f"/{r}/estop"].count == 1, {t: i.count for t, i in bag.topics.items()}
    print(f"\n[measure] {row}: fault -> verdict {v['faults'][0]['detected_unix_s'] - fault_wall:.2f} s wall, "
          f"fault -> exit {run.lines[-1][0] - fault_wall:.2f} s; {lines[0]}")
    return v


def _still(run: Run, v: dict, row: str, unbridged: str = "") -> dict[str, dict]:
    """Every robot stands still at the end; each robot's last POST is zero, but ``unbridged``'s (its bridge
    died driving it, its own motor timeout stopped it); how long after the estop each moved is printed."""
    emu = _emulated(run.out, v)
    for r in ROBOTS:
        final = emu[r]["final"]
        assert final["twist"] == [0.0, 0.0, 0.0] and final["setpoint"] == [0.0, 0.0, 0.0], (r, final)
        if r == unbridged:
            assert final["motor_timeouts"] >= 1, (r, final)
        else:
            assert final["last_post_body"] == [0.0, 0.0, 0.0], (r, final)
        assert emu[r]["rejected"] == 0, (r, emu[r])
        moved = final["moving_until_unix_s"]
        print(f"[measure] {row}: {r} stood still {moved - v['estop']['sent_unix_s']:+.2f} s after the estop "
              f"(last non-zero POST {final['last_nonzero_post_unix_s'] - v['estop']['sent_unix_s']:+.2f} s)")
    return emu


def test_bridge_killed_mid_run_stops_the_run_and_zeroes_the_other_robots(tmp_path):
    run, rc, fault_wall, _ = _faulted_run(tmp_path, "robotino1/robotino_bridge", signal.SIGKILL)
    v = _judge(run, rc, fault_wall, 4, "/robotino1/robotino_bridge", ("exited during the run", "SIGKILL"),
               "robotino1 bridge killed")
    assert sorted(v["estop"]["zero_velocity_seen"]) == ["robotino2", "robotino3"], v["estop"]
    for r in ("robotino2", "robotino3"):
        log = (run.out / "logs" / f"{r}_robotino_bridge.log").read_text()
        assert "estop ENGAGED: zero latched" in log and "zero sent to the robot" in log, log[-2000:]
    assert v["processes"]["robotino1/robotino_bridge"]["status"] == -signal.SIGKILL
    assert all(p["status"] == 0 for k, p in v["processes"].items() if k != "robotino1/robotino_bridge"), v["processes"]
    _still(run, v, "robotino1 bridge killed", unbridged="robotino1")


def test_hung_bridge_is_named_by_its_silent_odometry(tmp_path):
    """A bridge SIGSTOPped: its robot stops by its own timeout; /<r>/odom silent past --silence-s names it."""
    run, rc, fault_wall, _ = _faulted_run(tmp_path, "robotino2/robotino_bridge", signal.SIGSTOP, "--silence-s", "3")
    v = _judge(run, rc, fault_wall, 4, "/robotino2/robotino_bridge", ("no message on /robotino2/odom",),
               "robotino2 bridge hung (SIGSTOP)")
    assert {"robotino1", "robotino3"} <= set(v["estop"]["zero_velocity_seen"]), v["estop"]
    _still(run, v, "robotino2 bridge hung")


def test_emulated_robots_killed_fail_the_run_naming_them(tmp_path):
    run, rc, fault_wall, _ = _faulted_run(tmp_path, "robotino_emulator", signal.SIGKILL)
    _judge(run, rc, fault_wall, 4, "robotino_emulator", ("exited during the run", "SIGKILL"),
           "emulated robots killed")
    assert not (run.out / "emulator_stats.json").exists()        # killed: it wrote nothing
    for r in ROBOTS:                                             # every bridge latched zero and then exited
        log = (run.out / "logs" / f"{r}_robotino_bridge.log").read_text()
        assert "estop ENGAGED: zero latched" in log, log[-2000:]
