"""The supervisor's plan of a run through Robotino bridges, its options, the recorder gate, stop order (no ROS).

What ``run_scenario.sh CONFIG --robots rest-emulator|rest`` starts (supervisor/plan.py)
is asserted from the plan itself: no plant; the emulated robots on one port per robot;
one bridge per robot with its host and port, ``initial_pose`` from the scenario and
odometry at 1/dt; the recorder records every topic of ``ros.topics.bridge_run_topics``;
the leader and the bridges wait for it; the watched topics have no ``/clock``; the
bridge is the one writer of ``/<r>/odom``. Bad option combinations: one line, exit 2.
"""
from __future__ import annotations

import io
import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from graph_util import require_sched_fifo, wait_for
from uav_ugv_formation.cli import run_scenario
from uav_ugv_formation.core.scenario import load_scenario
from uav_ugv_formation.ros import topics
from uav_ugv_formation.ros.recorder_gate import GateState
from uav_ugv_formation.supervisor.options import UsageError
from uav_ugv_formation.supervisor.plan import make_plan, robot_endpoints
from uav_ugv_formation.supervisor.procs import Proc, stop_in_order
from uav_ugv_formation.supervisor.watch import ProgressWatch, Watched

REPO = Path(__file__).resolve().parents[1]
EXP2 = REPO / "config" / "robotino_exp2.yaml"


def _plan(tmp_path, *args: str):
    opts = run_scenario.parse_args([str(EXP2), *args])
    sc = load_scenario(opts.config)
    opts.endpoints = robot_endpoints(opts, sc)
    return opts, sc, make_plan(opts, sc, tmp_path)


def _param(argv: list[str], name: str) -> str:
    values = [a.split(":=", 1)[1] for a in argv if a.startswith(name + ":=")]
    assert len(values) == 1, (name, argv)
    return values[0]


def test_rest_emulator_plan_starts_emulated_robots_bridges_and_the_graph_without_a_plant(tmp_path):
    opts, sc, plan = _plan(tmp_path, "--robots", "rest-emulator", "--base-port", "19100")
    assert opts.mode == "realtime" and plan.bridges and plan.bag == tmp_path / "bag"
    roles = [p.role for p in plan.procs]
    assert roles == ["recorder", "robots", "bridge", "bridge", "bridge", "graph"]
    assert not any("ugv_plant" in n for p in plan.procs for n in p.nodes)
    emulator = plan.procs[1]
    assert [emulator.argv[i + 1] for i, a in enumerate(emulator.argv) if a == "--port"] == ["19100", "19101", "19102"]
    recorded = topics.bridge_run_topics(list(sc.robot_names))
    rec = plan.procs[0].argv
    assert _param(rec, "topics") == "[" + ",".join(f"'{t}:{ty}'" for t, ty in recorded.items()) + "]"
    assert _param(rec, "use_sim_time") == "false"
    wanted = "[" + ",".join(f"'{t}'" for t in recorded) + "]"
    for j, (name, bridge) in enumerate(zip(sc.robot_names, plan.procs[2:5])):
        argv = bridge.argv
        assert bridge.nodes == (f"/{name}/robotino_bridge",)
        assert argv[argv.index("--ns") + 1] == name and argv[argv.index("--port") + 1] == str(19100 + j)
        assert argv[argv.index("--host") + 1] == "127.0.0.1" and argv[argv.index("--backend") + 1] == "rest"
        pose = [float(x) for x in _param(argv, "initial_pose").strip("[]").split(",")]
        assert pose == [float(v) for v in sc.initial_poses[j]]
        assert float(_param(argv, "odom_rate_hz")) == pytest.approx(1.0 / sc.dt)
        assert _param(argv, "wait_for_recorder_topics") == wanted
    graph = plan.procs[5]
    assert graph.nodes == ("/quadrotor_leader", "/efd_shape_broadcaster",
                           *(f"/{r}/formation_controller" for r in sc.robot_names))
    assert _param(graph.argv, "wait_for_recorder_topics") == wanted and _param(graph.argv, "use_sim_time") == "false"
    assert graph.argv[-3:] == ["quadrotor_leader", "efd_shape_broadcaster", "robots"]
    # watched: no /clock; the leader's state is the run's clock; each robot's odometry from its bridge
    assert topics.CLOCK not in [w.topic for w in plan.watched] and plan.watched[0].topic == topics.LEADER_STATE
    for r in sc.robot_names:
        assert Watched(f"/{r}/odom", f"/{r}/robotino_bridge") in plan.watched
        assert plan.writers[f"/{r}/odom"] == f"/{r}/robotino_bridge"
        assert plan.writers[f"/{r}/cmd_vel_sent"] == f"/{r}/robotino_bridge"
        assert f"/{r}/estop" not in plan.writers              # the supervisor's, and anyone's by hand


