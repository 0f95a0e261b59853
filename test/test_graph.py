"""The node graph as real processes over Fast DDS, against the batch simulator.

Tolerance of the graph-versus-batch comparison: 1e-6 m on every Table 2 cell
and final distance, and the same switch step. Both run the same core code in
the same order on the same float64 numbers; the only numerical difference is
the robot heading passing through an odometry quaternion (≈1e-16 rad per
step). Through the switching term sign(e_v) such a difference could in
principle grow, so we allow 1e-6 m, far below the 1 cm scale of the figures
(measured: below 1e-15 m on Sec. 7.1 Case 2).
"""
from __future__ import annotations

import copy
import json
import re
import signal
import subprocess
import threading
from pathlib import Path

import pytest
import yaml

from graph_util import (REPO, SCRIPTS, executable, graph_env, processes_matching, require_graph, run_scenario, stop,
                        stop_group, summary, wait_for)
from uav_ugv_formation.core.scenario import load_scenario
from uav_ugv_formation.core.sim import simulate

CONFIG = REPO / "config"
CELLS = ("overshoot_ex", "overshoot_ey", "mean_abs_ex", "mean_abs_ey")
TOL = 1e-6


@pytest.fixture(autouse=True)
def _graph():
    require_graph()


def assert_matches_batch(graph: dict, config, case=None):
    batch = simulate(load_scenario(config, case=case)).summary()
    assert graph["deployment"]["switch_time_s"] == pytest.approx(batch["deployment"]["switch_time_s"], abs=1e-9)
    for name in batch["robots"]:
        for cell in CELLS:
            assert graph["tvf"][name][cell] == pytest.approx(batch["tvf"][name][cell], abs=TOL), (name, cell)
        assert graph["deployment"]["final_distance_m"][name] == pytest.approx(
            batch["deployment"]["final_distance_m"][name], abs=TOL)
    return batch


