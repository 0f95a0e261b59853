"""``run_scenario.sh CONFIG [options]``: run the whole node graph of a scenario, supervised.

    scripts/run_scenario.sh CONFIG [--case 1|2] [--out DIR] [--mode lockstep|realtime]
                            [--compose auto|none|robot|all] [--no-record] [--quiet]
                            [--stall-s S] [--silence-s S] [--startup-s S] [--exit-s S] [--kill-after-s S]
                            [--robots sim|rest-emulator|rest] [--hosts H1[:P1],H2,...] [--base-port P]
                            [--sid-file FILE] [--allow-publisher NODE ...]
                            [--viz all|tf|none] [--foxglove [--foxglove-host H] [--foxglove-port P]]

Starts the recorder (every topic of the graph into DIR/bag, rosbag2/MCAP), then
``ugv_plant``, ``quadrotor_leader``, ``efd_shape_broadcaster``,
``formation_visualizer`` and, per robot, a ``formation_controller`` (and a
``torque_controller`` in Case 2) in the robot's namespace, each through its
``scripts/run_<node>.sh`` (``--compose robot``: one process per robot for its
two nodes; ``--compose all``: every node in one process; ``auto``, the default:
none up to 8 robots, all above). Each process runs in its own process group
(:mod:`supervisor.procs`: with ``ros2`` on PATH the started pid is ``ros2
run``'s wrapper; signals go to the group).

The 3-D view: ``--viz`` (default ``all``) is what ``formation_visualizer``
sends: ``all`` (``/tf``, ``/tf_static``, ``/formation/markers``,
``/diagnostics``), ``tf`` (frames only; the markers' and diagnostics' publishers
exist, silent), ``none`` (the visualizer is not started; the plant and the
recorder then expect the graph without :data:`ros.topics.VIZ_TOPICS`). The
visualizer is a node of the graph: watched like the others (its exit before
the end is a node failure; with ``--viz all`` a silent ``/diagnostics`` is
too). ``--foxglove`` also starts ``foxglove_bridge`` (the live view, a
WebSocket server on ``ws://H:P``, ``--foxglove-host`` 127.0.0.1,
``--foxglove-port`` 8765; 0: any free port, logged): nothing waits for it, it is
stopped first at the end, and if it exits during the run (a port taken: its
own status 2) the run goes on and ends with status 4, one line naming it and
its last log line. With ``--robots`` the visualizer is not started (``--viz none``; the
bridges broadcast their robots' frames on ``/tf`` and their own ``/diagnostics``),
``--foxglove`` serves the recorded topics and those.

``--robots rest-emulator|rest`` (Sec. 7.2 closed through Robotino bridges, Case 1,
realtime, wall clock): no plant; the robots are emulated (``robotino_emulator``,
one process, one port per robot on 127.0.0.1: free ports, or ``--base-port P``
and up) or real (``--hosts``, one ``HOST[:PORT]`` per robot in the scenario's
order, port 80 by default; ``--sid-file`` for robots with web passwords), each
driven by one ``robotino_bridge`` (``scripts/run_robotino_bridge.sh``, REST
backend, ``initial_pose`` from the scenario, odometry at 1/dt: a realtime
controller advances its deployment filter by dt per odometry message). The
recorder records :func:`ros.topics.bridge_run_topics` (the graph's topics, each
bridge's outputs, each ``/<r>/estop``); the leader and the bridges publish
nothing until it records all of them (:mod:`ros.recorder_gate`). Watched:
``/leader/state`` (the run's clock: its first message is t = 0), each robot's
``odom`` (from its bridge), ``/formation/shape``, each ``cmd_vel``. ``--compose
auto`` puts leader, broadcaster and controllers in one process. At the end of a
complete run :func:`cli.robotino_loop.compare` prints the figures beside the
ideal plant's and the Robotino model's and writes ``loop.json``.

It watches every process and the graph (:mod:`supervisor.watch`,
:mod:`supervisor.dupes`) and stops the run when

* a process exits before the end of the run (at once for a non-zero status; a
  status 0 when the end has not been seen 3 s later), or the recorder dies;
* a lockstep step has not advanced for ``--stall-s`` (4 s), or a watched topic
  is silent for ``--silence-s`` (6 s), or the first step has not come within
  ``--startup-s`` (120 s) of the start (the limits sit above the nodes'
  ``leader_wait_s`` / ``leader_hold_s`` of 0.5 s: a leader paused ~3 s is ridden out);
* a Robotino bridge or the emulated robots exit (they run until stopped);
* a second node of one name, or a second publisher on a topic of the graph
  (``/<r>/cmd_vel``, ``/<r>/wheel_torques``, ``/<r>/odom``, ``/<r>/tracking``,
  ``/clock``, ``/leader/state``, ``/formation/shape``, ``/formation/phase``, a
  bridge's outputs) appears (``--allow-publisher NODE``, repeatable: the
  publishers of the node of that fully qualified name, e.g. ``/fault_probe``, a
  fault injector or a tool started on purpose, are reported once and not a fault);
* after the end, a node has not exited within ``--exit-s`` (30 s);
* SIGINT or SIGTERM (Ctrl-C).

Then it publishes ``true`` on every robot's ``/<r>/estop`` (the plant and the
Robotino bridges latch zero), waits (2 s; 5 s with bridges) for zero-velocity
odometry of every robot whose odometry source still runs, stops the graph
(SIGINT to each group, SIGKILL after ``--kill-after-s``, 5 s), then the bridges
(each sends zero to its robot), the emulated robots, then the recorder (which
closes the bag), and exits with one line naming the node and why. A bridge that
exits non-zero when stopped (4: its robot did not acknowledge zero) fails the run (4). Printed at the end: the
published-versus-recorded message counts (recorded counts read from the MCAP
file with the ``mcap`` library's reader, :func:`bag.reader.count_messages`), the deployment line
and Table 2 (from DIR/summary.json, the shape broadcaster's run summary, also
written when Ctrl-C comes after the end). Progress: one updating line on a
terminal, plain lines otherwise (:mod:`supervisor.progress`).

Files in DIR (default ``bags/<scenario>_case<C>_<time>/``): ``bag/``,
``logs/<process>.log``, ``stats/`` (published counts per node), ``summary.json``,
``counts.json`` (per topic ``published``/``recorded``), with ``--robots``
``emulator_stats.json``, ``loop.json`` and the batch summaries
(:mod:`cli.robotino_loop`), ``run.json`` (the verdict:
``status``, ``status_name``, ``reasons`` [one line each], ``faults`` [``node``,
``why``, ``status``, ``detected_unix_s``, ``run_time_s``, ``stopped_run`` (false: the live
view's exit, the run went on)], ``estop``
[``sent_unix_s``, ``subscribers``, ``zero_velocity_seen``], ``killed`` [processes that
needed SIGKILL], ``interrupted``, ``run_time_s`` (simulated), ``wall_s``,
``supervisor_cpu_s``, ``processes_cpu_s`` (the started processes, once reaped),
``processes`` [per process label: ``role``, ``status``, ``cpu_s``, ``wall_s``, ``max_rss_kib``],
with ``--robots`` ``endpoints`` [per robot: host, port]).

Exit status (:mod:`core.status`, the one table of every command):

{EXIT_STATUS_TABLE}

A node's own status 2, 3, 5 or 6 propagates; any other non-zero status or a
signal is a node failure (4). Several causes: the most severe
(:func:`core.status.most_severe`), every cause printed, one line each.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence

from ..core import status as _status
from ..core.errors import ScenarioError
from ..core.status import ExitStatus, most_severe, summary_verdict
from ..bag.reader import BagError, count_messages, integrity, open_bag
from ..ros.recorder_gate import write_published
from ..supervisor.plan import Plan, make_plan, robot_endpoints, scripts_dir
from ..supervisor.procs import Proc, describe_exit, node_status, pids_running_node, stop_in_order
from ..supervisor.watch import Fault, ProgressWatch, run_time

def _exit_status_table() -> str:
    """The table of core/status.py's docstring (the one table; shown by --help)."""
    doc = _status.__doc__ or ""
    start = doc.index("======")
    rules = [i for i in range(start, len(doc)) if doc.startswith("======", i) and doc[i - 1] == "\n"]
    return doc[start:doc.index("\n", rules[2])]


