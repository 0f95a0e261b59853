"""The supervised run of cli/run_scenario.py: start, watch, estop, stop in order; its outcome and exit status."""
from __future__ import annotations

import faulthandler
import json
import os
import resource
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from ..core.status import ExitStatus, most_severe, summary_verdict
from ..ros.recorder_gate import write_published
from ..ros.shm import clean_zombies
from ..ros.teardown import bounded_teardown
from .plan import Plan
from .procs import Proc, describe_exit, node_status, pids_running_node, stop_in_order
from .watch import Fault, ProgressWatch, run_time
from .results import _last_line, _processes, log_tail, diverged_nodes, latency_line, print_summary, report_counts

from .options import Options, UsageError

PROG = "run_scenario.sh"
PHASE_DONE = 3
EARLY_EXIT_GRACE_S = 3.0     # a status-0 exit is a fault when the end is not seen this much later
ESTOP_ACK_S = 1.0            # wait for the estop acknowledgements at most this long
ZERO_WAIT_S = 2.0            # ... and for zero-velocity odometry of every robot at most this long
ZERO_WAIT_ROBOTS_S = 5.0     # ... on Robotinos (from 0.68 m/s: the robot's 500 ms motor timeout, or its 1.7 s ramp)
DUPES_EVERY_S = 0.5
GROUND_EVERY_S = 0.2      # a robot host looks for the ground station's writers (supervisor/ground.py)
FAULT_LOG_LINES = 8        # lines of the blamed process's log printed under a fault
CLOSE_S = 10.0            # the supervisor's own ROS node torn down within this, else it exits without (close_bounded)


# ----------------------------------------------------------------------------- the run
@dataclass
class Outcome:
    statuses: list[ExitStatus] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)
    faults: list[dict] = field(default_factory=list)
    killed: list[str] = field(default_factory=list)
    estop: Optional[dict] = None
    interrupted: bool = False
    done: bool = False
    ended_by: Optional[str] = None    # across hosts: phase (DONE heard), nodes (they exited on it), ground_left

    def stopping_faults(self) -> list[dict]:
        """The faults that stopped the run (not the live view's exit)."""
        return [f for f in self.faults if f.get("stopped_run", True)]

    def add(self, status: ExitStatus, reason: str) -> None:
        self.statuses.append(status)
        self.reasons.append(reason)


