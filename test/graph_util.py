"""Helpers for tests that start the real node graph as processes over Fast DDS."""
from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import time
from pathlib import Path
from typing import Optional

import pytest

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = REPO / "scripts"
INSTALL_LIB = [REPO / "install" / "lib" / "uav_ugv_formation", REPO / "install" / "uav_ugv_formation" / "lib" / "uav_ugv_formation"]


def import_ros_or_skip() -> None:
    """At the top of a test module, before its ROS imports: under scripts/test.sh
    (``UAV_UGV_REQUIRE_ROS=1``) a missing rclpy fails the module, under bare pytest it is skipped."""
    if os.environ.get("UAV_UGV_REQUIRE_ROS") == "1":
        import rclpy  # noqa: F401
    else:
        pytest.importorskip("rclpy")
        pytest.importorskip("uav_ugv_msgs.msg")


def require_sched_fifo(priority: int) -> None:
    """Skip, with the supervisor's own one-line reason, where this process may not start children under
    SCHED_FIFO at ``priority`` (``supervisor.options.check_rt_priority``: tried, not inferred)."""
    from uav_ugv_formation.supervisor.options import UsageError, check_rt_priority

    try:
        check_rt_priority(priority)
    except UsageError as exc:
        pytest.skip(str(exc))


def require_graph() -> None:
    """Fail (under scripts/test.sh) or skip (bare pytest) when the workspace is not built and sourced."""
    try:
        import rclpy  # noqa: F401
        import uav_ugv_msgs.msg  # noqa: F401
    except ImportError as exc:
        if os.environ.get("UAV_UGV_REQUIRE_ROS") == "1":
            pytest.fail(f"ROS workspace not importable: {exc}")
        pytest.skip(f"ROS workspace not importable: {exc}")
    if executable("ugv_plant") is None:
        pytest.fail("install/lib/uav_ugv_formation/ugv_plant not found: run scripts/setup.sh")


def executable(name: str) -> Optional[Path]:
    for d in INSTALL_LIB:
        if (d / name).is_file():
            return d / name
    return None


def graph_env(domain: Optional[int] = None) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain if domain is not None else random.randint(100, 230))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def run_scenario(config: Path, out: Path, *args: str, timeout: float = 600.0,
                 env: Optional[dict] = None) -> subprocess.CompletedProcess:
    return subprocess.run([str(SCRIPTS / "run_scenario.sh"), str(config), "--out", str(out), "--quiet", *args],
                          capture_output=True, text=True, timeout=timeout, env=env or graph_env())


def summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def processes_matching(pattern: str) -> list[str]:
    """Command lines of live processes containing ``pattern`` (excluding pgrep itself)."""
    if shutil.which("pgrep") is None:
        out = []
        for pid in os.listdir("/proc"):
            if pid.isdigit():
                try:
                    cmd = (Path("/proc") / pid / "cmdline").read_bytes().replace(b"\0", b" ").decode()
                except OSError:
                    continue
                if pattern in cmd:
                    out.append(cmd)
        return out
    proc = subprocess.run(["pgrep", "-af", pattern], capture_output=True, text=True)
    return [line for line in proc.stdout.splitlines() if "pgrep" not in line]


def stop(proc: subprocess.Popen, timeout: float = 10.0) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def stop_group(proc: subprocess.Popen, timeout: float = 30.0) -> None:
    """SIGINT to the process group of ``proc`` (started with ``start_new_session``), SIGKILL after ``timeout``."""
    if proc.poll() is not None:
        return
    os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def wait_for(predicate, timeout: float, period: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(period)
    return predicate()