def test_rest_plan_drives_the_hosts_and_starts_no_emulator(tmp_path):
    _, sc, plan = _plan(tmp_path, "--robots", "rest", "--hosts", "10.0.0.1,10.0.0.2:8080,10.0.0.3", "--no-record",
                        "--compose", "none")
    assert plan.bag is None and "robots" not in [p.role for p in plan.procs]
    bridges = [p for p in plan.procs if p.role == "bridge"]
    assert [(b.argv[b.argv.index("--host") + 1], b.argv[b.argv.index("--port") + 1]) for b in bridges] == [
        ("10.0.0.1", "80"), ("10.0.0.2", "8080"), ("10.0.0.3", "80")]
    assert not any(a.startswith("wait_for_recorder_topics:=") for p in plan.procs for a in p.argv)  # nothing to wait for
    assert [p.label for p in plan.procs if p.role == "graph"] == [
        "quadrotor_leader", "efd_shape_broadcaster", *(f"{r}/formation_controller" for r in sc.robot_names)]


def test_free_ports_are_distinct(tmp_path):
    opts, _, plan = _plan(tmp_path, "--robots", "rest-emulator")
    ports = [port for _, port in opts.endpoints]
    assert len(set(ports)) == 3 and all(1024 <= p <= 65535 for p in ports)


@pytest.mark.parametrize("args, words", [
    (["--robots", "rest"], "--hosts: --robots rest needs one HOST[:PORT] per robot"),
    (["--robots", "rest", "--hosts", "a,b"], "--hosts: 3 robots (robotino1, robotino2, robotino3) need 3 hosts, got 2"),
    (["--robots", "rest", "--hosts", "a,b:x,c"], "--hosts: 'b:x' is not HOST or HOST:PORT"),
    (["--robots", "rest-emulator", "--hosts", "a,b,c"], "--hosts: only with --robots rest"),
    (["--hosts", "a,b,c"], "--hosts: only with --robots rest-emulator|rest"),
    (["--robots", "rest-emulator", "--mode", "lockstep"], "--mode lockstep: robots run in real time"),
    (["--robots", "rest-emulator", "--case", "2"], "--case 2: --robots drives the robots' velocity interface"),
    (["--robots", "rest-emulator", "--base-port", "80"], "--base-port must be in 1024..65471"),
    (["--robots", "rest", "--hosts", "a,b,c", "--base-port", "2000"], "--base-port: only with --robots rest-emulator"),
    (["--robots", "rest-emulator", "--sid-file", "/nonexistent/sid"], "--sid-file: no such file"),
])
def test_bad_robot_options_are_refused_in_one_line(tmp_path, args, words):
    _assert_refused(tmp_path, EXP2, args, words)


def _assert_refused(tmp_path, config: Path, args: list[str], words: str) -> None:
    """run_scenario.sh CONFIG ARGS exits 2 with one line containing ``words``, before making the run's directory."""
    err = io.StringIO()
    old, sys.stderr = sys.stderr, err
    try:
        rc = run_scenario.main([str(config), "--out", str(tmp_path / "out"), *args])
    finally:
        sys.stderr = old
    lines = err.getvalue().splitlines()
    assert rc == 2 and len(lines) == 1 and words in lines[0] and lines[0].startswith("run_scenario.sh: "), lines
    assert not (tmp_path / "out").exists()


