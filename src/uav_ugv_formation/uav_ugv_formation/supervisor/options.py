"""run_scenario.sh's options: parsing and checks (one line and exit 2 on a bad one; cli/run_scenario.py)."""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Sequence, Union

from ..core.enums import Mode, RobotsKind

PROG = "run_scenario.sh"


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
    mode: Mode = Mode.LOCKSTEP
    compose: str = "auto"
    record: bool = True
    quiet: bool = False
    stall_s: float = 4.0
    silence_s: float = 6.0
    startup_s: float = 120.0
    exit_s: float = 30.0
    kill_after_s: float = 5.0
    robots: RobotsKind = RobotsKind.SIM
    hosts: str = ""
    base_port: int = 0
    sid_file: str = ""
    viz: str = "all"               # all | tf | none (formation_visualizer's output; none: not started)
    foxglove: bool = False
    foxglove_host: str = "127.0.0.1"
    foxglove_port: int = 8765
    allow_publishers: tuple[str, ...] = ()       # --allow-publisher: nodes whose extra publishers are no fault
    endpoints: list[tuple[str, int]] = field(default_factory=list)    # with --robots: (host, port) per robot
    control_rt_priority: int = 0   # --control-rt-priority: the graph's processes under SCHED_FIFO (0: off)


def parse_args(argv: Sequence[str]) -> Options:
    """The command line, checked at once; UsageError (one line naming the option) on bad input."""
    ap = _Parser(prog=PROG, add_help=False)
    ap.add_argument("config")
    ap.add_argument("--case", choices=("1", "2"))
    ap.add_argument("--out")
    ap.add_argument("--mode", choices=[m.value for m in Mode])     # default: lockstep; realtime with --robots
    ap.add_argument("--compose", choices=("auto", "none", "robot", "all"), default="auto")
    ap.add_argument("--no-record", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--robots", choices=[r.value for r in RobotsKind], default=RobotsKind.SIM.value)
    ap.add_argument("--hosts", default="")
    ap.add_argument("--base-port", type=_port, default=0)
    ap.add_argument("--sid-file", default="")
    ap.add_argument("--allow-publisher", action="append", default=[], type=_node_name)
    ap.add_argument("--viz", choices=("all", "tf", "none"))     # default: all; none with --robots
    ap.add_argument("--foxglove", action="store_true")
    ap.add_argument("--foxglove-host", default=None)
    ap.add_argument("--foxglove-port", type=_any_port, default=None)
    ap.add_argument("--control-rt-priority", type=rt_priority, default=0)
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
    mode = Mode(a.mode) if a.mode else (Mode.LOCKSTEP if a.robots == RobotsKind.SIM else Mode.REALTIME)
    if a.control_rt_priority:
        if mode != Mode.REALTIME:
            raise UsageError("--control-rt-priority: realtime mode only (a lockstep graph runs flat out: under "
                             "SCHED_FIFO it would starve the rest of the machine)")
        check_rt_priority(a.control_rt_priority)
    return Options(config.resolve(), int(a.case) if a.case else None, Path(a.out) if a.out else None, mode,
                   a.compose, not a.no_record, a.quiet, a.stall_s, a.silence_s, a.startup_s, a.exit_s,
                   a.kill_after_s, RobotsKind(a.robots), a.hosts, a.base_port,
                   str(Path(a.sid_file).resolve()) if a.sid_file else "", viz, a.foxglove,
                   a.foxglove_host or "127.0.0.1", 8765 if a.foxglove_port is None else a.foxglove_port,
                   allow_publishers=tuple(a.allow_publisher), control_rt_priority=a.control_rt_priority)


def rt_priority(text: str) -> int:
    """``--control-rt-priority N``: 0 (off) or a SCHED_FIFO priority 1..99."""
    try:
        n = int(text)
    except ValueError:
        n = None
    if n is None or not 0 <= n <= 99:
        raise argparse.ArgumentTypeError(f"--control-rt-priority takes an integer 0..99 (0: off), got {text!r}")
    return n


def check_rt_priority(n: int) -> None:
    """UsageError unless this process may start children under SCHED_FIFO at priority ``n``.

    Tried, not inferred from the rights: a short-lived thread of this process asks for SCHED_FIFO at ``n``
    (``sched_setscheduler`` acts on the calling thread; the thread ends, nothing else changes). Root, CAP_SYS_NICE
    or RLIMIT_RTPRIO are needed but not enough: a process in a cpu cgroup without a real-time budget
    (``cpu.rt_runtime_us`` 0, as Docker's containers and systemd's slices have by default) is refused even as
    root (EPERM); so is every child it would start."""
    import os
    import threading

    refused: list[OSError] = []

    def probe() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(n))
        except OSError as exc:
            refused.append(exc)

    t = threading.Thread(target=probe, name="rt-priority-probe")
    t.start()
    t.join()
    if refused:
        exc = refused[0]
        raise UsageError(f"--control-rt-priority {n}: SCHED_FIFO refused here ({exc.strerror}): it needs root, "
                         f"CAP_SYS_NICE or an RLIMIT_RTPRIO of at least {n}, and a cpu cgroup with a real-time "
                         f"budget (cpu.rt_runtime_us > 0)")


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


def begin(argv: Optional[Sequence[str]], doc: str, prog: str, parse: Callable[[Sequence[str]], Any],
          deployment_field: Callable[[Any], bool] = lambda _opts: True) -> Union[int, tuple[Any, Any]]:
    """A supervising command's start (run_scenario.sh, run_host.sh): ``(options, scenario)``, or the exit status
    when there is nothing to run: 0 for ``--help``, 2 without arguments or on a bad option or scenario (one line
    on stderr). ``deployment_field(options)``: whether loading certifies the Task-1 field too."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(doc)
        return 0 if argv else 2
    try:
        opts = parse(argv)
    except UsageError as exc:
        print(f"{prog}: {exc} (see --help)", file=sys.stderr)
        return 2
    from ..core.errors import ScenarioError
    from ..core.scenario import load_scenario

    try:
        return opts, load_scenario(opts.config, case=opts.case, deployment_field=deployment_field(opts))
    except ScenarioError as exc:
        print(f"{prog}: bad scenario {opts.config}: {exc}", file=sys.stderr)
        return 2
