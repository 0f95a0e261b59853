"""ros/teardown.py: a process whose DDS teardown is stuck in C with the GIL held (what Fast DDS's
participant deletion does, eProsima/Fast-DDS#6513) still exits, with its own status and one line.

The stuck teardown is a libc ``sleep`` called through ``ctypes.PyDLL`` (which keeps the GIL, as rclpy's
``destroy_node`` does): no Python thread or signal handler could end it.
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src" / "uav_ugv_formation"
LINE = "DDS teardown did not finish within"


def _run(code: str, tmp_path: Path) -> subprocess.CompletedProcess:
    script = tmp_path / "prog.py"
    script.write_text(textwrap.dedent(code))
    env = dict(os.environ, PYTHONPATH=f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    return subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, env=env)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="POSIX timers through glibc: Linux only")
@pytest.mark.parametrize("status", [0, 4, 130])
def test_a_teardown_stuck_with_the_gil_exits_with_the_status_and_names_itself(tmp_path, status):
    proc = _run(f"""
        import ctypes
        from uav_ugv_formation.ros.teardown import bounded_teardown
        print("work done", flush=True)
        with bounded_teardown({status}, "prog", limit_s=0.3):
            ctypes.PyDLL(None).sleep(3600)     # in C, GIL held
        print("unreachable", flush=True)
        raise SystemExit(99)
        """, tmp_path)
    assert proc.returncode == status, proc.stdout + proc.stderr
    out = proc.stdout + proc.stderr
    assert "work done" in out and "unreachable" not in out
    lines = [ln for ln in out.splitlines() if LINE in ln]
    assert len(lines) == 1 and lines[0].startswith("prog: ") and f"exiting {status} without it" in lines[0], out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="POSIX timers through glibc: Linux only")
def test_a_teardown_in_time_disarms_the_watchdog(tmp_path):
    proc = _run("""
        import time
        from uav_ugv_formation.ros.teardown import bounded_teardown
        with bounded_teardown(4, "prog", limit_s=0.2):
            pass
        time.sleep(1.0)                       # past both timers: had they stayed armed, exit 4 and the line
        print("after", flush=True)
        """, tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "after" in proc.stdout and LINE not in proc.stdout + proc.stderr


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="POSIX timers through glibc: Linux only")
def test_run_many_exits_with_the_nodes_code_when_destroy_node_is_stuck(tmp_path):
    """The real wiring (ros.node_base.run_many over rclpy): the node's on_shutdown runs before the teardown,
    and a destroy_node stuck in C still ends the process with the node's exit code."""
    rclpy = pytest.importorskip("rclpy")
    del rclpy
    marker = tmp_path / "shutdown_ran"
    proc = _run(f"""
        import ctypes
        from rclpy.node import Node
        from uav_ugv_formation.ros.node_base import run_many

        class Stuck(Node):
            def __init__(self):
                super().__init__("stuck_teardown")
                self.exit_code = 3
            def on_shutdown(self):
                open({str(marker)!r}, "w").write("yes")
            def destroy_node(self):
                ctypes.PyDLL(None).sleep(3600)

        raise SystemExit(run_many([Stuck], ["prog"]))
        """, tmp_path)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert marker.read_text() == "yes"
    assert sum(LINE in ln for ln in (proc.stdout + proc.stderr).splitlines()) == 1