def test_robotino_loop_is_an_alias_that_needs_robots(capsys):
    from uav_ugv_formation.cli.robotino_loop import main

    assert main([str(EXP2)]) == 2
    assert capsys.readouterr().err.strip() == "robotino_loop: --robots rest-emulator|rest is required (or use run_scenario.sh)"
    assert main([str(EXP2), "--robots", "rest", "--hosts", "a"]) == 2        # run_scenario.sh's own check
    assert "run_scenario.sh: --hosts: 3 robots" in capsys.readouterr().err


# ----------------------------------------------------------------------------- the recorder gate
def test_gate_opens_once_every_topic_is_matched_for_the_settle_time():
    g = GateState(("/a", "/b"), settle_s=0.5, deadline=100.0)
    assert not g.update(0.0)
    g.matched = frozenset({"/a"})
    assert not g.update(1.0)
    g.matched = frozenset({"/a", "/b", "/other"})
    assert not g.update(2.0) and not g.update(2.4)
    g.matched = frozenset({"/b"})                  # one dropped: the settle time starts again
    assert not g.update(2.6)
    g.matched = frozenset({"/a", "/b"})
    assert not g.update(3.0) and not g.update(3.49)
    assert g.update(3.5) and g.missing_at_open == ()
    g.matched = frozenset()
    assert g.update(4.0)                           # open for good


def test_gate_opens_at_its_deadline_naming_the_missing_topics():
    g = GateState(("/a", "/b"), settle_s=0.5, deadline=30.0)
    g.matched = frozenset({"/b"})
    assert not g.update(29.9)
    assert g.update(30.0) and g.missing_at_open == ("/a",)


# ----------------------------------------------------------------------------- wall-clock stamps
def test_wall_clock_stamps_count_from_the_first_leader_state_and_a_silent_bridge_is_named():
    chain = [Watched("/leader/state", "/quadrotor_leader"), Watched("/r1/odom", "/r1/robotino_bridge"),
             Watched("/r2/odom", "/r2/robotino_bridge")]
    w = ProgressWatch(chain, 0.1, "realtime", silence_s=3.0, started_wall=0.0, relative_stamps=True)
    t0 = 1_797_000_000_000_000_000                        # ns since the epoch
    w.record("/r1/odom", t0 - 500_000_000, 0.5)           # before the run's first leader state: no step yet
    assert w.step == -1 and w.first_step_wall is None
    k, f = 0, None
    while f is None and k < 200:
        wall = 1.0 + k / 10
        w.record("/leader/state", t0 + k * 100_000_000, wall)
        w.record("/r1/odom", t0 + k * 100_000_000 + 3_000_000, wall)
        if k < 40:                                        # r2's bridge stops after wall 4.9 s
            w.record("/r2/odom", t0 + k * 100_000_000 + 7_000_000, wall)
        f = w.check(wall)
        k += 1
    assert w.step == k - 1 and math.isclose(w.step * w.dt, (k - 1) * 0.1)     # from the first leader state
    assert f.node == "/r2/robotino_bridge" and "no message on /r2/odom for 3." in f.why, f
    assert 7.85 < wall < 8.05


