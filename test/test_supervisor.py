"""The supervisor's decisions without ROS: progress verdicts, exit statuses, duplicates, counts, CLI, progress line."""
from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import json
import time

import pytest

from uav_ugv_formation.core.status import ExitStatus, most_severe
from uav_ugv_formation.supervisor.dupes import allowed_publishers, duplicate_nodes, extra_publishers, fqn
from uav_ugv_formation.supervisor.procs import Proc, describe_exit, group_members, node_status, stop_group
from uav_ugv_formation.supervisor.progress import Progress
from uav_ugv_formation.supervisor.watch import ProgressWatch, Watched

DT = 0.02
DT_NS = 20_000_000
CHAIN = [Watched("/clock", "/ugv_plant"), Watched("/ugv1/odom", "/ugv_plant"),
         Watched("/leader/state", "/quadrotor_leader"), Watched("/formation/shape", "/efd_shape_broadcaster"),
         Watched("/ugv1/cmd_vel", "/ugv1/formation_controller"), Watched("/ugv1/wheel_torques", "/ugv1/torque_controller")]


def feed(w: ProgressWatch, k: int, wall: float, skip: tuple[str, ...] = ()) -> None:
    """Every topic of step k at `wall`, except those in skip."""
    for x in CHAIN:
        if x.topic not in skip:
            w.record(x.topic, k * DT_NS, wall)


def first_fault(w: ProgressWatch, start: float, end: float, period: float = 0.1):
    """Check every period from start to end; (time, fault) of the first verdict, or (None, None)."""
    n = 0
    while start + n * period <= end + 1e-9:
        f = w.check(start + n * period)
        if f is not None:
            return start + n * period, f
        n += 1
    return None, None


def test_lockstep_stall_names_the_first_missing_input_of_the_step():
    w = ProgressWatch(CHAIN, DT, "lockstep", stall_s=4.0, silence_s=4.0, started_wall=0.0)
    for k in range(10):
        feed(w, k, 1.0 + 0.01 * k)
        assert w.check(1.0 + 0.01 * k) is None
    # step 10: odometry, leader, shape in; ugv1's controller never answers
    feed(w, 10, 1.2, skip=("/ugv1/cmd_vel", "/ugv1/wheel_torques"))
    when, f = first_fault(w, 1.3, 10.0)
    assert when == pytest.approx(5.3) and f.node == "/ugv1/formation_controller" and f.status == ExitStatus.NODE_FAILURE
    assert "step 10 (t = 0.20 s) stalled for 4.1 s" in f.why
    assert "/ugv1/cmd_vel (from /ugv1/formation_controller)" in f.why and "/ugv1/wheel_torques" in f.why


def test_lockstep_stall_with_every_input_in_blames_the_plant():
    w = ProgressWatch(CHAIN, DT, "lockstep", started_wall=0.0)
    feed(w, 0, 1.0)
    when, f = first_fault(w, 1.1, 10.0)
    assert when == pytest.approx(5.1) and f.node == "/ugv_plant" and "the plant did not step" in f.why


def test_silent_topic_is_named_and_a_pause_below_the_limit_is_not():
    w = ProgressWatch(CHAIN, DT, "realtime", silence_s=4.0, started_wall=0.0)
    wall, k = 1.0, 0
    while wall < 20.0:                        # the leader is silent from 5.0 to 8.5 s (3.5 s < 4 s): no verdict
        feed(w, k, wall, skip=("/leader/state",) if 5.0 <= wall < 8.5 else ())
        assert w.check(wall) is None, (wall, w.check(wall))
        wall, k = wall + 0.02, k + 1
    while wall < 30.0:                        # from 20 s on it stays silent
        feed(w, k, wall, skip=("/leader/state",))
        f = w.check(wall)
        if f is not None:
            break
        wall, k = wall + 0.02, k + 1
    assert f.node == "/quadrotor_leader" and "no message on /leader/state for 4.0 s" in f.why
    assert 24.0 < wall < 24.1


def test_the_supervisors_own_stall_is_not_blamed_on_the_graph():
    w = ProgressWatch(CHAIN, DT, "lockstep", started_wall=0.0)
    feed(w, 0, 1.0)
    assert w.check(1.05) is None
    assert w.check(9.0) is None          # we were not scheduled for 8 s: the silence clocks restart
    when, f = first_fault(w, 9.1, 20.0)
    assert when == pytest.approx(13.1) and f.node == "/ugv_plant"    # ... and count again from 9.0


