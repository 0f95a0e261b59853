"""Load-time bounds of a scenario: every check here refuses the scenario with one line naming the key.

Run by :func:`scenario.load_scenario` once the schema (:mod:`sections`) has typed every key;
each bound is derived below, so a scenario that passes can run to its end.

Names (``robots.names``; :func:`ros_name_problem`). A robot name becomes the
namespace ``/<name>``, the frames ``<name>/odom``, ``<name>/base_link``, the
topics ``/<name>/cmd_vel`` ... and the remap rule ``-r __ns:=/<name>``. ROS 2's
rules for a name token (rmw's ``rmw_validate_namespace``/``rmw_validate_full_topic_name``,
which rclpy's ``validate_namespace``/``validate_full_topic_name`` call, and the
lexer of rcl's ``--ros-args`` parser): ASCII letters, digits and ``_`` only; not
starting with a digit; no ``__`` (rmw accepts ``ugv__1``, but rcl's lexer reads
``__`` as the start of a reserved token such as ``__ns`` and refuses the remap
rule, which is why the graph hung or crashed on it). We add at most 64
characters, so every topic stays far below rmw's 255. test_validation.py checks
this rule against rclpy's validators and rcl's own argument parser, name by name.

``dt`` [s]:

* lower: dt >= 1 ms (a Python node's step costs ~1 ms of CPU, ``bench/README.md``:
  below that realtime mode cannot keep up) and dt a whole number of
  microseconds (stamps are integer nanoseconds, t_k = k·dt: a finer dt would
  make stamps and step times drift apart).
* upper: every closed loop of the scenario is sampled with a zero-order hold
  at dt. A first-order loop ė = −λe sampled at dt has the pole 1 − λ dt: it
  overshoots and alternates sign for λ dt > 1 and is unstable beyond 2. We
  require dt·λ_max <= 1 over the loops (their rates λ [1/s], fastest pole
  magnitude): the kinematic laws (24)/(31) linearised about e = 0 (e^x:
  K_x; (e^y, e^θ): λ² + k K_θ λ + v k K_y = 0 with k = v + K_v, at the largest
  reference speed v: in Task 1 the particle's ``force_max``, in Task 2
  |ṗ_q| + |ψ̇_q| ρ + |ρ̇| of (25), ρ the largest EFD offset, from the leader
  reference and the shape over the whole task, at 201 times); the torque loop
  K₄ of (44) (Case 2) or the Case 1 servo K_s; λ₁ and the filter ω of Task 1;
  and, for the quadrotor leader, each PID of (48) (s² + kp td s + kp: ω_n, or
  the fast real root when over-damped). The RK4 integration of the plant
  (dt/4 per sub-step) sees the heading turn at most at w_max: h·w_max <= 1
  keeps it far inside RK4's stability limit (2.83 on the imaginary axis); it
  never binds before the loops do. Sec. 7.1: λ_max = 20 1/s (the leader's
  roll/pitch PID, ω_n = 20 rad/s; next the Task-2 lateral loop at
  v = 10.1 m/s, 13.5 1/s), so dt <= 0.05 s: its 0.02 s passes, 1.0 s is
  refused; ``freeform6.yaml`` (dt = 0.05 s, same leader) sits on the bound.
* step count: (deployment.time_limit_s + tvf.duration_s)/dt <= 200 000 steps
  (Sec. 7.1: 2 500; at the graph's ~5 ms per lockstep step that is 17 min,
  at the batch simulator's ~1 ms 3 min): above it a run would take hours
  (``tvf.duration_s: 1e9`` ran without end).

Expressions (the leader reference pieces, ``shape.time_variation``) are
evaluated, with the derivatives the run uses (orders 0-2), at every step time
k·dt of Task 2, k = 0 .. duration/dt + 2, through the very functions the run
calls; the first failure or non-finite value names its key and t.

Initial poses:

* footprint: the robots' axle centres (the tracked point c is d ahead of the
  axle) must be at least 2 r apart, r = ``robots.footprint_radius_m``
  (default hypot(L_w, R_w): the wheels sit at ±L_w and reach R_w ahead of and
  behind the axle; 0.335 m for the Sec. 7.1 robot). Two robots at one pose
  stayed within 1.5 mm of each other all run.
* distance: no robot farther from the deployment curve than
  ``deployment.force_max`` × ``deployment.time_limit_s`` (the virtual force
  (22) moves the reference at most ``force_max`` m/s, so Task 1 cannot bring a
  robot from farther before its time limit; 150 m for Sec. 7.1). x = 2e6 ran
  to its end with NaN.

Error bound (``tvf.max_error_m``, default the equivalent radius sqrt(area/π)
of the Task-2 curve at t = 0: an error as large as the formation itself means
the robot is no longer in it; 6.86 m for Sec. 7.1, where Case 1's largest
error is 3.3 m): a Task-2 overshoot beyond it fails the run as diverged
(:func:`divergence`).
"""
from __future__ import annotations

