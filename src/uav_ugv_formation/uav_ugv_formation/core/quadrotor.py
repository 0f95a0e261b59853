"""Quadrotor leader: model (6)-(9) and the cascaded PID of Fig. 10, (47)-(48).

Model (Sec. 2.2).  State: position chi = (x, y, z), its rate, Euler angles
eta = (phi, theta, psi) and their rates.  Inputs u = (u_z, u_phi, u_theta,
u_psi) (thrust N, torques N m).

* Translational dynamics (8), derived from (6) ``M chidd = -M g e_z + u_z R e_z``
  with the Z-Y-X rotation matrix (the printed (8) is garbled: "u_x, u_z M/M, u_y"):

      xdd = u_x u_z / M,  ydd = u_y u_z / M,  zdd = -g + C_theta C_phi u_z / M,
      u_x = C_psi S_theta C_phi + S_psi S_phi,
      u_y = S_psi S_theta C_phi - C_psi S_phi            (as printed after (9)).

* Rotational dynamics (9), as printed (the usual Euler-angle approximation of
  (6)-(7) for small angles: body rates ~ Euler rates):

      phidd   = thetad psid (Iy - Iz)/Ix - Jr thetad Omega_r / Ix + u_phi / Ix
      thetadd = phid psid (Iz - Ix)/Iy + Jr phid Omega_r / Iy + u_theta / Iy
      psidd   = phid thetad (Ix - Iy)/Iz + u_psi / Iz

  with Omega_r = -Omega_1 + Omega_2 - Omega_3 + Omega_4.  The rotor speeds are
  obtained by inverting the input map printed after (9),
  u_phi = b l (O3^2 - O4^2), u_theta = b l (O1^2 - O2^2),
  u_psi = sigma (O1^2 + O2^2 - O3^2 - O4^2), u_z = b sum O_i^2;
  negative O_i^2 (inputs outside the rotor envelope) are clipped to 0.  Only
  the gyroscopic term uses the rotor speeds; the inputs are applied as given.

* Integration: fixed-step RK4 with ``substeps`` sub-steps per control period
  ``dt`` and zero-order-hold inputs.

Parameters.  The paper takes them from its ref. [27, Table E], which we do not
have.  :class:`QuadrotorParams` defaults to a common small quadrotor
(Bouabdallah's OS4: m = 0.65 kg, l = 0.23 m, Ix = Iy = 7.5e-3, Iz = 1.3e-2
kg m^2, Jr = 6e-5 kg m^2, b = 3.13e-5 N s^2, sigma (drag, "d") = 7.5e-7 N m s^2).

Control (Sec. 6 end, Fig. 10).  Every ``dt`` (the paper's dt = 0.02 s):

1. altitude/yaw (fully actuated): PID (48) on e_z, e_psi (yaw error wrapped to
   (-pi, pi]) with reference feed-forward and gravity compensation
       u_z   = M (g + zdd_r + PID_z) / (C_phi C_theta),
       u_psi = Iz (psidd_r + PID_psi);
2. x, y (under-actuated): PID (48) on e_x, e_y with reference acceleration
   feed-forward gives the virtual inputs
       u_x = M (xdd_r + PID_x) / u_z,   u_y = M (ydd_r + PID_y) / u_z;
3. (47): phi_r = asin(u_x S_psi - u_y C_psi),
         theta_r = asin((u_x C_psi + u_y S_psi) / C_phi_r).
   With the u_x, u_y above, u_x S_psi - u_y C_psi = S_phi and
   u_x C_psi + u_y S_psi = S_theta C_phi exactly, so the printed signs of (47)
   are correct.  The asin arguments and the angles are clipped to
   ``max_tilt`` (default 0.6 rad; our addition);
4. roll/pitch: PID (48) u_phi = Ix PID_phi(phi_r - phi), same for theta.

PID form (48) ``u = Kp [e + (1/Ti) int e dt + Td de/dt]`` with gains given per
unit mass/inertia (the outputs above are accelerations), i.e. (48) with Kp
scaled by M or I.  de/dt is "derivative on measurement": the measured rate
enters with a minus sign and the reference rate is the analytic one from the
(C2) reference for x, y, z, psi and, for phi/theta, a backward difference of
phi_r/theta_r scaled by ``rate_feedforward`` (Fig. 10: phi_r, theta_r
"feed-forward" the roll/pitch blocks).  There is no set-point kick because
the reference is continuous.  Anti-windup: the integral term Kp/Ti int e is
clamped to +-``i_limit``.  Ti = inf disables the integral.  The thrust is
clipped to [0.1, ``max_thrust_ratio``] M g (our addition).

Remark 6.2 (optional, off by default): the UGV formation error
(xi_x, xi_y) shifts the x/y position errors, e_x = x_r - x - k xi_x (clamped
to +-``max_correction``).  The paper defines xi as sums of squares, which have
no sign; the caller should pass a signed measure (e.g. sum e_j |e_j|) for the
correction to point somewhere meaningful.

Departures from the paper, summarised: (8) re-derived from (6); PID gains
scaled by mass/inertia and with reference feed-forward; tilt and thrust
limits; parameters not from [27]; yaw kept unwrapped in the state (errors are
wrapped).  No rclpy here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from .errors import ScenarioError
from .kinematic import wrap_angle
from .leader_reference import LeaderReference, ReferenceSample
from .validate import check_keys, number


# ----------------------------------------------------------------- helpers
# -------------------------------------------------------------- parameters
@dataclass(frozen=True)
class QuadrotorParams:
    """Mechanical parameters of (6)-(9). Defaults: Bouabdallah's OS4 (see module doc)."""

    mass: float = 0.65      # M_q [kg]
    g: float = 9.81         # [m/s^2]
    Ix: float = 7.5e-3      # [kg m^2]
    Iy: float = 7.5e-3
    Iz: float = 1.3e-2
    Jr: float = 6e-5        # rotor inertia [kg m^2]
    l: float = 0.23         # arm length [m]
    b: float = 3.13e-5      # lift coefficient [N s^2]
    sigma: float = 7.5e-7   # drag coefficient [N m s^2]

    @classmethod
    def from_config(cls, cfg: Optional[Mapping], key: str = "leader.params") -> "QuadrotorParams":
        names = [f.name for f in fields(cls)]
        cfg = check_keys(cfg, key, names, none_ok=True)
        values = {}
        for k, v in cfg.items():
            x = number(v, f"{key}.{k}", allow_inf=True)
            if not math.isfinite(x) or x <= 0.0:
                raise ScenarioError(f"{key}.{k}", "must be a finite number > 0")
            values[k] = x
        return replace(cls(), **values)