def test_startup_limit_and_done():
    w = ProgressWatch(CHAIN, DT, "lockstep", startup_s=10.0, started_wall=0.0)
    when, f = first_fault(w, 0.0, 20.0)
    assert when == pytest.approx(10.1) and f.node == "/ugv_plant" and "no first step within 10 s" in f.why and "/clock" in f.why
    w2 = ProgressWatch(CHAIN, DT, "lockstep", started_wall=0.0)
    feed(w2, 0, 1.0)
    w2.done = True
    assert first_fault(w2, 1.0, 40.0) == (None, None)


@pytest.mark.parametrize("rc, text, status", [
    (0, "status 0 (SUCCESS)", ExitStatus.SUCCESS),
    (6, "status 6 (DIVERGED)", ExitStatus.DIVERGED),
    (2, "status 2 (BAD_INPUT)", ExitStatus.BAD_INPUT),
    (1, "status 1 (FAILURE)", ExitStatus.NODE_FAILURE),
    (-9, "killed by SIGKILL", ExitStatus.NODE_FAILURE),
    (247, "status 247 (killed by SIGKILL, through ros2 run)", ExitStatus.NODE_FAILURE),   # sys.exit(-9)
    (130, "status 130 (INTERRUPTED)", ExitStatus.NODE_FAILURE),   # a node interrupted by someone else
    (17, "status 17", ExitStatus.NODE_FAILURE),
])
def test_exit_statuses_in_words_and_for_the_run(rc, text, status):
    assert describe_exit(rc) == text
    assert node_status(rc) == status


def test_ros2_run_exit_status_of_a_killed_child_is_256_minus_the_signal():
    """What ros2cli's main does with run_executable's negative return code: sys.exit(-9)."""
    p = subprocess.run([sys.executable, "-c", "import sys; sys.exit(-9)"])
    assert p.returncode == 247 and describe_exit(p.returncode).endswith("through ros2 run)")


def test_duplicates_from_graph_snapshots():
    nodes = [("formation_controller", "/ugv1"), ("formation_controller", "/ugv1"), ("ugv_plant", "/"),
             ("_ros2cli_daemon_0", "/"), ("_ros2cli_daemon_0", "/")]
    assert duplicate_nodes(nodes) == {"/ugv1/formation_controller": 2}
    assert fqn("ugv_plant", "/") == "/ugv_plant"
    pubs = {"/ugv1/cmd_vel": ["/ugv1/formation_controller", "/ugv1/formation_controller"], "/ugv1/odom": ["/ugv_plant"]}
    assert extra_publishers(pubs, ["/ugv1/cmd_vel", "/ugv1/odom", "/ugv2/odom"]) == {
        "/ugv1/cmd_vel": ["/ugv1/formation_controller", "/ugv1/formation_controller"]}
    # --allow-publisher: a named injector is not counted (and is reported apart); anyone else still is
    pubs["/ugv1/odom"] = ["/ugv_plant", "/fault_probe"]
    assert extra_publishers(pubs, ["/ugv1/odom"], ["/fault_probe"]) == {}
    assert allowed_publishers(pubs, ["/ugv1/cmd_vel", "/ugv1/odom"], ["/fault_probe"]) == {"/ugv1/odom": ["/fault_probe"]}
    pubs["/ugv1/odom"].append("/intruder")
    assert extra_publishers(pubs, ["/ugv1/odom"], ["/fault_probe"]) == {"/ugv1/odom": ["/intruder", "/ugv_plant"]}


def test_process_group_stop_reaches_a_child_the_wrapper_never_forwards_to(tmp_path):
    """A wrapper that swallows SIGINT and dies on SIGTERM (ros2 run's behaviour): the group is signalled."""
    marker = tmp_path / "child_stopped"
    child = (f"import signal, sys, time, pathlib\n"
             f"signal.signal(signal.SIGINT, lambda *a: (pathlib.Path({str(marker)!r}).write_text('ok'), sys.exit(0)))\n"
             f"print('ready', flush=True)\n"
             f"while True: time.sleep(0.05)\n")
    wrapper = (f"import subprocess, sys\n"
               f"p = subprocess.Popen([sys.executable, '-c', {child!r}])\n"
               f"while p.returncode is None:\n"
               f"    try: p.communicate()\n"
               f"    except KeyboardInterrupt: pass\n"
               f"sys.exit(p.returncode)\n")
    proc = Proc("wrapped", [sys.executable, "-c", wrapper], tmp_path / "w.log", ("/x",))
    proc.start(dict(os.environ))
    assert _wait(lambda: "ready" in (tmp_path / "w.log").read_text(), 60)
    assert len(proc.members()) == 2                      # wrapper and child, one group
    killed = stop_group([proc], signal.SIGINT, grace_s=30)
    assert killed == [] and marker.read_text() == "ok" and proc.returncode == 0
    assert group_members(proc.pid) == []