import math
import re
from dataclasses import replace
from typing import TYPE_CHECKING, Any, Mapping, Optional, Sequence

import numpy as np

from .errors import ScenarioError

if TYPE_CHECKING:
    from .scenario import Scenario

MIN_DT_S = 1e-3
MAX_STEPS = 200_000
MAX_NAME_LENGTH = 64
DT_LAMBDA_MAX = 1.0
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def ros_name_problem(name: str) -> Optional[str]:
    """Why ``name`` cannot be a ROS 2 namespace token (module doc), or None."""
    if not name:
        return "is empty"
    if len(name) > MAX_NAME_LENGTH:
        return f"is longer than {MAX_NAME_LENGTH} characters"
    if not all(c.isascii() and (c.isalnum() or c == "_") for c in name):
        return "has characters other than ASCII letters, digits and '_' (ROS names)"
    if name[0].isdigit():
        return "starts with a digit (ROS names)"
    if "__" in name:
        return "contains '__' (reserved in ROS names: rcl refuses the remap rule __ns:=/NAME)"
    assert _NAME.match(name)
    return None


# ----------------------------------------------------------------------------- dt
def _second_order_rate(a1: float, a0: float) -> float:
    """Largest |root| of s² + a1 s + a0 (a1, a0 >= 0) [1/s]."""
    disc = a1 * a1 - 4.0 * a0
    if disc <= 0.0:
        return math.sqrt(a0)
    return 0.5 * (a1 + math.sqrt(disc))


def _lateral_rate(v: float, gains) -> float:
    """Fastest pole of the (e^y, e^θ) loop of (24) linearised at reference speed v [m/s]."""
    k = abs(v) + gains.K_v
    return _second_order_rate(k * gains.K_theta, abs(v) * k * gains.K_y)


def loop_rates(sc: "Scenario", v_task2: float) -> dict[str, float]:
    """Rate [1/s] of every closed loop sampled at dt (module doc), by name."""
    rates = {
        "deployment e^x loop (24), K_x": sc.deployment_gains.K_x,
        f"deployment lateral loop (24) at v = {sc.deployment.force_max:.3g} m/s": _lateral_rate(
            sc.deployment.force_max, sc.deployment_gains),
        "deployment lambda1 (19)": sc.deployment.lambda1,
        "deployment filter omega": _second_order_rate(2 * sc.deployment.filter_zeta * sc.deployment.filter_omega,
                                                      sc.deployment.filter_omega ** 2),
        "tvf e^x loop (31), K_x": sc.tvf_gains.K_x,
        f"tvf lateral loop (31) at v = {v_task2:.3g} m/s": _lateral_rate(v_task2, sc.tvf_gains),
        "plant RK4 sub-step (dt/4) at w_max": sc.limits.w_max / 4.0,
    }
    if sc.case == 2:
        rates["torque loop (44), K4"] = max(sc.torque.K4)
    else:
        rates["Case 1 servo K_s"] = max(sc.case1_servo)
    from .enums import LeaderModel
    from .quadrotor_pid import PID_AXES
    if sc.leader.model is LeaderModel.QUADROTOR:
        for axis in PID_AXES:
            g = getattr(sc.leader.gains, axis)
            rates[f"leader PID {axis} (48)"] = _second_order_rate(g.kp * g.td, g.kp)
    return rates


