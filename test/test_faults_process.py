"""Process faults on Sec. 7.1 Case 2 (issue #13, first table): the supervisor's verdicts.

Each test starts ``run_scenario.sh`` on a trimmed copy of ``sim_case2.yaml``
(deployment tolerance 0.5 m, Task 2 of 20 s: long enough that no run can end
before its fault), waits until the run is observed mid-run (a progress line at
t >= 1 s), injects one fault and asserts: the exit status, the one-line
verdict naming the node, every robot commanded to zero (a probe node sees
``true`` latched on every ``/<r>/estop``; the plant logged each brake and,
where it still runs, the supervisor saw zero-velocity odometry of every robot),
no process left (no live process in any of the run's process groups, none
whose command line names the run's directory), and a readable bag. No timing
is asserted: the time from the fault to the verdict is printed (``-s``) for the
record.
"""
from __future__ import annotations

import copy
import itertools
import json
import os
import re
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Optional

import pytest
import yaml

from fault_util import ProbeNode
from graph_util import REPO, SCRIPTS, graph_env, processes_matching, require_graph, stop_group, wait_for

CASE2 = REPO / "config" / "sim_case2.yaml"
ROBOTS = ("ugv1", "ugv2", "ugv3")


@pytest.fixture(autouse=True)
def _graph():
    require_graph()


def trimmed(tmp: Path, duration: float = 20.0) -> Path:
    cfg = copy.deepcopy(yaml.safe_load(CASE2.read_text()))
    cfg["deployment"]["tolerance_m"] = 0.5
    cfg["tvf"]["duration_s"] = duration
    path = tmp / "case2_trimmed.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


