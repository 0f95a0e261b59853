"""``run_host.sh HOST CONFIG [options]``: one host's part of the graph split across machines, supervised.

    scripts/run_host.sh ground|ROBOT CONFIG [--case 1|2] [--out DIR] [--compose auto|none] [--no-record] [--quiet]
                        [--discovery multicast|HOST:PORT] [--serve-discovery IP:PORT] [--domain-id N]
                        [--fastdds-profile FILE] [--resume STATE_JSON] [--join-s S] [--ground-lost-s S]
                        [--stall-s S] [--silence-s S] [--startup-s S] [--exit-s S] [--kill-after-s S]
                        [--allow-publisher NODE ...] [--control-rt-priority N]

HOST is ``ground`` (leader, shape broadcaster, the run's recorder) or one of the
scenario's ``robots.names`` (that robot's plant or, on a real robot, its bridge,
its formation controller and torque loop, and its own recorder): the split and
what each host watches are in :mod:`supervisor.hosts`, the network set-up in
docs/multihost.md. Every host starts from the same scenario file, runs realtime
on the wall clock (lockstep is single-host: ``run_scenario.sh``), and is
supervised by the one supervisor of ``run_scenario.sh`` (:mod:`cli.run_scenario`:
process groups, exits, silence, duplicates, estop, counts, exit statuses), which
watches this host's processes and topics only: a robot host cut off or
restarted is no verdict on the ground station, and the ground station's link
down is none on a robot host (its robot holds zero after ``leader_hold_s``).

Network (the environment of every process started here, and of the supervisor):

* ``--discovery multicast`` (default): Fast DDS's simple discovery, multicast on
  the subnet (``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``);
  ``--discovery HOST:PORT``: a Fast DDS discovery server there
  (``ROS_DISCOVERY_SERVER``; for Wi-Fi, where multicast is poor); the
  supervisor is a super client (``ROS_SUPER_CLIENT``) so that its duplicate
  check sees the graph. ``--serve-discovery IP:PORT`` (ground): run the
  server too (``fast-discovery-server -i 0 -l IP -p PORT``, role
  ``discovery``, stopped last).
* ``--domain-id N``: ``ROS_DOMAIN_ID`` (else the environment's, 0 by default):
  one id per lab fleet, the same on every host of a run.
* ``--fastdds-profile FILE`` (default ``config/fastdds_net.xml``, unless
  ``FASTRTPS_DEFAULT_PROFILES_FILE`` names a profile of the user's: the one
  ``scripts/_common.sh`` chose, which ``UAV_FASTDDS_PROFILE`` names, is
  replaced): UDPv4 only, no shared memory (``useBuiltinTransports`` false),
  discovery lease 4 s announced every 1 s.

Robot hosts: ``--resume STATE_JSON`` rejoins a run after this host's processes
died: the plant starts from the robot's last saved state (``DIR/state.json`` of
the run that died; the robot standing there) instead of the initial pose, the
controller picks the run up from the next shape and leader state; nothing else
restarts. ``--join-s`` (60 s): how long the ground station's leader waits for
every robot host's topics in its recorder before the mission starts without the
missing ones (and a robot's plant for the ground station). Files in DIR
(default ``bags/<scenario>_<host>_<time>/``): as ``run_scenario.sh`` (``bag/``,
``logs/``, ``stats/``, ``counts.json``, ``run.json`` with ``host``), plus
``summary.json`` on the ground station, ``state.json`` and ``ground.json`` (when it heard
phase TVF, for a restart) on a robot host; ``run.json``'s ``ended_by``: ``phase`` (the
supervisor heard DONE), ``nodes`` (the nodes exited on it first), ``ground_left`` (above),
null (a fault or a signal stopped the run).

``--silence-s`` is 12 s here (6 s in ``run_scenario.sh``): a robot computer's
process that saw the end leaves in up to 6 s over a starved link.
``--control-rt-priority N`` (0: off, the default; 1..99): this host's graph processes (a robot
computer's plant or bridge, controller and torque loop, with their DDS threads; the ground station's
leader and broadcaster) run under SCHED_FIFO at priority N, so that on a loaded computer the control
loop is not queued behind the recorder, the supervisor and anything else (needs root, CAP_SYS_NICE or
an RLIMIT_RTPRIO of N, and a cpu cgroup with a real-time budget: tried at start, exit 2 otherwise). The test bed gives 10: at load 9-13 on its 2 cores the
plants at normal priority missed 13-19 % of their 20 ms ticks (a nice value does not help: -5 missed as
many; docs/multihost.md). The kernel's RT throttling (95 % of each second) bounds a runaway.
``--allow-publisher NODE`` (repeatable): as ``run_scenario.sh``'s, the
publishers of that fully qualified node (a fault injector) are no duplicate.

The end of a robot host's run: phase DONE (its nodes exit 0 on it), or, when that
never reaches it (a starved or cut link at the end: nobody resends it once the ground
station's processes are gone), the ground station gone (its writers of
``/formation/phase`` and ``/leader/state`` no longer in the graph) once ``tvf.duration_s``
has passed since this host heard phase TVF: exit 0, one line saying so. Gone for
``--ground-lost-s`` (10 s; the robot holds zero meanwhile) before that: exit 4 naming the
ground station's nodes, when they left and for how long (:mod:`supervisor.ground`).

Exit status: the table of :mod:`core.status` (``run_scenario.sh --help``);
2 for a bad HOST, option or scenario, one line naming it; on a robot host, 4 also
for the ground station gone mid-run (above).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

from ..core.enums import Mode
from ..supervisor.ground import LOST_S
from ..supervisor.hosts import GROUND, hosts_of, make_host_plan
from ..supervisor.plan import scripts_dir
from ..supervisor.options import (Options, UsageError, _node_name, _Parser, _positive, begin, check_rt_priority,
                                  rt_priority)
from ..supervisor.run import run_dir, run_plan

PROG = "run_host.sh"
# --silence-s across hosts: a robot computer's process whose nodes saw the end leaves in up to 3 x 2 s (each node
# waits 2 s for its subscribers' acknowledgements, ros.node_base; over a starved link the ground's recorder never
# acknowledges), and its silent topics then were a false node failure at run_scenario's 6 s
SILENCE_S = 12.0


@dataclass
class HostOptions(Options):
    host: str = ""
    discovery: str = "multicast"
    serve_discovery: str = ""
    domain_id: Optional[int] = None
    fastdds_profile: str = ""
    resume: Optional[Path] = None
    join_s: float = 60.0
    ground_lost_s: float = LOST_S


def _endpoint(opt: str):
    def parse(text: str) -> str:
        host, _, port = text.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise argparse.ArgumentTypeError(f"{opt} takes HOST:PORT, got {text!r}")
        return text
    return parse


def _domain(text: str) -> int:
    if not text.isdigit() or not 0 <= int(text) <= 232:
        raise argparse.ArgumentTypeError(f"--domain-id takes 0..232 (ROS 2 on Linux: 0..101, 215..232 safest), "
                                         f"got {text!r}")
    return int(text)


def parse_args(argv: Sequence[str]) -> HostOptions:
    """The command line, checked at once; UsageError (one line naming the option) on bad input."""
    ap = _Parser(prog=PROG, add_help=False)
    ap.add_argument("host")
    ap.add_argument("config")
    ap.add_argument("--case", choices=("1", "2"))
    ap.add_argument("--out")
    ap.add_argument("--compose", choices=("auto", "none"), default="auto")
    ap.add_argument("--no-record", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--discovery", default="multicast")
    ap.add_argument("--serve-discovery", type=_endpoint("--serve-discovery"), default=None)
    ap.add_argument("--domain-id", type=_domain)
    ap.add_argument("--fastdds-profile", default="")
    ap.add_argument("--resume", default="")
    ap.add_argument("--allow-publisher", action="append", default=[], type=_node_name)
    ap.add_argument("--control-rt-priority", type=rt_priority, default=0)
    for opt, default in (("--stall-s", 4.0), ("--silence-s", SILENCE_S), ("--startup-s", 120.0), ("--exit-s", 30.0),
                         ("--kill-after-s", 5.0), ("--join-s", 60.0), ("--ground-lost-s", LOST_S)):
        ap.add_argument(opt, type=_positive(opt), default=default)
    a = ap.parse_args(list(argv))
    config = Path(a.config)
    if not config.is_file():
        raise UsageError(f"CONFIG: no such scenario file {a.config!r}")
    if a.discovery != "multicast":
        try:
            _endpoint("--discovery")(a.discovery)
        except argparse.ArgumentTypeError:
            raise UsageError(f"--discovery takes 'multicast' or HOST:PORT of a discovery server, "
                             f"got {a.discovery!r}") from None
    if a.serve_discovery and a.host != GROUND:
        raise UsageError("--serve-discovery: only on the ground station (HOST ground)")
    if a.resume and a.host == GROUND:
        raise UsageError("--resume: only on a robot host (the ground station's leader cannot rejoin its own run)")
    if a.resume and not Path(a.resume).is_file():
        raise UsageError(f"--resume: no such state file {a.resume!r}")
    if a.fastdds_profile and not Path(a.fastdds_profile).is_file():
        raise UsageError(f"--fastdds-profile: no such file {a.fastdds_profile!r}")
    if a.control_rt_priority:
        check_rt_priority(a.control_rt_priority)
    return HostOptions(config=config.resolve(), case=int(a.case) if a.case else None,
                       out=Path(a.out) if a.out else None, mode=Mode.REALTIME, compose=a.compose,
                       record=not a.no_record, quiet=a.quiet, stall_s=a.stall_s, silence_s=a.silence_s,
                       startup_s=a.startup_s, exit_s=a.exit_s, kill_after_s=a.kill_after_s, host=a.host,
                       discovery=a.discovery, serve_discovery=a.serve_discovery or "", domain_id=a.domain_id,
                       fastdds_profile=str(Path(a.fastdds_profile).resolve()) if a.fastdds_profile else "",
                       resume=Path(a.resume).resolve() if a.resume else None, join_s=a.join_s,
                       ground_lost_s=a.ground_lost_s, control_rt_priority=a.control_rt_priority,
                       allow_publishers=tuple(a.allow_publisher), viz="none")     # no 3-D view across hosts


def network_env(opts: HostOptions, env: dict[str, str]) -> dict[str, Optional[str]]:
    """The DDS settings of this host (module docstring), as changes to ``env``: name -> value (None: unset)."""
    root = scripts_dir().parent
    out: dict[str, Optional[str]] = {"ROS_LOCALHOST_ONLY": None, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
                                     "RMW_IMPLEMENTATION": env.get("RMW_IMPLEMENTATION") or "rmw_fastrtps_cpp"}
    own = env.get("FASTRTPS_DEFAULT_PROFILES_FILE") or env.get("FASTDDS_DEFAULT_PROFILES_FILE")
    if own and own == env.get("UAV_FASTDDS_PROFILE"):
        own = None        # scripts/_common.sh's default (fastdds_default.xml: SHM and UDP), not the user's
    if opts.fastdds_profile or not own:
        out["FASTRTPS_DEFAULT_PROFILES_FILE"] = opts.fastdds_profile or str(root / "config" / "fastdds_net.xml")
        out["FASTDDS_DEFAULT_PROFILES_FILE"] = None
        out["UAV_FASTDDS_PROFILE"] = out["FASTRTPS_DEFAULT_PROFILES_FILE"]      # the profile chosen here
    out["ROS_DISCOVERY_SERVER"] = None if opts.discovery == "multicast" else opts.discovery
    if opts.domain_id is not None:
        out["ROS_DOMAIN_ID"] = str(opts.domain_id)
    return out


def main(argv: Optional[Sequence[str]] = None) -> int:
    started = begin(argv, __doc__ or "", PROG, parse_args, deployment_field=lambda o: o.host == GROUND)
    if isinstance(started, int):
        return started
    opts, sc = started
    if opts.host not in hosts_of(sc):
        print(f"{PROG}: HOST: {opts.host!r} is not a host of {opts.config.name} ({', '.join(hosts_of(sc))})",
              file=sys.stderr)
        return 2
    out = run_dir(PROG, opts.out, scripts_dir().parent / "bags" / f"{sc.name}_{opts.host}_{time.strftime('%Y%m%d_%H%M%S')}",
                  opts.record)
    if out is None:
        return 2
    if opts.resume is not None and opts.resume != (out / "state.json"):   # the plant resumes from DIR/state.json
        (out / "state.json").write_bytes(opts.resume.read_bytes())
    for name, value in network_env(opts, dict(os.environ)).items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value
    plan = make_host_plan(opts, sc, out)
    if opts.discovery != "multicast":    # the supervisor sees the whole graph; the nodes need not
        os.environ["ROS_SUPER_CLIENT"] = "true"
        plan.env["ROS_SUPER_CLIENT"] = None
    return run_plan(opts, sc, out, plan)


if __name__ == "__main__":
    raise SystemExit(main())
