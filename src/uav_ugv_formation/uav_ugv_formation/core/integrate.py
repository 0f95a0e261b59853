"""One classical Runge-Kutta (RK4) step, the integrator of every model in the core.

Used by the UGV dynamics (11)-(13) (:mod:`ugv`), the deployment particle and its
reference filter (22) (:mod:`deployment`, :mod:`deploy_batch`) and the quadrotor
(8)-(9) (:mod:`quadrotor`). One step of length h from x:

    k1 = f(x, 0),  k2 = f(x + h/2 k1, 1/2),  k3 = f(x + h/2 k2, 1/2),  k4 = f(x + h k3, 1),
    x⁺ = x + h/6 (k1 + 2 k2 + 2 k3 + k4).

The second argument of ``f`` is the stage node c ∈ {0, 1/2, 1} (the stage time is
t + c h): a right-hand side with time-varying inputs (the UGV's disturbance τ̄_d(t))
reads its input at that node, an autonomous one ignores it. The arithmetic is
written exactly as the three copies it replaces were (same operations, same order),
so every trajectory is unchanged to the bit.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

RHS = Callable[[np.ndarray, float], np.ndarray]
"""f(x, c): the state derivative at x, at stage node c ∈ {0, 0.5, 1} of the step."""


def rk4_step(f: RHS, x: np.ndarray, h: float) -> np.ndarray:
    """x after one RK4 step of length ``h`` [s] of ẋ = f(x, c); ``x`` any shape f accepts, result the same shape."""
    k1 = f(x, 0.0)
    k2 = f(x + 0.5 * h * k1, 0.5)
    k3 = f(x + 0.5 * h * k2, 0.5)
    k4 = f(x + h * k3, 1.0)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


__all__ = ["RHS", "rk4_step"]