class Supervisor:
    """Starts the plan, watches it, decides, stops it (see the module docstring)."""

    def __init__(self, opts: Options, sc: Any, out: Path, plan: Plan) -> None:
        from ..ros import topics
        from ..supervisor.progress import Progress
        from ..supervisor.rosio import SupervisorNode

        self.opts, self.sc, self.out, self.plan = opts, sc, out, plan
        self.graph_procs = [p for p in plan.procs if p.role == "graph"]     # they exit by themselves at the end
        self.services = [p for p in plan.procs if p.role in ("bridge", "robots", "discovery")]    # run until stopped
        self.views = [p for p in plan.procs if p.role == "view"]     # the live view: nothing waits for it
        self.recorder = next((p for p in plan.procs if p.role == "recorder"), None)
        self.outcome = Outcome()
        self.signal: Optional[int] = None
        self.watch = ProgressWatch(plan.watched, sc.dt, opts.mode, opts.stall_s, opts.silence_s, opts.startup_s,
                                   started_wall=time.monotonic(), relative_stamps=plan.wall_stamps)
        types = {w.topic: (topics.TYPES.get(w.topic) or topics.TYPES[w.topic.rsplit("/", 1)[1]]) for w in plan.watched}
        self.robots = list(plan.estop_robots or sc.robot_names)      # the robots this supervisor stops
        self.ros = SupervisorNode(self.robots, plan.watched, self.watch.record, types)
        self.progress = Progress(enabled=not opts.quiet)
        self.done_wall: Optional[float] = None
        self.early_exits: dict[str, float] = {}
        self.dupes_since: dict[str, float] = {}      # duplicate line -> when first seen (plan.dupe_persist_s)
        self.allowed_seen: set[tuple[str, str]] = set()      # (topic, node) of --allow-publisher, reported once
        self.views_down: set[str] = set()
        self.start_fault: Optional[Fault] = None     # a process that could not be started (start)

    def say(self, text: str, err: bool = False) -> None:
        self.progress.end_line()
        print(text, file=sys.stderr if err else sys.stdout, flush=True)

    # ------------------------------------------------------------------ start
    def start(self) -> None:
        env = dict(os.environ)
        for name, value in self.plan.env.items():
            if value is None:
                env.pop(name, None)
            else:
                env[name] = value
        for p in self.plan.procs:
            try:
                p.start(env)
            except (OSError, subprocess.SubprocessError) as exc:     # the ones started are stopped by the caller
                how = (f"SCHED_FIFO at {p.rt_priority} refused in the child" if p.rt_priority
                       and isinstance(exc, subprocess.SubprocessError) else str(exc))
                self.start_fault = Fault(self._who(p), f"could not start ({how})")
                return
            if not self.opts.quiet:
                extra = f" -> {self.plan.bag}" if p.role == "recorder" else ""
                self.say(f"[run] {p.label}{extra} (pid {p.pid})")
        if not self.opts.quiet:
            where = ("; robots: " + ", ".join(f"{r} -> {h}:{port}" for r, (h, port) in
                                              zip(self.sc.robot_names, self.opts.endpoints))) if self.plan.bridges else ""
            view = f"; live view on {self.plan.view}" if self.plan.view else ""
            self.say(f"[run] {len(self.graph_procs) + len(self.services) + len(self.views)} processes{where}{view}; "
                     f"logs in {self.out / 'logs'}")

    # ------------------------------------------------------------------ watch
    def fault(self, f: Fault, stops_run: bool = True) -> None:
        self.outcome.add(f.status, f.line())
        self.outcome.faults.append({"node": f.node, "why": f.why, "status": int(f.status),
                                    "detected_unix_s": time.time(), "run_time_s": run_time(self.watch),
                                    "stopped_run": stops_run})
        self.say(f"[run] FAULT at t = {run_time(self.watch):.2f} s: {f.line()}"
                 + ("" if stops_run else " (the run goes on)"), err=True)
        proc = self._proc_of(f.node)
        if proc is not None and proc.log.is_file():
            self.outcome.faults[-1]["log"] = str(proc.log)
            tail = log_tail(proc.log, FAULT_LOG_LINES)
            where = proc.log.relative_to(self.out) if proc.log.is_relative_to(self.out) else proc.log
            self.say(f"[run]   {where}, its last {len(tail)} lines:" if tail else f"[run]   {where} is empty", err=True)
            for line in tail:
                self.say(f"[run]   | {line}", err=True)

    def _proc_of(self, node: str) -> Optional[Proc]:
        """The process a fault blames: the one running ``node`` (a node name or a process label)."""
        return next((p for p in self.plan.procs if node == self._who(p) or node in p.nodes or node == p.label), None)

    def _check_views(self) -> None:
        """The live view exited during the run: a node failure (4) that does not stop the run."""
        for p in self.views:
            if p.label in self.views_down or p.poll() is None:
                continue
            self.views_down.add(p.label)
            last = _last_line(p.log)
            self.fault(Fault(self._who(p), f"exited during the run ({describe_exit(p.returncode)})"
                             + (f": {last}" if last else ""), ExitStatus.NODE_FAILURE), stops_run=False)

    def _who(self, p: Proc) -> str:
        if not p.nodes:
            return p.label
        return p.nodes[0] if len(p.nodes) == 1 else f"{p.label} [{', '.join(p.nodes)}]"

    def _check_procs(self, now: float) -> Optional[Fault]:
        if self.plan.end_on_clean_exit and not self.watch.done and self.graph_procs \
                and all(p.poll() == 0 for p in self.graph_procs):
            # a robot host (run_host.sh): its nodes exit 0 only on phase DONE, which reached them; the
            # supervisor's own copy of the phase may still be on its way over a starved link
            self.watch.done, self.done_wall = True, now
            self.outcome.ended_by = "nodes"
            self.say("[run] the host's nodes saw the end of the run (phase DONE) and exited")
        for p in self.plan.procs:
            rc = p.poll()
            if rc is None or p.role == "view":     # the view: _check_views
                continue
            if p.role == "recorder":
                return Fault("/recorder", f"the recorder exited during the run ({describe_exit(rc)})",
                             ExitStatus.RECORDING_INCOMPLETE)
            if rc != 0 or p.role != "graph":     # a bridge or the robots: never by themselves
                st = node_status(rc)
                return Fault(self._who(p), f"exited during the run ({describe_exit(rc)})",
                             st if st != ExitStatus.SUCCESS else ExitStatus.NODE_FAILURE)
            if self.watch.done:
                continue
            first = self.early_exits.setdefault(p.label, now)
            if now - first > EARLY_EXIT_GRACE_S:
                return Fault(self._who(p), "exited (status 0) before the end of the run")
        return None

    def _check_dupes(self) -> Optional[Fault]:
        from ..supervisor.dupes import allowed_publishers, duplicate_nodes, extra_publishers

        writers = self.plan.writers
        nodes, pubs = self.ros.graph(list(writers))
        allowed = self.opts.allow_publishers
        for topic, names in allowed_publishers(pubs, list(writers), allowed).items():
            for n in names:
                if (topic, n) not in self.allowed_seen:
                    self.allowed_seen.add((topic, n))
                    self.say(f"[run] {n} also publishes on {topic} (--allow-publisher): not a fault", err=True)
        own = self.plan.own_nodes
        found = [(name, f"{n} nodes named {name} ({self._pids(name)})") for name, n in duplicate_nodes(nodes).items()
                 if own is None or name in own]
        for topic, names in extra_publishers(pubs, list(writers), allowed).items():
            shown = [n if "_UNKNOWN_" not in n else "(a node not yet named)" for n in names]
            found.append((writers[topic], f"{len(names)} publishers on {topic}: {', '.join(shown)} "
                                          f"({self._pids(writers[topic])})"))
        if self.plan.dupe_persist_s > 0:      # across hosts: a killed host's participants outlive it by their lease
            now = time.monotonic()
            self.dupes_since = {key: self.dupes_since.get(key, now) for key in (n for n, _ in found)}
            found = [(n, line + f" (for {now - self.dupes_since[n]:.1f} s)") for n, line in found
                     if now - self.dupes_since[n] >= self.plan.dupe_persist_s]
        if not found:
            return None
        return Fault(found[0][0], "duplicate in the graph: " + "; ".join(line for _, line in found))

    def _check_ground(self, now: float) -> Optional[Fault]:
        """A robot host: the ground station gone after Task 2 ends the run (0), gone mid-run a fault (supervisor/ground.py)."""
        from ..supervisor import ground

        g = self.plan.ground
        had = g.tvf_unix_s
        v = g.update(time.time(), self.ros.phase, self.ros.any_writer(ground.ground_topics()))
        if had is None and g.tvf_unix_s is not None and self.plan.ground_file is not None:
            ground.save(self.plan.ground_file, g)
        if isinstance(v, Fault):
            return v
        if v is not None:
            self.watch.done, self.done_wall = True, now
            self.outcome.ended_by = "ground_left"
            self.say(f"[run] {v}")
        return None

    def _pids(self, name: str) -> str:
        ours = [p for p in self.plan.procs if name in p.nodes]
        own_pids = [m for p in self.plan.procs for m in p.members()] + [p.pid for p in self.plan.procs]
        parts = [f"ours: {p.label} pid {','.join(map(str, p.members() or [p.pid]))}" for p in ours]
        others = pids_running_node(name, exclude=own_pids)
        parts.append("other: " + (f"pid {','.join(map(str, others))}" if others else "pid unknown (not started by this run)"))
        return "; ".join(parts)

    def loop(self) -> None:
        next_watch = next_dupes = next_ground = 0.0
        while True:
            self.ros.spin_once(0.05)
            now = time.monotonic()
            if self.signal is not None:
                self.outcome.interrupted = True
                self.say(f"[run] interrupted ({signal.Signals(self.signal).name}): stopping the graph", err=True)
                return
            if self.ros.phase == PHASE_DONE and not self.watch.done:
                self.watch.done, self.done_wall = True, now
                self.outcome.ended_by = "phase"
                if not self.opts.quiet:
                    self.say(f"[run] end of the run at t = {run_time(self.watch):.2f} s: waiting for the nodes to exit")
            f = self._check_procs(now)
            if not self.watch.done:
                self._check_views()
            if f is None and now >= next_watch:
                next_watch = now + 0.1
                f = self.watch.check(now)
            if f is None and now >= next_dupes:
                next_dupes = now + DUPES_EVERY_S
                f = self._check_dupes()
            if f is None and self.plan.ground is not None and not self.watch.done and now >= next_ground:
                next_ground = now + GROUND_EVERY_S
                f = self._check_ground(now)
                if f is None and self.watch.done:       # the ground station left after Task 2: the end
                    self.outcome.done = True
                    return
            if f is not None:
                self.fault(f)
                return
            if self.watch.done:
                if all(p.poll() is not None and not p.members() for p in self.graph_procs):
                    self.outcome.done = True
                    return
                if now - (self.done_wall or now) > self.opts.exit_s:
                    left = [self._who(p) for p in self.graph_procs if p.alive()]
                    self.fault(Fault(left[0], f"did not exit within {self.opts.exit_s:g} s of the end of the run"
                                     + (f" (also: {', '.join(left[1:])})" if left[1:] else "")))
                    self.outcome.done = True
                    return
            if self.watch.first_step_wall is not None and not self.watch.done:
                t = run_time(self.watch)
                wall = now - self.watch.first_step_wall
                self.progress.update(t, self.ros.phase, t / wall if wall > 0.5 else None)

    # ------------------------------------------------------------------ stop
    def estop(self) -> None:
        from ..ros import topics

        sent = time.time()
        reached = self.ros.estop(ESTOP_ACK_S)
        robots = self.robots
        if self.plan.bridges and self.plan.bag is not None:      # /<r>/estop is recorded: count what we sent
            write_published(str(self.out / "stats"), "/" + self.ros.node.get_name(),
                            {topics.robot_topic(r, topics.ESTOP): 1 for r in robots})
        # the robots whose odometry source (plant, bridge) still runs
        live = [r for r in robots if any(self.plan.writers.get(topics.robot_topic(r, topics.ODOM)) in p.nodes
                                         and p.poll() is None for p in self.plan.procs)]
        end = time.monotonic() + (ZERO_WAIT_ROBOTS_S if self.plan.bridges else ZERO_WAIT_S)
        while time.monotonic() < end and not set(live) <= self.ros.zero_seen:
            self.ros.spin_once(0.05)
        zero = [r for r in robots if r in self.ros.zero_seen]
        self.outcome.estop = {"sent_unix_s": sent, "subscribers": reached, "zero_velocity_seen": zero}
        self.say(f"[run] estop: zero commanded to {', '.join(robots)} ({reached} subscribers); "
                 f"odometry at zero velocity from: {', '.join(zero) or 'none'}", err=True)

    def stop(self) -> None:
        """The graph, then the bridges (zero to the robots), the emulated robots, the recorder."""
        killed = stop_in_order(self.plan.procs, signal.SIGINT, self.opts.kill_after_s, max(30.0, self.opts.kill_after_s))
        self.outcome.killed = [p.label for p in killed]
        faulted = {f["node"] for f in self.outcome.faults}
        for p in self.services:       # stopped by us: a bridge's 4 is zero not acknowledged by its robot
            if self._who(p) in faulted or p.returncode in (0, None):
                continue
            if p.label in self.outcome.killed:
                why = f"did not stop within {self.opts.kill_after_s:g} s of SIGINT (SIGKILLed)"
            else:
                why = f"exited with {describe_exit(p.returncode)} when stopped" + (
                    " (zero not acknowledged by its robot; its own 500 ms timeout stops it)"
                    if p.role == "bridge" and p.returncode == ExitStatus.NODE_FAILURE else "")
            status = node_status(p.returncode)
            self.outcome.add(status if status != ExitStatus.SUCCESS else ExitStatus.NODE_FAILURE,
                             f"{self._who(p)}: {why}")
        if killed:
            self.say(f"[run] killed (SIGKILL, did not stop within the limit): {', '.join(p.label for p in killed)}",
                     err=True)

    def close(self) -> None:
        self.ros.close()


