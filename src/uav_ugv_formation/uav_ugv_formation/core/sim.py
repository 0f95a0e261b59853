"""In-process batch simulator: Task 1 (deployment) then Task 2 (TVF) for one scenario.

This is the oracle the ROS graph is tested against: the same core calls, in
the same order, at the same period dt.

One control period, at time t:
1. the leader state is read (the quadrotor of (6)-(9) with its PID cascade,
   or the virtual leader of Sec. 7.2);
2. each robot's reference: Task 1, the IPF particle and low-pass filter of
   (16)-(22) (centred on the hovering leader); Task 2, (25)-(27) from the
   leader state and the dynamical EFDs with the robot's δ_j;
3. the error (23) and the pseudo-velocity (24) / (31)-(33);
4. the velocity loop: Case 2, the robust torque law (45); Case 1, the
   model-free velocity servo (see :mod:`torque`);
5. plant (11)-(13) and leader advance by dt (RK4, zero-order hold).

Task switch (event-driven): Task 2 starts at the first step where every
robot's true distance to the curve is below ``deployment.tolerance_m`` or when
``deployment.time_limit_s`` has passed (then ``deployment.complete`` is false
and ``deployment.off_curve`` names the robots beyond the tolerance; see
:func:`status.summary_verdict`). The leader hovers during Task 1 and follows
its reference in Task-2 time t − t_switch.

Divergence: the run stops at the first step a robot's state is non-finite
(the plant node exits 6 there); the summary's ``diverged`` is null or the list
of one-line reasons, that one and every robot whose Task-2 error exceeds
``tvf.max_error_m`` (:func:`bounds.divergence`); ``core.status.summary_verdict``
turns it into exit status 6.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable, Optional, Sequence

import numpy as np

from .bounds import divergence
from .efd import EFD
from .field import FieldChoice
from .enums import CompareWith
from .formation import (PHASE_DEPLOYMENT, PHASE_DONE, PHASE_TVF, ControlOutput, DeploymentOutcome,
                        FormationControllerCore, ShapeBroadcasterCore, ShapeSample)
from .ipf import IPF
from .kinematic import predict_pose, tracking_error
from .metrics import PAPER_DEPLOYMENT_SWITCH_S, PAPER_TABLE2, TABLE2_ROWS, table2
from .leader import LeaderState, build_leader
from .scenario import Scenario
from .torque import RobustTorqueController, VelocityServo
from .tvf import LeaderPlanar
from .ugv import FrictionDisturbance, UGVPlant, friction_models


def leader_planar(s: LeaderState) -> LeaderPlanar:
    return LeaderPlanar(np.array([s.x, s.y]), np.asarray(s.xy_velocity, dtype=float),
                        np.asarray(s.xy_acceleration, dtype=float), float(s.psi), float(s.psi_dot),
                        float(s.psi_ddot))


@dataclass
class RobotLog:
    """Per-step samples of one robot."""

    rows: list[list[float]] = field(default_factory=list)
    COLUMNS = ("t", "phase", "x", "y", "theta", "v", "w", "x_r", "y_r", "theta_r", "v_r", "w_r",
               "e_x", "e_y", "e_theta", "v_c", "w_c", "tau_r", "tau_l", "h", "curve_distance",
               "lyapunov", "lyap_definite", "lyap_residual", "ipf_distance")

    def array(self) -> np.ndarray:
        return np.array(self.rows, dtype=float).reshape(-1, len(self.COLUMNS))


@dataclass
class SimulationResult:
    scenario: Scenario
    ipf: IPF                             # the deployment field (an IPF, or field.SignedDistanceField)
    switch_time_s: float
    switched_by: str
    deltas: list[float]
    t: np.ndarray
    robots: dict[str, np.ndarray]        # name -> (steps, len(RobotLog.COLUMNS))
    leader: np.ndarray                   # (steps, 12): t, x, y, z, phi, theta, psi, x_r, y_r, z_r, psi_r, u_z
    final_distance_m: dict[str, float]   # true distance to the curve at the switch [m]
    field_choice: Optional[FieldChoice] = None
    outcome: Optional[DeploymentOutcome] = None
    curve: Optional[EFD] = None          # the Task-1 curve
    diverged: list[str] = field(default_factory=list)    # why the run stopped early (non-finite state)

    def column(self, robot: str, name: str) -> np.ndarray:
        return self.robots[robot][:, RobotLog.COLUMNS.index(name)]

    def tvf_mask(self) -> np.ndarray:
        return self.robots[self.scenario.robot_names[0]][:, 1] == PHASE_TVF

    def table2(self) -> list[dict[str, float]]:
        m = self.tvf_mask()
        return [table2(self.column(n, "e_x")[m], self.column(n, "e_y")[m]) for n in self.scenario.robot_names]

    def summary(self) -> dict[str, Any]:
        assert self.field_choice is not None and self.outcome is not None
        return run_summary(self.scenario, self.field_choice, self.outcome, self.deltas, self.table2(), self.diverged)


def run_summary(sc: Scenario, choice: FieldChoice, outcome: DeploymentOutcome, deltas: Sequence[float],
                rows: Sequence[dict[str, Any]], diverged: Sequence[str] = ()) -> dict[str, Any]:
    """The run's JSON summary (batch simulator and node graph alike); ``rows``: Table 2 per robot.

    ``ipf``: the deployment field (:meth:`field.FieldChoice.summary`: method, degree, terms,
    certificate); ``deployment``: :meth:`formation.DeploymentOutcome.summary` (true and IPF
    distances, ``complete``, ``off_curve``, ``partial_allowed``) with ``tolerance_m``;
    ``diverged``: null, or one-line reasons: ``diverged`` given here (a non-finite state) and
    those of :func:`bounds.divergence` (non-finite Table 2 cells, errors beyond
    ``tvf.max_error_m``); ``max_error_m``: that bound. The exit status follows from it by
    :func:`status.summary_verdict`.
    """
    reasons = list(diverged) + (divergence(sc, rows) or [])
    paper = PAPER_TABLE2.get(sc.case, {}) if sc.compare_with == CompareWith.TABLE2 else {}
    per_robot = {}
    for j, name in enumerate(sc.robot_names):
        per_robot[name] = {**rows[j], "paper": {r: paper[r][j] for r in TABLE2_ROWS if j < len(paper.get(r, []))}}
    return {
        "config": str(sc.path) if sc.path else sc.name,
        "scenario": sc.name,
        "case": sc.case,
        "seed": sc.seed,
        "dt": sc.dt,
        "robots": list(sc.robot_names),
        "ipf": choice.summary(),
        "deployment": {**outcome.summary(), "tolerance_m": sc.tolerance_m, "time_limit_s": sc.time_limit_s,
                       "paper_switch_time_s": PAPER_DEPLOYMENT_SWITCH_S if paper else None},
        "tvf": {"duration_s": sc.tvf_duration_s, "delta_rad": dict(zip(sc.robot_names, deltas)), **per_robot},
        "paper_table2": {"case": sc.case, **paper} if paper else None,
        "diverged": reasons or None,
        "max_error_m": sc.max_error_m,
    }


def velocity_loops(sc: Scenario, models: list[FrictionDisturbance]) -> list:
    """Case 2: the robust torque loop (45) per robot; Case 1: the velocity servo."""
    if sc.case == 2:
        return [RobustTorqueController(sc.ugv, m, sc.torque, sc.limits) for m in models]
    return [VelocityServo(sc.ugv, sc.case1_servo, sc.limits) for _ in models]


def make_plant(sc: Scenario, models: list[FrictionDisturbance], rows: Optional[Sequence[int]] = None) -> UGVPlant:
    """The plant of every robot, or of the robots ``rows`` (indices into the scenario's robots) with their
    ``models``: rows of (11)-(13) are independent, so a plant of some robots steps exactly their rows."""
    rows = list(range(sc.n_robots)) if rows is None else list(rows)
    poses = np.asarray(sc.initial_poses, dtype=float)[rows].reshape(len(rows), 3)
    return UGVPlant([sc.ugv] * len(rows), models, np.column_stack([poses, np.zeros((len(rows), 2))]))


@dataclass
class SimParts:
    """What a batch run steps, built once per run (by :func:`sim_parts`, or given to :func:`simulate`)."""

    leader: Any
    broadcaster: ShapeBroadcasterCore
    plant: UGVPlant
    loops: list
    controllers: list[FormationControllerCore]
    max_steps: int


def sim_parts(sc: Scenario) -> SimParts:
    """Leader at the hover point, broadcaster, plant, velocity loops and controllers of ``sc``."""
    leader = build_leader(sc.leader, sc.dt)
    l0 = leader.state
    models = friction_models(sc)
    return SimParts(leader, ShapeBroadcasterCore(sc, np.array([l0.x, l0.y]), float(l0.psi)), make_plant(sc, models),
                    velocity_loops(sc, models), [FormationControllerCore(sc, j) for j in range(sc.n_robots)],
                    int(round((sc.time_limit_s + sc.tvf_duration_s) / sc.dt)) + 2)


def step_time(k: int, dt: float) -> float:
    """t_k = k·dt (from the step counter, never accumulated)."""
    return k * dt


def next_task_time(shape: ShapeSample, dt: float) -> float:
    """Task-2 time the leader tracks at the end of the step (0: hover in Task 1)."""
    return shape.task_time + dt if shape.phase != PHASE_DEPLOYMENT else 0.0


def seen_step(k: int, previous: int, latency_steps: int) -> int:
    """The plant step whose state the graph acts on at step k: src_k = max(src_{k-1}, k − L_k), in [0, k].

    A realtime graph acts on the latest odometry it has, so src never goes back (messages arrive in order);
    ``latency_steps`` L_k >= 0 is how old that odometry is at the plant's tick.
    """
    return min(k, max(previous, k - max(0, int(latency_steps)), 0))


@dataclass(frozen=True)
class StepView:
    """One step of :func:`simulate` as its ``on_step`` hook sees it, before the plant and leader advance."""

    k: int
    t: float                          # t_k [s]
    leader: LeaderState               # L_k
    planar: LeaderPlanar              # L_k in the plane
    states: np.ndarray                # (N, 5) plant states q_k, (x, y, θ, v, w)
    shape: ShapeSample                # S_k
    outputs: list[ControlOutput]      # each controller's output at step k
    taus: np.ndarray                  # (N, 2) wheel torques applied over [t_k, t_k + dt) [N m]


def simulate(sc: Scenario, progress: Optional[Callable[[float, int], None]] = None,
             parts: Optional[SimParts] = None, on_step: Optional[Callable[[StepView], None]] = None,
             latency: Optional[Callable[[int], int]] = None,
             horizon: Optional[Callable[[int, int], float]] = None) -> SimulationResult:
    """Run Task 1 then Task 2 of scenario ``sc``; return logs and metrics.

    Per step k: leader state L_k; shape S_k from the robots' positions and L_k;
    each controller's command from (q_k, L_k, S_k); the velocity loop; then the
    plant, the leader (tracking Task-2 time S_k.task_time + dt) and the
    deployment references advance by dt.

    ``parts``: the objects to step (default :func:`sim_parts` of ``sc``; bench/perf.py passes
    them with their calls timed); ``on_step``: called once per step with its :class:`StepView`
    after the commands and before the plant advances (bench/perf.py times the nodes' message
    conversions on it). Neither changes the run.

    ``latency`` (None: the lockstep graph, exactly): steps of pose-to-torque latency at step k, as in a
    realtime graph on a loaded host (:func:`seen_step`): each controller and velocity loop of step k works
    on the plant state of step src_k instead of k, while the shape's switch test, the logs and the errors
    (23) reported are of the true state of step k. bench/latency.py measures the loop's margin with it.
    ``horizon`` (with ``latency``): steps h_k(k, k − src_k) the controllers predict that pose forward by
    (:func:`kinematic.predict_pose`, with the velocities of the same odometry) before their law: latency
    compensation as the realtime graph does it (bench/latency.py compares it with none).
    """
    dt = sc.dt
    parts = sim_parts(sc) if parts is None else parts
    past: list[np.ndarray] = []             # plant states of steps src_{k-1} .. k (latency only)
    src = -1
    leader, broadcaster, plant, loops, controllers = (parts.leader, parts.broadcaster, parts.plant, parts.loops,
                                                      parts.controllers)
    logs = [RobotLog() for _ in sc.robot_names]
    leader_rows: list[list[float]] = []
    diverged: list[str] = []
    for k in range(parts.max_steps):
        t = step_time(k, dt)
        ls = leader.state
        lp = leader_planar(ls)
        states = plant.state
        shape = broadcaster.step(t, [s[:2] for s in states], lp.p, lp.psi)
        if shape.phase == PHASE_DONE:
            break
        seen = states
        if latency is not None:
            past.append(states.copy())
            new_src = seen_step(k, src, latency(k))
            del past[:len(past) - 1 - (k - new_src)]
            src, seen = new_src, past[0]
        taus = np.zeros((sc.n_robots, 2))
        outputs = []
        for j, ctrl in enumerate(controllers):
            s = states[j]
            q = seen[j][:3]
            if horizon is not None and seen is not states:
                q = predict_pose(q, seen[j][3], seen[j][4], horizon(k, k - src) * dt, sc.ugv.d)
            out = ctrl.step(q, lp, shape)
            taus[j] = loops[j].torques(np.array([out.v_c, out.w_c]), seen[j][3:5], dt)
            if seen is not states:
                out = replace(out, e=tracking_error(s[:3], out.ref))
            outputs.append(out)
            ref = out.ref
            logs[j].rows.append([t, shape.phase, *s[:3], *s[3:5], *ref.p, ref.theta, ref.v, ref.w, *out.e,
                                 out.v_c, out.w_c, *taus[j], out.h, out.curve_distance, out.lyapunov,
                                 out.lyap_definite, out.lyap_residual, out.ipf_distance])
            ctrl.advance(dt)
        leader_rows.append([t, *ls.position, *ls.euler, *ls.reference_position, ls.reference_psi, ls.inputs[0]])
        if on_step is not None:
            on_step(StepView(k, t, ls, lp, states, shape, outputs, taus))
        plant.step(taus, dt)
        bad = ~np.isfinite(plant.state).all(axis=1)
        if bad.any():
            diverged = [f"{sc.robot_names[j]}: the simulation diverged at t = {t + dt:.2f} s (non-finite state)"
                        for j in np.flatnonzero(bad)]
            break
        leader.step(next_task_time(shape, dt))
        if progress is not None and k % 250 == 0:
            progress(t, shape.phase)
    t_arr = np.array([r[0] for r in logs[0].rows])
    return SimulationResult(sc, broadcaster.ipf, broadcaster.t_switch, broadcaster.switched_by,
                            list(broadcaster.deltas), t_arr,
                            {n: lg.array() for n, lg in zip(sc.robot_names, logs)},
                            np.array(leader_rows), broadcaster.final_distance, broadcaster.field_choice,
                            broadcaster.outcome, broadcaster.curve, diverged)