def test_sigterm_to_the_wrapper_alone_would_orphan_the_child_but_the_group_stop_does_not(tmp_path):
    child = "import time\nprint('ready', flush=True)\nwhile True: time.sleep(0.05)\n"   # default SIGTERM: dies
    wrapper = f"import subprocess, sys\np = subprocess.Popen([sys.executable, '-c', {child!r}])\np.wait()\n"
    proc = Proc("wrapped", [sys.executable, "-c", wrapper], tmp_path / "w.log", ("/x",))
    proc.start(dict(os.environ))
    assert _wait(lambda: "ready" in (tmp_path / "w.log").read_text(), 60)
    kid = [m for m in proc.members() if m != proc.pid][0]
    os.kill(proc.pid, signal.SIGTERM)                     # what a pid-only stop did
    proc.popen.wait(30)
    assert _wait(lambda: proc.members() == [kid], 30)     # orphaned, still alive, still in the group
    assert proc.alive()
    stop_group([proc], signal.SIGTERM, grace_s=30)
    assert group_members(proc.pid) == []


def _wait(pred, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.05)
    return pred()


def test_bag_counts_and_integrity_for_the_verdict(tmp_path):
    """What report_counts reads: counts from the MCAP itself, and a cut bag is not clean."""
    from uav_ugv_formation.bag.reader import count_messages, integrity, open_bag
    from uav_ugv_formation.bag.writer import BagWriter

    bag = BagWriter(tmp_path / "b")
    bag.add_topic("/a", "std_msgs/msg/UInt8")
    bag.add_topic("/b", "std_msgs/msg/UInt8")
    for i in range(7):
        bag.write("/a", i, b"\x00\x01\x00\x00\x05")
    bag.write("/b", 9, b"\x00\x01\x00\x00\x05")
    bag.flush()
    assert count_messages(tmp_path / "b") == {"/a": 7, "/b": 1}   # before close: no footer, still counted
    assert integrity(open_bag(tmp_path / "b"))                     # ... and not clean
    bag.close()
    assert count_messages(tmp_path / "b") == {"/a": 7, "/b": 1}
    assert integrity(open_bag(tmp_path / "b")) == []


def test_report_counts_fewer_is_a_loss_more_only_with_allowed_publishers(tmp_path, capsys):
    """published (stats) against recorded (the MCAP): fewer in the bag is exit 5; more is exit 5 too (an
    unknown publisher) unless ``--allow-publisher`` named one, then the extras are printed, not a fault."""
    from uav_ugv_formation.bag.writer import BagWriter
    from uav_ugv_formation.supervisor.results import report_counts
    from uav_ugv_formation.supervisor.run import Outcome
    from uav_ugv_formation.ros.recorder_gate import write_published

    bag = BagWriter(tmp_path / "b")
    bag.add_topic("/a", "std_msgs/msg/UInt8")
    for i in range(7):
        bag.write("/a", i, b"\x00\x01\x00\x00\x05")
    bag.close()
    cases = [(7, False, ExitStatus.SUCCESS), (8, False, ExitStatus.RECORDING_INCOMPLETE),
             (8, True, ExitStatus.RECORDING_INCOMPLETE), (5, False, ExitStatus.RECORDING_INCOMPLETE),
             (5, True, ExitStatus.SUCCESS)]
    for published, allowed, status in cases:
        out = tmp_path / f"run{published}{allowed}"
        write_published(str(out / "stats"), "/n", {"/a": published})
        o = Outcome()
        report_counts(out, tmp_path / "b", o, faulted=False, extra_allowed=allowed)
        assert most_severe(o.statuses) == status, (published, allowed, o.reasons)
        assert json.loads((out / "counts.json").read_text()) == {"/a": {"published": published, "recorded": 7}}
    assert "/a +2" in capsys.readouterr().out


def test_a_diverged_plant_names_its_robots_to_the_supervisor(tmp_path):
    """The plant's stats file (write_published with its extra stats) carries one line per diverged robot;
    the supervisor reads them back as the reasons of its exit 6, and a stats file without them adds none."""
    from uav_ugv_formation.supervisor.results import diverged_nodes, published_counts
    from uav_ugv_formation.ros.recorder_gate import write_published

    line = "ugv1: the simulation diverged at t = 3.94 s: state (x, y, theta, v, w) = (1, 2, 0, 100.2, 0)"
    write_published(str(tmp_path), "/ugv_plant", {"/clock": 197}, {"rejected_commands": {}, "diverged": [line]})
    write_published(str(tmp_path), "/ugv1/formation_controller", {"/ugv1/cmd_vel": 196})
    assert diverged_nodes(tmp_path) == [line]
    assert published_counts(tmp_path) == {"/clock": 197, "/ugv1/cmd_vel": 196}    # the counts are untouched
    assert diverged_nodes(tmp_path / "none") == []


