"""The supervisor's processes: each in its own process group, stopped by group.

A process of the graph is started through its ``scripts/run_<node>.sh``,
which execs ``ros2 run uav_ugv_formation NODE`` when ``ros2`` is on PATH, the
installed executable otherwise. ``ros2 run`` (ros2run's ``run_executable``)
is a wrapper: it Popens the node and only waits; SIGTERM kills the wrapper and
orphans the node, SIGINT to the wrapper alone never reaches the node. So the
pid the supervisor holds may be the wrapper's, and every signal goes to the
process group instead (``start_new_session=True``: pgid = the started pid;
the wrapper's child inherits it), and "stopped" means "no live process left in
the group" (read from ``/proc``), never "the wrapper exited".

Exit statuses of a process as the supervisor reads them
(:func:`node_status`): 0, or one of :class:`core.status.ExitStatus` that a
node reports on its own (2 bad input, 3, 5, 6 diverged) propagates; anything
else (1, a signal, ``ros2 run``'s 256 - N for a child killed by signal N)
is a node failure (4).
"""
from __future__ import annotations

import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

from ..core.status import ExitStatus

ROLES = ("view", "graph", "bridge", "robots", "recorder", "discovery")      # in stop order
PROPAGATED = (ExitStatus.BAD_INPUT, ExitStatus.DEPLOYMENT_INCOMPLETE, ExitStatus.RECORDING_INCOMPLETE,
              ExitStatus.DIVERGED)


@dataclass
class Proc:
    """One process the supervisor starts and watches.

    ``nodes``: the fully qualified names of the ROS nodes it runs (for
    duplicate detection and to name who failed); ``role``, one of :data:`ROLES`
    in stop order: ``view`` (the live view, ``foxglove_bridge``: it only listens,
    runs until stopped, stopped first), ``graph`` (the scenario's nodes: they exit by themselves at
    the end of the run, stopped first), ``bridge`` (a Robotino bridge: runs
    until stopped, after the graph, so it sends zero to its robot last),
    ``robots`` (the emulated robots, after the bridges), ``recorder`` (so
    the bag gets every message), ``discovery`` (a Fast DDS discovery server,
    ``run_host.sh ground --serve-discovery``: last, so nobody loses discovery
    while it stops). Once reaped: ``returncode``, and ``cpu_s``
    (user + system CPU of the process and the children it waited for) over
    ``wall_s`` (start to exit), and ``max_rss_kib`` (the largest resident set of
    those, KiB: ``ru_maxrss``). ``rt_priority``: the process starts under SCHED_FIFO at that
    priority (``run_host.sh --control-rt-priority``; 0: the normal policy, inherited).
    """

    label: str
    argv: list[str]
    log: Path
    nodes: tuple[str, ...]
    role: str = "graph"
    popen: Optional[subprocess.Popen] = field(default=None, repr=False)
    returncode: Optional[int] = None
    exited_wall: Optional[float] = None
    started_wall: Optional[float] = None
    cpu_s: Optional[float] = None
    max_rss_kib: Optional[int] = None      # peak resident memory of the process and its waited-for children
    rt_priority: int = 0

    @property
    def wall_s(self) -> Optional[float]:
        if self.started_wall is None or self.exited_wall is None:
            return None
        return self.exited_wall - self.started_wall

    @property
    def pid(self) -> int:
        assert self.popen is not None
        return self.popen.pid

    def start(self, env: dict[str, str]) -> None:
        self.log.parent.mkdir(parents=True, exist_ok=True)
        with open(self.log, "ab") as log:
            self.popen = subprocess.Popen(self.argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                          env=env, start_new_session=True,
                                          preexec_fn=self._realtime if self.rt_priority else None)
        self.started_wall = time.monotonic()

    def _realtime(self) -> None:
        """In the child before exec: SCHED_FIFO at ``rt_priority`` (its threads and children inherit it)."""
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.rt_priority))

    def poll(self) -> Optional[int]:
        """The started process's exit status (None while it runs); the group may outlive it."""
        if self.popen is None:
            return None
        if self.returncode is None:
            if self.popen.returncode is not None:       # reaped elsewhere (Popen.wait): no CPU figure
                self.returncode, self.exited_wall = self.popen.returncode, time.monotonic()
                return self.returncode
            try:
                pid, status, usage = os.wait4(self.popen.pid, os.WNOHANG)
            except ChildProcessError:
                pid, status, usage = 0, 0, None
                self.popen.poll()
                if self.popen.returncode is not None:
                    self.returncode, self.exited_wall = self.popen.returncode, time.monotonic()
            if pid:
                self.returncode, self.exited_wall = os.waitstatus_to_exitcode(status), time.monotonic()
                self.popen.returncode = self.returncode
                self.cpu_s = usage.ru_utime + usage.ru_stime
                self.max_rss_kib = int(usage.ru_maxrss)
        return self.returncode

    def members(self) -> list[int]:
        """Live (non-zombie) pids of the process group."""
        return [] if self.popen is None else group_members(self.popen.pid)

    def alive(self) -> bool:
        return self.popen is not None and (self.poll() is None or bool(self.members()))

    def signal(self, sig: int) -> None:
        """Send ``sig`` to the whole process group (and SIGCONT, so a stopped process handles it)."""
        if self.popen is None:
            return
        for s in (sig, signal.SIGCONT) if sig != signal.SIGKILL else (sig,):
            try:
                os.killpg(self.popen.pid, s)
            except (ProcessLookupError, PermissionError):
                pass