def _check_dt_grid(sc: "Scenario") -> None:
    """dt's lower bound, its microsecond grid and the step count (before anything is sampled at dt)."""
    dt = sc.dt
    if dt < MIN_DT_S:
        raise ScenarioError("dt", f"must be >= {MIN_DT_S:g} s (a node's step costs ~1 ms), got {dt!r}")
    if abs(dt * 1e6 - round(dt * 1e6)) > 1e-6:
        raise ScenarioError("dt", f"must be a whole number of microseconds (stamps are integer ns), got {dt!r}")
    steps = (sc.time_limit_s + sc.tvf_duration_s) / dt
    if steps > MAX_STEPS:
        key = "tvf.duration_s" if sc.tvf_duration_s / dt > MAX_STEPS / 2 else (
            "deployment.time_limit_s" if sc.time_limit_s / dt > MAX_STEPS / 2 else "dt")
        raise ScenarioError(key, f"the run would take (deployment.time_limit_s + tvf.duration_s)/dt = {steps:.0f} "
                                 f"steps, more than {MAX_STEPS}")


def _check_dt_loops(sc: "Scenario", v_task2: float) -> None:
    """dt's upper bound: dt·λ <= 1 for the fastest closed loop."""
    dt = sc.dt
    rates = loop_rates(sc, v_task2)
    name, lam = max(rates.items(), key=lambda kv: kv[1])
    if dt * lam > DT_LAMBDA_MAX:
        raise ScenarioError("dt", f"{dt:g} s is too coarse for the fastest closed loop ({name}: {lam:.3g} 1/s): "
                                  f"dt·λ must be <= {DT_LAMBDA_MAX:g}, i.e. dt <= {DT_LAMBDA_MAX / lam:.4g} s")


# ----------------------------------------------------------------------------- expressions
def task2_grid(sc: "Scenario") -> np.ndarray:
    """Task-2 step times k·dt, k = 0 .. duration/dt + 2 [s]."""
    n = int(math.ceil(sc.tvf_duration_s / sc.dt - 1e-9)) + 2
    return np.arange(n + 1) * sc.dt


def check_expressions(sc: "Scenario") -> None:
    """Every expression of the scenario over the Task-2 step times it is evaluated at (module doc)."""
    grid = task2_grid(sc)
    ref = sc.leader.reference
    for expr, lo, hi in ref.expression_windows():
        expr.check_range(grid[(grid > 0.0) & (grid < hi)] if lo <= 0.0 else grid[(grid >= lo) & (grid < hi)])
    for exprs in sc.shape.dynamic.variation.values():
        for expr in exprs:
            expr.check_range(grid)


def reference_speed(sc: "Scenario", samples: int = 201) -> float:
    """Largest Task-2 reference speed [m/s] bound |ṗ_q| + |ψ̇_q| ρ + |ρ̇| (module doc), on ``samples`` times."""
    ref = sc.leader.reference
    dyn = sc.shape.dynamic
    speed = 0.0
    for t in np.linspace(0.0, sc.tvf_duration_s, samples):
        s = ref.sample(float(t))
        rho, rho_dot = (float(np.sum(np.hypot(A, C) + np.hypot(B, D)))      # >= max over δ of |EFDs(δ, t)| (27)
                        for A, B, C, D in (dyn.vectors(float(t), order) for order in (0, 1)))
        speed = max(speed, float(np.hypot(*s.velocity[:2])) + abs(s.psi_dot) * rho + rho_dot)
    return speed


