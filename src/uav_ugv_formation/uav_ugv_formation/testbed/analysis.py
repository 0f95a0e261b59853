"""Figures of a run across hosts from its bags: what each robot did around a fault (no ROS; rosbags decodes).

Inputs: the ground station's directory (its bag holds the leader's states and the
shapes as sent, and what reached it from the robots; ``summary.json`` the δ_j and the
task switch) and each robot host's directory (its own bag: the robot's odometry,
commands and tracking states as they happened on the robot, link or no link; ``stats``:
what its nodes published). All stamps are wall-clock (every host's clock, the same on
the test bed; chrony/PTP on real machines, docs/multihost.md).

* :func:`formation_error`: at every odometry stamp t of Task 2 the distance
  ‖c_j(t) − p_jr(t)‖ [m] of the robot's point c to its reference (25) built from the
  leader's state *as the leader had it* (the ground bag, carried to t at constant
  acceleration over at most one period) and the EFD offset (27) at the Task-2 time
  of t: the formation error a bystander measures, whatever the robot knew. (The
  tracking states' own e_x, e_y are zero while a robot holds.)
* :func:`commands`: each cmd_vel with the age of the freshest leader sample the robot
  held when it was sent (the robot's own record of ``/leader/state``, or of its
  ``leader_relay`` under partial access, by receive time).
* :func:`outage_figures`: for a window [t_down, t_up] (wall s) the commands during it
  (their largest |v|, |w|, the largest sample age of a non-zero one; those sent with a sample older than ``leader_hold_s`` and
  their largest |v|, |w|, which must be 0; and, by the controller's own judgement, the
  non-zero commands of a step whose tracking state says ``leader_stale``: 0), the formation error in the ``after_s``
  (4 s) before, during, and in the ``after_s`` after, the recovery (first fresh leader
  sample after t_up; the time until the error is back under ``bound_m`` for the rest
  of that window, None if it is not), per robot.
* :func:`realtime_factor`: how fast the robot's plant ran against the wall clock
  (a loaded host slows its simulated robot; the errors then say more about the CPU
  than the network).
* :func:`message_counts`: per topic, published (the robot hosts' and the ground's
  stats), recorded on the ground, recorded on the robot's own computer.
"""
from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Optional, Sequence

import numpy as np

from ..bag.reader import count_messages, open_bag
from ..core.efd import efd_offset
from ..core.scenario import Scenario
from ..core.tvf import LeaderPlanar, tvf_reference
from ..ros.convert import leader_planar      # the graph's own conversion (a rosbags message has the same fields)

NS = 1_000_000_000


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * NS + int(msg.header.stamp.nanosec)


def read(bag_dir: Path, topics: Iterable[str]) -> dict[str, list[tuple[int, int, Any]]]:
    """topic -> [(header stamp ns, receive time ns, decoded message)] in recording order."""
    bag = open_bag(bag_dir)
    want = [t for t in topics if t in bag.topics]
    out: dict[str, list[tuple[int, int, Any]]] = {t: [] for t in topics}
    for m in bag.messages(want):
        d = bag.decode(m)
        out[m.topic].append((_stamp(d), m.log_time, d))
    return out


@dataclass
class Mission:
    """What the ground station knew: leader states, Task-2 time by stamp, δ_j."""

    sc: Scenario
    leader_t: np.ndarray          # stamps [ns]
    leader: list[LeaderPlanar]
    shape_t: np.ndarray           # stamps [ns] of Task-2 shapes
    task_time: np.ndarray         # [s] at those stamps
    deltas: dict[str, float]

    @classmethod
    def load(cls, sc: Scenario, ground: Path) -> "Mission":
        s = json.loads((ground / "summary.json").read_text())
        d = read(ground / "bag", ["/leader/state", "/formation/shape"])
        lt = np.array([st for st, _, _ in d["/leader/state"]])
        order = np.argsort(lt, kind="stable")
        leader = [leader_planar(d["/leader/state"][i][2]) for i in order]
        shapes = sorted((st, float(m.task_time)) for st, _, m in d["/formation/shape"] if int(m.phase) == 2)
        return cls(sc, lt[order], leader, np.array([a for a, _ in shapes]), np.array([b for _, b in shapes]),
                   {n: float(v) for n, v in s["tvf"]["delta_rad"].items()})

    def reference(self, robot: str, t_ns: int) -> Optional[np.ndarray]:
        """p_jr at t (None outside Task 2 or before the leader's first state)."""
        if not len(self.shape_t) or t_ns < self.shape_t[0] or t_ns > self.shape_t[-1] + NS // 10:
            return None
        i = int(np.searchsorted(self.leader_t, t_ns, side="right")) - 1
        if i < 0:
            return None
        lead = self.leader[i].extrapolated((t_ns - int(self.leader_t[i])) / NS)
        k = int(np.searchsorted(self.shape_t, t_ns, side="right")) - 1
        tt = self.task_time[k] + (t_ns - int(self.shape_t[k])) / NS
        dyn = self.sc.shape.dynamic
        o = [np.asarray(efd_offset(*dyn.vectors(tt, order), self.deltas[robot]), dtype=float).reshape(2)
             for order in (0, 1, 2)]
        return tvf_reference(lead, *o).p


