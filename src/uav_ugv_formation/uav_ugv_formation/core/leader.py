"""The leaders the UGVs follow: the quadrotor of (6)-(9) under the PID of Fig. 10, and the virtual leader.

:class:`QuadrotorLeader` integrates :mod:`quadrotor_model` under the cascade of
:mod:`quadrotor_pid` (47)-(48); :class:`VirtualLeader` is its reference exactly
(Sec. 7.2). :func:`build_leader` makes the one a scenario's typed ``leader``
section (:class:`leader_spec.LeaderSpec`) names.

Remark 6.2 (optional, off by default): the UGV formation error
(xi_x, xi_y) shifts the x/y position errors, e_x = x_r - x - k xi_x (clamped
to +-``max_correction``).  The paper defines xi as sums of squares, which have
no sign; the caller should pass a signed measure (e.g. sum e_j |e_j|) for the
correction to point somewhere meaningful.
:func:`remark_6_2_feedback` is that signed measure from the robots' Task-2
errors, as the leader node receives them (``TrackingState``): each robot's
(e_x, e_y) of (28), in its own frame, rotated to the world by its θ_j, then
xi = Σ_j (e_j,x |e_j,x|, e_j,y |e_j,y|) [m²].

Departures from the paper, summarised: (8) re-derived from (6); PID gains
scaled by mass/inertia and with reference feed-forward; tilt and thrust
limits; parameters not from [27]; yaw kept unwrapped in the state (errors are
wrapped).  No rclpy here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

from .kinematic import wrap_angle
from .leader_reference import LeaderReference, ReferenceSample
from .quadrotor_model import QuadrotorParams, rk4_step, rotor_speed_mix, state_derivative
from .quadrotor_pid import PID_AXES, Pid, QuadrotorGains

if TYPE_CHECKING:
    from .leader_spec import LeaderSpec


# -------------------------------------------------------------------- state
@dataclass(frozen=True)
class LeaderState:
    """What the UGVs receive from the leader (Sec. 6: state, dynamics, inputs)."""

    t: float                        # Task-2 time this state corresponds to
    position: np.ndarray            # (3,) x, y, z [m]
    velocity: np.ndarray            # (3,)
    acceleration: np.ndarray        # (3,) from the dynamics at this state/inputs
    euler: np.ndarray               # (3,) phi, theta, psi [rad] (psi unwrapped)
    euler_rate: np.ndarray          # (3,)
    euler_acc: np.ndarray           # (3,)
    inputs: np.ndarray              # (4,) u_z, u_phi, u_theta, u_psi
    reference_position: np.ndarray  # (3,) reference at t
    reference_psi: float

    @property
    def x(self) -> float:
        return float(self.position[0])

    @property
    def y(self) -> float:
        return float(self.position[1])

    @property
    def psi(self) -> float:
        return float(self.euler[2])

    @property
    def psi_dot(self) -> float:
        return float(self.euler_rate[2])

    @property
    def psi_ddot(self) -> float:
        return float(self.euler_acc[2])

    @property
    def xy_velocity(self) -> np.ndarray:
        return self.velocity[:2].copy()

    @property
    def xy_acceleration(self) -> np.ndarray:
        return self.acceleration[:2].copy()

    @property
    def speed(self) -> float:
        """Horizontal speed |(xd, yd)| (the v_q of (29)-(33))."""
        return float(np.hypot(self.velocity[0], self.velocity[1]))


# ---------------------------------------------------------------- Remark 6.2
def world_error(e_x: float, e_y: float, theta: float) -> tuple[float, float]:
    """A robot's tracking error (e_x, e_y) of (28) [m], in its frame at heading ``theta`` [rad], in the world frame."""
    c, s = math.cos(theta), math.sin(theta)
    return c * e_x - s * e_y, s * e_x + c * e_y


def remark_6_2_feedback(errors: Iterable[tuple[float, float]]) -> Optional[tuple[float, float]]:
    """xi = Σ_j (e_x |e_x|, e_y |e_y|) [m²] of the robots' world-frame errors [m] (module doc); None for none."""
    errs = list(errors)
    if not errs:
        return None
    xi = np.sum([[ex * abs(ex), ey * abs(ey)] for ex, ey in errs], axis=0)
    return float(xi[0]), float(xi[1])


def position_correction(feedback: Optional[Sequence[float]], gain: float, max_correction: float) -> np.ndarray:
    """Remark 6.2's shift of the x/y position errors: clip(−k xi, ±max_correction) [m], shape (2,).

    ``feedback`` xi (2,) [m²] or None (no shift); ``gain`` k [1/m]; ``max_correction`` [m].
    """
    if feedback is None or gain == 0.0:
        return np.zeros(2)
    xi = np.asarray(feedback, dtype=float).reshape(2)
    return np.clip(-gain * xi, -max_correction, max_correction)


