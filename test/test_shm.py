"""ros/shm.py: the shared-memory files of a SIGKILLed Fast DDS participant are removed, a live one's are kept.

Real processes: two rclpy nodes (Fast DDS, shared-memory transport, the default on one host) in child
processes; one is SIGKILLed, so its participant is never deleted and its segment stays in /dev/shm; then
:func:`clean_zombies` runs Fast DDS's own ``fastdds shm clean``.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from graph_util import graph_env, import_ros_or_skip, stop

from uav_ugv_formation.ros.shm import ShmCleaned, clean_zombies, fastdds_tool, parse_clean

SHM = Path("/dev/shm")
NODE = ("import os, sys, time, rclpy\n"
        "rclpy.init(); n = rclpy.create_node('shm_' + str(os.getpid()))\n"
        "print('up', flush=True); time.sleep(600)\n")

REPORT = "shm.clean:\n3 ports in use\n2 segments in use\n5 zombie ports cleaned\n355 zombie segments cleaned\n"


def test_the_tool_report_is_read_count_by_count():
    assert parse_clean(REPORT) == ShmCleaned(ports=5, segments=355, ports_in_use=3, segments_in_use=2)
    assert parse_clean("shm.clean:\n3 ports in use\n") is None           # a report cut short is no report
    assert "355 zombie Fast DDS shared-memory segments and 5 ports" in parse_clean(REPORT).line()


def _segments() -> set[str]:
    """Segment names (``fastrtps_<hex id>``, not the port files) in /dev/shm."""
    return {p.name for p in SHM.glob("fastrtps_*") if "port" not in p.name and not p.name.endswith("_el")}


def _node(env: dict) -> tuple[subprocess.Popen, set[str]]:
    """A node in a child process, up, and the segment(s) that appeared with it."""
    before = _segments()
    proc = subprocess.Popen([sys.executable, "-c", NODE], stdout=subprocess.PIPE, text=True, env=env)
    assert proc.stdout.readline().strip() == "up"
    return proc, _segments() - before


def test_a_killed_participants_segment_is_removed_and_a_live_ones_kept():
    import_ros_or_skip()
    if not SHM.is_dir() or fastdds_tool() is None:
        pytest.skip("no /dev/shm, or no tools/fastdds in this environment (the fastdds wheel)")
    env = graph_env()
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)       # the default transports: UDP and shared memory
    env.pop("FASTDDS_DEFAULT_PROFILES_FILE", None)
    killed, k_seg = _node(env)
    live, l_seg = _node(env)
    try:
        assert len(k_seg) == 1 and len(l_seg) == 1 and k_seg != l_seg, (k_seg, l_seg)
        killed.kill()
        killed.wait()
        assert k_seg <= _segments()                         # a SIGKILL leaves the segment behind
        cleaned = clean_zombies()
        assert cleaned is not None and cleaned.segments >= 1 and cleaned.segments_in_use >= 1, cleaned
        left = _segments()
        assert not k_seg & left, "the killed participant's segment is still there"
        assert l_seg <= left, "the live participant's segment was removed"
        (seg,) = l_seg
        assert (SHM / f"{seg}_el").exists()
        assert live.poll() is None
    finally:
        stop(live)
        if killed.poll() is None:
            killed.kill()