def formation_error(m: Mission, robot_bag: Path, robot: str) -> tuple[np.ndarray, np.ndarray]:
    """(stamps [ns], ‖c_j − p_jr‖ [m]) at every Task-2 odometry stamp of the robot's own bag."""
    odom = read(robot_bag, [f"/{robot}/odom"])[f"/{robot}/odom"]
    ts, es = [], []
    for st, _, msg in odom:
        ref = m.reference(robot, st)
        if ref is None:
            continue
        c = np.array([msg.pose.pose.position.x, msg.pose.pose.position.y])
        ts.append(st)
        es.append(float(np.linalg.norm(c - ref)))
    return np.array(ts, dtype=np.int64), np.array(es)


def commands(robot_bag: Path, robot: str, sample_topic: str) -> list[tuple[int, float, float, float]]:
    """[(stamp ns, v, w, age of the freshest leader sample held [s])] of every cmd_vel of the robot's own bag."""
    d = read(robot_bag, [f"/{robot}/cmd_vel", sample_topic])
    samples = sorted((rt, st) for st, rt, _ in d[sample_topic])
    rts = np.array([a for a, _ in samples], dtype=np.int64)
    best = np.maximum.accumulate(np.array([b for _, b in samples], dtype=np.int64)) if samples else np.array([])
    out = []
    for st, rt, msg in d[f"/{robot}/cmd_vel"]:
        i = int(np.searchsorted(rts, rt, side="right")) - 1
        age = (st - int(best[i])) / NS if i >= 0 else math.inf
        out.append((st, float(msg.twist.linear.x), float(msg.twist.angular.z), age))
    return out


def _stats(window: np.ndarray) -> dict[str, float]:
    return {"max_m": float(window.max()) if window.size else math.nan,
            "mean_m": float(window.mean()) if window.size else math.nan, "samples": int(window.size)}


def outage_figures(m: Mission, robot_dir: Path, robot: str, t_down: float, t_up: float, hold_s: float,
                   sample_topic: str = "/leader/state", bound_m: float = 0.25, margin_s: float = 0.1,
                   after_s: float = 4.0) -> dict:
    """The figures of one robot around a fault window [t_down, t_up] (wall s); see the module docstring."""
    down, up = int(t_down * NS), int(t_up * NS)
    cmds = commands(robot_dir / "bag", robot, sample_topic)
    during = [c for c in cmds if down <= c[0] <= up]
    stale = [c for c in during if c[3] > hold_s + margin_s]
    held = [c for c in during if c[3] > hold_s]
    fresh_after = next((c for c in cmds if c[0] > up and c[3] <= hold_s), None)
    flags = {st: bool(msg.leader_stale) for st, _, msg in read(robot_dir / "bag", [f"/{robot}/tracking"])[
        f"/{robot}/tracking"]}
    flagged = [c for c in during if flags.get(c[0]) and (c[1] != 0.0 or c[2] != 0.0)]
    t, e = formation_error(m, robot_dir / "bag", robot)
    late = up + int(after_s * NS)
    before, dur, after = e[(t < down) & (t >= down - int(after_s * NS))], e[(t >= down) & (t <= up)], \
        e[(t > up) & (t <= late)]
    over = np.flatnonzero((e > bound_m) & (t <= late))
    last_over = t[over[-1]] if over.size else None
    settle = 0.0 if last_over is None or last_over <= up else (last_over - up) / NS
    if last_over is not None and last_over >= late - NS // 10:
        settle = None                  # not back under the bound within after_s
    first_zero = next((c for c in during if c[1] == 0.0 and c[2] == 0.0), None)
    return {
        "robot": robot, "window_s": [t_down, t_up], "duration_s": t_up - t_down,
        "commands": {"n": len(during), "max_abs_v": max((abs(c[1]) for c in during), default=0.0),
                     "max_abs_w": max((abs(c[2]) for c in during), default=0.0),
                     "max_age_s": max((c[3] for c in during), default=0.0),
                     "max_age_nonzero_s": max((c[3] for c in during if c[1] != 0.0 or c[2] != 0.0), default=0.0),
                     "held": len(held), "zero_from_s": None if first_zero is None else (first_zero[0] - down) / NS,
                     "age_at_zero_s": None if first_zero is None else first_zero[3],
                     "stale_flag_at_zero": None if first_zero is None else flags.get(first_zero[0]),
                     "stale_nonzero": sum(1 for c in stale if c[1] != 0.0 or c[2] != 0.0),
                     "stale_max_abs_v": max((abs(c[1]) for c in stale), default=0.0),
                     "stale_max_abs_w": max((abs(c[2]) for c in stale), default=0.0),
                     "flagged_nonzero": len(flagged)},
        "error": {"before": _stats(before), "during": _stats(dur), "after": _stats(after), "after_s": after_s,
                  "final_2s": _stats(e[t > t[-1] - 2 * NS]) if t.size else _stats(e[:0])},
        "recovery": {"leader_back_s": None if fresh_after is None else (fresh_after[0] - up) / NS,
                     "error_settled_s": None if settle is None else float(settle), "bound_m": bound_m},
        "tracking_samples": int(t.size),
    }


