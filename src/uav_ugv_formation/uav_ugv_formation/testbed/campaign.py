"""The faults of issue #12 on Sec. 7.1 Case 2 across 1 + 3 hosts, one combined run each (tests and bench).

:func:`run_campaign` builds a 4-host :class:`testbed.netns.NetBed` (ground, ugv1..ugv3),
starts ``run_host.sh`` on each (Case 2, realtime, wall clock, ``--control-rt-priority`` 10), waits for the ground
station's task switch, injects the faults of ``kind`` at fixed offsets into Task 2
(``tvf.duration_s`` trimmed in a copy of the scenario), waits for every host to exit,
takes the bed down and returns the figures (:mod:`testbed.analysis`):

==================  =================================================================
kind                faults (offsets from the task switch, s)
==================  =================================================================
``clean``           none (the reference run)
``links``           every link fault in one run (Task 2 32 s): the ground station's
                    link down 2 s at 1; ugv1's 0.5 s at 4; ugv2's 2 s at 5.5; ugv3's
                    5 s at 8.5; the formation's recovery judged over the 2 s before 26
                    (12.5 s after the last cut); the ground station limited to
                    256 kbit/s (tbf, both ways) from 26; its link down for good from
                    30, 2 s before the end, so that phase DONE reaches no robot host
                    (each ends on the ground station leaving: ``supervisor.ground``)
``restart``         every process of ugv2's host SIGKILLed at 3, the host restarted at
                    once with ``--resume`` (its plant from its last saved state);
                    Task 2 30 s: the restart took 17 s at load 13
``partial``         ``network.leader_access: [ugv1]`` (ugv2, ugv3 through relays), no fault
``partial_cut``     the same, ugv1's link down 2 s at 3
``ground_killed``   every process of the ground station SIGKILLed at 1 (mid-run); the
                    robot hosts run with ``--ground-lost-s 3`` and must stop with 4
                    naming the ground station, their robots holding zero (no figures
                    from the ground: it has no summary)
==================  =================================================================

One run per kind: a run's start-up, Task 1 and end cost ~30-40 s of the machine at
low load (twice that at load 15), so ``links`` shares them between the six link faults
(they were two runs); each fault's window ends before the next begins, so its figures
are its own.

Each fault's figures, per robot: :func:`testbed.analysis.outage_figures` over the
fault window (recovery looked for in the ``AFTER_S`` = 10 s after it; ``lost_in_window``: the
messages stamped in the window that the robot's own bag holds and the ground's does not); the formation
error's maximum over the 2 s before ``SETTLED_AT`` (``settled_2s_max_m``: the end of
Task 2, or for ``links`` the start of the 256 kbit/s limit); per host: exit status, reasons, the processes (pids unchanged: nobody
restarted but the killed host); the message counts (published per host, recorded on
the ground, recorded on the robot's own computer); the ground's summary (Table 2); per
robot host the loop's latency (``latency``: what its plant measured, what its controller
predicted its pose by: :func:`_latency`).
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Callable, Optional

import yaml

from ..core.scenario import load_scenario
from ..supervisor.options import UsageError, check_rt_priority
from . import analysis
from .multihost import MultiHostRun
from .netns import NetBed

HOSTS = ("ground", "ugv1", "ugv2", "ugv3")
KINDS = ("clean", "links", "restart", "partial", "partial_cut", "ground_killed")
HOLD_S = 0.5          # the controllers' leader_hold_s (default)
AFTER_S = 10.0        # the window after a fault in which the error's recovery is looked for
TVF_S = {"clean": 8.0, "links": 32.0, "restart": 30.0, "partial": 8.0, "partial_cut": 16.0, "ground_killed": 20.0}
GROUND_LOST_S = 3.0   # ground_killed: the robot hosts' --ground-lost-s
CONTROL_RT_PRIORITY = 10   # every host's --control-rt-priority (SCHED_FIFO): the control loops keep their ticks
# links: (host, offset into Task 2 [s], length [s]) of each cut, in order; then the limit and the final cut
LINK_CUTS = (("ground", 1.0, 2.0), ("ugv1", 4.0, 0.5), ("ugv2", 5.5, 2.0), ("ugv3", 8.5, 5.0))
LIMIT_AT_S, FINAL_CUT_BEFORE_END_S = 26.0, 2.0    # 2 s: the switch line reaches us late on a loaded host


def make_config(src: Path, dst: Path, tvf_s: float, partial: bool) -> Path:
    raw = yaml.safe_load(src.read_text())
    raw["name"] = f"{raw.get('name', 'scenario')}_net"
    raw["tvf"]["duration_s"] = float(tvf_s)
    if partial:
        raw["network"] = {"leader_access": ["ugv1"]}
    dst.write_text(yaml.safe_dump(raw, sort_keys=False))
    return dst


def _load() -> list[float]:
    """The machine's load averages (1, 5, 15 min) when the figures were taken (/proc/loadavg)."""
    try:
        return [float(x) for x in Path("/proc/loadavg").read_text().split()[:3]]
    except (OSError, ValueError):
        return []


