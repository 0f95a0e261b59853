"""The Task-2 time a realtime leader tracks: continuous, monotone, rate-bounded.

In lockstep the leader tracks exactly the Task-2 time of the shape of step k
plus dt (the batch simulator's rule, ``sim.next_task_time``). In realtime the
leader runs on its own timer and reads the mission clock from the latest shape
it has, whose age it knows. After the leader's process was paused (or starved)
the latest shape can be seconds old, and the fresh ones can come seconds later
(a reliable reader delivers nothing while the missed samples are repaired:
measured 2.4 s with Fast DDS's default 3 s heartbeat). Taking the stale shape's
time froze the leader's reference (Table 1 at the held time) for 2.5 s, and the
first fresh shape then moved it 12.6 m in one tick: the formation reference's
speed jumped from 0 to 11 m/s and its heading by 2.6 rad, and a Case-2 robot
fell into a saturated oscillation (33 m of error).

:func:`track_task_time` gives τ_k+1 from τ_k:

* target: the shape's time carried to the tick, τ_s + age + dt, while the
  shape is at most ``max_age`` old (or that far ahead: clocks of two hosts);
  else the leader's own clock, τ_k + dt (the
  mission clock runs unless the broadcaster holds it, which the leader learns
  from the next fresh shape);
* τ_k+1 = τ_k + clip(target − τ_k, 0, ``max_rate``·dt): never backwards (a
  held mission clock holds the leader: the rise is 0), and a lag is caught up
  at most ``max_rate`` times as fast as real time, so the leader's reference
  moves at most ``max_rate`` times Table 1's speed, never jumps;
* the first Task-2 tick (τ_k None: Task 1 ended, or a restarted leader) takes
  the target as it is.
"""
from __future__ import annotations

from typing import Optional


def track_task_time(prev: Optional[float], shape_task_time: float, shape_age_s: float, dt: float,
                    max_age_s: float = 0.5, max_rate: float = 1.5) -> float:
    """τ_k+1 [s] of the realtime leader (module docstring).

    ``prev`` τ_k [s] (None on the first Task-2 tick); ``shape_task_time`` τ_s [s] of the latest shape;
    ``shape_age_s`` [s] its age at this tick; ``dt`` [s] the period; ``max_age_s`` [s] above which the
    shape is not carried forward; ``max_rate`` (>= 1, unitless) the largest rise per tick in units of dt.
    """
    fresh = abs(shape_age_s) <= max_age_s
    if prev is None:
        return max(0.0, shape_task_time + (shape_age_s if fresh else 0.0) + dt)
    target = shape_task_time + shape_age_s + dt if fresh else prev + dt
    return prev + min(max(target - prev, 0.0), max_rate * dt)


__all__ = ["track_task_time"]