def realtime_factor(robot_bag: Path, robot: str, dt: float) -> Optional[float]:
    """Simulated over wall time of the robot's plant: (odometry messages − 1)·dt over their stamps' span (wall
    clock). A realtime plant steps dt per tick of its timer, so a host too loaded to tick every dt runs its robot
    slower than the wall clock the leader flies on (1.0: real time; None: fewer than two odometry messages)."""
    st = [s for s, _, _ in read(robot_bag, [f"/{robot}/odom"])[f"/{robot}/odom"]]
    if len(st) < 2 or max(st) <= min(st):
        return None
    return (len(st) - 1) * dt / ((max(st) - min(st)) / NS)


def published(host_dir: Path) -> dict[str, int]:
    """Messages published per topic by a host's nodes (their stats files; the supervisor's own count)."""
    from ..supervisor.results import published_counts

    return published_counts(host_dir / "stats")


def message_counts(ground: Path, robot_dirs: Sequence[Sequence[Path]], robots: Sequence[str]) -> dict[str, dict]:
    """Per robot topic: published (summed over the robot's host runs; a killed run wrote no counts: its own
    recorder's, a lower bound), recorded on
    the ground, recorded on the robot's own computer (summed over its runs)."""
    g = count_messages(ground / "bag")
    out: dict[str, dict] = {}
    for dirs, r in zip(robot_dirs, robots):
        for d in dirs:
            local = count_messages(d / "bag")
            pub = published(d) or local      # a killed run wrote no stats: what its own recorder holds
            for topic in sorted(t for t in {*pub, *local} if t.startswith(f"/{r}/")):
                row = out.setdefault(topic, {"published": 0, "recorded_local": 0,
                                             "recorded_ground": g.get(topic, 0)})
                row["published"] += pub.get(topic, 0)
                row["recorded_local"] += local.get(topic, 0)
    for row in out.values():
        row["lost_at_ground"] = row["published"] - row["recorded_ground"]
    return out


@functools.lru_cache(maxsize=32)
def _header_stamps(bag_dir: str, prefix: str) -> dict[str, np.ndarray]:
    """Header stamps [ns] of every message of the topics under ``prefix`` in a bag (raw CDR, not decoded)."""
    from ..supervisor.rosio import stamp_of

    bag = open_bag(bag_dir)
    out: dict[str, list[int]] = {}
    for m in bag.messages([t for t in bag.topics if t.startswith(prefix)]):
        out.setdefault(m.topic, []).append(stamp_of(m.data))
    return {t: np.array(v, dtype=np.int64) for t, v in out.items()}


def lost_in_window(ground: Path, robot_dirs: Sequence[Path], robot: str, t_down: float, t_up: float) -> dict[str, int]:
    """Per topic of ``robot``: the messages stamped in [t_down, t_up] (wall s) in the robot's own bags (its
    host's runs: all it published, the tests check them complete) whose stamps the ground station's bag does
    not hold (whenever they arrived: a repair after the link came back counts as held). A set difference, not
    a count difference: a killed host's own bag lacks the last messages it had not written yet, which the
    ground may hold (the restart run: 2 per topic), and those are not "lost" (nor negative)."""
    lo, hi = int(t_down * NS), int(t_up * NS)
    g = _header_stamps(str(ground / "bag"), f"/{robot}/")
    own: dict[str, list[np.ndarray]] = {}
    for d in robot_dirs:
        for topic, st in _header_stamps(str(d / "bag"), f"/{robot}/").items():
            own.setdefault(topic, []).append(st[(st >= lo) & (st <= hi)])
    return {topic: int(np.setdiff1d(np.concatenate(parts), g.get(topic, np.array([], dtype=np.int64))).size)
            for topic, parts in own.items()}


__all__ = ["Mission", "commands", "formation_error", "lost_in_window", "message_counts", "outage_figures",
           "published", "read", "realtime_factor"]
