"""bench/perf.py parts batch and core: batch-simulator steps per second; each core call and message conversion per step."""
from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Callable

import numpy as np

from perf_base import make_scenario, print_table


# ----------------------------------------------------------------------------- part: batch
def part_batch(sizes: list[int], tmp: Path) -> dict:
    from uav_ugv_formation.core.scenario import load_scenario
    from uav_ugv_formation.core.sim import simulate
    out: dict = {}
    for n in sizes:
        sc = load_scenario(make_scenario(tmp, n))
        t0 = time.perf_counter()
        r = simulate(sc)
        wall = time.perf_counter() - t0
        steps = len(r.t)
        out[f"N{n}"] = {"n": n, "steps": steps, "wall_s": wall, "steps_per_s": steps / wall,
                        "ms_per_step": 1e3 * wall / steps, "rtf": steps * sc.dt / wall}
    print_table("Batch simulator (core.sim.simulate, one process, same scenarios)",
                ["N", "steps", "wall s", "steps/s", "ms/step", "RTF"],
                [[v["n"], v["steps"], f"{v['wall_s']:.2f}", f"{v['steps_per_s']:.0f}", f"{v['ms_per_step']:.2f}",
                  f"{v['rtf']:.1f}"] for v in out.values()])
    return out


# ----------------------------------------------------------------------------- part: core
class Timings:
    def __init__(self) -> None:
        self.ns: dict[str, list[int]] = {}

    def call(self, key: str, fn: Callable, *args):
        t0 = time.perf_counter_ns()
        r = fn(*args)
        self.ns.setdefault(key, []).append(time.perf_counter_ns() - t0)
        return r

    def add(self, key: str, ns: int) -> None:
        self.ns.setdefault(key, []).append(ns)

    def median_us(self, key: str) -> float:
        v = self.ns.get(key)
        return statistics.median(v) / 1e3 if v else float("nan")


def _phase_tag(phase: int) -> str:
    from uav_ugv_formation.core.formation import PHASE_DEPLOYMENT
    return "deploy" if phase == PHASE_DEPLOYMENT else "tvf"


def _time_parts(parts, tm: Timings, n: int) -> None:
    """Replace the step calls of ``parts`` (core.sim.SimParts) by timed ones (instance attributes), keys as printed."""
    def timed(obj, name: str, key: Callable[..., str]) -> None:
        fn = getattr(obj, name)

        def wrapper(*args):
            t0 = time.perf_counter_ns()
            r = fn(*args)
            tm.add(key(r, *args), time.perf_counter_ns() - t0)
            return r
        setattr(obj, name, wrapper)

    timed(parts.broadcaster, "step", lambda r, *a: f"broadcaster.step [{_phase_tag(r.phase)}]")
    timed(parts.plant, "step", lambda r, *a: f"UGVPlant.step (N = {n})")
    timed(parts.leader, "step", lambda r, *a: "leader.step")
    for loop in parts.loops:
        timed(loop, "torques", lambda r, *a: "RobustTorqueController.torques")
    for ctrl in parts.controllers:             # step and advance, summed per step (as a node calls them)
        step, advance, pending = ctrl.step, ctrl.advance, {}

        def ctrl_step(q, lp, shape, step=step, pending=pending):
            t0 = time.perf_counter_ns()
            out = step(q, lp, shape)
            pending["ns"], pending["tag"] = time.perf_counter_ns() - t0, _phase_tag(shape.phase)
            return out

        def ctrl_advance(dt, advance=advance, pending=pending):
            t0 = time.perf_counter_ns()
            advance(dt)
            tm.add(f"FormationControllerCore.step+advance [{pending['tag']}]",
                   pending["ns"] + time.perf_counter_ns() - t0)
        ctrl.step, ctrl.advance = ctrl_step, ctrl_advance