def _at(t_wall: float) -> None:
    """Sleep until wall time ``t_wall`` (a fault's schedule: when it happens, not whether it worked)."""
    left = t_wall - time.time()
    if left > 0:
        time.sleep(left)


def _rt_priority(say: Callable[[str], None]) -> int:
    """CONTROL_RT_PRIORITY where this machine grants SCHED_FIFO, else 0 (normal priority) and one line: the
    plants may then fall behind real time, and the recovery is not judged (test_multihost's REALTIME_MIN)."""
    try:
        check_rt_priority(CONTROL_RT_PRIORITY)
    except UsageError as exc:
        say(f"campaign: {exc}; the hosts run at normal priority")
        return 0
    return CONTROL_RT_PRIORITY


def run_campaign(kind: str, root: Path, source: Path, domain: int, tvf_s: Optional[float] = None,
                 say: Callable[[str], None] = lambda s: None, timeout_s: float = 420.0) -> dict[str, Any]:
    """One combined run of ``kind`` (module docstring) under ``root``; its figures (also ``root/figures.json``)."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    root.mkdir(parents=True, exist_ok=True)
    partial = kind.startswith("partial")
    config = make_config(source, root / "scenario.yaml", tvf_s or TVF_S[kind], partial)
    sc = load_scenario(config, deployment_field=False)
    bed = NetBed(HOSTS)
    rt = _rt_priority(say)
    run = MultiHostRun(bed, config, root, domain,
                       options=("--case", "2", *(("--control-rt-priority", str(rt)) if rt else ())))
    faults: list[dict[str, Any]] = []
    started = time.time()
    load_before = _load()
    bed.up()
    try:
        for h in HOSTS:
            run.start(h, *(("--ground-lost-s", f"{GROUND_LOST_S:g}") if kind == "ground_killed" and h != "ground"
                           else ()))
        if not run.wait_log("ground", "task switch at", 240):
            raise RuntimeError(f"{kind}: no task switch on the ground station within 240 s "
                               f"(logs in {root / 'ground' / 'logs'})")
        t0 = time.time()
        say(f"{kind}: task switch seen {t0 - started:.1f} s after the start")

        def outage(host: str, at: float, length: float) -> None:
            _at(t0 + at)
            down = run.mark(f"{host} down")
            bed.link(host, False)
            _at(down + length)
            bed.link(host, True)
            faults.append({"name": f"{host} link down {length:g} s", "host": host, "t_down": down,
                           "t_up": run.mark(f"{host} up")})

        settled_at = None
        if kind == "links":
            for host, at, length in LINK_CUTS:
                outage(host, at, length)
            _at(t0 + LIMIT_AT_S)
            bed.limit("ground", 256)
            limited = run.mark("ground limited")
            settled_at = limited
            _at(t0 + sc.tvf_duration_s - FINAL_CUT_BEFORE_END_S)
            tc = bed.tc_stats("ground")
            bed.link("ground", False)
            cut = run.mark("ground down for good")
            faults.append({"name": "ground link 256 kbit/s", "host": "ground", "t_down": limited, "t_up": cut,
                           "tc": tc})
            faults.append({"name": "ground link down at the end (phase DONE lost)", "host": "ground",
                           "t_down": cut, "t_up": None})
        elif kind == "restart":
            _at(t0 + 3.0)
            down = run.mark("ugv2 killed")
            killed = run.kill_host("ugv2")
            state = run.procs["ugv2"].out / "state.json"
            run.start("ugv2", resume=state)
            rejoined = run.wait_log("ugv2", "resumed from", 60)
            faults.append({"name": "ugv2 host killed and restarted", "host": "ugv2", "t_down": down,
                           "t_up": run.mark("ugv2 restarted"), "killed_pids": killed, "rejoined": rejoined})
        elif kind == "partial_cut":
            outage("ugv1", 3.0, 2.0)
        elif kind == "ground_killed":
            _at(t0 + 1.0)
            down = run.mark("ground killed")
            faults.append({"name": "ground station killed mid-run", "host": "ground", "t_down": down,
                           "t_up": None, "killed_pids": run.kill_host("ground")})
        statuses = run.wait(timeout_s)
        if kind in ("links", "ground_killed"):
            faults[-1]["t_up"] = time.time()
    finally:
        run.stop()
        bed.down()
    figures = _figures(kind, root, sc, run, faults, statuses, settled_at)
    figures["load_before"] = load_before
    figures["control_rt_priority"] = rt
    (root / "figures.json").write_text(json.dumps(figures, indent=2, default=str))
    return figures


def _figures(kind: str, root: Path, sc: Any, run: MultiHostRun, faults: list[dict], statuses: dict,
             settled_at: Optional[float] = None) -> dict:
    ground = run.procs["ground"].out
    hosts = {}
    for p in [*run.finished, *run.procs.values()]:
        f = p.out / "run.json"
        j = json.loads(f.read_text()) if f.is_file() else {}
        hosts[p.out.name] = {"status": j.get("status"), "reasons": j.get("reasons", []),
                             "exit": p.popen.returncode, "processes": j.get("processes", {}),
                             "ended_by": j.get("ended_by")}
    out: dict[str, Any] = {"kind": kind, "statuses": statuses, "hosts": hosts, "marks": run.marks, "faults": []}
    mission = analysis.Mission.load(sc, ground) if (ground / "summary.json").is_file() else None
    partial = sc.network is not None and sc.network.partial
    robot_dirs = {r: [p.out for p in [*run.finished, *run.procs.values()] if p.host == r] for r in sc.robot_names}
    for f in faults:
        row = dict(f)
        if mission is not None and f.get("t_up") is not None:
            row["robots"] = {}
            for r in sc.robot_names:
                d = robot_dirs[r][-1]
                topic = f"/{r}/leader_relay" if partial else "/leader/state"
                row["robots"][r] = analysis.outage_figures(mission, d, r, f["t_down"], f["t_up"], HOLD_S, topic,
                                                           after_s=AFTER_S)
                row["robots"][r]["lost_in_window"] = analysis.lost_in_window(ground, robot_dirs[r], r, f["t_down"],
                                                                             f["t_up"])
        if mission is None and f.get("t_up") is not None:     # no ground summary: the robots' commands only
            row["commands"] = {r: _commands_after(robot_dirs[r][-1] / "bag", r, f["t_down"]) for r in sc.robot_names}
        out["faults"].append(row)
    if mission is not None:
        out["summary"] = json.loads((ground / "summary.json").read_text())
        out["errors"] = {}
        for r in sc.robot_names:
            t, e = analysis.formation_error(mission, robot_dirs[r][-1] / "bag", r)
            end = t[-1] if settled_at is None or not e.size else int(settled_at * analysis.NS)
            settled = e[(t > end - 2 * analysis.NS) & (t <= end)] if e.size else e
            out["errors"][r] = {"max_m": float(e.max()) if e.size else None,
                                "mean_m": float(e.mean()) if e.size else None,
                                "final_2s_max_m": float(e[t > t[-1] - 2 * analysis.NS].max()) if e.size else None,
                                "settled_2s_max_m": float(settled.max()) if settled.size else None}
    out["realtime_factor"] = {r: analysis.realtime_factor(d / "bag", r, sc.dt) for r in sc.robot_names
                              for d in robot_dirs[r][-1:]}
    out["latency"] = {r: _latency(robot_dirs[r][-1] / "stats", r) for r in sc.robot_names}
    out["load"] = _load()
    if kind != "ground_killed":       # the killed ground station's bag was never closed, its nodes wrote no stats
        out["counts"] = analysis.message_counts(ground, [robot_dirs[r] for r in sc.robot_names], sc.robot_names)
    (root / "figures.json").write_text(json.dumps(out, indent=2, default=str))
    return out


def _latency(stats: Path, robot: str) -> dict[str, Any]:
    """The robot host's loop latency: its plant's measured odometry-to-torque latency (``actuation_latency_s``:
    p50/p95/max [s], ticks) and the horizon its controller predicted its pose by (``latency_compensation_s``:
    mean/max [s], steps); None where the node wrote no stats (a killed host)."""
    def read(name: str, key: str) -> Optional[dict]:
        f = stats / f"{robot}__{name}.json"
        try:
            j = json.loads(f.read_text()).get(key)
        except (OSError, ValueError):
            return None
        return j.get(robot) if key == "actuation_latency_s" and isinstance(j, dict) else j
    return {"plant": read("ugv_plant", "actuation_latency_s"),
            "controller": read("formation_controller", "latency_compensation_s")}


def _commands_after(bag: Path, robot: str, t_down: float) -> dict[str, Any]:
    """The robot's commands from ``t_down`` (wall s) on, from its own bag: how many, how many held (sample older
    than leader_hold_s), non-zero ones on a sample older than leader_hold_s + 0.1 s, the largest age of a non-zero
    one, the largest |v| and |w| after the sample was leader_hold_s old."""
    cmds = [c for c in analysis.commands(bag, robot, "/leader/state") if c[0] >= int(t_down * analysis.NS)]
    nonzero = [c for c in cmds if c[1] != 0.0 or c[2] != 0.0]
    held = [c for c in cmds if c[3] > HOLD_S]
    return {"n": len(cmds), "held": len(held), "stale_nonzero": sum(1 for c in nonzero if c[3] > HOLD_S + 0.1),
            "max_age_nonzero_s": max((c[3] for c in nonzero), default=0.0),
            "held_max_abs_v": max((abs(c[1]) for c in held), default=0.0),
            "held_max_abs_w": max((abs(c[2]) for c in held), default=0.0)}


__all__ = ["HOSTS", "KINDS", "make_config", "run_campaign"]
