"""core/stamps.py and core/rotation.py: stamps <-> ns <-> s, and the message quaternions against scipy's Rotation."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from uav_ugv_formation.core.rotation import euler_quaternion, quaternion_yaw, yaw_quaternion
from uav_ugv_formation.core.stamps import join_ns, ns_of_s, split_ns, stamp_ns, stamp_s


@pytest.mark.parametrize("ns", [0, 1, 999_999_999, 1_000_000_000, 12_345_678_901_234])
def test_split_and_join_are_inverse_with_nanosec_below_one_second(ns):
    sec, nanosec = split_ns(ns)
    assert 0 <= nanosec < 1_000_000_000 and join_ns(sec, nanosec) == ns
    assert stamp_ns(SimpleNamespace(sec=sec, nanosec=nanosec)) == ns


def test_seconds_of_a_stamp_and_back():
    assert stamp_s(SimpleNamespace(sec=12, nanosec=500_000_000)) == 12.5
    assert ns_of_s(0.02 * 37) == 740_000_000          # rounded, not truncated (0.74 is 0.7399999... in binary)
    assert split_ns(ns_of_s(3.25)) == (3, 250_000_000)


def _q(t):
    return SimpleNamespace(x=t[0], y=t[1], z=t[2], w=t[3])


@pytest.mark.parametrize("phi, theta, psi", [(0.0, 0.0, 0.0), (0.1, -0.2, 0.3), (-1.0, 0.7, 3.0), (0.4, 1.2, -2.9)])
def test_euler_quaternion_is_scipys_intrinsic_zyx(phi, theta, psi):
    ours = np.array(euler_quaternion(phi, theta, psi))
    ref = Rotation.from_euler("ZYX", [psi, theta, phi]).as_quat()          # (x, y, z, w)
    assert np.allclose(ours, ref, atol=1e-15) or np.allclose(ours, -ref, atol=1e-15)
    assert math.isclose(quaternion_yaw(_q(ours)), Rotation.from_quat(ours).as_euler("ZYX")[0], abs_tol=1e-12)


@pytest.mark.parametrize("yaw", [0.0, 0.5, -2.0, math.pi - 1e-9, -math.pi + 1e-9])
def test_yaw_quaternion_round_trip(yaw):
    q = yaw_quaternion(yaw)
    assert q[:2] == (0.0, 0.0) and math.isclose(math.hypot(q[2], q[3]), 1.0)
    assert math.isclose(quaternion_yaw(_q(q)), yaw, abs_tol=1e-12)
