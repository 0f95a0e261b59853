"""The per-step logic of the shape broadcaster and of one formation controller.

Both the batch simulator (:mod:`sim`) and the ROS nodes call these classes, so the
graph computes exactly what the oracle computes.

``ShapeBroadcasterCore`` (Task switch, eqs. (3), (25), Fig. 8): during Task 1
the curve is the t = 0 shape about the hovering leader, and the deployment
field H is chosen and certified once for it (:mod:`field`; the shape sample
carries its :class:`field.FieldDescriptor`, so every controller evaluates the
same field). At the first step where every robot's TRUE distance to the curve
(nearest point on dense samples refined by Newton on δ, :mod:`projection`) is
below ``deployment.tolerance_m`` (or at ``deployment.time_limit_s``) it
switches to Task 2 and assigns each robot the δ_j of the curve point nearest
to it, in the leader frame. The IPF estimate |H|/|∇H| is not used for the
switch: a robot resting on a spurious branch of the zero set has |H| = 0 there.
At the switch it records the outcome (:class:`DeploymentOutcome`): true and
IPF distances, ``complete`` (every robot within the tolerance) and the robots
off the curve. In Task 2 it
publishes the EFD vectors and their first two time derivatives at Task-2 time
t − t_switch; after ``tvf.duration_s`` the phase is DONE. The switch is decided
from the robots' positions at the same step (in the graph: their odometry),
not from their tracking states, which are computed from the shape of that
very step and would delay the switch by one period.

Leader loss (``leader_fresh=False``: the nodes' leader state is older than
``leader_hold_s``): the mission clock holds. In Task 2 the Task-2 time stops
advancing (so does Task 1's clock against ``deployment.time_limit_s``): the
controllers hold their robots at zero meanwhile, and when the leader is back
the formation resumes from where it stopped instead of from where it would
have been (``held_s`` is the total; Task 2 then ends ``held_s`` later in run
time). Without the hold the formation's reference runs on while the robots
stand still, and they come back tens of metres behind it (a 3 s pause:
errors of 10-18 m).

``FormationControllerCore`` (one robot): Task 1, the IPF particle and filter
(16)-(22) and the law (24); Task 2, the reference (25)-(27) and the same law
(31)-(33) (see :mod:`kinematic`). Every command is saturated to
``robots.limits`` (:mod:`limits`; the unsaturated one is reported too). Its
tracking state reports H, the true distance to the Task-1 curve
(``curve_distance``) and the IPF estimate |H|/|∇H| (``ipf_distance``).

Leader loss and return (the nodes pass ``leader=None`` when the leader state
is stale): the command is zero and the deployment reference generator does not
advance (the robot is held; in Task 2 the broadcaster holds the formation's
time too, see ``ShapeBroadcasterCore.step``). When leader states come back the
law is re-engaged through the ramp of :func:`limits.ramp` over
T_re = :func:`limits.reentry_time` (counted in steps of dt): the command goes
continuously from the held zero to the law's, never faster than the wheels can
follow, and the errors are those of the true formation reference throughout
(no re-anchoring: what the tracking state reports is what Table 2 measures).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Optional, Sequence

import numpy as np

from .deployment import DeploymentReference
from .efd import EFD, efd_offset
from .enums import Phase, XiW
from .field import FieldDescriptor, field_from_descriptor
from .ipf import fit_ipf
from .kinematic import (Reference, control_law, lyapunov, lyapunov_rate_terms, tracking_error, xi_w_paper)
from .limits import ramp, reentry_time, saturate_command
from .projection import CurveProjector
from .scenario import Scenario, build_deployment_field, deployment_curve
from .tvf import LeaderPlanar, assign_delta, to_reference, tvf_reference

# The phases of FormationShape.phase (wire values 1, 2, 3): names kept for the nodes' imports.
PHASE_DEPLOYMENT, PHASE_TVF, PHASE_DONE = Phase.DEPLOYMENT, Phase.TVF, Phase.DONE

Vectors = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class ShapeSample:
    """What /formation/shape carries for one step."""

    phase: int
    task_time: float
    center: np.ndarray                 # (a0, c0) [m]
    psi: float                         # rotation of the offsets [rad]
    vectors: tuple[Vectors, Vectors, Vectors]   # (A, B, C, D) and their 1st, 2nd time derivatives
    deltas: tuple[float, ...] = ()     # δ_j in robot order (Task 2)
    field: Optional[FieldDescriptor] = None   # the deployment field of the Task-1 curve

    def curve(self) -> EFD:
        """The curve of this sample in the world frame."""
        A, B, C, D = self.vectors[0]
        return EFD(0.0, 0.0, A, B, C, D).rotated(self.psi).translated(float(self.center[0]), float(self.center[1]))

    def offsets(self, delta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """EFDs(δ, t) of (27) and its first two time derivatives."""
        return tuple(efd_offset(*v, delta) for v in self.vectors)  # type: ignore[return-value]


@dataclass
class DeploymentOutcome:
    """How Task 1 ended: at the switch, every robot's true and IPF distance [m] and the verdict."""

    switch_time_s: float = math.nan
    switched_by: str = ""                         # "tolerance" or "time_limit"
    final_distance_m: dict[str, float] = field(default_factory=dict)        # true distance to the curve
    final_ipf_distance_m: dict[str, float] = field(default_factory=dict)    # |H| / |grad H|
    complete: bool = False                        # every robot within deployment.tolerance_m
    off_curve: dict[str, float] = field(default_factory=dict)               # robots beyond it: true distance
    partial_allowed: bool = False                 # deployment.allow_partial

    def summary(self) -> dict:
        return {"switch_time_s": self.switch_time_s, "switched_by": self.switched_by,
                "final_distance_m": dict(self.final_distance_m),
                "final_ipf_distance_m": dict(self.final_ipf_distance_m),
                "complete": self.complete, "off_curve": dict(self.off_curve),
                "partial_allowed": self.partial_allowed}