# ------------------------------------------------------------------ leaders
FormationFeedback = Optional[Sequence[float]]


DEFAULT_PARAMS, DEFAULT_GAINS = QuadrotorParams(), QuadrotorGains()     # frozen: safe as shared defaults


class QuadrotorLeader:
    """Quadrotor (6)-(9) tracking a :class:`LeaderReference` with the PID of Fig. 10."""

    def __init__(self, reference: LeaderReference, params: QuadrotorParams = DEFAULT_PARAMS,
                 gains: QuadrotorGains = DEFAULT_GAINS, dt: float = 0.02, substeps: int = 5,
                 feedback_gain: float = 0.0, max_correction: float = 0.5) -> None:
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError("dt must be > 0")
        if substeps < 1:
            raise ValueError("substeps must be >= 1")
        self.reference = reference
        self.params = params
        self.gains = gains
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.feedback_gain = float(feedback_gain)
        self.max_correction = float(max_correction)
        self._pid = {axis: Pid(getattr(gains, axis)) for axis in PID_AXES}
        ref0 = reference.sample(0.0)
        self._s = np.zeros(12)
        self._s[0:3] = ref0.position
        self._s[8] = ref0.psi
        self._inputs = np.array([params.mass * params.g, 0.0, 0.0, 0.0])
        self._att_ref_prev = np.zeros(2)
        self._ref = ref0

    # -------------------------------------------------------------- output
    @property
    def state(self) -> LeaderState:
        s = self._s
        d = state_derivative(s, self._inputs, rotor_speed_mix(self._inputs, self.params), self.params)
        return LeaderState(
            t=self._ref.t, position=s[0:3].copy(), velocity=s[3:6].copy(),
            acceleration=d[3:6].copy(), euler=s[6:9].copy(), euler_rate=s[9:12].copy(),
            euler_acc=d[9:12].copy(), inputs=self._inputs.copy(),
            reference_position=self._ref.position.copy(), reference_psi=self._ref.psi)

    # ------------------------------------------------------------- control
    def _position_correction(self, feedback: FormationFeedback) -> np.ndarray:
        return position_correction(feedback, self.feedback_gain, self.max_correction)

    def _altitude_yaw(self, ref: ReferenceSample) -> tuple[float, float]:
        p, g, s, dt = self.params, self.gains, self._s, self.dt
        acc_z = ref.acceleration[2] + self._pid["z"].update(
            ref.position[2] - s[2], ref.velocity[2] - s[5], dt)
        tilt = max(math.cos(s[6]) * math.cos(s[7]), 0.2)
        u_z = p.mass * (p.g + acc_z) / tilt
        u_z = min(max(u_z, 0.1 * p.mass * p.g), g.max_thrust_ratio * p.mass * p.g)
        acc_psi = ref.psi_ddot + self._pid["psi"].update(
            wrap_angle(ref.psi - s[8]), ref.psi_dot - s[11], dt)
        return u_z, p.Iz * acc_psi

    def _attitude_reference(self, ref: ReferenceSample, u_z: float,
                            correction: np.ndarray) -> tuple[float, float]:
        """Virtual inputs u_x, u_y and (47) -> (phi_r, theta_r) [rad], clipped to max_tilt.

        ``ref``: the position reference sample [m, m/s, m/s²]; ``u_z``: thrust [N]; ``correction``: (2,) [m]
        added to the position error (Remark 6.2's feedback).
        """
        p, s, dt = self.params, self._s, self.dt
        acc_x = ref.acceleration[0] + self._pid["x"].update(
            ref.position[0] - s[0] + correction[0], ref.velocity[0] - s[3], dt)
        acc_y = ref.acceleration[1] + self._pid["y"].update(
            ref.position[1] - s[1] + correction[1], ref.velocity[1] - s[4], dt)
        u_x, u_y = p.mass * acc_x / u_z, p.mass * acc_y / u_z
        lim = math.sin(self.gains.max_tilt)
        sps, cps = math.sin(s[8]), math.cos(s[8])
        phi_r = math.asin(min(max(u_x * sps - u_y * cps, -lim), lim))
        theta_r = math.asin(min(max((u_x * cps + u_y * sps) / math.cos(phi_r), -lim), lim))
        return phi_r, theta_r

    def _roll_pitch(self, phi_r: float, theta_r: float) -> tuple[float, float]:
        p, g, s, dt = self.params, self.gains, self._s, self.dt
        rate_ff = g.rate_feedforward * (np.array([phi_r, theta_r]) - self._att_ref_prev) / dt
        self._att_ref_prev = np.array([phi_r, theta_r])
        u_phi = p.Ix * self._pid["phi"].update(phi_r - s[6], rate_ff[0] - s[9], dt)
        u_theta = p.Iy * self._pid["theta"].update(theta_r - s[7], rate_ff[1] - s[10], dt)
        return u_phi, u_theta

    def control(self, ref: ReferenceSample, feedback: FormationFeedback = None) -> np.ndarray:
        """Inputs (u_z, u_phi, u_theta, u_psi) for the current state (updates PID memory)."""
        u_z, u_psi = self._altitude_yaw(ref)
        phi_r, theta_r = self._attitude_reference(ref, u_z, self._position_correction(feedback))
        u_phi, u_theta = self._roll_pitch(phi_r, theta_r)
        return np.array([u_z, u_phi, u_theta, u_psi])

    def step(self, t_task: float, formation_feedback: FormationFeedback = None) -> LeaderState:
        """Advance one dt tracking ``reference.sample(t_task)``.

        ``t_task`` is the Task-2 time at the end of the step (0 during Task 1:
        hover); the control is computed from the current state and held for dt.
        """
        ref = self.reference.sample(max(float(t_task), 0.0))
        self._inputs = self.control(ref, formation_feedback)
        h = self.dt / self.substeps
        om = rotor_speed_mix(self._inputs, self.params)     # inputs are held over the sub-steps
        for _ in range(self.substeps):
            self._s = rk4_step(self._s, self._inputs, self.params, h, om)
        self._ref = ref
        return self.state

    def resume_at(self, x: float, y: float, psi: float) -> None:
        """A restarted leader takes over the formation's centre: position (x, y) [m] and yaw psi [rad] of
        the last shape, at rest and level at its hover altitude, PID memories cleared (no other state
        survives a process restart)."""
        z = self._s[2]
        self._s = np.zeros(12)
        self._s[0:3] = (x, y, z)
        self._s[8] = psi
        self._inputs = np.array([self.params.mass * self.params.g, 0.0, 0.0, 0.0])
        self._att_ref_prev = np.zeros(2)
        for pid in self._pid.values():
            pid.reset()