def finish(sup: Supervisor) -> int:
    o, out, plan = sup.outcome, sup.out, sup.plan
    if sup.signal is not None and not o.interrupted:      # a Ctrl-C during the stop counts too
        o.interrupted = True
        print(f"[run] interrupted ({signal.Signals(sup.signal).name}) while stopping", file=sys.stderr, flush=True)
    faulted = bool(o.stopping_faults()) or o.interrupted
    if plan.bag is not None:
        report_counts(out, plan.bag, o, faulted, extra_allowed=bool(sup.opts.allow_publishers))
    for line in diverged_nodes(out / "stats"):        # the plant named each robot whose state diverged
        o.add(ExitStatus.DIVERGED, f"diverged: {line}")
    latency = latency_line(out / "stats")
    if latency:
        print(latency, flush=True)
    if plan.summary is not None and plan.summary.is_file() and (o.done or o.interrupted):
        s = json.loads(plan.summary.read_text())
        status, lines = summary_verdict(s)
        print_summary(s)
        for line in lines:
            o.add(status, line) if status != ExitStatus.SUCCESS else print(f"[run] warning: {line}", flush=True)
        print(f"[run] summary: {plan.summary}", flush=True)
    elif o.done and not o.stopping_faults() and plan.summary is not None:
        o.add(ExitStatus.NODE_FAILURE, f"/efd_shape_broadcaster: no run summary written ({plan.summary})")
    if plan.bridges and plan.summary is not None and plan.summary.is_file() and o.done:
        from ..cli.robotino_loop import compare

        compare(sup.sc, out, json.loads(plan.summary.read_text()), plan.robots, _processes(plan),
                plan.emulator_stats)
    if o.interrupted:
        o.statuses.append(ExitStatus.INTERRUPTED)
    status = most_severe(o.statuses)
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    verdict = {"status": int(status), "status_name": status.name, "reasons": o.reasons, "faults": o.faults,
               "estop": o.estop, "killed": o.killed, "interrupted": o.interrupted,
               "run_time_s": run_time(sup.watch), "wall_s": time.monotonic() - sup.watch.started_wall,
               "supervisor_cpu_s": me.ru_utime + me.ru_stime, "processes_cpu_s": kids.ru_utime + kids.ru_stime,
               "processes": _processes(plan)}
    if plan.host is not None:
        verdict["host"] = plan.host
        verdict["ended_by"] = o.ended_by       # phase | nodes | ground_left | null (a fault, a signal)
    if plan.bridges:
        verdict["endpoints"] = {r: list(e) for r, e in zip(sup.sc.robot_names, sup.opts.endpoints)}
    (out / "run.json").write_text(json.dumps(verdict, indent=2) + "\n")
    if status == ExitStatus.SUCCESS:
        return 0
    head = f"[run] {status.name} (exit {int(status)})"
    for reason in o.reasons:
        print(f"{head}: {reason}", file=sys.stderr, flush=True)
    if not o.reasons:
        print(f"{head}: stopped on request (logs in {out / 'logs'})", file=sys.stderr, flush=True)
    return int(status)


