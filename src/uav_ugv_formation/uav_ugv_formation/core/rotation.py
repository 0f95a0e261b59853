"""Quaternions (x, y, z, w) of the messages: yaw <-> quaternion, Z-Y-X Euler -> quaternion.

One copy each for the nodes (:mod:`..ros.convert`, :mod:`..ros.robotino_convert`), the
bag readers (:mod:`..bag.report`) and the synthetic bags (:mod:`..bag.synthetic`).

Scalar forms, not ``scipy.spatial.transform.Rotation``: these run on the per-step
hot path (every odometry and leader message of every step), and one call costs
1.1 µs here against 33 µs for ``Rotation.from_euler("ZYX", ...).as_quat()`` and
23 µs for ``Rotation.from_quat(q).as_euler("ZYX")[0]`` (measured with timeit,
numpy 2.4 / scipy 1.17, 20000 calls). Where there is no hot path (a bag's frames
drawn as matrices, :mod:`..bag.scene`) scipy is used.
"""
from __future__ import annotations

import math
from typing import Any


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` [rad] about z."""
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def quaternion_yaw(q: Any) -> float:
    """Yaw [rad] in (−π, π] of a unit quaternion ``q`` with ``.x .y .z .w`` (the Z of Z-Y-X Euler angles)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def euler_quaternion(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of Z-Y-X Euler angles: roll ``phi`` φ, pitch ``theta`` θ, yaw ``psi`` ψ [rad]."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


__all__ = ["euler_quaternion", "quaternion_yaw", "yaw_quaternion"]