# ----------------------------------------------------------------------------- stop order
def _stopped_in_order(tmp_path, roles: list[str]) -> tuple[list[str], list[Proc]]:
    """Start one child per role (it notes its role on SIGINT), stop them with stop_in_order: the order noted."""
    order = tmp_path / "order"
    child = ("import signal, sys, time\n"
             "def stop(*_):\n"
             "    open({order!r}, 'a').write({role!r} + '\\n'); sys.exit(0)\n"
             "signal.signal(signal.SIGINT, stop)\n"
             "print('ready', flush=True)\n"
             "while True: time.sleep(0.05)\n")
    procs = [Proc(f"{role}{i}", [sys.executable, "-c", child.format(order=str(order), role=role)],
                  tmp_path / f"{i}.log", (), role=role) for i, role in enumerate(roles)]
    for p in procs:
        p.start(dict(os.environ))
    for p in procs:
        assert wait_for(lambda p=p: "ready" in p.log.read_text(), 60)
    assert stop_in_order(procs, signal.SIGINT, 30.0, 30.0) == []
    return order.read_text().split(), procs


def test_processes_stop_role_by_role_graph_bridges_robots_recorder(tmp_path):
    order, procs = _stopped_in_order(tmp_path, ["recorder", "robots", "bridge", "graph", "bridge", "graph"])
    assert order == ["graph", "graph", "bridge", "bridge", "robots", "recorder"]
    for p in procs:
        assert p.returncode == 0 and p.cpu_s is not None and p.cpu_s > 0 and p.wall_s > 0, p


def test_allow_publisher_takes_fully_qualified_node_names():
    opts = run_scenario.parse_args([str(EXP2), "--allow-publisher", "/fault_probe", "--allow-publisher", "/ns/tool"])
    assert opts.allow_publishers == ("/fault_probe", "/ns/tool")
    assert run_scenario.parse_args([str(EXP2)]).allow_publishers == ()
    with pytest.raises(run_scenario.UsageError, match="--allow-publisher takes a fully qualified node name"):
        run_scenario.parse_args([str(EXP2), "--allow-publisher", "fault_probe"])


# ----------------------------------------------------------------------------- the 3-D view and the live view
CASE2 = REPO / "config" / "sim_case2.yaml"


def _sim_plan(tmp_path, *args: str):
    opts = run_scenario.parse_args([str(CASE2), *args])
    sc = load_scenario(opts.config)
    return opts, sc, make_plan(opts, sc, tmp_path)


def test_sim_plan_starts_the_visualizer_as_a_watched_node_of_the_graph(tmp_path):
    opts, sc, plan = _sim_plan(tmp_path)
    assert opts.viz == "all" and not opts.foxglove and plan.view is None
    viz = [p for p in plan.procs if p.nodes == ("/formation_visualizer",)]
    assert len(viz) == 1 and viz[0].role == "graph" and _param(viz[0].argv, "viz_output") == "all"
    for t in topics.VIZ_TOPICS:
        assert plan.writers[t] == "/formation_visualizer"
    assert Watched("/diagnostics", "/formation_visualizer", step_input=False) in plan.watched
    assert plan.watched[0].topic == topics.CLOCK
    # every graph node of a recorded run waits for its writers' match with the recorder; the plant and the
    # recorder keep the graph's full topic list (viz:=false absent)
    graph = [p for p in plan.procs if p.role == "graph"]
    assert all(_param(p.argv, "recorder_node") == "/recorder" for p in graph)
    assert not any(a == "viz:=false" for p in plan.procs for a in p.argv)
    _, _, plan = _sim_plan(tmp_path, "--no-record", "--viz", "tf")
    assert not any(a.startswith("recorder_node:=") for p in plan.procs for a in p.argv)
    assert Watched("/diagnostics", "/formation_visualizer", step_input=False) not in plan.watched   # frames only


def test_viz_none_starts_no_visualizer_and_narrows_the_plant_and_recorder_topics(tmp_path):
    for compose in ("none", "all"):
        _, sc, plan = _sim_plan(tmp_path, "--viz", "none", "--compose", compose)
        assert not any("/formation_visualizer" in p.nodes for p in plan.procs)
        assert not set(topics.VIZ_TOPICS) & set(plan.writers)
        assert set(plan.writers) == set(topics.graph_topics(list(sc.robot_names), viz=False))
        recorder = next(p for p in plan.procs if p.role == "recorder")
        plant = next(p for p in plan.procs if "/ugv_plant" in p.nodes)
        assert _param(recorder.argv, "viz") == "false" and _param(plant.argv, "viz") == "false"
    assert plan.procs[1].argv[-4:] == ["ugv_plant", "quadrotor_leader", "efd_shape_broadcaster", "robots"]
    _, _, plan = _sim_plan(tmp_path, "--compose", "all")
    assert plan.procs[1].argv[-5:] == ["ugv_plant", "quadrotor_leader", "efd_shape_broadcaster",
                                       "formation_visualizer", "robots"]
    assert "/formation_visualizer" in plan.procs[1].nodes


