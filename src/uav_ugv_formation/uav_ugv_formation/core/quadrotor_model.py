"""Quadrotor model (6)-(9): parameters, dynamics, RK4.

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

The controller is :mod:`quadrotor_pid` (Fig. 10, (47)-(48)), the leaders
:mod:`leader`. No rclpy here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import integrate
from .schema import key


@dataclass(frozen=True)
class QuadrotorParams:
    """Mechanical parameters of (6)-(9) (scenario ``leader.params``). Defaults: Bouabdallah's OS4 (module doc)."""

    mass: float = key(0.65, "kg", "M_q", positive=True)
    g: float = key(9.81, "m/s²", "gravity", positive=True)
    Ix: float = key(7.5e-3, "kg m²", "inertia about x", positive=True)
    Iy: float = key(7.5e-3, "kg m²", "inertia about y", positive=True)
    Iz: float = key(1.3e-2, "kg m²", "inertia about z", positive=True)
    Jr: float = key(6e-5, "kg m²", "rotor inertia", positive=True)
    l: float = key(0.23, "m", "arm length", positive=True)
    b: float = key(3.13e-5, "N s²", "lift coefficient", positive=True)
    sigma: float = key(7.5e-7, "N m s²", "drag coefficient", positive=True)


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
    return integrate.rk4_step(lambda x, c: state_derivative(x, inputs, om, p), s, h)   # autonomous: c unused
