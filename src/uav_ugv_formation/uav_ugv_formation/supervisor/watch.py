"""Progress of a running graph, judged from message arrivals alone (no ROS here).

The supervisor (:mod:`cli.run_scenario`) feeds :class:`ProgressWatch` with
every message it receives on the watched topics (topic, header stamp, wall
time of arrival) and asks it, a few times a second, whether the run still
makes progress. Three limits, all wall-clock seconds, all options of
``run_scenario.sh``:

* ``startup_s`` (default 120): from the start of the processes to the first
  step (the first ``/clock``; in a run through Robotino bridges, which has no
  plant and no ``/clock``, the first ``/leader/state``). The plant itself starts the run at most
  ``wait_for_graph_s`` (30 s) after it is up, without the missing nodes.
* ``stall_s`` (lockstep, default 4): the step (``/clock``) has not advanced for
  this long. Step k needs, in this order, the odometry of every robot of step
  k (``ugv_plant``), the leader state of step k (``quadrotor_leader``), the
  shape of step k (``efd_shape_broadcaster``), each robot's ``cmd_vel`` of step
  k (its ``formation_controller``) and, in Case 2, its ``wheel_torques`` of
  step k (its ``torque_controller``); the verdict names the producers of every
  missing input, the first of that chain first (or the plant, when every input
  arrived and it still did not step).
* ``silence_s`` (both modes, default 6): a watched topic has had no message for
  this long since the first step (realtime: the producer stopped; lockstep:
  for this long while the steps went on, i.e. a node nobody waits for, such
  as a leader the others go on without after ``leader_wait_s``, stopped). 6 s: twice the 3 s leader pause of issue #13
  that a run must ride out (the robots hold zero and re-engage).

The limits sit above what a healthy run does: the broadcaster and the
controllers stop waiting for a silent leader after ``leader_wait_s`` (0.5 s,
wall), controllers hold zero after ``leader_hold_s`` (0.5 s simulated), so a
leader paused for up to ~3 s costs one step of ~0.5 s and then a silent
``/leader/state`` shorter than 6 s: no verdict. A whole-process stall of the
supervisor itself (a loaded machine) is not blamed on the graph: when two
checks are more than ``self_stall_s`` apart, the silence clocks restart.
After the run's end (phase DONE) nothing is judged any more.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from ..core.enums import Mode
from ..core.status import ExitStatus


@dataclass(frozen=True)
class Watched:
    """A topic the supervisor listens to and the node that publishes it.

    ``step_input``: part of the lockstep step chain (a message of every step);
    the list order of the watched topics is the chain order.
    """

    topic: str
    producer: str            # fully qualified node name, e.g. '/ugv1/formation_controller'
    step_input: bool = True


@dataclass
class Fault:
    """Why the supervisor stops a run: the node to blame, one line, the exit status."""

    node: str
    why: str
    status: ExitStatus = ExitStatus.NODE_FAILURE

    def line(self) -> str:
        return f"{self.node}: {self.why}"


@dataclass
class _Seen:
    last_wall: Optional[float] = None
    max_step: int = -1


@dataclass
class ProgressWatch:
    """Stall and silence verdicts from arrivals; see the module docstring.

    ``watched[0]`` must be the clock topic (the plant's ``/clock``; on real robots,
    where no plant runs, the leader's state): its step is the run's step. ``dt`` [s]
    maps a stamp to a step index k = round(t/dt); with ``relative_stamps`` (wall-clock
    stamps) t counts from the first stamp seen on ``watched[0]``.
    """

    watched: list[Watched]
    dt: float
    mode: str                       # 'lockstep' | 'realtime'
    stall_s: float = 4.0
    silence_s: float = 6.0
    startup_s: float = 120.0
    started_wall: float = 0.0       # when the processes were started
    relative_stamps: bool = False   # stamps are wall-clock (real robots): the first one of watched[0] is step 0
    self_stall_s: float = 1.0
    seen: dict[str, _Seen] = field(default_factory=dict)
    first_step_wall: Optional[float] = None
    step_wall: Optional[float] = None      # when the clock's step last advanced
    done: bool = False
    _last_check: Optional[float] = None
    _resumed: float = 0.0
    _origin_ns: Optional[int] = None

    def __post_init__(self) -> None:
        self.dt_ns = int(round(self.dt * 1e9))
        self.clock = self.watched[0].topic
        self.seen = {w.topic: _Seen() for w in self.watched}
        self._resumed = self.started_wall

    @property
    def step(self) -> int:
        """The run's current step (-1 before the first)."""
        return self.seen[self.clock].max_step

    def record(self, topic: str, stamp_ns: int, wall: float) -> None:
        """One message of ``topic`` stamped ``stamp_ns`` [ns] arrived at ``wall`` [s]."""
        s = self.seen.get(topic)
        if s is None:
            return
        s.last_wall = wall
        if self.relative_stamps:
            if self._origin_ns is None and topic == self.clock:
                self._origin_ns = stamp_ns
            if self._origin_ns is None:
                return                   # no step is known before the first message of the clock topic
            stamp_ns -= self._origin_ns
        k = int(round(stamp_ns / self.dt_ns))
        if topic == self.clock:
            if self.first_step_wall is None:
                self.first_step_wall = wall
            if k > s.max_step:
                self.step_wall = wall
        s.max_step = max(s.max_step, k)

    def check(self, now: float) -> Optional[Fault]:
        """A fault, or None while the run makes progress (or is over)."""
        if self._last_check is not None and now - self._last_check > self.self_stall_s:
            self._resumed = now          # we were not scheduled: nobody is late because of that
        self._last_check = now
        if self.done:
            return None
        if self.first_step_wall is None:
            waited = now - max(self.started_wall, self._resumed)
            if waited > self.startup_s:
                quiet = [w.topic for w in self.watched if self.seen[w.topic].last_wall is None]
                return Fault(self.watched[0].producer, f"no first step within {self.startup_s:g} s of the start"
                             + (f" (no message yet on {', '.join(quiet)})" if quiet else ""))
            return None
        if self.mode == Mode.LOCKSTEP:
            fault = self._stall(now)
            if fault is not None:
                return fault
        return self._silence(now)

    def _since(self, wall: Optional[float], now: float) -> float:
        base = max(wall if wall is not None else self.first_step_wall or now, self.first_step_wall or now,
                   self._resumed)
        return now - base

    def _stall(self, now: float) -> Optional[Fault]:
        waited = self._since(self.step_wall, now)
        if waited <= self.stall_s:
            return None
        k = self.step
        missing = [w for w in self.watched[1:] if w.step_input and self.seen[w.topic].max_step < k]
        t = k * self.dt
        head = f"lockstep step {k} (t = {t:.2f} s) stalled for {waited:.1f} s (limit {self.stall_s:g} s)"
        if not missing:
            return Fault(self.watched[0].producer, f"{head}: every input of the step arrived, the plant did not step")
        what = ", ".join(f"{w.topic} (from {w.producer})" for w in missing)
        return Fault(missing[0].producer, f"{head}: no {what}")

    def _silence(self, now: float) -> Optional[Fault]:
        if self.mode == Mode.LOCKSTEP:   # quiet while the steps went on (a stalled step is the stall rule's)
            ref = self.step_wall or now
            silent = [(w, ref - max(self.seen[w.topic].last_wall or self.first_step_wall or ref, self._resumed))
                      for w in self.watched]
        else:
            silent = [(w, self._since(self.seen[w.topic].last_wall, now)) for w in self.watched]
        silent = [(w, s) for w, s in silent if s > self.silence_s]
        if not silent:
            return None
        w, s = silent[0]
        also = [x.topic for x, _ in silent[1:]]
        return Fault(w.producer, f"no message on {w.topic} for {s:.1f} s (limit {self.silence_s:g} s)"
                     + (f"; also silent: {', '.join(also)}" if also else ""))


def run_time(watch: ProgressWatch) -> float:
    """Simulated time of the current step [s] (0 before the first)."""
    return max(watch.step, 0) * watch.dt


__all__ = ["Fault", "ProgressWatch", "Watched", "run_time"]