def test_foxglove_adds_a_view_started_last_with_its_address(tmp_path):
    opts, sc, plan = _sim_plan(tmp_path, "--foxglove", "--foxglove-host", "0.0.0.0", "--foxglove-port", "0")
    view = plan.procs[-1]
    assert view.role == "view" and view.nodes == ("/foxglove_bridge",) and plan.view == "ws://0.0.0.0:0"
    assert _param(view.argv, "host") == "0.0.0.0" and _param(view.argv, "port") == "0"
    assert _param(view.argv, "use_sim_time") == "true"
    assert "/foxglove_bridge" not in plan.writers.values()       # it only listens
    _, sc, plan = _plan(tmp_path, "--robots", "rest-emulator", "--foxglove")
    view = plan.procs[-1]
    served = _param(view.argv, "topics").strip("[]").replace("'", "").split(",")
    assert set(served) == set(topics.bridge_run_topics(list(sc.robot_names))) | {"/tf", "/diagnostics"}
    assert _param(view.argv, "use_sim_time") == "false" and _param(view.argv, "port") == "8765"
    assert not any("/formation_visualizer" in p.nodes for p in plan.procs)


@pytest.mark.parametrize("args, words", [
    (["--viz", "full"], "argument --viz: invalid choice: 'full'"),
    (["--foxglove", "--foxglove-port", "70000"], "--foxglove-port takes a port number 0-65535, got '70000'"),
    (["--foxglove", "--foxglove-port", "x"], "--foxglove-port takes a port number 0-65535, got 'x'"),
    (["--foxglove-port", "9000"], "--foxglove-port: only with --foxglove"),
    (["--foxglove-host", "0.0.0.0"], "--foxglove-host: only with --foxglove"),
    (["--robots", "rest-emulator", "--viz", "all"], "--viz all: the 3-D view runs with the simulated plant only"),
])
def test_bad_view_options_are_refused_in_one_line(tmp_path, args, words):
    _assert_refused(tmp_path, EXP2 if "--robots" in args else CASE2, args, words)


def test_the_view_stops_first(tmp_path):
    order, procs = _stopped_in_order(tmp_path, ["recorder", "graph", "view"])
    assert order == ["view", "graph", "recorder"]
    assert all(p.max_rss_kib and p.max_rss_kib > 1000 for p in procs)     # ru_maxrss of each, KiB


def test_control_rt_priority_puts_the_control_loop_under_sched_fifo(tmp_path):
    """--control-rt-priority N (realtime): every graph process but the visualizer alone starts under SCHED_FIFO at
    N; the recorder does not. Lockstep and bad values are refused naming the option; 0 is off."""
    require_sched_fifo(10)
    _, _, plan = _sim_plan(tmp_path / "rt", "--mode", "realtime", "--compose", "none", "--control-rt-priority", "10")
    prio = {p.label: p.rt_priority for p in plan.procs}
    assert prio["recorder"] == 0 and prio["formation_visualizer"] == 0, prio
    control = {k: v for k, v in prio.items() if k not in ("recorder", "formation_visualizer")}
    assert {"ugv_plant", "quadrotor_leader", "efd_shape_broadcaster"} <= set(control), prio
    assert set(control.values()) == {10}, prio
    _, _, plan = _sim_plan(tmp_path / "off", "--mode", "realtime", "--compose", "none")
    assert all(p.rt_priority == 0 for p in plan.procs)
    _, _, plan = _plan(tmp_path / "bridges", "--robots", "rest-emulator", "--control-rt-priority", "5")
    prio = {p.role: {q.rt_priority for q in plan.procs if q.role == p.role} for p in plan.procs}
    assert prio["bridge"] == {5} and prio["graph"] == {5} and prio["recorder"] == {0} and prio["robots"] == {0}, prio
    for args in (["--control-rt-priority", "10"], ["--mode", "realtime", "--control-rt-priority", "100"],
                 ["--mode", "realtime", "--control-rt-priority", "x"]):
        with pytest.raises((UsageError, SystemExit)) as exc:
            run_scenario.parse_args([str(CASE2), *args])
        if exc.type is UsageError:
            assert "--control-rt-priority" in str(exc.value)