class ShapeBroadcasterCore:
    """Owns the shape, its deployment field (and certificate) and the task switch."""

    def __init__(self, sc: Scenario, leader_xy: np.ndarray, leader_psi: float) -> None:
        self.sc = sc
        self.hover_center = np.array(leader_xy, dtype=float)
        self.hover_psi = float(leader_psi)
        self.curve = deployment_curve(sc.shape, self.hover_center, self.hover_psi)
        self.field_choice = build_deployment_field(sc, self.curve)
        self.ipf = self.field_choice.field
        self.descriptor = self.field_choice.descriptor
        self.projector = CurveProjector(self.curve)
        self.phase = PHASE_DEPLOYMENT
        self.outcome = DeploymentOutcome(partial_allowed=sc.allow_partial)
        self.deltas: tuple[float, ...] = ()
        self.held_s = 0.0                   # mission time held while the leader was lost
        self._held_at_switch = 0.0
        self._t_prev: Optional[float] = None
        zero = np.zeros(sc.shape.n_h)
        self._static0 = (sc.shape.dynamic.vectors(0.0), (zero,) * 4, (zero,) * 4)

    @property
    def t_switch(self) -> float:
        return self.outcome.switch_time_s

    @property
    def switched_by(self) -> str:
        return self.outcome.switched_by

    @property
    def final_distance(self) -> dict[str, float]:
        return self.outcome.final_distance_m

    def distances(self, positions: Sequence[np.ndarray]) -> np.ndarray:
        """True distances [m] of the robots to the Task-1 curve (one vectorised projection)."""
        return self.projector.distance(np.array(positions, dtype=float).reshape(-1, 2))

    def _end_deployment(self, t: float, positions: Sequence[np.ndarray], dist: np.ndarray, reached: bool,
                        leader_xy: np.ndarray, leader_psi: float) -> None:
        sc, o = self.sc, self.outcome
        self.phase = PHASE_TVF
        o.switch_time_s, o.switched_by = t, ("tolerance" if reached else "time_limit")
        shape0 = sc.shape.dynamic.at(0.0)
        self.deltas = tuple(assign_delta(leader_xy, leader_psi, shape0, p) for p in positions)
        o.final_distance_m = {n: float(d) for n, d in zip(sc.robot_names, dist)}
        o.final_ipf_distance_m = {n: float(self.ipf.distance(np.asarray(p, dtype=float)))
                                  for n, p in zip(sc.robot_names, positions)}
        o.off_curve = {n: float(d) for n, d in zip(sc.robot_names, dist) if not d < sc.tolerance_m}
        o.complete = not o.off_curve

    def step(self, t: float, positions: Sequence[np.ndarray], leader_xy: np.ndarray, leader_psi: float,
             leader_fresh: bool = True) -> ShapeSample:
        """The shape of step time t [s], given every robot's position (2,) [m] and the leader at t.

        ``leader_fresh=False``: the leader is lost; the mission clock holds (module doc).
        """
        sc = self.sc
        if not leader_fresh and self._t_prev is not None and self.phase != PHASE_DONE:
            self.held_s += t - self._t_prev
        self._t_prev = t
        if self.phase == PHASE_DEPLOYMENT:
            dist = self.distances(positions)
            reached = bool(np.all(dist < sc.tolerance_m))
            if reached or t - self.held_s >= sc.time_limit_s - 1e-9:   # Task 1's clock holds too
                self._held_at_switch = self.held_s
                self._end_deployment(t, positions, dist, reached, leader_xy, leader_psi)
        if self.phase == PHASE_DEPLOYMENT:
            return ShapeSample(PHASE_DEPLOYMENT, 0.0, self.hover_center, self.hover_psi, self._static0,
                               field=self.descriptor)
        t_task = t - self.t_switch - (self.held_s - self._held_at_switch)
        if t_task > sc.tvf_duration_s + 1e-9:
            self.phase = PHASE_DONE
        dyn = sc.shape.dynamic
        vectors = (dyn.vectors(t_task), dyn.vectors(t_task, 1), dyn.vectors(t_task, 2))
        return ShapeSample(self.phase, t_task, np.array(leader_xy, dtype=float), float(leader_psi), vectors,
                           self.deltas, self.descriptor)