class VirtualLeader:
    """Leader that is exactly its reference (Sec. 7.2, Robotino experiments); inputs zero."""

    def __init__(self, reference: LeaderReference, dt: float = 0.02) -> None:
        self.reference = reference
        self.dt = float(dt)
        self._ref = reference.sample(0.0)

    @property
    def state(self) -> LeaderState:
        r = self._ref
        return LeaderState(
            t=r.t, position=r.position.copy(), velocity=r.velocity.copy(),
            acceleration=r.acceleration.copy(), euler=np.array([0.0, 0.0, r.psi]),
            euler_rate=np.array([0.0, 0.0, r.psi_dot]), euler_acc=np.array([0.0, 0.0, r.psi_ddot]),
            inputs=np.zeros(4), reference_position=r.position.copy(), reference_psi=r.psi)

    def resume_at(self, x: float, y: float, psi: float) -> None:
        """Nothing to restore: the virtual leader's state is its reference at the next step."""

    def step(self, t_task: float, formation_feedback: FormationFeedback = None) -> LeaderState:
        """State = reference at ``t_task`` (the feedback is ignored)."""
        self._ref = self.reference.sample(max(float(t_task), 0.0))
        return self.state


Leader = Union[QuadrotorLeader, VirtualLeader]


def build_leader(spec: "LeaderSpec", dt: float) -> Leader:
    """The leader of a typed ``leader`` section (model: quadrotor | virtual), hovering at the reference's t = 0."""
    from .enums import LeaderModel
    if spec.model is LeaderModel.VIRTUAL:
        return VirtualLeader(spec.reference, dt)
    fb = spec.remark_6_2
    return QuadrotorLeader(spec.reference, spec.params, spec.gains, dt, spec.substeps,
                           feedback_gain=fb.gain if fb.enabled else 0.0, max_correction=fb.max_correction)


def leader_from_config(cfg: Mapping, dt: float, key: str = "leader") -> Leader:
    """The leader of a raw ``leader:`` mapping (tests, tools): :class:`leader_spec.LeaderSpec` validates it,
    :func:`build_leader` builds it."""
    from .schema import load
    from .leader_spec import LeaderSpec
    return build_leader(load(LeaderSpec, cfg, key), dt)
