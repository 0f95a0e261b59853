"""A bag of the graph's topics made from a batch-simulator run (no ROS graph needed).

``python -m uav_ugv_formation.bag.synthetic config/sim_case2.yaml --out DIR``
runs :func:`core.sim.simulate` and converts its per-step logs into the
messages the node graph publishes (``ros.topics.graph_topics``), one of each
per control step k at sim time t_k = k*dt, written with the recorder's
:class:`~.recorder.BagWriter` (log time = header stamp = t_k, as a recorder
under ``use_sim_time`` would stamp them):

* ``/clock`` (t_k), ``/leader/state`` (pose, Euler angles, reference, u_z; the
  simulator does not log the leader's velocities, torques u_phi..u_psi: zero),
* ``/formation/shape``: Task 1 the deployment curve (EFD about the hovering
  leader's start, rotated by its yaw), Task 2 the dynamic EFD at task time
  about the leader's current position and yaw, with the derivatives, the IPF
  terms and the robots' δ_j,
* per robot ``odom`` (pose and v, ω), ``tracking`` (every TrackingState
  field the simulator logs), ``cmd_vel`` (v_c, ω_c), ``wheel_torques``.

The report of such a bag equals the simulator's own metrics (tests check 1e-9).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..core.rotation import euler_quaternion
from ..core.scenario import Scenario, load_scenario
from ..core.sim import PHASE_DEPLOYMENT, PHASE_TVF, RobotLog, SimulationResult, simulate
from ..core.stamps import ns_of_s, split_ns
from ..ros import topics as graph
from . import typestore as ts
from .writer import BagWriter

FRAME = "map"


def stamp(t: float) -> dict[str, int]:
    """builtin_interfaces/Time of t seconds (rounded to the nanosecond)."""
    sec, nanosec = split_ns(ns_of_s(t))
    return {"sec": sec, "nanosec": nanosec}


def quaternion(roll: float, pitch: float, yaw: float) -> dict[str, float]:
    """Z-Y-X Euler angles [rad] -> quaternion dict."""
    return dict(zip("xyzw", euler_quaternion(roll, pitch, yaw)))


def _shape_msg(sc: Scenario, res: SimulationResult, k: int, phase: int) -> dict[str, Any]:
    lead = res.leader
    t = float(res.t[k])
    if phase == PHASE_DEPLOYMENT:
        a0, c0, psi, t_task = float(lead[0, 1]), float(lead[0, 2]), float(lead[0, 6]), 0.0
        vec = [sc.shape.dynamic.vectors(0.0, 0)] + [tuple(np.zeros(sc.shape.n_h) for _ in range(4))] * 2
        delta: list[float] = []
    else:
        t_task = t - res.switch_time_s
        a0, c0, psi = float(lead[k, 1]), float(lead[k, 2]), float(lead[k, 6])
        vec = [sc.shape.dynamic.vectors(t_task, order) for order in (0, 1, 2)]
        delta = list(res.deltas)
    names = ("a", "b", "c", "d")
    msg: dict[str, Any] = {"header": {"stamp": stamp(t), "frame_id": FRAME}, "phase": phase, "task_time": t_task,
                           "n_h": sc.shape.n_h, "a0": a0, "c0": c0, "psi": psi,
                           "ipf_degree": res.ipf.degree,
                           "ipf_terms": [{"i": i, "j": j, "a_ij": a} for i, j, a in res.ipf.terms()],
                           "ipf_max_curve_distance": float(res.ipf.max_curve_distance),
                           "robot_names": list(sc.robot_names), "delta": delta}
    if res.field_choice is not None:
        desc = res.field_choice.descriptor
        msg.update({"field_kind": desc.kind, "ipf_frame": np.array(desc.frame if desc.kind == "ipf" else (), float),
                    "ipf_coeffs": np.array(desc.coeffs, dtype=float)})
    for order, suffix in enumerate(("", "_dot", "_ddot")):
        for n, v in zip(names, vec[order]):
            msg[n + suffix] = np.asarray(v, dtype=float)
    return msg


def step_messages(sc: Scenario, res: SimulationResult, k: int) -> list[tuple[str, str, dict[str, Any]]]:
    """(topic, type, values) of every graph message at step k."""
    C = {c: i for i, c in enumerate(RobotLog.COLUMNS)}
    t = float(res.t[k])
    hdr = {"stamp": stamp(t), "frame_id": FRAME}
    L = res.leader[k]
    phase = int(res.robots[sc.robot_names[0]][k, C["phase"]])
    out: list[tuple[str, str, dict[str, Any]]] = [
        (graph.CLOCK, graph.TYPES[graph.CLOCK], {"clock": stamp(t)}),
        (graph.LEADER_STATE, graph.TYPES[graph.LEADER_STATE], {
            "header": hdr,
            "pose": {"position": {"x": L[1], "y": L[2], "z": L[3]}, "orientation": quaternion(L[4], L[5], L[6])},
            "euler": {"x": L[4], "y": L[5], "z": L[6]},
            "u_z": L[11], "reference_position": {"x": L[7], "y": L[8], "z": L[9]}, "reference_yaw": L[10]}),
        (graph.FORMATION_SHAPE, graph.TYPES[graph.FORMATION_SHAPE], _shape_msg(sc, res, k, phase)),
    ]
    if k == 0 or int(res.robots[sc.robot_names[0]][k - 1, C["phase"]]) != phase:   # published on change
        out.append((graph.FORMATION_PHASE, graph.TYPES[graph.FORMATION_PHASE], {"data": phase}))
    for j, name in enumerate(sc.robot_names):
        r = res.robots[name][k]
        g = {c: float(r[i]) for c, i in C.items()}
        delta = float(res.deltas[j]) if phase == PHASE_TVF else 0.0
        tau_v = (g["tau_r"] + g["tau_l"]) / sc.ugv.R_w
        tau_w = sc.ugv.L_w * (g["tau_r"] - g["tau_l"]) / sc.ugv.R_w
        out += [
            (graph.robot_topic(name, graph.ODOM), graph.TYPES[graph.ODOM], {
                "header": {"stamp": stamp(t), "frame_id": f"{name}/odom"}, "child_frame_id": f"{name}/base_link",
                "pose": {"pose": {"position": {"x": g["x"], "y": g["y"]}, "orientation": quaternion(0, 0, g["theta"])}},
                "twist": {"twist": {"linear": {"x": g["v"]}, "angular": {"z": g["w"]}}}}),
            (graph.robot_topic(name, graph.CMD_VEL), graph.TYPES[graph.CMD_VEL], {
                "header": {"stamp": stamp(t), "frame_id": f"{name}/base_link"},
                "twist": {"linear": {"x": g["v_c"]}, "angular": {"z": g["w_c"]}}}),
            (graph.robot_topic(name, graph.TRACKING), graph.TYPES[graph.TRACKING], {
                "header": hdr, "robot_name": name, "phase": phase,
                "reference_pose": {"x": g["x_r"], "y": g["y_r"], "theta": g["theta_r"]},
                "reference_v": g["v_r"], "reference_w": g["w_r"],
                "pose": {"x": g["x"], "y": g["y"], "theta": g["theta"]},
                "e_x": g["e_x"], "e_y": g["e_y"], "e_theta": g["e_theta"], "v_c": g["v_c"], "w_c": g["w_c"],
                "e_v": g["v_c"] - g["v"], "e_w": g["w_c"] - g["w"], "h_value": g["h"],
                "curve_distance": g["curve_distance"], "delta": delta, "lyapunov": g["lyapunov"],
                "ipf_distance": g["ipf_distance"],
                # #13: never held; v_c_unsat = v_c while the limits do not bind (they never do on Sec. 7.1)
                "v_c_unsat": g["v_c"], "w_c_unsat": g["w_c"], "reentry_scale": 1.0}),
            (graph.robot_topic(name, graph.WHEEL_TORQUES), graph.TYPES[graph.WHEEL_TORQUES], {
                "header": {"stamp": stamp(t), "frame_id": f"{name}/base_link"},
                "tau_right": g["tau_r"], "tau_left": g["tau_l"], "tau_v": tau_v, "tau_w": tau_w}),
        ]
    return out


def write_bag(sc: Scenario, res: SimulationResult, out: Path) -> BagWriter:
    """Write the bag of a finished simulation to directory ``out`` (must not exist)."""
    custom = {"source": "synthetic (core.sim.simulate)", "scenario": sc.name, "case": str(sc.case),
              "robots": ",".join(sc.robot_names), "dt": repr(sc.dt), "seed": str(sc.seed)}
    bag = BagWriter(Path(out), custom, flush_period_s=1e9, flush_messages=5000)
    for topic, typ in graph.graph_topics(list(sc.robot_names), viz=False).items():   # no 3-D view topics
        bag.add_topic(topic, typ)
    for k in range(len(res.t)):
        t_ns = ns_of_s(float(res.t[k]))
        for topic, typ, values in step_messages(sc, res, k):
            bag.write(topic, t_ns, ts.serialize(typ, values))
    bag.close()
    return bag


def main(argv: Optional[list[str]] = None) -> int:
    """CLI: simulate a scenario and write its bag."""
    ap = argparse.ArgumentParser(prog="python -m uav_ugv_formation.bag.synthetic", description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--out", required=True, help="bag directory to create")
    ap.add_argument("--case", type=int, choices=(1, 2))
    a = ap.parse_args(argv)
    sc = load_scenario(a.scenario, case=a.case)
    res = simulate(sc)
    bag = write_bag(sc, res, Path(a.out))
    size = sum(f.stat().st_size for f in Path(a.out).iterdir())
    dur = float(res.t[-1] - res.t[0]) + sc.dt
    print(f"{a.out}: {sum(bag.counts.values())} messages, {size} bytes, {dur:.2f} s simulated, "
          f"{size / dur / 1024:.1f} KiB per simulated second")
    return 0


if __name__ == "__main__":
    sys.exit(main())