def prepare_out(out: Path, record: bool) -> None:
    """Make DIR/logs, remove what an earlier run left there; UsageError (--out) if DIR/bag exists already."""
    if record and (out / "bag").exists():
        raise UsageError(f"--out: {out / 'bag'} exists already (choose another --out)")
    (out / "logs").mkdir(parents=True, exist_ok=True)
    for stale in ("summary.json", "counts.json", "run.json", "loop.json", "emulator_stats.json"):
        (out / stale).unlink(missing_ok=True)
    for f in (out / "stats").glob("*.json"):
        f.unlink()


def run_dir(prog: str, given: Optional[Path], default: Path, record: bool) -> Optional[Path]:
    """The run's DIR (``--out``, else ``default``), resolved and prepared (:func:`prepare_out`); None, after one
    line on stderr, when ``--out`` is refused (its bag exists already: exit 2)."""
    out = (given or default).resolve()
    try:
        prepare_out(out, record)
    except UsageError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return None
    return out


def run_plan(opts: Options, sc: Any, out: Path, plan: Plan) -> int:
    """Start, watch, stop and judge ``plan`` (also each host's part: ``cli/run_host.py``); the exit status.

    ``kill -USR1`` the supervisor's pid: every thread's Python stack on its stderr (faulthandler), the run going
    on; for a supervisor that does not exit (the test bed sends it before stopping a host still running).
    The verdict (``run.json``, the exit status) is made before the supervisor's own ROS node is torn down, and
    that teardown is bounded (:func:`close_bounded`). Last, the zombie Fast DDS shared-memory files that the
    killed or cut-short processes left are removed (:func:`ros.shm.clean_zombies`; one line when there were any).
    """
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    sup = Supervisor(opts, sc, out, plan)

    def on_signal(signum, _frame):
        if sup.signal is None:
            sup.signal = signum

    signal.signal(signal.SIGINT, on_signal)     # also: children start with the default dispositions
    signal.signal(signal.SIGTERM, on_signal)
    try:
        sup.start()
        if sup.start_fault is not None:
            sup.fault(sup.start_fault)
        else:
            sup.loop()
        if sup.outcome.stopping_faults() or sup.outcome.interrupted:
            sup.estop()
        sup.stop()
    except BaseException:
        stop_in_order(plan.procs, signal.SIGINT, opts.kill_after_s, opts.kill_after_s)
        with bounded_teardown(ExitStatus.FAILURE, "[run] supervisor"):
            sup.close()
        raise
    status = finish(sup)
    close_bounded(sup, status, out / "run.json")
    cleaned = clean_zombies()         # what killed or cut-short processes left in /dev/shm (ros/shm.py)
    if cleaned is not None and cleaned.segments + cleaned.ports and not opts.quiet:
        sup.say(f"[run] {cleaned.line()}")
    return status


