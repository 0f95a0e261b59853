"""Which commands the plant applies: stamps, duplicates, non-finite values, stale commands.

The simulated plant is the robots' motor drivers: a command only moves a
robot if it is finite, of the right time, and not superseded. Per robot the
gate keeps the last accepted command (value and stamp, integer ns) and
:meth:`CommandGate.offer` decides on each new one:

* non-finite: refused;
* lockstep (stamps are t_k = k·dt and the plant is at step k_now): accepted
  only when k = k_now. k = k_now − 1 is a late duplicate (a node answering a
  resend the plant no longer needs): dropped without a warning. Any other k is
  stale (k < k_now) or from the future (k > k_now): refused;
* realtime (compared with the plant's clock t_now = k_now·dt): refused when
  older than ``max_age_s`` (default 0.5 s), more than ``max_future_s``
  (default 0.1 s, 5 steps at the Sec. 7.1 dt: clocks of other machines)
  ahead, or older than the command already accepted for that robot;
* a different value with the stamp of the command already accepted (two
  publishers on one robot's topic): refused, the first one stays.

:meth:`CommandGate.applied` gives the commands to apply at t_now: each
robot's accepted command while it is at most ``max_age_s`` old, zero after
that (no robot keeps moving on a command nobody renews: a dead controller's
last torque used to stay applied). What zero means is the caller's: zero
wheel torques (Case 2), zero velocity set-points for the servo (Case 1).
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Mapping, Optional

import numpy as np

STALE, FUTURE, NONFINITE, CONFLICT, LATE_DUPLICATE, OUT_OF_ORDER = (
    "stale", "future", "non-finite", "conflict", "late duplicate", "out of order")


@dataclass
class CommandGate:
    """Commands of ``n`` robots (2 values each), stamps in integer ns."""

    n: int
    dt_ns: int
    lockstep: bool
    max_age_ns: int = 500_000_000
    max_future_ns: int = 100_000_000
    value: np.ndarray = field(init=False)
    stamp: np.ndarray = field(init=False)
    refused: Counter = field(default_factory=Counter)      # (robot index, reason) -> count

    def __post_init__(self) -> None:
        self.value = np.zeros((self.n, 2))
        self.stamp = np.full(self.n, -1, dtype=np.int64)

    def offer(self, j: int, stamp_ns: int, value: np.ndarray, now_ns: int) -> Optional[str]:
        """Accept robot j's command stamped ``stamp_ns`` at plant time ``now_ns``; None, or why it is refused."""
        reason = self._judge(j, stamp_ns, np.asarray(value, dtype=float), now_ns)
        if reason is None:
            self.value[j] = value
            self.stamp[j] = stamp_ns
        else:
            self.refused[(j, reason)] += 1
        return reason

    def _judge(self, j: int, stamp_ns: int, value: np.ndarray, now_ns: int) -> Optional[str]:
        if not np.all(np.isfinite(value)):
            return NONFINITE
        if self.lockstep:                      # the step first: a resent command of the last step is not
            k, k_now = int(round(stamp_ns / self.dt_ns)), int(round(now_ns / self.dt_ns))   # this step's
            if k == k_now - 1:
                return LATE_DUPLICATE
            if k != k_now:
                return STALE if k < k_now else FUTURE
        if stamp_ns == self.stamp[j]:
            return None if np.array_equal(value, self.value[j]) else CONFLICT
        if self.lockstep:
            return None
        age = now_ns - stamp_ns
        if age > self.max_age_ns:
            return STALE
        if -age > self.max_future_ns:
            return FUTURE
        if stamp_ns < self.stamp[j]:
            return OUT_OF_ORDER
        return None

    def fresh(self, now_ns: int) -> np.ndarray:
        """(n,) bool: robot j has a command at most ``max_age_ns`` old at ``now_ns``."""
        return (self.stamp >= 0) & (now_ns - self.stamp <= self.max_age_ns)

    def applied(self, now_ns: int) -> np.ndarray:
        """(n, 2) commands to apply at ``now_ns``: the accepted ones while fresh, zero otherwise."""
        return np.where(self.fresh(now_ns)[:, None], self.value, 0.0)


def latency_summary(counts: Mapping[int, int], dt: float) -> dict[str, float]:
    """p50, p95 and largest pose-to-torque latency [s] from ``counts`` (latency in steps -> ticks), ``dt`` [s].

    The plant (realtime) counts, at each tick, how many steps old the command it applies is: the command
    carries the stamp of the odometry it was computed from, so this is the whole loop's latency, odometry
    to actuation. Returns {"p50_s", "p95_s", "max_s", "ticks"}; zeros when nothing was counted.
    """
    steps = np.array(sorted(counts), dtype=float)
    n = np.array([counts[int(k)] for k in steps], dtype=float)
    if n.sum() <= 0:
        return {"p50_s": 0.0, "p95_s": 0.0, "max_s": 0.0, "ticks": 0}
    cdf = np.cumsum(n) / n.sum()
    pct = (lambda q: float(steps[int(np.searchsorted(cdf, q))]) * dt)
    return {"p50_s": pct(0.5), "p95_s": pct(0.95), "max_s": float(steps[-1]) * dt, "ticks": int(n.sum())}


__all__ = ["latency_summary", "CommandGate", "STALE", "FUTURE", "NONFINITE", "CONFLICT", "LATE_DUPLICATE", "OUT_OF_ORDER"]
