"""Partial access to the leader (the paper's next step, end of Sec. 7.2): a relay of stamped states.

Scenario key ``network`` (docs/scenario.md)::

    network:
      leader_access: [ugv1]          # robots that receive /leader/state directly (default: all)
      neighbours:                    # whom each robot listens to (default: every other robot)
        ugv2: [ugv1]
        ugv3: [ugv1, ugv2]

Design (docs/multihost.md, "Partial access to the leader"). Every robot keeps
one leader sample: the leader's planar state L = (p, ṗ, p̈, ψ, ψ̇, ψ̈) of
Assumption 2 together with the time t_s at which the leader had it (the
leader's own stamp). Robot j's sample is the freshest (largest t_s) of

* the leader's own message, if j is in ``leader_access``, and
* the samples its neighbours relay on ``/<n>/leader_relay`` (LeaderState,
  stamped with the leader's original t_s, values as the leader sent them),

and j relays it in turn when it is fresher than what j relayed last. This is
max-consensus on the stamp: the freshest sample travels one hop per message
and never comes back older, whatever the cycles of the neighbour graph, so
every robot connected to an access robot holds, after the relay latencies
along its shortest path, exactly the leader's state of t_s. Relaying the
original sample (not a prediction) means predictions never compound: only the
receiver predicts, once, from t_s to its own step time t:

    L̂(t) = L(t_s) carried by τ = t − t_s at constant p̈ and ψ̈
          p̂ = p + ṗ τ + ½ p̈ τ²,  ṗ̂ = ṗ + p̈ τ,  ψ̂ = ψ + ψ̇ τ + ½ ψ̈ τ²,  ψ̇̂ = ψ̇ + ψ̈ τ    (the leader's dynamics
          as a double integrator in position and yaw; :meth:`tvf.LeaderPlanar.extrapolated`).

Error bound (Taylor with the Lagrange remainder): if the leader's jerk is
bounded, |p⃛| ≤ J and |ψ⃛| ≤ J_ψ over [t_s, t], then

    |p̂ − p(t)| ≤ J τ³/6,   |ṗ̂ − ṗ(t)| ≤ J τ²/2,   |p̈̂ − p̈(t)| ≤ J τ,   |ψ̂ − ψ(t)| ≤ J_ψ τ³/6.

(:func:`prediction_bound`; for a leader of constant jerk the error is exactly
J τ³/6, test/test_multihost.py.) The TVF reference (25), p_r = p_q + R(ψ_q) o(δ, t),
then errs by at most |Δp| + ‖o‖ |Δψ|. A sample is used while τ ≤
``leader_hold_s`` (the controller's parameter, 0.5 s): beyond it the robot
commands zero, exactly as a robot that hears the leader directly and loses it.
So under partial access a robot whose relay path is cut keeps a bounded
prediction for leader_hold_s and then stops. The Sec. 7.1 quadrotor's
acceleration is far from smooth (its tilt loop: J = 69 m/s³ at the joins of
Table 1's pieces, finite differences of its flown Task 2), so the bound is
0.09 mm over one period (20 ms, a relay hop) and 1.4 m at τ = 0.5 s; the
errors met on that flight: 0.29 mm at 20 ms (its step-wise inputs make the
sampled J an underestimate), 11 mm at 0.1 s, 0.41 m at 0.5 s.

:func:`hops` gives each robot's distance (in relays) from the leader; a robot
that no access robot reaches is a bad scenario (``network.neighbours``).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Optional, Sequence

import numpy as np

from .errors import ScenarioError
from .tvf import LeaderPlanar


@dataclass(frozen=True)
class LeaderAccess:
    """Who hears the leader directly (``direct``) and whom each robot listens to (``neighbours``)."""

    direct: tuple[str, ...]
    neighbours: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def partial(self) -> bool:
        """True when some robot does not hear the leader directly (relays are on)."""
        return set(self.direct) != set(self.neighbours)

    def hears_leader(self, robot: str) -> bool:
        return robot in self.direct

    def listens_to(self, robot: str) -> tuple[str, ...]:
        return tuple(self.neighbours.get(robot, ()))


def full_access(names: Sequence[str]) -> LeaderAccess:
    """Every robot hears the leader (the default; no relay)."""
    return LeaderAccess(tuple(names), {n: tuple(m for m in names if m != n) for n in names})


def leader_access(direct: Optional[Sequence[str]], neighbours: Optional[Mapping[str, Sequence[str]]],
                  names: Sequence[str]) -> LeaderAccess:
    """The ``network`` section (typed: :class:`sections.NetworkSection`) checked against ``robots.names``.

    ``direct``: the robots of ``network.leader_access`` (None: ``all``); ``neighbours``: whom each robot
    listens to (None: every other robot). ScenarioError naming the key when a name is not a robot, a robot
    lists itself, or some robot has no relay path from the leader (:func:`hops`).
    """
    names = list(names)
    access = list(names) if direct is None else list(direct)
    bad = [a for a in access if a not in names]
    if bad or len(set(access)) != len(access):
        raise ScenarioError("network.leader_access", f"must list distinct robots of {names}, got {list(access)}")
    table: dict[str, tuple[str, ...]] = {n: tuple(m for m in names if m != n) for n in names}
    for r, lst in (neighbours or {}).items():
        key = f"network.neighbours.{r}"
        if r not in names:
            raise ScenarioError(key, f"{r!r} is not a robot of {names}")
        if any(m not in names or m == r for m in lst):
            raise ScenarioError(key, f"expected a list of other robots of {names}, got {list(lst)!r}")
        table[str(r)] = tuple(str(m) for m in lst)
    la = LeaderAccess(tuple(n for n in names if n in access), table)
    far = [n for n, h in hops(la, names).items() if h is None]
    if far:
        raise ScenarioError("network.neighbours", f"no relay path from a robot of network.leader_access "
                                                  f"({', '.join(la.direct)}) to {', '.join(far)}")
    return la


def hops(access: LeaderAccess, names: Iterable[str]) -> dict[str, Optional[int]]:
    """Relays between the leader and each robot: 0 for direct access, None if unreachable (BFS)."""
    names = list(names)
    dist: dict[str, Optional[int]] = {n: (0 if n in access.direct else None) for n in names}
    todo = deque(n for n in names if dist[n] == 0)
    while todo:      # j listens to n: the sample goes n -> j
        n = todo.popleft()
        for j in names:
            if dist[j] is None and n in access.listens_to(j):
                dist[j] = int(dist[n]) + 1       # type: ignore[arg-type]
                todo.append(j)
    return dist


@dataclass(frozen=True)
class LeaderSample:
    """The leader's planar state as the leader had it at ``stamp_ns`` [ns], and who passed it on."""

    stamp_ns: int
    state: LeaderPlanar
    source: str                   # "leader" (heard directly) or the neighbour it came from