def close_bounded(sup: "Supervisor", status: int, verdict: Path, limit_s: float = CLOSE_S) -> None:
    """Tear the supervisor's ROS node down (DDS participant, rclpy context) within ``limit_s``, else exit with
    ``status`` (the verdict, already made: the run is judged, its processes stopped, its bag closed).

    The bound is :func:`ros.teardown.bounded_teardown`'s: Fast DDS's participant deletion can spin for tens of
    seconds with the GIL held (eProsima/Fast-DDS#6513, seen in graph nodes; a robot host's supervisor once never
    exited after stopping its robot, the ground station SIGKILLed mid-run, 1 bed run in 4), so no Python can act
    then; a POSIX timer prints the one line and exits. The verdict file carries ``"teardown"`` while the teardown
    runs (nothing can be written once it is stuck); a teardown in time removes it again."""
    line = (f"the supervisor's own ROS node did not shut down within {limit_s:g} s (DDS teardown): exited "
            f"with the verdict made ({status})")
    try:
        data = json.loads(verdict.read_text())
        verdict.write_text(json.dumps({**data, "teardown": line}, indent=2) + "\n")
    except (OSError, ValueError):
        data = None
    sys.stdout.flush()
    sys.stderr.flush()
    with bounded_teardown(status, "[run] supervisor", limit_s):
        sup.close()
    if data is not None:
        verdict.write_text(json.dumps(data, indent=2) + "\n")