__doc__ = (__doc__ or "").replace("{EXIT_STATUS_TABLE}", _exit_status_table())
PROG = "run_scenario.sh"
PHASE_DONE = 3
EARLY_EXIT_GRACE_S = 3.0     # a status-0 exit is a fault when the end is not seen this much later
ESTOP_ACK_S = 1.0            # wait for the estop acknowledgements at most this long
ZERO_WAIT_S = 2.0            # ... and for zero-velocity odometry of every robot at most this long
ZERO_WAIT_ROBOTS_S = 5.0     # ... on Robotinos (from 0.68 m/s: the robot's 500 ms motor timeout, or its 1.7 s ramp)
DUPES_EVERY_S = 0.5
GROUND_EVERY_S = 0.2      # a robot host looks for the ground station's writers (supervisor/ground.py)


class UsageError(Exception):
    """A bad command-line argument: one line, exit 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not argparse's usage block
        raise UsageError(message)


def _positive(name: str):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} takes a number of seconds, got {text!r}") from None
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(f"{name} must be a positive number of seconds, got {text!r}")
        return v
    return parse


@dataclass
class Options:
    config: Path
    case: Optional[int] = None
    out: Optional[Path] = None
    mode: str = "lockstep"
    compose: str = "auto"
    record: bool = True
    quiet: bool = False
    stall_s: float = 4.0
    silence_s: float = 6.0
    startup_s: float = 120.0
    exit_s: float = 30.0
    kill_after_s: float = 5.0
    robots: str = "sim"
    hosts: str = ""
    base_port: int = 0
    sid_file: str = ""
    viz: str = "all"               # all | tf | none (formation_visualizer's output; none: not started)
    foxglove: bool = False
    foxglove_host: str = "127.0.0.1"
    foxglove_port: int = 8765
    allow_publishers: tuple[str, ...] = ()       # --allow-publisher: nodes whose extra publishers are no fault
    endpoints: list[tuple[str, int]] = field(default_factory=list)    # with --robots: (host, port) per robot


def parse_args(argv: Sequence[str]) -> Options:
    """The command line, checked at once; UsageError (one line naming the option) on bad input."""
    ap = _Parser(prog=PROG, add_help=False)
    ap.add_argument("config")
    ap.add_argument("--case", choices=("1", "2"))
    ap.add_argument("--out")
    ap.add_argument("--mode", choices=("lockstep", "realtime"))     # default: lockstep; realtime with --robots
    ap.add_argument("--compose", choices=("auto", "none", "robot", "all"), default="auto")
    ap.add_argument("--no-record", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--robots", choices=("sim", "rest-emulator", "rest"), default="sim")
    ap.add_argument("--hosts", default="")
    ap.add_argument("--base-port", type=_port, default=0)
    ap.add_argument("--sid-file", default="")
    ap.add_argument("--allow-publisher", action="append", default=[], type=_node_name)
    ap.add_argument("--viz", choices=("all", "tf", "none"))     # default: all; none with --robots
    ap.add_argument("--foxglove", action="store_true")
    ap.add_argument("--foxglove-host", default=None)
    ap.add_argument("--foxglove-port", type=_any_port, default=None)
    for opt, default in (("--stall-s", 4.0), ("--silence-s", 6.0), ("--startup-s", 120.0), ("--exit-s", 30.0),
                         ("--kill-after-s", 5.0)):
        ap.add_argument(opt, type=_positive(opt), default=default)
    a = ap.parse_args(list(argv))
    config = Path(a.config)
    if not config.is_file():
        raise UsageError(f"CONFIG: no such scenario file {a.config!r}")
    _check_robot_options(a)
    if a.robots != "sim" and a.viz not in (None, "none"):
        raise UsageError(f"--viz {a.viz}: the 3-D view runs with the simulated plant only (--robots sim); "
                         f"the Robotino bridges publish their own /tf and /diagnostics")
    viz = a.viz or ("all" if a.robots == "sim" else "none")
    for opt, value in (("--foxglove-host", a.foxglove_host), ("--foxglove-port", a.foxglove_port)):
        if value is not None and not a.foxglove:
            raise UsageError(f"{opt}: only with --foxglove")
    if a.foxglove_host is not None and not a.foxglove_host.strip():
        raise UsageError("--foxglove-host: empty host")
    mode = a.mode or ("lockstep" if a.robots == "sim" else "realtime")
    return Options(config.resolve(), int(a.case) if a.case else None, Path(a.out) if a.out else None, mode,
                   a.compose, not a.no_record, a.quiet, a.stall_s, a.silence_s, a.startup_s, a.exit_s,
                   a.kill_after_s, a.robots, a.hosts, a.base_port,
                   str(Path(a.sid_file).resolve()) if a.sid_file else "", viz, a.foxglove,
                   a.foxglove_host or "127.0.0.1", 8765 if a.foxglove_port is None else a.foxglove_port,
                   allow_publishers=tuple(a.allow_publisher))


def _node_name(text: str) -> str:
    if not text.startswith("/") or text.endswith("/") or " " in text:
        raise argparse.ArgumentTypeError(f"--allow-publisher takes a fully qualified node name such as "
                                         f"/fault_probe, got {text!r}")
    return text


def _port(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--base-port takes a port number, got {text!r}") from None
    if not 1024 <= v <= 65535 - 64:
        raise argparse.ArgumentTypeError(f"--base-port must be in 1024..65471, got {text!r}")
    return v


def _any_port(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--foxglove-port takes a port number 0-65535, got {text!r}") from None
    if not 0 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"--foxglove-port takes a port number 0-65535, got {text!r}")
    return v


def _check_robot_options(a: argparse.Namespace) -> None:
    """Options that only make sense with (or without) --robots; UsageError naming the option."""
    if a.robots == "sim":
        for opt, value in (("--hosts", a.hosts), ("--base-port", a.base_port), ("--sid-file", a.sid_file)):
            if value:
                raise UsageError(f"{opt}: only with --robots rest-emulator|rest")
        return
    if a.mode == "lockstep":
        raise UsageError("--mode lockstep: robots run in real time (no simulated plant steps them); "
                         "leave --mode out or give --mode realtime")
    if a.robots == "rest" and not a.hosts:
        raise UsageError("--hosts: --robots rest needs one HOST[:PORT] per robot")
    if a.robots == "rest-emulator" and a.hosts:
        raise UsageError("--hosts: only with --robots rest (the emulated robots listen on 127.0.0.1)")
    if a.robots == "rest" and a.base_port:
        raise UsageError("--base-port: only with --robots rest-emulator (give real robots' ports in --hosts)")
    if a.sid_file and not Path(a.sid_file).is_file():
        raise UsageError(f"--sid-file: no such file {a.sid_file!r}")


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
            p.start(env)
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


# ----------------------------------------------------------------------------- results
def _last_line(log: Path) -> str:
    """The last non-empty line of a log (what a process said last), or ''."""
    try:
        lines = [ln.strip() for ln in log.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return lines[-1] if lines else ""


def published_counts(stats_dir: Path) -> dict[str, int]:
    out: dict[str, int] = {}
    for f in sorted(stats_dir.glob("*.json")):
        try:
            for topic, n in json.loads(f.read_text())["published"].items():
                out[topic] = out.get(topic, 0) + int(n)
        except (OSError, ValueError, KeyError):
            continue
    return out


def diverged_nodes(stats_dir: Path) -> list[str]:
    """The one-line reasons a node wrote to its stats file when it diverged (the plant: ``diverged``,
    one per robot, naming it and its state), in file order."""
    lines: list[str] = []
    for f in sorted(stats_dir.glob("*.json")):
        try:
            lines += [str(x) for x in json.loads(f.read_text()).get("diverged") or []]
        except (OSError, ValueError, AttributeError):
            continue
    return lines


def report_counts(out: Path, bag: Path, outcome: Outcome, faulted: bool, extra_allowed: bool = False) -> None:
    """Published (nodes' stats) versus recorded (the MCAP file itself); counts.json.

    ``extra_allowed`` (``--allow-publisher`` given): a node the operator named also publishes on graph
    topics and writes no stats, so a topic may hold more messages than the graph's nodes published;
    those extras are printed, not a fault. Fewer recorded than published is always a loss.
    """
    published = published_counts(out / "stats")
    try:
        rec, problems = count_messages(bag), integrity(open_bag(bag))
    except BagError as exc:
        rec, problems = {}, [str(exc)]
    counts = {t: {"published": n, "recorded": rec.get(t, 0)} for t, n in sorted(published.items())}
    (out / "counts.json").write_text(json.dumps(counts, indent=2))
    lost = {t: c for t, c in counts.items() if c["recorded"] < c["published"]}
    more = {t: c for t, c in counts.items() if c["recorded"] > c["published"]}
    bad = {**lost, **({} if extra_allowed else more)}
    total = sum(c["published"] for c in counts.values())
    print(f"recorded {sum(c['recorded'] for c in counts.values())}/{total} published messages on {len(counts)} topics"
          + ("" if not bad else "; MISMATCH: " + ", ".join(f"{t} {c['recorded']}/{c['published']}"
                                                            for t, c in bad.items()))
          + ("" if not (more and extra_allowed) else
             "; from --allow-publisher nodes: " + ", ".join(f"{t} +{c['recorded'] - c['published']}"
                                                            for t, c in more.items())), flush=True)
    if problems:
        outcome.add(ExitStatus.RECORDING_INCOMPLETE,
                    f"recording incomplete: the bag was not closed cleanly ({'; '.join(problems)}); "
                    f"{sum(rec.values())} messages readable")
    elif lost and not faulted:
        outcome.add(ExitStatus.RECORDING_INCOMPLETE, f"recording incomplete: {len(lost)} topic(s) with fewer "
                                                     f"messages in the bag than published")
    elif bad and not faulted:
        outcome.add(ExitStatus.RECORDING_INCOMPLETE, f"recording incomplete: {len(bad)} topic(s) with more "
                                                     f"messages in the bag than the graph published (an "
                                                     f"unknown publisher)")


def print_summary(s: dict) -> None:
    from ..core.metrics import format_table2

    d = s["deployment"]
    print(f"deployment: switch at {d['switch_time_s']:.2f} s ({d['switched_by']}), final distance "
          + ", ".join(f"{n} {v * 100:.2f} cm" for n, v in d["final_distance_m"].items()), flush=True)
    if s.get("diverged"):              # errors beyond tvf.max_error_m: the reasons follow, one line each
        print("diverged: no Table 2", flush=True)
    elif s["tvf"]["duration_s"] > 0:
        rows = [s["tvf"][n] for n in s["robots"]]
        print(format_table2({s["case"]: rows}, s["robots"], with_paper=s["paper_table2"] is not None), flush=True)


def _processes(plan: Plan) -> dict[str, dict]:
    """Per started process: role, exit status, CPU seconds (with the children it waited for), wall seconds,
    peak resident memory [KiB]."""
    return {p.label: {"role": p.role, "status": p.returncode, "cpu_s": p.cpu_s, "wall_s": p.wall_s,
                      "max_rss_kib": p.max_rss_kib} for p in plan.procs}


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
        from .robotino_loop import compare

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


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    try:
        opts = parse_args(argv)
    except UsageError as exc:
        print(f"{PROG}: {exc} (see --help)", file=sys.stderr)
        return 2
    from ..core.scenario import load_scenario

    try:
        sc = load_scenario(opts.config, case=opts.case)
    except ScenarioError as exc:
        print(f"{PROG}: bad scenario {opts.config}: {exc}", file=sys.stderr)
        return 2
    if opts.robots != "sim":        # Robotino bridges and robots instead of the simulated plant
        try:
            opts.endpoints = robot_endpoints(opts, sc)
        except ValueError as exc:
            print(f"{PROG}: {exc} (see --help)", file=sys.stderr)
            return 2
    root = scripts_dir().parent
    run_name = f"{sc.name}_case{sc.case}" if opts.robots == "sim" else f"{sc.name}_{opts.robots}"
    out = opts.out or root / "bags" / f"{run_name}_{time.strftime('%Y%m%d_%H%M%S')}"
    out = out.resolve()
    try:
        prepare_out(out, opts.record)
    except UsageError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    return run_plan(opts, sc, out, make_plan(opts, sc, out))


def prepare_out(out: Path, record: bool) -> None:
    """Make DIR/logs, remove what an earlier run left there; UsageError (--out) if DIR/bag exists already."""
    if record and (out / "bag").exists():
        raise UsageError(f"--out: {out / 'bag'} exists already (choose another --out)")
    (out / "logs").mkdir(parents=True, exist_ok=True)
    for stale in ("summary.json", "counts.json", "run.json", "loop.json", "emulator_stats.json"):
        (out / stale).unlink(missing_ok=True)
    for f in (out / "stats").glob("*.json"):
        f.unlink()


def run_plan(opts: Options, sc: Any, out: Path, plan: Plan) -> int:
    """Start, watch, stop and judge ``plan`` (also each host's part: ``cli/run_host.py``); the exit status."""
    sup = Supervisor(opts, sc, out, plan)

    def on_signal(signum, _frame):
        if sup.signal is None:
            sup.signal = signum

    signal.signal(signal.SIGINT, on_signal)     # also: children start with the default dispositions
    signal.signal(signal.SIGTERM, on_signal)
    try:
        sup.start()
        sup.loop()
        if sup.outcome.stopping_faults() or sup.outcome.interrupted:
            sup.estop()
        sup.stop()
    except BaseException:
        stop_in_order(plan.procs, signal.SIGINT, opts.kill_after_s, opts.kill_after_s)
        sup.close()
        raise
    sup.close()
    return finish(sup)


if __name__ == "__main__":
    raise SystemExit(main())
