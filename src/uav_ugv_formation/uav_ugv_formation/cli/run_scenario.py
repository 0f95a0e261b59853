"""``run_scenario.sh CONFIG [options]``: run the whole node graph of a scenario, supervised.

    scripts/run_scenario.sh CONFIG [--case 1|2] [--out DIR] [--mode lockstep|realtime]
                            [--compose auto|none|robot|all] [--no-record] [--quiet]
                            [--stall-s S] [--silence-s S] [--startup-s S] [--exit-s S] [--kill-after-s S]
                            [--robots sim|rest-emulator|rest] [--hosts H1[:P1],H2,...] [--base-port P]
                            [--sid-file FILE] [--allow-publisher NODE ...] [--control-rt-priority N]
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

import sys
import time
from typing import Optional, Sequence

from ..core import status as _status
from ..supervisor.plan import make_plan, robot_endpoints, scripts_dir

from ..supervisor.options import PROG, UsageError, begin, parse_args
from ..supervisor.run import run_dir, run_plan


def _exit_status_table() -> str:
    """The table of core/status.py's docstring (the one table; shown by --help)."""
    doc = _status.__doc__ or ""
    start = doc.index("======")
    rules = [i for i in range(start, len(doc)) if doc.startswith("======", i) and doc[i - 1] == "\n"]
    return doc[start:doc.index("\n", rules[2])]


__doc__ = (__doc__ or "").replace("{EXIT_STATUS_TABLE}", _exit_status_table())


def main(argv: Optional[Sequence[str]] = None) -> int:
    started = begin(argv, __doc__, PROG, parse_args)
    if isinstance(started, int):
        return started
    opts, sc = started
    if opts.robots != "sim":        # Robotino bridges and robots instead of the simulated plant
        try:
            opts.endpoints = robot_endpoints(opts, sc)
        except ValueError as exc:
            print(f"{PROG}: {exc} (see --help)", file=sys.stderr)
            return 2
    root = scripts_dir().parent
    run_name = f"{sc.name}_case{sc.case}" if opts.robots == "sim" else f"{sc.name}_{opts.robots}"
    out = run_dir(PROG, opts.out, root / "bags" / f"{run_name}_{time.strftime('%Y%m%d_%H%M%S')}", opts.record)
    if out is None:
        return 2
    return run_plan(opts, sc, out, make_plan(opts, sc, out))


__all__ = ["main", "parse_args", "UsageError", "PROG"]     # the command line's parts, as before the split


if __name__ == "__main__":
    raise SystemExit(main())
