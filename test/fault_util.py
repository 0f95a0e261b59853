"""Helpers for the fault tests: a probe node that records every graph topic, and fault injectors.

The probe is a real rclpy node in the test process (its own context), spun by a
thread; it records (topic, message) for every topic of ``topics.graph_topics`` (without the markers and
diagnostics of the 3-D view; with ``/tf``)
in arrival order. Messages it is told to ignore (an injector's own, marked by
``child_frame_id``) are kept apart.
"""
from __future__ import annotations

import importlib
import math
import os
import re
import signal
import subprocess
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator, Optional

from graph_util import SCRIPTS, stop, wait_for

INJECTED = "injected"        # child_frame_id of the injector's odometry


class ProbeNode:
    """A node of this test process on the run's domain, spun in a thread (subclasses add entities in setup)."""

    def __init__(self, env: dict, name: str) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self._saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.setup()
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def setup(self) -> None:
        pass

    def _spin(self) -> None:
        while not self._stop.is_set() and self.ctx.ok():
            self.ex.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        import rclpy
        self._stop.set()
        self._thread.join(10)
        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)
        for k, v in self._saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class Probe(ProbeNode):
    """Subscribes to every topic of the graph of ``robots``; ``extra(node)`` may add publishers/timers."""

    def __init__(self, env: dict, robots: list[str], extra: Optional[Callable] = None) -> None:
        self.robots, self._extra = robots, extra
        self.lock = threading.Lock()
        self.msgs: list[tuple[str, object]] = []
        super().__init__(env, "fault_probe")

    def setup(self) -> None:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from uav_ugv_formation.ros import topics
        reliable = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1000)
        latched = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        # the graph's topics and /tf (frames from the odometry); not the markers and diagnostics: big arrays
        # whose decoding in this test process made it fall seconds behind the run on a loaded machine
        wanted = {**topics.graph_topics(self.robots, viz=False), topics.TF: topics.TYPES[topics.TF]}
        for topic, typ in wanted.items():
            pkg, _, name = typ.split("/")
            cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
            self.node.create_subscription(cls, topic, lambda m, t=topic: self._got(t, m),
                                          latched if topic == topics.FORMATION_PHASE else reliable)
        self.extra = self._extra(self.node) if self._extra is not None else None

    def _got(self, topic: str, msg) -> None:
        with self.lock:
            self.msgs.append((topic, msg))

    def on(self, topic: str) -> list:
        with self.lock:
            return [m for t, m in self.msgs if t == topic]

    def count(self) -> int:
        with self.lock:
            return len(self.msgs)


def nonfinite_messages(probe: Probe) -> list[tuple[str, str]]:
    """(topic, field) of every recorded message with a non-finite field, the injector's own left out."""
    from uav_ugv_formation.ros.checks import nonfinite_field
    bad = []
    with probe.lock:
        msgs = list(probe.msgs)
    for topic, m in msgs:
        if getattr(m, "child_frame_id", "") == INJECTED:
            continue
        f = nonfinite_field(m)
        if f:
            bad.append((topic, f))
    return bad


@contextmanager
def graph(config: Path, out: Path, env: dict, *args: str) -> Iterator[tuple[subprocess.Popen, list[str]]]:
    """run_scenario.sh as a process; yields it and its output lines (read by a thread); stops it at the end."""
    proc = subprocess.Popen([str(SCRIPTS / "run_scenario.sh"), str(config), "--out", str(out), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: [lines.append(line) for line in proc.stdout], daemon=True)
    reader.start()
    try:
        yield proc, lines
    finally:
        if proc.poll() is None:
            stop(proc, 30)
        reader.join(10)


def pid_of(lines: list[str], label: str, timeout: float = 120.0) -> int:
    pattern = re.compile(rf"\[run\] {re.escape(label)} \(pid (\d+)\)")
    assert wait_for(lambda: any(pattern.search(line) for line in lines), timeout), "".join(lines)[-3000:]
    return int(next(pattern.search(line).group(1) for line in lines if pattern.search(line)))


def pause(pid: int) -> None:
    os.kill(pid, signal.SIGSTOP)


def resume(pid: int) -> None:
    os.kill(pid, signal.SIGCONT)


def finite(x: float) -> bool:
    return math.isfinite(x)