@dataclass(frozen=True)
class PidGains:
    """Gains of (48): u = kp [e + (1/ti) int e + td de/dt]; |kp/ti int e| <= i_limit."""

    kp: float
    ti: float = math.inf
    td: float = 0.0
    i_limit: float = math.inf

    @classmethod
    def from_config(cls, base: "PidGains", cfg: Any, key: str) -> "PidGains":
        cfg = check_keys(cfg, key, ("kp", "ti", "td", "i_limit"), none_ok=True)
        values = {}
        for k, v in cfg.items():
            x = number(v, f"{key}.{k}", allow_inf=True)
            if x < 0.0 or (k in ("kp", "td") and not math.isfinite(x)):
                raise ScenarioError(f"{key}.{k}", "must be >= 0" + (" and finite" if k in ("kp", "td") else ""))
            if k == "ti" and x == 0.0:
                raise ScenarioError(f"{key}.{k}", "must be > 0 (use .inf to disable the integral)")
            values[k] = x
        return replace(base, **values)


_PID_AXES = ("x", "y", "z", "psi", "phi", "theta")


@dataclass(frozen=True)
class QuadrotorGains:
    """Tuned cascaded-PID gains (per unit mass/inertia) and limits.

    Roll/pitch: omega_n = 20 rad/s, zeta = 0.8 (kp = omega_n^2, td = 2 zeta/omega_n);
    x/y: omega_n = 2 rad/s, zeta = 0.9; z: 3 rad/s; psi: 4 rad/s.  On the
    blended Table 1 (:data:`~.leader_reference.TABLE1_CONFIG`) at dt = 0.02 s
    with 5 RK4 substeps: max horizontal error 0.28 m, yaw error 0.006 rad,
    altitude error 0.11 m, max tilt 0.63 rad (tested in test/test_leader.py).
    """

    x: PidGains = field(default_factory=lambda: PidGains(kp=4.0, ti=8.0, td=0.9, i_limit=1.0))
    y: PidGains = field(default_factory=lambda: PidGains(kp=4.0, ti=8.0, td=0.9, i_limit=1.0))
    z: PidGains = field(default_factory=lambda: PidGains(kp=9.0, ti=6.0, td=0.6, i_limit=2.0))
    psi: PidGains = field(default_factory=lambda: PidGains(kp=16.0, ti=8.0, td=0.45, i_limit=2.0))
    phi: PidGains = field(default_factory=lambda: PidGains(kp=400.0, td=0.08))
    theta: PidGains = field(default_factory=lambda: PidGains(kp=400.0, td=0.08))
    max_tilt: float = 0.6            # rad, clip of phi_r, theta_r
    rate_feedforward: float = 0.5    # weight of d(phi_r)/dt in the roll/pitch derivative term
    max_thrust_ratio: float = 3.0    # u_z <= ratio * M g

    @classmethod
    def from_config(cls, cfg: Optional[Mapping], key: str = "leader.gains") -> "QuadrotorGains":
        scalars = ("max_tilt", "rate_feedforward", "max_thrust_ratio")
        cfg = check_keys(cfg, key, _PID_AXES + scalars, none_ok=True)
        base = cls()
        values: dict[str, Any] = {}
        for k, v in cfg.items():
            if k in _PID_AXES:
                values[k] = PidGains.from_config(getattr(base, k), v, f"{key}.{k}")
            else:
                x = number(v, f"{key}.{k}", allow_inf=True)
                if not math.isfinite(x) or x < 0.0:
                    raise ScenarioError(f"{key}.{k}", "must be a finite number >= 0")
                if k == "max_tilt" and not 0.0 < x < 1.5:
                    raise ScenarioError(f"{key}.{k}", "must be in (0, 1.5) rad")
                if k == "max_thrust_ratio" and x <= 1.0:
                    raise ScenarioError(f"{key}.{k}", "must be > 1 (the leader must be able to hover)")
                values[k] = x
        return replace(base, **values)


