"""``uav-ugv-report BAG [--out DIR]``: the paper's metrics and figures from a bag alone.

From ``/<robot>/tracking`` (required), ``/<robot>/odom``, ``/<robot>/wheel_torques``,
``/leader/state`` and ``/formation/shape`` (optional; their figures and
numbers are skipped when absent):

* Table 2 per robot over Task 2 (tracking.phase == PHASE_TVF; steps held at
  zero for a stale leader or invalid odometry, and the re-entry ramp after them,
  left out, as in the run summary), with
  :func:`core.metrics.table2`, printed beside the paper's values;
* the deployment switch time: stamp of the first PHASE_TVF tracking message
  minus the stamp of the first PHASE_DEPLOYMENT one (also from the bag start);
* final distance to the curve per robot at the switch: the true Euclidean
  distance to the last Task-1 ``/formation/shape`` EFD curve from the odometry
  position at the switch stamp, beside the IPF estimate |H|/|grad H|
  (``tracking.ipf_distance``; in bags recorded before that field existed,
  ``tracking.curve_distance`` held it); robots whose true distance is not below
  ``--tolerance`` (default 0.05 m, ``deployment.tolerance_m`` of the shipped
  scenarios) are listed as off the curve (``deployment.off_curve``,
  ``deployment.complete``) with one line each;
* the leader's tracking errors (reference_position, reference_yaw vs pose, euler.z):
  max / mean |.| of horizontal, altitude and yaw errors, whole run and Task 2;
* ``report.json`` and PNG figures like the paper's Figs. 11-16 in ``--out``
  (default ``<bag>/report``), and the deployment figure ``deployment.png``
  (:mod:`plot.deployment`: H over the workspace, its zero set, the curve, the
  Task-1 paths).

Times are header stamps in seconds. A bag that was not closed cleanly (no MCAP
footer, no metadata.yaml, or its recording_summary.json says so) gets one warning
line on stderr and is reported from what it holds (``report.json``: ``bag.clean``,
``bag.integrity``); scenario and case come from the MCAP's own ``rosbag2`` record.
Exit 2 with one line on bad input.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..core.efd import EFD, distance_to_curve
from ..core.kinematic import wrap_angle
from ..core.metrics import PAPER_DEPLOYMENT_SWITCH_S, PAPER_TABLE2, format_table2, table2
from ..core.rotation import quaternion_yaw
from ..core.stamps import stamp_s
from ..ros import topics as graph
from .reader import Bag, BagError, custom_data, ensure_type, integrity, open_bag

PHASE_DEPLOYMENT, PHASE_TVF = 1, 2


def _columns(rows: list[tuple], names: tuple[str, ...]) -> dict[str, np.ndarray]:
    arr = np.array(rows, dtype=float).reshape(-1, len(names))
    arr = arr[np.argsort(arr[:, 0], kind="stable")]
    return {n: arr[:, i] for i, n in enumerate(names)}


@dataclass
class Shape:
    """One /formation/shape sample reduced to its world-frame EFD curve."""

    t: float
    phase: int
    task_time: float
    curve: EFD


@dataclass
class RunData:
    """Arrays decoded from a bag."""

    robots: list[str]
    tracking: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    odom: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    torques: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    leader: Optional[dict[str, np.ndarray]] = None
    shapes: list[Shape] = field(default_factory=list)


TRACK_COLS = ("t", "phase", "e_x", "e_y", "e_theta", "h", "curve_distance", "x", "y", "theta",
              "x_r", "y_r", "theta_r", "v_r", "w_r", "v_c", "w_c", "ipf_distance", "held")
ODOM_COLS = ("t", "x", "y", "theta", "v", "w")
TORQUE_COLS = ("t", "tau_r", "tau_l")
LEADER_COLS = ("t", "x", "y", "z", "phi", "theta", "psi", "x_r", "y_r", "z_r", "psi_r",
               "u_z", "u_phi", "u_theta", "u_psi")


def robots_of(bag: Bag) -> list[str]:
    """Robots with a tracking topic, in custom_data 'robots' order when given."""
    found = [n.split("/")[1] for n in bag.topics
             if n.count("/") == 2 and n.endswith("/" + graph.TRACKING)]
    order = [r for r in custom_data(bag).get("robots", "").split(",") if r in found]
    return order + sorted(r for r in found if r not in order)


def load(bag: Bag) -> RunData:
    """Decode the topics the report uses (BagError if tracking is missing or undecodable)."""
    robots = robots_of(bag)
    want_t = graph.TYPES[graph.TRACKING]
    if not robots:
        raise BagError("missing_topics", f"{bag.path}: no /<robot>/tracking topic ({want_t}); the report needs it")
    for r in robots:
        topic = graph.robot_topic(r, graph.TRACKING)
        ensure_type(bag, topic)
        if bag.topics[topic].msgtype != want_t:
            raise BagError("missing_topics", f"{bag.path}: {topic} has type {bag.topics[topic].msgtype}, the report needs {want_t}")
    kinds: dict[str, tuple[str, Optional[str]]] = {graph.LEADER_STATE: ("leader", None),
                                                   graph.FORMATION_SHAPE: ("shape", None)}
    for r in robots:
        kinds[graph.robot_topic(r, graph.TRACKING)] = ("tracking", r)
        kinds[graph.robot_topic(r, graph.ODOM)] = ("odom", r)
        kinds[graph.robot_topic(r, graph.WHEEL_TORQUES)] = ("torques", r)
    used = {}
    for topic, (kind, r) in kinds.items():
        info = bag.topics.get(topic)
        expect = {"leader": graph.TYPES[graph.LEADER_STATE], "shape": graph.TYPES[graph.FORMATION_SHAPE],
                  "tracking": want_t, "odom": graph.TYPES[graph.ODOM],
                  "torques": graph.TYPES[graph.WHEEL_TORQUES]}[kind]
        if info is not None and info.msgtype == expect:
            ensure_type(bag, topic)
            used[topic] = (kind, r)
    rows: dict[tuple[str, Optional[str]], list[tuple]] = {k: [] for k in used.values()}
    shapes: list[Shape] = []
    for m in bag.messages(used):
        kind, r = used[m.topic]
        d = bag.decode(m)
        if kind == "tracking":
            # curve_distance: true distance; older bags (no ipf_distance) held the IPF estimate there
            new = hasattr(d, "ipf_distance")
            rows[(kind, r)].append((stamp_s(d.header.stamp), d.phase, d.e_x, d.e_y, d.e_theta, d.h_value,
                                    d.curve_distance if new else math.nan,
                                    d.pose.x, d.pose.y, d.pose.theta, d.reference_pose.x, d.reference_pose.y,
                                    d.reference_pose.theta, d.reference_v, d.reference_w, d.v_c, d.w_c,
                                    d.ipf_distance if new else d.curve_distance,
                                    # held at zero or ramping back in (#13): left out of Table 2, as in the summary
                                    float(getattr(d, "leader_stale", False) or getattr(d, "odom_invalid", False)
                                          or getattr(d, "reentry_scale", 1.0) < 1.0)))
        elif kind == "odom":
            p, tw = d.pose.pose, d.twist.twist
            rows[(kind, r)].append((stamp_s(d.header.stamp), p.position.x, p.position.y, quaternion_yaw(p.orientation),
                                    tw.linear.x, tw.angular.z))
        elif kind == "torques":
            rows[(kind, r)].append((stamp_s(d.header.stamp), d.tau_right, d.tau_left))
        elif kind == "leader":
            p, e, ref = d.pose.position, d.euler, d.reference_position
            rows[(kind, r)].append((stamp_s(d.header.stamp), p.x, p.y, p.z, e.x, e.y, e.z, ref.x, ref.y, ref.z,
                                    d.reference_yaw, d.u_z, d.u_phi, d.u_theta, d.u_psi))
        else:
            base = EFD(0.0, 0.0, np.asarray(d.a, float), np.asarray(d.b, float), np.asarray(d.c, float),
                       np.asarray(d.d, float))
            shapes.append(Shape(stamp_s(d.header.stamp), int(d.phase), float(d.task_time),
                                base.rotated(float(d.psi)).translated(float(d.a0), float(d.c0))))
    run = RunData(robots)
    for (kind, r), rr in rows.items():
        # A lockstep step can be published more than once (the plant resends a step while it
        # waits); keep the first message of each stamp.
        seen: set[float] = set()
        rr = [row for row in rr if not (row[0] in seen or seen.add(row[0]))]
        if kind == "tracking":
            run.tracking[r] = _columns(rr, TRACK_COLS)
        elif kind == "odom" and rr:
            run.odom[r] = _columns(rr, ODOM_COLS)
        elif kind == "torques" and rr:
            run.torques[r] = _columns(rr, TORQUE_COLS)
        elif kind == "leader" and rr:
            run.leader = _columns(rr, LEADER_COLS)
    run.shapes = sorted(shapes, key=lambda s: s.t)
    if not any(len(v["t"]) for v in run.tracking.values()):
        raise BagError("missing_topics", f"{bag.path}: the /<robot>/tracking topics hold no message")
    return run


def _stats(x: np.ndarray) -> dict[str, float]:
    a = np.abs(np.asarray(x, float))
    return {"max_abs": float(a.max()), "mean_abs": float(a.mean())} if a.size else {"max_abs": None, "mean_abs": None}


def metrics(run: RunData, bag: Bag, tolerance_m: float = 0.05) -> dict[str, Any]:
    """Every number of the report (JSON-ready); ``tolerance_m`` judges who is off the curve at the switch."""
    out: dict[str, Any] = {"robots": run.robots}
    firsts = [tr["t"][tr["phase"] == PHASE_DEPLOYMENT][:1] for tr in run.tracking.values()]
    t_dep = min((float(f[0]) for f in firsts if f.size), default=None)
    switches = {r: tr["t"][tr["phase"] == PHASE_TVF][:1] for r, tr in run.tracking.items()}
    t_sw = min((float(s[0]) for s in switches.values() if s.size), default=None)
    bag_start = bag.start_ns * 1e-9
    out["deployment"] = {
        "switch_time_s": (t_sw - t_dep) if t_sw is not None and t_dep is not None else None,
        "switch_stamp_s": t_sw, "first_deployment_stamp_s": t_dep,
        "switch_from_bag_start_s": (t_sw - bag_start) if t_sw is not None else None,
        "paper_switch_time_s": PAPER_DEPLOYMENT_SWITCH_S, "final_distance_m": {}}
    dep_shapes = [s for s in run.shapes if s.phase == PHASE_DEPLOYMENT and (t_sw is None or s.t <= t_sw)]
    for r, tr in run.tracking.items():
        i = np.flatnonzero(tr["phase"] == PHASE_TVF)
        if not i.size:
            continue
        k = int(i[0])
        fd: dict[str, Any] = {"curve_distance_ipf": float(tr["ipf_distance"][k]), "true": None, "position_from": None,
                              "tracking_true": None if math.isnan(tr["curve_distance"][k]) else float(tr["curve_distance"][k])}
        if dep_shapes:
            p, src = np.array([tr["x"][k], tr["y"][k]]), "tracking.pose"
            od = run.odom.get(r)
            if od is not None and od["t"].size:
                j = int(np.argmin(np.abs(od["t"] - tr["t"][k])))
                p, src = np.array([od["x"][j], od["y"][j]]), "odom"
            fd["true"] = distance_to_curve(dep_shapes[-1].curve, p)
            fd["position_from"] = src
        out["deployment"]["final_distance_m"][r] = fd
    dep = out["deployment"]
    true = {r: fd["true"] if fd["true"] is not None else fd["tracking_true"] for r, fd in dep["final_distance_m"].items()}
    dep["tolerance_m"] = tolerance_m
    dep["off_curve"] = {r: d for r, d in true.items() if d is not None and not d < tolerance_m}
    dep["complete"] = (not dep["off_curve"]) if true and all(d is not None for d in true.values()) else None
    ours = {}
    for r, tr in run.tracking.items():
        m = (tr["phase"] == PHASE_TVF) & (tr["held"] == 0.0)     # as the run summary: held steps left out
        ours[r] = {**table2(tr["e_x"][m], tr["e_y"][m]), "samples": int(m.sum())} if m.any() else None
    out["table2"] = ours
    try:
        case = int(custom_data(bag).get("case", 0))
    except ValueError:
        case = 0
    out["case"] = case or None
    out["paper_table2"] = PAPER_TABLE2.get(case)
    if run.leader is not None:
        L = run.leader
        eh = np.hypot(L["x_r"] - L["x"], L["y_r"] - L["y"])
        ez, ey = L["z_r"] - L["z"], wrap_angle(L["psi_r"] - L["psi"])
        tvf = L["t"] >= t_sw if t_sw is not None else np.zeros_like(L["t"], bool)
        out["leader"] = {span: {"horizontal_m": _stats(eh[m]), "altitude_m": _stats(ez[m]), "yaw_rad": _stats(ey[m]),
                                "samples": int(m.sum())}
                         for span, m in (("all", np.ones_like(tvf, bool)), ("task2", tvf))}
    else:
        out["leader"] = None
    return out


def print_report(bag: Bag, rep: dict[str, Any]) -> str:
    """The text the CLI prints."""
    lines = [f"bag: {bag.path}  ({bag.message_count} messages, {(bag.end_ns - bag.start_ns) * 1e-9:.2f} s"
             f"{', TRUNCATED: reporting what it holds' if bag.truncated else ''}"
             f"{', NOT CLOSED CLEANLY' if not bag.truncated and not bag.clean else ''}"
             f"{', metadata reconstructed' if bag.metadata_reconstructed else ''})"]
    names = rep["robots"]
    t2 = rep["table2"]
    if all(t2.get(r) for r in names):
        case = rep["case"] or 0
        lines.append(f"Table 2 (Task 2, {t2[names[0]]['samples']} samples per robot):")
        lines.append(format_table2({case: [t2[r] for r in names]}, names, with_paper=bool(rep["paper_table2"])))
    else:
        lines.append("Table 2: no Task-2 (PHASE_TVF) samples for " + ", ".join(r for r in names if not t2.get(r)))
    dep = rep["deployment"]
    if dep["switch_time_s"] is not None:
        lines.append(f"Deployment: switch to Task 2 after {dep['switch_time_s']:.3f} s (paper {PAPER_DEPLOYMENT_SWITCH_S} s); "
                     f"{dep['switch_from_bag_start_s']:.3f} s after the bag start")
        for r, fd in dep["final_distance_m"].items():
            true = f"{fd['true']:.4f} m (EFD, {fd['position_from']})" if fd["true"] is not None else "n/a (no shape)"
            lines.append(f"  {r}: distance to the curve at the switch {fd['curve_distance_ipf']:.4f} m (IPF), {true}")
        for r, d in dep.get("off_curve", {}).items():
            lines.append(f"  deployment incomplete: {r} is {d:.3f} m from the curve (tolerance {dep['tolerance_m']:g} m)")
    else:
        lines.append("Deployment: no switch to Task 2 in this bag")
    if rep["leader"]:
        for span, s in rep["leader"].items():
            if s["samples"]:
                lines.append(f"Leader errors ({span}, {s['samples']} samples): horizontal max {s['horizontal_m']['max_abs']:.3f} "
                             f"mean {s['horizontal_m']['mean_abs']:.3f} m; altitude max {s['altitude_m']['max_abs']:.3f} "
                             f"mean {s['altitude_m']['mean_abs']:.3f} m; yaw max {s['yaw_rad']['max_abs']:.4f} "
                             f"mean {s['yaw_rad']['mean_abs']:.4f} rad")
    else:
        lines.append("Leader errors: no /leader/state in this bag")
    return "\n".join(lines)



def main(argv: Optional[list[str]] = None) -> int:
    """CLI entry point (``uav-ugv-report`` / ``report``)."""
    ap = argparse.ArgumentParser(prog="uav-ugv-report", description="Table 2, deployment and leader metrics and "
                                 "Figs. 11-16 from a recorded bag.")
    ap.add_argument("bag")
    ap.add_argument("--out", help="output directory (default <bag>/report)")
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    ap.add_argument("--tolerance", type=float, default=0.05,
                    help="distance [m] under which a robot counts as on the curve at the switch (default 0.05)")
    args = ap.parse_args(argv)
    try:
        bag = open_bag(args.bag)
        run = load(bag)
    except BagError as e:
        print(f"uav-ugv-report: {e}", file=sys.stderr)
        return 2
    if bag.warning:
        print(f"uav-ugv-report: warning: {bag.warning}", file=sys.stderr, flush=True)
    rep = metrics(run, bag, args.tolerance)
    out = Path(args.out) if args.out else (Path(args.bag) if Path(args.bag).is_dir() else Path(args.bag).parent) / "report"
    out.mkdir(parents=True, exist_ok=True)
    rep["bag"] = {"path": str(bag.path), "messages": bag.message_count, "truncated": bag.truncated,
                  "clean": bag.clean, "integrity": integrity(bag), "metadata_reconstructed": bag.metadata_reconstructed, "duration_s": (bag.end_ns - bag.start_ns) * 1e-9,
                  "topics": {t: {"type": i.msgtype, "count": i.count} for t, i in bag.topics.items()},
                  "custom_data": custom_data(bag)}
    if not args.no_plots:
        from ..plot.figures import write_figures
        rep["figures"] = write_figures(run, rep, out)
        from ..plot.deployment import figure_from_bag
        fig = figure_from_bag(bag, run, out / "deployment.png")
        rep["figures"] += [str(fig)] if fig is not None else []
    (out / "report.json").write_text(json.dumps(rep, indent=2, default=float) + "\n")
    print(print_report(bag, rep))
    print(f"wrote {out / 'report.json'}" + (f" and {len(rep.get('figures', []))} figure(s)" if not args.no_plots else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