START_FAILS = """
import sys
from pathlib import Path
from uav_ugv_formation.cli import run_scenario
from uav_ugv_formation.core.scenario import load_scenario
from uav_ugv_formation.supervisor.plan import make_plan
from uav_ugv_formation.supervisor.run import run_dir, run_plan

opts = run_scenario.parse_args([sys.argv[1], "--mode", "realtime", "--compose", "none"])
sc = load_scenario(opts.config)
out = run_dir("test", Path(sys.argv[2]), Path(sys.argv[2]), opts.record)
plan = make_plan(opts, sc, out)
broken = next(p for p in plan.procs if p.label == "quadrotor_leader")
broken.argv = ["/nonexistent/quadrotor_leader", *broken.argv[1:]]
started = [p for p in plan.procs[:plan.procs.index(broken)]]
status = run_plan(opts, sc, out, plan)
print("STARTED", " ".join(str(p.pid) for p in started))
print("NOT STARTED", " ".join(p.label for p in plan.procs if p.popen is None))
raise SystemExit(status)
"""


def test_a_process_that_cannot_start_is_a_node_failure_naming_it_and_the_started_ones_stop(tmp_path):
    """A plan's process that cannot be started (here: its executable is missing; also SCHED_FIFO refused in the
    child) is a fault like any other: one line naming it, exit 4, the processes already started stopped by
    SIGINT, run.json written; no traceback, no process left behind."""
    from graph_util import graph_env, require_graph

    require_graph()
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-c", START_FAILS, str(CASE2), str(out)], capture_output=True, text=True,
                       timeout=300, env=graph_env())
    text = r.stdout + r.stderr
    assert r.returncode == 4, text
    assert "Traceback" not in text, text
    assert "FAULT at t = 0.00 s: /quadrotor_leader: could not start ([Errno 2] No such file or directory: " \
           "'/nonexistent/quadrotor_leader')" in text, text
    verdict = json.loads((out / "run.json").read_text())
    assert verdict["status"] == 4 and verdict["faults"][0]["node"] == "/quadrotor_leader", verdict
    started = [int(x) for x in next(ln for ln in r.stdout.splitlines() if ln.startswith("STARTED")).split()[1:]]
    assert started, r.stdout            # the recorder and the plant at least
    for pid in started:
        assert not Path(f"/proc/{pid}").exists() or "Z" in Path(f"/proc/{pid}/stat").read_text().split()[2], pid
    assert "quadrotor_leader" in next(ln for ln in r.stdout.splitlines() if ln.startswith("NOT STARTED"))
    assert verdict["killed"] == [], verdict           # stopped by SIGINT, none SIGKILLed


CPU_CGROUP = Path("/sys/fs/cgroup/cpu")