def freshest(samples: Iterable[Optional[LeaderSample]]) -> Optional[LeaderSample]:
    """The sample of the latest leader stamp (the first of equal stamps), None if there is none."""
    best: Optional[LeaderSample] = None
    for s in samples:
        if s is not None and (best is None or s.stamp_ns > best.stamp_ns):
            best = s
    return best


TAKE, UNUSABLE, FUTURE, OLDER = "take", "unusable", "future", "older"


def judge_sample(stamp_ns: int, now_ns: int, taken_ns: int, hold_ns: int, usable: bool) -> str:
    """What a robot does with a leader sample offered to it (``ros.leader_relay.RelayInput.offer``):

    * ``UNUSABLE``: it failed the leader input's validity check: handed to the input policy (counted,
      the input distrusted), never relayed;
    * ``FUTURE``: stamped more than ``hold_ns`` ahead of this host's clock ``now_ns``: refused (it would
      win the max-consensus for ever);
    * ``OLDER``: not fresher than the freshest taken so far (``taken_ns``): ignored;
    * ``TAKE``: the freshest: the controller's leader input, relayed on at once. All times [ns].
    """
    if not usable:
        return UNUSABLE
    if stamp_ns - now_ns > hold_ns:
        return FUTURE
    return OLDER if stamp_ns <= taken_ns else TAKE


def predict(sample: LeaderSample, t_ns: int) -> LeaderPlanar:
    """The leader state at ``t_ns`` [ns] predicted from ``sample`` at constant p̈, ψ̈ (module docstring)."""
    return sample.state.extrapolated((t_ns - sample.stamp_ns) * 1e-9)


def prediction_bound(jerk: float, yaw_jerk: float, tau: float) -> dict[str, float]:
    """Worst-case prediction errors after ``tau`` [s] for a leader of jerk ≤ ``jerk`` [m/s³], yaw jerk ≤ ``yaw_jerk``
    [rad/s³]: position [m], velocity [m/s], acceleration [m/s²], yaw [rad], yaw rate [rad/s]."""
    t = abs(float(tau))
    return {"position_m": jerk * t ** 3 / 6.0, "velocity_m_s": jerk * t * t / 2.0, "acceleration_m_s2": jerk * t,
            "yaw_rad": yaw_jerk * t ** 3 / 6.0, "yaw_rate_rad_s": yaw_jerk * t * t / 2.0}


def jerk_bounds(times: np.ndarray, acc: np.ndarray, yaw_acc: np.ndarray) -> tuple[float, float]:
    """max |p⃛|, max |ψ⃛| from sampled accelerations (N, 2) and yaw accelerations (N,) at ``times`` (N,) [s]."""
    dt = np.diff(np.asarray(times, dtype=float))
    jerk = np.linalg.norm(np.diff(np.asarray(acc, dtype=float), axis=0), axis=1) / dt
    yaw_jerk = np.abs(np.diff(np.asarray(yaw_acc, dtype=float))) / dt
    return float(jerk.max(initial=0.0)), float(yaw_jerk.max(initial=0.0))


__all__ = ["FUTURE", "OLDER", "TAKE", "UNUSABLE", "LeaderAccess", "LeaderSample", "freshest", "full_access", "hops",
           "jerk_bounds", "judge_sample", "leader_access", "predict", "prediction_bound"]