# ----------------------------------------------------------------------------- poses
def _check_poses(sc: "Scenario", footprint: float) -> None:
    from .efd import distance_to_curve
    from .scenario import deployment_curve
    poses = sc.initial_poses
    d = sc.ugv.d
    axles = poses[:, :2] - d * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])
    for j in range(len(poses)):
        for i in range(j):
            gap = float(np.linalg.norm(axles[j] - axles[i]))
            if gap < 2.0 * footprint:
                raise ScenarioError(f"robots.initial_poses[{j}]", f"{sc.robot_names[j]} is {gap:.3g} m from "
                                    f"{sc.robot_names[i]} (axle to axle), closer than two footprints "
                                    f"(2 × robots.footprint_radius_m = {2 * footprint:.3g} m)")
    hover = sc.leader.hover_point
    curve = deployment_curve(sc.shape, hover[:2], float(hover[3]))
    reach = sc.deployment.force_max * sc.time_limit_s
    pts = curve.sample(400)
    for j, p in enumerate(poses):
        rough = float(np.min(np.linalg.norm(pts - p[:2], axis=1)))
        dist = rough if rough > 2 * reach else distance_to_curve(curve, p[:2])
        if not dist <= reach:
            raise ScenarioError(f"robots.initial_poses[{j}]", f"{sc.robot_names[j]} is {dist:.3g} m from the "
                                f"deployment curve, farther than Task 1 can bring it (deployment.force_max × "
                                f"deployment.time_limit_s = {reach:.3g} m)")


def equivalent_radius(sc: "Scenario") -> float:
    """sqrt(area/π) of the Task-2 curve at t = 0 [m] (shoelace over 400 samples)."""
    pts = sc.shape.dynamic.at(0.0).sample(400)
    x, y = pts[:, 0], pts[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    return math.sqrt(area / math.pi)


# ----------------------------------------------------------------------------- entry points
def check_bounds(sc: "Scenario") -> "Scenario":
    """Check every bound of the typed scenario ``sc``; return it with ``tvf.max_error_m`` (or its default) set."""
    _check_dt_grid(sc)
    check_expressions(sc)
    v2 = reference_speed(sc) if sc.tvf_duration_s > 0 else 0.0
    _check_dt_loops(sc, v2)
    _check_poses(sc, sc.footprint_radius_m)
    bound = sc.spec.tvf.max_error_m
    return replace(sc, max_error_m=equivalent_radius(sc) if bound is None else bound)


def divergence(sc: "Scenario", rows: Sequence[Mapping[str, Any]]) -> Optional[list[str]]:
    """One-line reasons the run diverged (non-finite or beyond ``tvf.max_error_m``), or None.

    ``rows``: Table 2 per robot (robot order), as :func:`metrics.table2` gives them.
    """
    reasons = []
    if sc.tvf_duration_s <= 0:
        return None
    for name, row in zip(sc.robot_names, rows):
        cells = {k: float(row[k]) for k in ("overshoot_ex", "overshoot_ey", "mean_abs_ex", "mean_abs_ey") if k in row}
        bad = [k for k, v in cells.items() if not math.isfinite(v)]
        if bad:
            reasons.append(f"{name}: Table 2 cell(s) {', '.join(bad)} not finite")
            continue
        peak = max(abs(cells.get("overshoot_ex", 0.0)), abs(cells.get("overshoot_ey", 0.0)))
        if peak > sc.max_error_m:
            reasons.append(f"{name}: Task-2 error {peak:.3g} m exceeds tvf.max_error_m = {sc.max_error_m:.3g} m")
    return reasons or None


__all__ = ["ros_name_problem", "check_bounds", "divergence", "loop_rates", "reference_speed", "equivalent_radius",
           "MIN_DT_S", "MAX_STEPS", "MAX_NAME_LENGTH"]