class Pid:
    """Discrete PID (48), derivative supplied by the caller, clamped integral."""

    def __init__(self, gains: PidGains) -> None:
        self.gains = gains
        self.integral = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def update(self, error: float, error_rate: float, dt: float) -> float:
        """One step of the PID (48): K_p [e + (1/T_i) Σ e dt + T_d ė], the integral term clamped.

        ``error`` e_k (the controlled unit), ``error_rate`` ė_k (per s), ``dt`` [s]. Returns u_k.
        """
        g = self.gains
        out = g.kp * (error + g.td * error_rate)
        if math.isfinite(g.ti) and g.kp > 0.0:
            self.integral += error * dt
            bound = g.i_limit * g.ti / g.kp
            self.integral = min(max(self.integral, -bound), bound)
            out += g.kp / g.ti * self.integral
        return out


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


# ----------------------------------------------------------------- dynamics
def rotor_speed_mix(inputs: np.ndarray, p: QuadrotorParams) -> float:
    """Omega_r = -O1 + O2 - O3 + O4 of (9) [rad/s] from the inverted input map (O_i^2 clipped at 0).

    ``inputs`` (u_z [N], u_φ, u_θ, u_ψ [N m]) (4,); ``p`` the model (b, l, sigma).
    """
    u_z, u_phi, u_theta, u_psi = (float(v) for v in inputs)
    total = u_z / p.b                    # sum O_i^2
    front = 0.5 * (total + u_psi / p.sigma)   # O1^2 + O2^2
    side = 0.5 * (total - u_psi / p.sigma)    # O3^2 + O4^2
    d12 = u_theta / (p.b * p.l)          # O1^2 - O2^2
    d34 = u_phi / (p.b * p.l)            # O3^2 - O4^2
    sq = np.array([front + d12, front - d12, side + d34, side - d34]) * 0.5
    om = np.sqrt(np.clip(sq, 0.0, None))
    return float(-om[0] + om[1] - om[2] + om[3])


def thrust_direction(euler: np.ndarray) -> tuple[float, float, float]:
    """(u_x, u_y, C_theta C_phi) = R e_z of (6)/(8) for Z-Y-X Euler angles ``euler`` (φ, θ, ψ) (3,) [rad]; unit vector."""
    phi, theta, psi = euler
    sphi, cphi = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    sps, cps = math.sin(psi), math.cos(psi)
    return (cps * sth * cphi + sps * sphi, sps * sth * cphi - cps * sphi, cth * cphi)


def state_derivative(s: np.ndarray, inputs: np.ndarray, omega_r: float,
                     p: QuadrotorParams) -> np.ndarray:
    """d/dt of s = [x y z, xd yd zd, phi theta psi, phid thetad psid] by (6), i.e. (8)-(9).

    ``s`` (12,) [m, m/s, rad, rad/s]; ``inputs`` (u_z [N], u_φ, u_θ, u_ψ [N m]) (4,); ``omega_r`` Ω_r [rad/s]
    of the gyroscopic term of (6)/(9); ``p`` the model. Returns (12,). Scalar maths on Python floats (the
    same IEEE doubles as numpy's, ~10x less overhead for a 12-vector).
    """
    x = s.tolist()
    u_z, u_phi, u_theta, u_psi = inputs.tolist() if isinstance(inputs, np.ndarray) else inputs
    ux, uy, uzz = thrust_direction((x[6], x[7], x[8]))
    phid, thetad, psid = x[9], x[10], x[11]
    return np.array([
        x[3], x[4], x[5],
        ux * u_z / p.mass,
        uy * u_z / p.mass,
        -p.g + uzz * u_z / p.mass,
        phid, thetad, psid,
        thetad * psid * (p.Iy - p.Iz) / p.Ix - p.Jr * thetad * omega_r / p.Ix + u_phi / p.Ix,
        phid * psid * (p.Iz - p.Ix) / p.Iy + p.Jr * phid * omega_r / p.Iy + u_theta / p.Iy,
        phid * thetad * (p.Ix - p.Iy) / p.Iz + u_psi / p.Iz])