class Run:
    """run_scenario.sh as a child, its output lines collected with their arrival times."""

    def __init__(self, config: Path, out: Path, *args: str, env: Optional[dict] = None) -> None:
        self.out = out
        self.env = env or graph_env()
        self.proc = subprocess.Popen([str(SCRIPTS / "run_scenario.sh"), str(config), "--out", str(out), *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=self.env)
        self.lines: list[tuple[float, str]] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append((time.time(), line.rstrip("\n")))

    @property
    def text(self) -> str:
        return "\n".join(l for _, l in self.lines)

    def pid_of(self, label: str) -> int:
        assert wait_for(lambda: f"] {label} (pid " in self.text or f"] {label} -> " in self.text, 120), self.text
        return int(re.search(rf"\] {re.escape(label)}(?: -> \S+)? \(pid (\d+)\)", self.text).group(1))

    def pids(self) -> list[int]:
        return [int(p) for p in re.findall(r"\(pid (\d+)\)", self.text)]

    def mid_run(self, t_min: float = 1.0, timeout: float = 240.0) -> None:
        """Wait for a progress line at simulated t >= t_min (the run is under way, far from its end)."""
        def seen():
            return any(float(m.group(1)) >= t_min for _, l in self.lines
                       if (m := re.match(r"\[run\] t = +([0-9.]+) s", l)))
        assert wait_for(seen, timeout), self.text

    def wait(self, timeout: float = 240.0) -> int:
        try:
            return self.proc.wait(timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
            self._reader.join(10)

    def verdict(self) -> dict:
        return json.loads((self.out / "run.json").read_text())


class EstopProbe(ProbeNode):
    """Subscribed to every robot's latched estop topic."""

    def __init__(self, env: dict, robots: tuple[str, ...] = ROBOTS) -> None:
        self.robots = robots
        super().__init__(env, "estop_probe")

    def setup(self) -> None:
        from std_msgs.msg import Bool
        from uav_ugv_formation.ros.qos import ESTOP_QOS

        self.got: dict[str, bool] = {}
        self.subs = [self.node.create_subscription(Bool, f"/{r}/estop", lambda m, r=r: self.got.__setitem__(r, m.data),
                                                   ESTOP_QOS) for r in self.robots]

    def matched(self) -> bool:
        return all(s.get_publisher_count() > 0 for s in self.subs)


def group_alive(pgid: int) -> bool:
    from uav_ugv_formation.supervisor.procs import group_members
    return bool(group_members(pgid))


def assert_clean_stop(run: Run, rc: int, status: int, node: str, words: tuple[str, ...] = (),
                      probe: Optional[EstopProbe] = None, plant_alive: bool = True, row: str = "",
                      fault_wall: Optional[float] = None) -> dict:
    assert rc == status, run.text[-4000:]
    verdict_lines = [l for _, l in run.lines if l.startswith(f"[run] {run.verdict()['status_name']} (exit {status}): ")]
    assert verdict_lines and node in verdict_lines[0], run.text[-3000:]
    for w in words:
        assert w in verdict_lines[0], (w, verdict_lines[0])
    v = run.verdict()
    assert v["status"] == status and v["faults"] and v["faults"][0]["node"].startswith(node.split(" ")[0]), v
    # under the fault line, the blamed process's log: its path, then its last lines (each one a line of that log),
    # or that it is empty (a healthy node logs nothing until something happens)
    fault_log = Path(v["faults"][0]["log"])
    assert fault_log.parent == run.out / "logs" and fault_log.is_file(), v["faults"][0]
    i = next(i for i, (_, l) in enumerate(run.lines) if l.startswith("[run] FAULT at"))
    head = run.lines[i + 1][1]
    shown = [l[len("[run]   | "):] for _, l in itertools.takewhile(lambda x: x[1].startswith("[run]   | "),
                                                                        run.lines[i + 2:])]
    if head == f"[run]   logs/{fault_log.name} is empty":
        assert not shown, shown
    else:
        assert head == f"[run]   logs/{fault_log.name}, its last {len(shown)} lines:" and 1 <= len(shown) <= 8, \
            run.text[-3000:]
        logged = {re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", ln).strip()
                  for ln in fault_log.read_text(errors="replace").splitlines()}
        assert all(ln in logged or (ln.endswith("...") and any(x.startswith(ln[:-3]) for x in logged))
                   for ln in shown), (shown, run.text[-3000:])
    # every robot commanded to zero
    assert v["estop"] is not None and v["estop"]["subscribers"] >= len(ROBOTS), v
    if probe is not None:
        assert wait_for(lambda: all(probe.got.get(r) is True for r in ROBOTS), 30), probe.got
    if plant_alive:
        plant = run.out / "logs" / "ugv_plant.log"
        assert sorted(v["estop"]["zero_velocity_seen"]) == list(ROBOTS), (
            v["estop"], v["killed"], v["processes"].get("ugv_plant"), run.text[-3000:],
            plant.read_text()[-2000:] if plant.is_file() else "no plant log")
        log = plant.read_text()
        for r in ROBOTS:
            assert f"estop: {r} braked to zero velocity" in log, log[-2000:]
    # no process left
    for pid in run.pids():
        assert wait_for(lambda pid=pid: not group_alive(pid), 30), (pid, processes_matching(str(run.out)))
    assert wait_for(lambda: not processes_matching(str(run.out)), 30), processes_matching(str(run.out))
    # the bag is readable (complete, or truncated and still read)
    from uav_ugv_formation.bag.reader import open_bag
    bag = open_bag(run.out / "bag")
    assert sum(t.count for t in bag.topics.values()) > 0
    if fault_wall is not None:
        detected = v["faults"][0]["detected_unix_s"]
        exited = run.lines[-1][0]
        print(f"\n[measure] {row}: fault -> verdict {detected - fault_wall:.2f} s wall, "
              f"fault -> exit {exited - fault_wall:.2f} s; {verdict_lines[0]}")
    return v


def _kill_and_judge(tmp_path, label: str, sig: int, mode: str, status: int, node: str, words: tuple[str, ...],
                    plant_alive: bool = True, row: str = "") -> dict:
    config = trimmed(tmp_path)
    run = Run(config, tmp_path / "run", "--mode", mode)
    probe = EstopProbe(run.env)
    try:
        pid = run.pid_of(label)
        assert wait_for(probe.matched, 120), "the probe never matched the supervisor's estop publishers"
        run.mid_run()
        fault_wall = time.time()
        os.killpg(pid, sig)
        rc = run.wait()
        return assert_clean_stop(run, rc, status, node, words, probe, plant_alive, row or label, fault_wall)
    finally:
        probe.close()
        if run.proc.poll() is None:
            run.proc.kill()


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_controller_killed_stops_the_run_and_zeroes_every_robot(tmp_path, mode):
    _kill_and_judge(tmp_path, "ugv1/formation_controller", signal.SIGKILL, mode, 4, "/ugv1/formation_controller",
                    ("exited during the run", "SIGKILL"), row=f"ugv1 controller killed, {mode}")


def test_shape_broadcaster_killed(tmp_path):
    _kill_and_judge(tmp_path, "efd_shape_broadcaster", signal.SIGKILL, "lockstep", 4, "/efd_shape_broadcaster",
                    ("SIGKILL",), row="shape broadcaster killed")


def test_leader_killed(tmp_path):
    _kill_and_judge(tmp_path, "quadrotor_leader", signal.SIGKILL, "lockstep", 4, "/quadrotor_leader",
                    ("SIGKILL",), row="leader killed")


def test_recorder_sigkilled_fails_as_recording_incomplete(tmp_path):
    v = _kill_and_judge(tmp_path, "recorder", signal.SIGKILL, "lockstep", 5, "/recorder",
                        ("recorder exited during the run", "SIGKILL"), row="recorder SIGKILLed")
    assert any("not closed cleanly" in r for r in v["reasons"]), v


def test_stalled_torque_loop_is_named_by_the_lockstep_watch(tmp_path):
    """A hung (SIGSTOPped) process: the step stalls past --stall-s; the verdict names the missing input."""
    v = _kill_and_judge(tmp_path, "ugv2/torque_controller", signal.SIGSTOP, "lockstep", 4, "/ugv2/torque_controller",
                        ("stalled", "/ugv2/wheel_torques"), row="ugv2 torque loop hung (SIGSTOP), lockstep")
    assert "stalled" in v["faults"][0]["why"]


def test_silent_leader_in_realtime_is_named(tmp_path):
    """Realtime: a leader hung past --silence-s (the broadcaster and controllers go on without it)."""
    _kill_and_judge(tmp_path, "quadrotor_leader", signal.SIGSTOP, "realtime", 4, "/quadrotor_leader",
                    ("no message on /leader/state",), row="leader hung (SIGSTOP), realtime")


def test_second_controller_of_a_robot_is_refused(tmp_path):
    config = trimmed(tmp_path)
    run = Run(config, tmp_path / "run", "--mode", "realtime")
    probe = EstopProbe(run.env)
    dup = None
    try:
        run.pid_of("ugv1/formation_controller")
        assert wait_for(probe.matched, 120)
        run.mid_run()
        dup = subprocess.Popen([str(SCRIPTS / "run_formation_controller.sh"), "--ns", "ugv1", "--scenario", str(config),
                                "--mode", "realtime"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               env=run.env, start_new_session=True)
        fault_wall = time.time()
        rc = run.wait()
        v = assert_clean_stop(run, rc, 4, "/ugv1/formation_controller", ("duplicate", f"pid {dup.pid}"), probe,
                              row="second ugv1 formation controller", fault_wall=fault_wall)
        why = v["faults"][0]["why"]     # seen first as a second node of the name, or as a second publisher
        assert "2 nodes named /ugv1/formation_controller" in why or "2 publishers on /ugv1/cmd_vel" in why, why
    finally:
        probe.close()
        if dup is not None:
            stop_group(dup)
        if run.proc.poll() is None:
            run.proc.kill()


def test_ctrl_c_after_the_end_still_writes_the_summary(tmp_path):
    config = trimmed(tmp_path, duration=1.0)
    run = Run(config, tmp_path / "run")
    try:
        assert wait_for(lambda: "[run] end of the run at" in run.text, 240), run.text
        run.proc.send_signal(signal.SIGINT)
        rc = run.wait()
    finally:
        if run.proc.poll() is None:
            run.proc.kill()
    assert rc == 130, run.text
    s = json.loads((run.out / "summary.json").read_text())
    assert s["source"] == "ros_graph" and s["deployment"]["switch_time_s"] > 0
    assert run.verdict()["interrupted"] is True
    assert wait_for(lambda: not processes_matching(str(run.out)), 30), processes_matching(str(run.out))