@pytest.mark.parametrize("case", [2, 1])
def test_sec71_graph_matches_the_batch_simulator(tmp_path, case):
    proc = run_scenario(CONFIG / f"sim_case{case}.yaml", tmp_path, "--case", str(case))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    g = summary(tmp_path)
    assert g["source"] == "ros_graph" and g["case"] == case
    assert all(g["tvf"][n]["samples"] == 1001 for n in g["robots"])     # 20 s at 0.02 s, both ends
    batch = assert_matches_batch(g, CONFIG / f"sim_case{case}.yaml", case)
    assert "mean_abs_ex" in proc.stdout and "paper" in proc.stdout
    # Every run is recorded, and nothing published is missing from the bag.
    counts = json.loads((tmp_path / "counts.json").read_text())
    assert len(counts) == (20 if case == 2 else 17)       # with the 3-D view's /tf, /tf_static, markers, diagnostics
    assert counts["/formation/phase"] == {"published": 3, "recorded": 3}    # deployment, TVF, done
    assert counts["/tf_static"]["published"] == counts["/tf_static"]["recorded"] >= 1    # again per later reader
    low_rate = {"/formation/phase", "/tf_static", "/formation/markers", "/diagnostics"}
    assert all(c["published"] == c["recorded"] > 1000 for t, c in counts.items() if t not in low_rate), counts
    # 5 Hz of simulated time, fewer if the visualizer fell behind (nobody waits for it): at least 1 Hz
    assert counts["/formation/markers"]["published"] == counts["/formation/markers"]["recorded"] > 30
    assert "recorded" in proc.stdout and "MISMATCH" not in proc.stdout
    # The report computed from the bag alone gives the batch simulator's figures.
    rep_dir = tmp_path / "report"
    r = subprocess.run([str(executable("report")), str(tmp_path / "bag"), "--out", str(rep_dir), "--no-plots"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rep = json.loads((rep_dir / "report.json").read_text())
    assert rep["case"] == case
    assert rep["deployment"]["switch_time_s"] == pytest.approx(batch["deployment"]["switch_time_s"], abs=1e-9)
    for name in batch["robots"]:
        for cell in CELLS:
            assert rep["table2"][name][cell] == pytest.approx(batch["tvf"][name][cell], abs=TOL), (name, cell)


def test_six_robots_on_a_free_form_shape_converge(tmp_path):
    proc = run_scenario(CONFIG / "freeform6.yaml", tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    g = summary(tmp_path)
    assert len(g["robots"]) == 6 and g["ipf"]["certified"] is True     # exact degree 8 has false branches: a fit
    assert g["deployment"]["complete"] is True and g["deployment"]["off_curve"] == {}
    assert g["deployment"]["switched_by"] == "tolerance"
    assert max(g["deployment"]["final_distance_m"].values()) < 0.06
    assert max(g["tvf"][n]["mean_abs_ex"] for n in g["robots"]) < 0.05
    assert max(g["tvf"][n]["mean_abs_ey"] for n in g["robots"]) < 0.05
    assert_matches_batch(g, CONFIG / "freeform6.yaml")


def _short_scenario(tmp_path, **changes) -> "Path":
    cfg = yaml.safe_load((CONFIG / "sim_case2.yaml").read_text())
    cfg = copy.deepcopy(cfg)
    cfg["deployment"]["tolerance_m"] = 0.5
    cfg["tvf"]["duration_s"] = changes.get("duration", 4.0)
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def _start_graph(config, out, env, *args):
    proc = subprocess.Popen([str(SCRIPTS / "run_scenario.sh"), str(config), "--out", str(out), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    lines: list[str] = []
    threading.Thread(target=lambda: [lines.append(l) for l in proc.stdout], daemon=True).start()
    return proc, lines


def test_leader_blackout_stops_the_robots_and_they_resume(tmp_path):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from uav_ugv_msgs.msg import TrackingState

    env = graph_env()
    config = _short_scenario(tmp_path, duration=6.0)
    # the pause below lasts as long as 40 steps take (seconds under load): above the supervisor's
    # default silence limit, which would (rightly) stop a run whose leader is gone that long
    proc, lines = _start_graph(config, tmp_path / "run", env, "--silence-s", "120")
    ctx = rclpy.Context()
    import os
    old = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    rclpy.init(context=ctx)
    node = rclpy.create_node("blackout_probe", context=ctx)
    got: list[tuple[float, bool, float, float]] = []
    node.create_subscription(TrackingState, "/ugv1/tracking",
                             lambda m: got.append((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec,
                                                   m.leader_stale, m.v_c, m.w_c)), 50)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    spin = threading.Thread(target=lambda: [ex.spin_once(0.05) for _ in iter(lambda: proc.poll() is None, False)],
                            daemon=True)
    spin.start()
    try:
        assert wait_for(lambda: any("quadrotor_leader (pid" in l for l in lines), 60)
        leader_pid = int(re.search(r"quadrotor_leader \(pid (\d+)\)", "".join(lines)).group(1))
        assert wait_for(lambda: len(got) > 50, 120), "no tracking states received"
        os.kill(leader_pid, signal.SIGSTOP)
        assert wait_for(lambda: any(s for _, s, _, _ in got), 60), "controller never reported a stale leader"
        stale_since = len(got)
        assert wait_for(lambda: len(got) > stale_since + 40, 60)     # keep running without the leader
        os.kill(leader_pid, signal.SIGCONT)
        assert wait_for(lambda: not got[-1][1], 60), "controller did not resume after the leader came back"
        proc.wait(300)
    finally:
        if proc.poll() is None:
            stop(proc)
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        if old is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = old
    assert proc.returncode == 0, "".join(lines)[-3000:]
    stale = [(v, w) for _, s, v, w in got if s]
    assert stale and all(v == 0.0 and w == 0.0 for v, w in stale)      # zero command while stale
    first_stale = next(i for i, g in enumerate(got) if g[1])
    assert any(not s for _, s, _, _ in got[first_stale:])              # resumed
    assert any(abs(v) > 0 for _, s, v, _ in got[first_stale:] if not s)


def test_ctrl_c_stops_every_process(tmp_path):
    """Race-free: SIGINT only once the supervisor reports the run mid-way (t >= 2 s of a 27 s run), and
    a SIGINT at any moment of the supervisor's life (even while it stops a finished run) exits 130."""
    config = _short_scenario(tmp_path, duration=20.0)
    proc, lines = _start_graph(config, tmp_path / "run", graph_env())

    def mid_run():
        return any(float(m.group(1)) >= 2.0 for l in list(lines) if (m := re.match(r"\[run\] t = +([0-9.]+) s", l)))
    try:
        assert wait_for(lambda: any("processes; logs in" in l for l in lines), 120), "".join(lines)
        assert wait_for(mid_run, 240), "".join(lines)
        assert len(processes_matching(str(tmp_path / "run"))) >= 10      # recorder and 9 graph processes
        # SIGUSR1: the supervisor's stacks (faulthandler, supervisor.run.run_plan), the run going on
        proc.send_signal(signal.SIGUSR1)
        assert wait_for(lambda: any("in loop" in l for l in list(lines)), 60), "".join(lines)[-3000:]
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        proc.wait(120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, "".join(lines)
    assert json.loads((tmp_path / "run" / "run.json").read_text())["interrupted"] is True
    assert (tmp_path / "run" / "bag" / "metadata.yaml").is_file()          # the recorder closed the bag
    assert wait_for(lambda: not processes_matching(str(tmp_path / "run")), 30), processes_matching(str(tmp_path / "run"))


def test_bad_scenario_stops_nodes_with_exit_2(tmp_path):
    cfg = yaml.safe_load((CONFIG / "sim_case2.yaml").read_text())
    cfg["tvf"]["gains"]["K_x"] = float("nan")
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(cfg))
    env = graph_env()
    for exe in ("ugv_plant", "quadrotor_leader", "efd_shape_broadcaster", "formation_controller", "torque_controller"):
        p = subprocess.run([str(executable(exe)), "--ros-args", "-r", "__ns:=/ugv1", "-p", f"scenario:={bad}"],
                           capture_output=True, text=True, timeout=60, env=env)
        assert p.returncode == 2, (exe, p.stdout, p.stderr)
        assert "tvf.gains.K_x" in p.stderr, (exe, p.stderr)
    p = run_scenario(bad, tmp_path / "out", env=env)
    assert p.returncode == 2 and "tvf.gains.K_x" in p.stderr


@pytest.mark.parametrize("compose", ["all", "robot"])
def test_composed_graph_gives_the_same_run(tmp_path, compose):
    config = _short_scenario(tmp_path, duration=3.0)
    proc = run_scenario(config, tmp_path / "run", "--compose", compose)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert_matches_batch(summary(tmp_path / "run"), config)
    counts = json.loads((tmp_path / "run" / "counts.json").read_text())
    assert all(c["published"] == c["recorded"] for c in counts.values()), counts


@pytest.mark.parametrize("range_, preset, ours, expected, range_after", [
    # localhost-only discovery: UDP on 127.0.0.1 without shared memory; the range rmw_fastrtps leaves to the profile
    ("LOCALHOST", None, False, "config/fastdds_localhost.xml", "SYSTEM_DEFAULT"),
    ("LOCALHOST", "/my/own.xml", False, "/my/own.xml", "LOCALHOST"),     # a user's profile is kept, and the range
    ("SUBNET", None, False, "config/fastdds_default.xml", "SUBNET"),    # multicast discovery: 0.1 s heartbeats only
    ("SUBNET", "/my/own.xml", False, "/my/own.xml", "SUBNET"),
    # ours, chosen by an earlier activation without a range (scripts/test.sh), chosen again for LOCALHOST
    ("LOCALHOST", "config/fastdds_default.xml", True, "config/fastdds_localhost.xml", "SYSTEM_DEFAULT"),
    # run_host.sh's own profile (it sets UAV_FASTDDS_PROFILE to it) is kept by the nodes' scripts
    ("SUBNET", "config/fastdds_net.xml", True, "config/fastdds_net.xml", "SUBNET"),
])
def test_fast_dds_gets_our_profile_unless_the_user_has_one(range_, preset, ours, expected, range_after):
    import os
    import xml.etree.ElementTree as ET
    env = {k: v for k, v in os.environ.items()
           if k not in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE", "UAV_FASTDDS_PROFILE",
                        "UAV_DISCOVERY_RANGE", "ROS_STATIC_PEERS")}
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = range_
    if preset:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(REPO / preset) if preset.startswith("config/") else preset
        if ours:
            env["UAV_FASTDDS_PROFILE"] = env["FASTRTPS_DEFAULT_PROFILES_FILE"]
    p = subprocess.run(["bash", "-c", f'source "{SCRIPTS}/_common.sh" && uav_activate && echo '
                                      '"${FASTRTPS_DEFAULT_PROFILES_FILE:-}|${UAV_FASTDDS_PROFILE:-}|'
                                      '${ROS_AUTOMATIC_DISCOVERY_RANGE:-}|${UAV_DISCOVERY_RANGE:-}"'],
                       capture_output=True, text=True, timeout=60, env=env)
    assert p.returncode == 0, p.stderr
    got, chosen, range_now, remembered = p.stdout.strip().splitlines()[-1].split("|")
    assert got == (str(REPO / expected) if expected.startswith("config/") else expected)
    assert chosen == (got if expected.startswith("config/") else "")       # what run_host.sh may replace
    assert range_now == range_after
    assert remembered == ("LOCALHOST" if range_after == "SYSTEM_DEFAULT" else "")
    if expected in ("config/fastdds_default.xml", "config/fastdds_localhost.xml"):
        ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
        root = ET.parse(got).getroot()
        hb = root.find(".//f:data_writer/f:times/f:heartbeatPeriod", ns)
        assert (int(hb.find("f:sec", ns).text), int(hb.find("f:nanosec", ns).text)) == (0, 100_000_000)
        peers = root.find(".//f:maxInitialPeersRange", ns)
        assert (peers.text if peers is not None else None) == ("64" if range_ == "LOCALHOST" else None)
        kinds = [t.text for t in root.findall(".//f:transport_descriptor/f:type", ns)]
        assert kinds == (["UDPv4"] if range_ == "LOCALHOST" else [])


def _shm_and_udp(pid: int) -> tuple[list[str], list[tuple[str, int]]]:
    """The Fast DDS shared-memory files a process has mapped, and the (address, port) of its UDP sockets."""
    import os
    shm = sorted({ln.split()[-1] for ln in Path(f"/proc/{pid}/maps").read_text().splitlines()
                  if "/dev/shm/fastrtps" in ln})
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    udp = []
    for ln in Path(f"/proc/{pid}/net/udp").read_text().splitlines()[1:]:
        f = ln.split()
        if f[9] in inodes:
            addr, port = f[1].split(":")
            udp.append((".".join(str(int(addr[i:i + 2], 16)) for i in (6, 4, 2, 0)), int(port, 16)))
    return shm, sorted(udp)


PARTICIPANT = "import rclpy, time; rclpy.init(); n = rclpy.create_node('plain_participant'); time.sleep(60)"


@pytest.mark.parametrize("how", ["our script", "plain rclpy (control)"])
def test_a_node_on_one_host_talks_udp_on_loopback_without_shared_memory(tmp_path, how):
    """Under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (the tests', a user's shell) a node started by our scripts
    maps no Fast DDS shared memory and binds its UDP sockets to 127.0.0.1 only (config/fastdds_localhost.xml,
    range SYSTEM_DEFAULT: Fast DDS 2.14 declares a shared-memory port dead and recreates it when its listener
    has not woken for about a second, and its owner then hears nothing through it; the likely cause of a CI
    run's deaf torque controller). The control is a plain rclpy participant in the same environment:
    rmw_fastrtps's own LOCALHOST transports, shared memory among them, which the same reading finds."""
    import sys

    from uav_ugv_formation.supervisor.procs import group_members
    env = graph_env()
    if how == "our script":
        argv = [str(SCRIPTS / "run_ugv_plant.sh"), "--scenario", str(REPO / "config" / "sim_case2.yaml"),
                "--case", "2", "--mode", "lockstep"]        # it waits for the graph (30 s): a participant meanwhile
    else:
        argv = [sys.executable, "-c", PARTICIPANT]
        for k in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE", "UAV_FASTDDS_PROFILE"):
            env.pop(k, None)
    log = tmp_path / "node.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    seen: dict[int, tuple] = {}

    def participant_up() -> bool:
        for pid in group_members(proc.pid):
            try:
                shm, udp = _shm_and_udp(pid)
            except OSError:
                continue
            if len(udp) >= 3:         # discovery and user-data sockets bound: the transports are set up
                seen[pid] = (shm, udp)
        return bool(seen)

    try:
        assert wait_for(participant_up, 90), log.read_text()[-2000:]
    finally:
        stop_group(proc)
    (shm, udp), = seen.values()
    if how == "our script":
        assert shm == [] and udp and all(addr == "127.0.0.1" for addr, _ in udp), (shm, udp)
    else:
        assert shm and any(addr != "127.0.0.1" for addr, _ in udp), (shm, udp)