def _conversions_hook(sc, broadcaster, tm: Timings) -> Callable:
    """An on_step hook of core.sim.simulate timing the message conversions a node does per step, on its data."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message
    from uav_ugv_msgs.msg import FormationShape, LeaderState as LeaderStateMsg, TrackingState
    from uav_ugv_formation.ros import convert as cv
    clock = cv.StepClock(sc.dt)
    ipf_terms = cv.ipf_term_msgs(broadcaster.ipf.terms())   # prebuilt once, as the shape broadcaster node does

    def on_step(v) -> None:
        stamp = clock.stamp(v.k)
        smsg = tm.call("convert.shape_msg", cv.shape_msg, stamp, "map", v.shape, ipf_terms, broadcaster.ipf.degree,
                       broadcaster.ipf.max_curve_distance, sc.robot_names)
        data = tm.call("serialize FormationShape", serialize_message, smsg)
        tm.call("deserialize FormationShape", deserialize_message, data, FormationShape)
        tm.call("convert.shape_sample", cv.shape_sample, smsg)
        lmsg = tm.call("convert.leader_msg", cv.leader_msg, stamp, "map", v.leader)
        ldata = tm.call("serialize LeaderState", serialize_message, lmsg)
        tm.call("deserialize LeaderState", deserialize_message, ldata, LeaderStateMsg)
        tm.call("convert.leader_planar", cv.leader_planar, lmsg)
        tm.add("bytes FormationShape", len(data) * 1000)
        tm.add("bytes LeaderState", len(ldata) * 1000)
        out, s = v.outputs[0], v.states[0]
        omsg = tm.call("convert.odometry", cv.odometry, stamp, sc.robot_names[0], s, sc.ugv.d)
        odata = tm.call("serialize Odometry", serialize_message, omsg)
        tm.call("deserialize Odometry", deserialize_message, odata, Odometry)
        q, vel = tm.call("convert.odometry_state", cv.odometry_state, omsg)
        tmsg = tm.call("convert.tracking_msg", cv.tracking_msg, stamp, "map", sc.robot_names[0], v.shape.phase,
                       q, vel, out)
        tdata = tm.call("serialize TrackingState", serialize_message, tmsg)
        tm.call("deserialize TrackingState", deserialize_message, tdata, TrackingState)
        tm.call("convert.cmd_vel", cv.cmd_vel, stamp, "ugv1/base_link", out.v_c, out.w_c)
        tm.call("convert.wheel_torques_msg", cv.wheel_torques_msg, stamp, "ugv1/base_link", v.taus[0], np.zeros(2))
        tm.add("bytes Odometry", len(odata) * 1000)
        tm.add("bytes TrackingState", len(tdata) * 1000)
    return on_step


def instrumented_run(sc, conversions: bool) -> Timings:
    """core.sim.simulate with every core call timed (its parts wrapped); optionally the message
    conversions a node does per step, on the same data (its on_step hook)."""
    from uav_ugv_formation.core.sim import sim_parts, simulate
    tm = Timings()
    parts = sim_parts(sc)
    hook = _conversions_hook(sc, parts.broadcaster, tm) if conversions else None
    _time_parts(parts, tm, sc.n_robots)
    simulate(sc, parts=parts, on_step=hook)
    return tm


def part_core(sizes: list[int], tmp: Path) -> dict:
    from uav_ugv_formation.core.scenario import load_scenario
    try:
        import rclpy  # noqa: F401
        have_ros = True
    except ImportError:
        have_ros = False
        print("[perf] core: rclpy not importable (source install/setup.bash): conversions skipped")
    per_n: dict[int, Timings] = {}
    for i, n in enumerate(sizes):
        per_n[n] = instrumented_run(load_scenario(make_scenario(tmp, n)), conversions=have_ros and i == 0)
    keys = ["leader.step", "broadcaster.step [deploy]", "broadcaster.step [tvf]",
            "FormationControllerCore.step+advance [deploy]", "FormationControllerCore.step+advance [tvf]",
            "RobustTorqueController.torques", "UGVPlant.step"]
    out: dict = {"median_us": {}, "calls": {}}
    rows = []
    for key in keys:
        row = [key.replace("UGVPlant.step", "UGVPlant.step (all N robots)")]
        for n, tm in per_n.items():
            k = key if key != "UGVPlant.step" else f"UGVPlant.step (N = {n})"
            v = tm.median_us(k)
            out["median_us"].setdefault(key, {})[n] = v
            out["calls"].setdefault(key, {})[n] = len(tm.ns.get(k, []))
            row.append(f"{v:.1f}")
        rows.append(row)
    print_table("Core call per control step, µs (median over every call of an instrumented batch run; per robot "
                "unless noted)", ["call"] + [f"N = {n}" for n in per_n], rows)
    first = per_n[sizes[0]]
    conv = [k for k in first.ns if k.startswith(("convert.", "serialize", "deserialize"))]
    out["conversions_us"] = {k: first.median_us(k) for k in conv}
    out["message_bytes"] = {k.split()[1]: int(first.median_us(k)) for k in first.ns if k.startswith("bytes")}
    if conv:
        print_table(f"Message conversion (ros/convert.py) and rclpy serialisation, µs (median, N = {sizes[0]})",
                    ["call", "µs"], [[k, f"{first.median_us(k):.1f}"] for k in conv])
        print("  message sizes (CDR bytes): " + ", ".join(f"{k} {v}" for k, v in out["message_bytes"].items()))
    return out