def rk4_step(s: np.ndarray, inputs: np.ndarray, p: QuadrotorParams, h: float,
             om: float | None = None) -> np.ndarray:
    """One RK4 step of (8)-(9) of length ``h`` [s] with constant (ZOH) inputs; returns the new ``s`` (12,).

    ``s`` (12,) the state of :func:`state_derivative`; ``inputs`` (4,) [N, N m]; ``p`` the model;
    ``om``: their rotor-speed mix Ω_r [rad/s], if known (else computed).
    """
    om = rotor_speed_mix(inputs, p) if om is None else om
    k1 = state_derivative(s, inputs, om, p)
    k2 = state_derivative(s + 0.5 * h * k1, inputs, om, p)
    k3 = state_derivative(s + 0.5 * h * k2, inputs, om, p)
    k4 = state_derivative(s + h * k3, inputs, om, p)
    return s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


# ------------------------------------------------------------------ leaders
FormationFeedback = Optional[Sequence[float]]


class QuadrotorLeader:
    """Quadrotor (6)-(9) tracking a :class:`LeaderReference` with the PID of Fig. 10."""

    def __init__(self, reference: LeaderReference, params: QuadrotorParams = QuadrotorParams(),
                 gains: QuadrotorGains = QuadrotorGains(), dt: float = 0.02, substeps: int = 5,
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
        self._pid = {axis: Pid(getattr(gains, axis)) for axis in _PID_AXES}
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
        if feedback is None or self.feedback_gain == 0.0:
            return np.zeros(2)
        xi = np.asarray(feedback, dtype=float).reshape(2)
        return np.clip(-self.feedback_gain * xi, -self.max_correction, self.max_correction)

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
_LEADER_KEYS = ("model", "reference", "params", "gains", "remark_6_2", "substeps")


def leader_from_config(cfg: Mapping, dt: float, key: str = "leader") -> Leader:
    """Build the leader of a ``leader:`` section (model: quadrotor | virtual)."""
    cfg = check_keys(cfg, key, _LEADER_KEYS, none_ok=True)
    if "reference" not in cfg:
        raise ScenarioError(f"{key}.reference", "missing required key")
    model = cfg.get("model", "quadrotor")
    if model not in ("quadrotor", "virtual"):
        raise ScenarioError(f"{key}.model", f"must be 'quadrotor' or 'virtual', got {model!r}")
    reference = LeaderReference.from_config(cfg["reference"], f"{key}.reference")
    if model == "virtual":
        for k in ("params", "gains", "remark_6_2", "substeps"):
            if k in cfg:
                raise ScenarioError(f"{key}.{k}", "only meaningful with model: quadrotor")
        return VirtualLeader(reference, dt)
    params = QuadrotorParams.from_config(cfg.get("params"), f"{key}.params")
    gains = QuadrotorGains.from_config(cfg.get("gains"), f"{key}.gains")
    substeps = cfg.get("substeps", 5)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise ScenarioError(f"{key}.substeps", "must be an integer >= 1")
    fb_key = f"{key}.remark_6_2"
    fb = check_keys(cfg.get("remark_6_2"), fb_key, ("enabled", "gain", "max_correction"), none_ok=True)
    enabled = fb.get("enabled", False)
    if not isinstance(enabled, bool):
        raise ScenarioError(f"{fb_key}.enabled", "must be true or false")
    gain = number(fb.get("gain", 0.05), f"{fb_key}.gain", allow_inf=True)
    max_corr = number(fb.get("max_correction", 0.5), f"{fb_key}.max_correction", allow_inf=True)
    for k, v in (("gain", gain), ("max_correction", max_corr)):
        if not math.isfinite(v) or v < 0.0:
            raise ScenarioError(f"{fb_key}.{k}", "must be a finite number >= 0")
    return QuadrotorLeader(reference, params, gains, dt, substeps,
                           feedback_gain=gain if enabled else 0.0, max_correction=max_corr)