def test_sched_fifo_refused_by_a_cgroup_without_a_realtime_budget_is_one_line_and_exit_2(tmp_path):
    """Root is not enough: in a cpu cgroup whose ``cpu.rt_runtime_us`` is 0 (Docker's, systemd slices'
    default) SCHED_FIFO is refused with EPERM. ``--control-rt-priority`` tries it at start and refuses in one
    line, exit 2, before anything starts (it used to pass the check and die in a traceback, exit 1, after the
    recorder had started). Needs root and cgroup v1's cpu controller with RT group scheduling, else skipped."""
    if os.geteuid() != 0 or not (CPU_CGROUP / "cpu.rt_runtime_us").is_file():
        pytest.skip("needs root and /sys/fs/cgroup/cpu/cpu.rt_runtime_us (cgroup v1, CONFIG_RT_GROUP_SCHED)")
    group = CPU_CGROUP / f"uav_ugv_test_nort_{os.getpid()}"
    group.mkdir()
    try:
        assert (group / "cpu.rt_runtime_us").read_text().strip() == "0"        # a new group has no budget
        enter = f"echo $$ > {group / 'cgroup.procs'} && exec \"$@\""
        r = subprocess.run(["bash", "-c", enter, "bash", str(REPO / "scripts" / "run_scenario.sh"), str(CASE2),
                            "--mode", "realtime", "--control-rt-priority", "10", "--out", str(tmp_path / "run")],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 2, r.stdout + r.stderr
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and "--control-rt-priority 10: SCHED_FIFO refused here (Operation not permitted)" \
            in lines[0] and "cpu.rt_runtime_us" in lines[0], r.stderr
        assert "[run]" not in r.stdout and not (tmp_path / "run" / "bag").exists(), r.stdout      # nothing started
    finally:
        group.rmdir()


THREADS = """
import os, sys, time
import rclpy
rclpy.init()
node = rclpy.create_node("thread_probe")
from std_msgs.msg import String
node.create_publisher(String, "thread_probe", 10)
time.sleep(0.5)
for tid in sorted(os.listdir("/proc/self/task")):
    comm = open(f"/proc/self/task/{tid}/comm").read().strip()
    print(comm, os.sched_getscheduler(int(tid)), os.sched_getparam(int(tid)).sched_priority)
"""


@pytest.mark.parametrize("profile", ["fastdds_default.xml", "fastdds_localhost.xml", "fastdds_net.xml"])
def test_the_dds_sender_thread_runs_at_the_normal_policy_in_a_sched_fifo_process(tmp_path, profile):
    """Each of our Fast DDS profiles puts the asynchronous sender thread (dds.asyn: its loop retries without
    waiting while another thread holds a writer's mutex, ros2/rmw_fastrtps#666) at SCHED_OTHER in a process
    started under SCHED_FIFO (``--control-rt-priority``); every other thread keeps the process's SCHED_FIFO.
    Without it, two such threads once spun on both cores for 20 minutes, starving their mutexes' holders (same
    priority) and everything at normal priority: the run never reached Task 2."""
    from graph_util import graph_env, require_graph

    require_graph()
    require_sched_fifo(10)
    import xml.etree.ElementTree as ET

    ET.parse(REPO / "config" / profile)        # well-formed (Fast DDS's own parser accepts "--" in a comment)
    env = {**graph_env(), "FASTRTPS_DEFAULT_PROFILES_FILE": str(REPO / "config" / profile)}
    if profile == "fastdds_localhost.xml":
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"      # as scripts/_common.sh runs it
    log = tmp_path / "threads.log"
    p = Proc("thread_probe", [sys.executable, "-c", THREADS], log, (), rt_priority=10)
    p.start(env)
    assert p.popen.wait(60) == 0, log.read_text()
    rows = [ln.split() for ln in log.read_text().splitlines() if len(ln.split()) == 3 and ln.split()[1].isdigit()]
    threads = [(comm, (int(pol), int(prio))) for comm, pol, prio in rows]     # every thread: names repeat
    senders = [v for c, v in threads if c.startswith("dds.asyn")]
    assert senders and all(v == (os.SCHED_OTHER, 0) for v in senders), rows
    others = [v for c, v in threads if not c.startswith("dds.asyn")]
    assert len(others) >= 3 and all(v == (os.SCHED_FIFO, 10) for v in others), rows