@dataclass
class ControlOutput:
    """One controller step: command and everything the tracking state reports."""

    v_c: float
    w_c: float
    ref: Reference
    e: np.ndarray
    h: float
    curve_distance: float              # true distance to the Task-1 curve [m]
    lyapunov: float
    lyap_definite: float
    lyap_residual: float
    delta: float
    leader_stale: bool
    ipf_distance: float = math.nan     # |H| / |grad H| at the robot [m]
    v_c_unsat: float = 0.0         # the law's command before saturation and the re-entry ramp
    w_c_unsat: float = 0.0
    saturated: bool = False        # the limits bound
    reentry_scale: float = 1.0     # ramp factor while re-engaging after a leader loss (1: normal)


@dataclass
class FormationControllerCore:
    """The formation controller of robot ``index`` of scenario ``sc``."""

    sc: Scenario
    index: int
    dep_ref: Optional[DeploymentReference] = None
    theta_r: Optional[float] = None
    _key: Optional[tuple] = field(default=None, repr=False)
    _ipf: Optional[object] = field(default=None, repr=False)
    _projector: Optional[CurveProjector] = field(default=None, repr=False)
    _held: bool = field(default=False, repr=False)            # the last step held zero (leader lost)
    _reentry_k: Optional[int] = field(default=None, repr=False)   # steps since the leader came back

    def ipf_for(self, shape: ShapeSample):
        """Deployment field of a deployment sample's curve (from its descriptor), built once per distinct curve.

        A sample without a descriptor (an older broadcaster) gets the exact IPF of its curve.
        """
        key = (float(shape.center[0]), float(shape.center[1]), shape.psi,
               *(tuple(v) for v in shape.vectors[0]), shape.field)
        if key != self._key:
            curve = shape.curve()
            self._ipf = (field_from_descriptor(shape.field, curve) if shape.field is not None
                         else fit_ipf(curve, degree=self.sc.shape.ipf_degree, samples=self.sc.shape.ipf_samples))
            self._projector = CurveProjector(curve)
            self._key = key
        assert self._ipf is not None
        return self._ipf

    def step(self, q: np.ndarray, leader: Optional[LeaderPlanar], shape: ShapeSample) -> ControlOutput:
        """Command for the current step; call :meth:`advance` after it, once per period."""
        sc = self.sc
        ipf = self.ipf_for(shape) if shape.phase == PHASE_DEPLOYMENT or self._ipf is None else self._ipf
        if self.theta_r is None:
            self.theta_r = float(q[2])
        delta = 0.0                      # no curve parameter yet (Task 1): 0, so no message carries a NaN
        xi = 0.0
        if shape.phase == PHASE_DEPLOYMENT:
            if self.dep_ref is None:
                self.dep_ref = DeploymentReference.start(ipf, shape.curve(), sc.deployment, q)
            ref = self.dep_ref.reference()
            gains = sc.deployment_gains
            e = tracking_error(q, ref)
        else:
            if self.dep_ref is not None:
                self.theta_r = self.dep_ref.theta_r
                self.dep_ref = None
            delta = shape.deltas[self.index]
            gains = sc.tvf_gains
            if leader is None:
                ref = Reference(np.array(q[:2], dtype=float), np.zeros(2), float(q[2]), 0.0)
                e = np.zeros(3)
            else:
                tref = tvf_reference(leader, *shape.offsets(delta))
                ref = to_reference(tref, self.theta_r)
                self.theta_r = ref.theta
                e = tracking_error(q, ref)
                if gains.xi_w == XiW.PAPER:
                    xi = xi_w_paper(e, ref.v, leader.psi_dot, tref.offset_norm, tref.offset_rate_norm, gains, sc.ugv.d)
        saturated, scale = False, 1.0
        if leader is None or shape.phase == PHASE_DONE:
            v_u = w_u = v_c = w_c = 0.0
            self._held, self._reentry_k = leader is None, None
            scale = 0.0 if leader is None else 1.0
        else:
            v_u, w_u = control_law(e, ref, gains, xi)
            v_c, w_c, saturated = saturate_command(v_u, w_u, sc.limits)
            if self._held:                       # the leader is back: ramp the law in from the held zero
                self._held, self._reentry_k = False, 0
            if self._reentry_k is not None:
                scale = ramp(self._reentry_k * sc.dt / reentry_time(sc.ugv, sc.limits))
                self._reentry_k = None if scale >= 1.0 else self._reentry_k + 1
                v_c, w_c = scale * v_c, scale * w_c
        definite, residual = lyapunov_rate_terms(e, ref, w_c, gains, sc.ugv.d, xi)
        h, grad = ipf.value_and_gradient(q[:2])
        assert self._projector is not None
        true = self._projector.distance(np.asarray(q[:2], dtype=float))
        return ControlOutput(v_c, w_c, ref, e, h, true, lyapunov(e, gains), definite, residual, delta,
                             leader is None, ipf.distance_from(h, grad), v_u, w_u, saturated, scale)

    def held_output(self, last: Optional[ControlOutput], leader_stale: bool) -> ControlOutput:
        """Zero command for a step without usable inputs (odometry or shape): the robot is held like a
        leader loss (no advance, re-entry ramp afterwards); errors and reference are the last ones."""
        self._held, self._reentry_k = True, None
        if last is None:
            zero = np.zeros(2)
            return ControlOutput(0.0, 0.0, Reference(zero, zero, 0.0, 0.0), np.zeros(3), 0.0, 0.0, 0.0, 0.0, 0.0,
                                 0.0, leader_stale, ipf_distance=0.0, reentry_scale=0.0)
        return replace(last, v_c=0.0, w_c=0.0, v_c_unsat=0.0, w_c_unsat=0.0, saturated=False, reentry_scale=0.0,
                       leader_stale=leader_stale)

    def advance(self, dt: float) -> None:
        """Advance the deployment reference generator by one period (not while the robot is held)."""
        if self.dep_ref is not None and not self._held:
            self.dep_ref.step(dt)