def group_members(pgid: int) -> list[int]:
    """Pids of the live processes whose process group is ``pgid`` (zombies excluded)."""
    out = []
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            stat = (Path("/proc") / name / "stat").read_text()
        except OSError:
            continue
        rest = stat[stat.rfind(")") + 2:].split()
        if len(rest) > 2 and rest[0] not in ("Z", "X") and int(rest[2]) == pgid:
            out.append(int(name))
    return sorted(out)


def describe_exit(rc: int) -> str:
    """A process exit status in words: 'status 6 (DIVERGED)', 'killed by SIGKILL'."""
    if rc < 0:
        return f"killed by {_signame(-rc)}"
    if rc in ExitStatus._value2member_map_:
        return f"status {rc} ({ExitStatus(rc).name})"
    if 128 < rc < 256 and _signame(256 - rc, None):   # ros2 run: sys.exit(-N) of a child killed by N
        return f"status {rc} (killed by {_signame(256 - rc)}, through ros2 run)"
    if 128 < rc < 160 and _signame(rc - 128, None):    # a shell's 128 + N
        return f"status {rc} (killed by {_signame(rc - 128)})"
    return f"status {rc}"


def _signame(n: int, default: Optional[str] = "") -> Optional[str]:
    try:
        return signal.Signals(n).name
    except ValueError:
        return default if default is not None else None


def node_status(rc: int) -> ExitStatus:
    """What a node's exit status means for the run (see the module docstring)."""
    if rc == 0:
        return ExitStatus.SUCCESS
    if rc in [int(s) for s in PROPAGATED]:
        return ExitStatus(rc)
    return ExitStatus.NODE_FAILURE


def stop_group(procs: Sequence[Proc], sig: int, grace_s: float, poll_s: float = 0.05) -> list[Proc]:
    """Signal every live group with ``sig``; after ``grace_s`` SIGKILL what is left.

    Returns the processes that had to be killed. Waits (at most ``grace_s`` + 5 s)
    until no process of any group is alive.
    """
    live = [p for p in procs if p.alive()]
    for p in live:
        p.signal(sig)
    end = time.monotonic() + grace_s
    while time.monotonic() < end and any(p.alive() for p in live):
        time.sleep(poll_s)
    killed = [p for p in live if p.alive()]
    for p in killed:
        p.signal(signal.SIGKILL)
    end = time.monotonic() + 5.0
    while time.monotonic() < end and any(p.alive() for p in killed):
        time.sleep(poll_s)
    for p in live:
        p.poll()
    return killed


# ----------------------------------------------------------------------------- other processes
def _same_net_and_domain(pid: int) -> bool:
    """True when ``pid`` shares our network namespace and ROS_DOMAIN_ID (so its DDS can meet ours)."""
    try:
        if os.stat(f"/proc/{pid}/ns/net").st_ino != os.stat("/proc/self/ns/net").st_ino:
            return False
        env = dict(kv.split(b"=", 1) for kv in Path(f"/proc/{pid}/environ").read_bytes().split(b"\0") if b"=" in kv)
    except OSError:
        return False
    return env.get(b"ROS_DOMAIN_ID", b"0") == os.environ.get("ROS_DOMAIN_ID", "0").encode()


def pids_running_node(fqn: str, exclude: Sequence[int] = ()) -> list[int]:
    """Best effort: pids of processes (ours excluded) whose command line starts node ``fqn``.

    A process matches when its arguments name the node (an argument ending in
    ``/NAME`` or equal to ``NAME``, or ``__node:=NAME``) and its namespace
    (``__ns:=/NS``; none for the root namespace), and it shares our network
    namespace and ROS_DOMAIN_ID. Composed processes are not found.
    """
    ns, _, name = fqn.rpartition("/")
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) in exclude or int(entry) == os.getpid():
            continue
        try:
            args = [a.decode(errors="replace") for a in Path(f"/proc/{entry}/cmdline").read_bytes().split(b"\0") if a]
        except OSError:
            continue
        named = any(a == name or a.endswith("/" + name) or a == f"__node:={name}" for a in args)
        ns_args = [a.split(":=", 1)[1].rstrip("/") or "" for a in args if a.startswith("__ns:=")]
        if named and (ns_args[-1] if ns_args else "") == ns and _same_net_and_domain(int(entry)):
            out.append(int(entry))
    return out


def stop_in_order(procs: Sequence[Proc], sig: int, grace_s: float, recorder_grace_s: float) -> list[Proc]:
    """:func:`stop_group` role by role, in :data:`ROLES` order (the recorder with its own grace)."""
    killed: list[Proc] = []
    for role in ROLES:
        tier = [p for p in procs if p.role == role]
        if tier:
            killed += stop_group(tier, sig, recorder_grace_s if role == "recorder" else grace_s)
    return killed


__all__ = ["Proc", "ROLES", "stop_in_order", "describe_exit", "group_members", "node_status", "pids_running_node", "stop_group"]
