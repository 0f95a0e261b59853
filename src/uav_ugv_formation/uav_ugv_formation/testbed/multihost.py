"""Drive a run across the hosts of a :class:`testbed.netns.NetBed`: one ``run_host.sh`` per namespace.

:class:`MultiHostRun` starts ``scripts/run_host.sh HOST CONFIG --out ROOT/HOST ...`` inside
each host's namespace (its own process group; ROS_DOMAIN_ID given), waits on log lines
(:meth:`wait_log`, e.g. the ground station's task switch), kills every process of one
host (:meth:`kill_host`: SIGKILL to all the pids of its namespace, ``ip netns pids``:
the robot computer dies), restarts it (:meth:`start` with ``resume``), waits for every
host's supervisor to exit (:meth:`wait`) and reads each host's ``run.json``. Fault
injections on the links are the bed's (:meth:`NetBed.link`, :meth:`NetBed.limit`);
:meth:`mark` notes their wall-clock times (``time.time()``, the clock of every stamp).
No ROS here: the hosts are separate processes.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

from .netns import NetBed


def _repo() -> Path:
    here = Path(__file__).resolve()
    return next(d for d in here.parents if (d / "scripts" / "run_host.sh").is_file())


@dataclass
class HostProc:
    host: str
    out: Path
    popen: subprocess.Popen
    log: Path


@dataclass
class MultiHostRun:
    bed: NetBed
    config: Path
    root: Path                         # ROOT/<host>[_<n>] per host start
    domain: int
    options: Sequence[str] = ()        # for every host (e.g. --case 2)
    procs: dict[str, HostProc] = field(default_factory=dict)
    finished: list[HostProc] = field(default_factory=list)
    marks: list[tuple[str, float]] = field(default_factory=list)

    def start(self, host: str, *extra: str, resume: Optional[Path] = None) -> HostProc:
        n = sum(1 for p in self.finished if p.host == host)
        out = self.root / (host if n == 0 and host not in self.procs else f"{host}_{n + 1}")
        out.mkdir(parents=True, exist_ok=True)
        argv = [str(_repo() / "scripts" / "run_host.sh"), host, str(self.config), "--out", str(out), "--quiet",
                "--domain-id", str(self.domain), *self.options, *extra]
        if resume is not None:
            argv += ["--resume", str(resume)]
        env = dict(os.environ)
        for k in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE", "ROS_DISCOVERY_SERVER",
                  "ROS_LOCALHOST_ONLY", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
            env.pop(k, None)
        log = out / "run_host.log"
        with open(log, "ab") as f:
            popen = subprocess.Popen(self.bed.exec_argv(host, argv), stdin=subprocess.DEVNULL, stdout=f,
                                     stderr=subprocess.STDOUT, env=env, start_new_session=True)
        if host in self.procs:
            self.finished.append(self.procs[host])
        self.procs[host] = HostProc(host, out, popen, log)
        return self.procs[host]

    def mark(self, what: str) -> float:
        t = time.time()
        self.marks.append((what, t))
        return t

    def log_has(self, host: str, text: str) -> bool:
        logs = self.procs[host].out / "logs"
        for f in logs.glob("*.log") if logs.is_dir() else ():
            try:
                if text in f.read_text(errors="replace"):
                    return True
            except OSError:
                continue
        return False

    def wait_log(self, host: str, text: str, timeout: float) -> bool:
        """True once ``text`` is in one of host's process logs (False after ``timeout`` s or if it exited)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.log_has(host, text):
                return True
            if self.procs[host].popen.poll() is not None:
                return self.log_has(host, text)
            time.sleep(0.1)
        return False

    def pids(self, host: str) -> list[int]:
        out = subprocess.run(["ip", "netns", "pids", self.bed.ns(host)], capture_output=True, text=True).stdout
        return [int(p) for p in out.split()]

    def kill_host(self, host: str) -> list[int]:
        """SIGKILL every process in host's namespace (all of them ours: the bed's namespaces are ours)."""
        pids = self.pids(host)
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.procs[host].popen.wait(timeout=30)
        end = time.monotonic() + 10
        while self.pids(host) and time.monotonic() < end:
            time.sleep(0.05)
        return pids

    def wait(self, timeout: float) -> dict[str, Optional[int]]:
        """Exit status of every running host's supervisor (None: still running after ``timeout`` s)."""
        end = time.monotonic() + timeout
        for p in self.procs.values():
            try:
                p.popen.wait(timeout=max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        return {h: p.popen.poll() for h, p in self.procs.items()}

    def stop(self) -> None:
        """SIGINT to every host's supervisor still running; after 60 s SIGKILL everything in the bed's namespaces.

        A supervisor still running here gets SIGUSR1 first: its threads' stacks go to its run_host.log
        (faulthandler, :func:`supervisor.run.run_plan`), a record of where a host that never exited hung.
        """
        live = [p for p in self.procs.values() if p.popen.poll() is None]
        for p in live:
            try:
                os.kill(p.popen.pid, signal.SIGUSR1)
            except ProcessLookupError:
                pass
        if live:
            time.sleep(1.0)       # the dump is written by the signal handler: give it a moment before SIGINT
        for p in live:
            try:
                os.killpg(p.popen.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        end = time.monotonic() + 60
        for p in live:
            try:
                p.popen.wait(timeout=max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for h in self.bed.hosts:
            if self.pids(h):
                self.kill_host(h) if h in self.procs else None

    def run_json(self, host: str) -> dict:
        f = self.procs[host].out / "run.json"
        return json.loads(f.read_text()) if f.is_file() else {}


__all__ = ["HostProc", "MultiHostRun"]