def test_progress_line_plain_and_terminal():
    plain = io.StringIO()
    p = Progress(stream=plain, every_s=2.0, tty=False)
    for k in range(0, 301):
        p.update(k * 0.02, 1, 3.25)
    assert plain.getvalue().splitlines() == [f"[run] t = {t:7.2f} s  phase 1 deployment  RTF 3.2" for t in (0, 2, 4, 6)]
    term = io.StringIO()
    q = Progress(stream=term, tty=True)
    q.update(1.0, 2, 1.0)
    q.end_line()
    assert term.getvalue() == "\r\033[K[run] t =    1.00 s  phase 2 tracking  RTF 1.0\n"


@pytest.mark.parametrize("args, words", [
    (["--case", "x"], "--case: invalid choice: 'x'"),
    (["--mode", "foo"], "--mode: invalid choice: 'foo'"),
    (["--compose", "many"], "--compose: invalid choice"),
    (["--stall-s", "0"], "--stall-s must be a positive number"),
    (["--silence-s", "nan"], "--silence-s must be a positive number"),
    (["--frobnicate"], "unrecognized arguments: --frobnicate"),
])
def test_bad_cli_arguments_are_refused_at_once_in_one_line(args, words):
    from uav_ugv_formation.cli.run_scenario import main
    from conftest import REPO

    err = io.StringIO()
    old, sys.stderr = sys.stderr, err
    try:
        rc = main([os.path.join(REPO, "config", "sim_case2.yaml"), *args])
    finally:
        sys.stderr = old
    lines = err.getvalue().splitlines()
    assert rc == 2 and len(lines) == 1 and words in lines[0] and lines[0].startswith("run_scenario.sh: "), lines


@pytest.mark.parametrize("args", [["--case", "x"], ["--mode", "foo"]])
def test_the_script_refuses_bad_arguments_before_starting_anything(tmp_path, args):
    from conftest import REPO

    p = subprocess.run([os.path.join(REPO, "scripts", "run_scenario.sh"), os.path.join(REPO, "config", "sim_case2.yaml"),
                        "--out", str(tmp_path / "out"), *args], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and len(p.stderr.splitlines()) == 1 and args[0] in p.stderr, p.stderr
    assert not (tmp_path / "out").exists()          # nothing started, nothing written


def test_lockstep_leader_silent_while_the_steps_go_on_is_named_after_the_silence_limit():
    w = ProgressWatch(CHAIN, DT, "lockstep", stall_s=4.0, silence_s=6.0, started_wall=0.0)
    wall, k, f = 1.0, 0, None
    while wall < 30.0 and f is None:     # the leader stops at 3.0 s; the others go on at one step per 20 ms
        feed(w, k, wall, skip=("/leader/state",) if wall >= 3.0 else ())
        f = w.check(wall)
        wall, k = wall + 0.02, k + 1
    assert f.node == "/quadrotor_leader" and "no message on /leader/state" in f.why
    assert 9.0 < wall < 9.1


def test_the_exit_status_tables_agree():
    """core/status.py holds the table; the supervisor's docstring and the README repeat it."""
    import re as _re
    from conftest import REPO
    from uav_ugv_formation.cli import run_scenario
    from uav_ugv_formation.core import status

    def rst(doc):
        return [(int(m.group(1)), m.group(2)) for m in _re.finditer(r"^(\d+)\s+([A-Z_]+)\s{2,}", doc, _re.M)]

    readme = open(os.path.join(REPO, "README.md")).read()
    md = [(int(m.group(1)), m.group(2)) for m in _re.finditer(r"^\| (\d+) \| ([A-Z_]+) \|", readme, _re.M)]
    want = [(int(s), s.name) for s in ExitStatus]
    assert rst(status.__doc__) == want and rst(run_scenario.__doc__) == want and md == want
    # ... with the same meaning, word for word
    def meaning(doc, code):
        block = doc[doc.index(f"\n{code} "):].split("\n")[1:]
        text = [block[0].split(None, 2)[2]]
        for line in block[1:]:
            if not line.startswith(" " * 10):
                break
            text.append(line.strip())
        return " ".join(text)
    for s in ExitStatus:
        m = meaning(status.__doc__, int(s))
        assert meaning(run_scenario.__doc__, int(s)) == m
        assert f"| {int(s)} | {s.name} | {m} |" in readme, (s, m)
