"""A robot computer's view of the ground station (``run_host.sh ROBOT``): the end of a run whose phase DONE never came.

A robot host's run normally ends on ``/formation/phase`` DONE (latched, reliable): its
nodes exit 0 on it. Over a starved link (the ground station limited to 256 kbit/s) that
sample can be dropped, and once the ground station's processes have exited nobody can
resend it: the robot computer held zero until stopped. So each robot host also watches
whether the ground station is still there: the writers of ``/formation/phase`` and
``/leader/state`` (the broadcaster and the leader, :data:`GROUND_TOPICS`) in its graph.
They leave it when the ground's participants say goodbye or, if that was lost too, when
their discovery lease ends (4 s, ``config/fastdds_net.xml``).

When the ground station has gone (it was seen before, and now none of its writers is),
the robot holds zero (its controller's leader input is stale) and this host waits:

* **the end**: still gone once ``tvf.duration_s`` has passed since this host first heard
  phase TVF (``tvf_unix_s``). The broadcaster's Task-2 clock never runs faster than the
  wall clock (it holds while the leader is lost), so Task 2 is over on the ground by then
  (this host heard TVF no earlier than the switch). The run ends as if phase DONE had come:
  exit 0, one line saying so. The ground may vanish before that: over a 256 kbit/s link its
  participant announcements were dropped for longer than the lease ~4 s before the end
  (measured on the bed), so the test is when the run ends, not when it vanished.
* **mid-run**: gone for ``lost_s`` (``run_host.sh --ground-lost-s``, 10 s) before that (during
  Task 1, or earlier in Task 2; a robot's own link down for longer than the lease makes the
  ground vanish and come back): the run stops with 4 (NODE_FAILURE), one line naming the
  ground station's nodes, when they left and for how long.

So a ground station that died in the last ``lost_s`` of Task 2 is taken for the end (the
robot holds zero either way; the ground's own verdict says it failed).

A host restarted mid-run (``--resume DIR/state.json``) takes ``tvf_unix_s`` from the run
that died (``DIR/ground.json``, :func:`save`, :func:`load`), so its Task 2 counts from the
real switch, not from its own restart.

Times are Unix seconds (``time.time()``: every host's clock is the shared, synchronised
one, docs/multihost.md).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

from ..core.formation import PHASE_DONE, PHASE_TVF
from ..core.status import ExitStatus
from .watch import Fault

GROUND_NODES = "/efd_shape_broadcaster, /quadrotor_leader (the ground station)"
LOST_S = 10.0          # default --ground-lost-s


def ground_topics() -> tuple[str, ...]:
    """The ground station's writers a robot host looks for: ``/formation/phase``, ``/leader/state``."""
    from ..ros import topics

    return (topics.FORMATION_PHASE, topics.LEADER_STATE)


@dataclass
class GroundWatch:
    """Whether the ground station left, and whether that was the end of the run (module docstring).

    ``task2_s``: the scenario's ``tvf.duration_s`` [s]; ``lost_s``: how long a ground station
    gone mid-run is waited for [s]; ``tvf_unix_s``: when this host first heard phase TVF
    (Unix s; given on a resumed host).
    """

    task2_s: float
    lost_s: float = LOST_S
    tvf_unix_s: Optional[float] = None
    seen: bool = False                  # the ground station's writers were in the graph once
    gone_unix_s: Optional[float] = None  # since when they are not

    def update(self, now: float, phase: Optional[int], present: bool) -> Union[None, str, Fault]:
        """One look at the graph at Unix time ``now`` [s]: None (go on), the line of the run's end, or a Fault.

        ``phase``: the latest ``/formation/phase`` heard (None: none yet); ``present``: any writer of
        :func:`ground_topics` is in the graph.
        """
        if phase is not None and phase >= PHASE_TVF and self.tvf_unix_s is None:
            self.tvf_unix_s = now
        if phase == PHASE_DONE:
            return None                  # the usual end: the supervisor's own phase rule
        if present:
            self.seen, self.gone_unix_s = True, None
            return None
        if not self.seen:
            return None                  # not there yet: the start-up rules judge that
        if self.gone_unix_s is None:
            self.gone_unix_s = now
        into = None if self.tvf_unix_s is None else self.gone_unix_s - self.tvf_unix_s
        gone = now - self.gone_unix_s
        if self.tvf_unix_s is not None and now - self.tvf_unix_s >= self.task2_s:
            return (f"the ground station has been gone since {into:.1f} s into Task 2 and its {self.task2_s:g} s "
                    f"are over here: the run is over (its phase DONE never reached this host)")
        if gone < self.lost_s:
            return None
        when = "during Task 1" if into is None else f"{into:.1f} s into Task 2 (of {self.task2_s:g} s)"
        return Fault(GROUND_NODES, f"the ground station left mid-run ({when}) and has been gone for {gone:.1f} s "
                                   f"(limit --ground-lost-s {self.lost_s:g} s); this robot held zero",
                     ExitStatus.NODE_FAILURE)


def save(path: Path, watch: GroundWatch) -> None:
    """Keep ``tvf_unix_s`` for a restart of this host (``DIR/ground.json``)."""
    if watch.tvf_unix_s is not None:
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps({"tvf_unix_s": watch.tvf_unix_s}))
        tmp.replace(path)


def load(path: Path) -> Optional[float]:
    """``tvf_unix_s`` of the run that died (None when it never heard phase TVF, or no file)."""
    try:
        v = json.loads(path.read_text()).get("tvf_unix_s")
        return float(v) if v is not None else None
    except (OSError, ValueError, AttributeError, TypeError):
        return None


__all__ = ["GROUND_NODES", "GroundWatch", "LOST_S", "ground_topics", "load", "save"]
