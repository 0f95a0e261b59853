"""The input policy every node of the graph uses: waiting, freshness, validity, replay, duplicates.

A node declares its inputs (:class:`Input`) and one compute step; :class:`StepInputs`
subscribes, decides when the step runs and with which messages, publishes what
the step returns, and keeps it for replay. Lockstep versus realtime is the
node's ``mode`` parameter, read once here.

Every message of the graph is stamped t_k = k·dt (:class:`ros.convert.StepClock`).

Lockstep (the plant steps only when every robot's command of step k is in):

* Messages are filed by (step, input). Step k runs once every *required*
  input of step k is in and usable. An *optional* input (the leader state) is
  waited for ``wait_s`` of wall time; then the step runs with the input's
  latest usable message (of an older step), and the input is not waited for
  again until a message of it arrives (``leader_wait_s``). An optional input
  never heard yet is waited for without limit: there is nothing to go on
  with (a graph whose leader never comes stalls at step 0, for the
  supervisor to see). A compute step that returns None has not run: its
  inputs are kept and it is tried again at the next message or poll.
* Validity: each input's ``check`` (``ros.checks``: non-finite fields, values
  out of range) is applied to every message. An unusable message is logged
  (throttled: one line per second and input, with the count) and counted;
  it never replaces a usable one of the same step, and a usable one replaces
  it. Only when no usable message of a required input has come
  ``invalid_wait_s`` (wall) after the unusable one does the step run with it
  marked unusable (``StepView.problem``): the node then commands zero.
* Duplicates: the same message again (the plant resends a step while it
  waits) changes nothing; a *different* usable message for a step and input
  already filed is a conflict (a second publisher on the topic): the first
  is kept, the conflict logged and counted. A message of a trigger input for
  a step that already ran replays that step's outputs from the cache (the
  last ``keep`` steps): start-up order and a lost message do not matter, and
  a replay never recomputes (results stay deterministic).
* Steps that never complete (the graph moved on) are dropped once more than
  ``keep_pending`` steps are pending, the least recently touched first.
* A steady-clock timer of period ``input_poll_s`` (one per node, only in
  lockstep, only when some input can time out) checks the waits.

Realtime: each message of a *trigger* input runs the step with the latest
usable message of every other input (the step does not run before every
required input has been heard once); or, with ``timer=True``, only a timer of
period dt on the node clock runs it (the leader, the broadcaster; their
trigger inputs are triggers for the lockstep replay only). An
unusable message is logged and counted as in lockstep, and makes its input
unusable (``StepView.problem``) until a usable message stamped at least
``invalid_hold_s`` later arrives: a sensor that produced garbage is not
trusted again at once, so the command stays zero through a fault instead of
alternating with it. Nothing is cached.

Freshness is the node's call: ``StepView.age_s`` is the age of an input's
message relative to the step's stamp (simulated time), e.g. the controller's
``leader_hold_s``.
"""
from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

from rclpy.clock import Clock, ClockType

from ..core.enums import Mode
from .checks import finite_problem, memo_check
from .convert import StepClock, stamp_ns

# (publisher, message) pairs a step publishes, in order; (publisher, message, False): not replayed
Outputs = Sequence[tuple]


class ThrottledLog:
    """One log line per key and ``period_s`` (wall), with the number of events since the last line."""

    def __init__(self, logger, period_s: float = 1.0) -> None:
        self.logger = logger
        self.period = period_s
        self.last: dict[str, float] = {}
        self.pending: Counter[str] = Counter()
        self.counts: Counter[str] = Counter()

    def __call__(self, key: str, text: str, level: str = "warning") -> None:
        self.counts[key] += 1
        self.pending[key] += 1
        now = time.monotonic()
        if now - self.last.get(key, -math.inf) >= self.period:
            n = self.pending.pop(key)
            getattr(self.logger, level)(text + (f" ({n} since the last report)" if n > 1 else ""))
            self.last[key] = now


@dataclass(frozen=True)
class Input:
    """One input of a node's step."""

    name: str
    msg_type: type
    topic: str
    qos: Any
    required: bool = True
    wait_s: float = math.inf             # optional inputs, lockstep: wall time to wait for it per step
    trigger: bool = False                # realtime: runs the step; lockstep: a duplicate replays the step
    check: Callable[[Any], Optional[str]] = finite_problem
    invalid_hold_s: float = 0.0          # realtime: unusable for this long (stamps) after an unusable message
    reaction: str = "ignored"            # what the node does with an unusable one (for the log line)
    subscribe: bool = True               # False: the node feeds it with StepInputs.put (the leader relay, #12)


@dataclass(slots=True)
class _Slot:
    msg: Any
    problem: Optional[str]
    since: float                          # wall time it was filed


@dataclass(slots=True)
class StepView:
    """What one step runs with."""

    k: int                               # step index
    stamp_ns: int                        # the step's stamp (lockstep k·dt; realtime the trigger's, or the clock's)
    msgs: dict[str, Any]                 # per input: the message used (None: never heard)
    problems: dict[str, str] = field(default_factory=dict)   # per input: why its message is unusable
    own: dict[str, bool] = field(default_factory=dict)        # per input: the message is of this very step

    def msg(self, name: str) -> Any:
        return self.msgs.get(name)

    def problem(self, name: str) -> Optional[str]:
        return self.problems.get(name)

    def usable(self, name: str) -> bool:
        return self.msgs.get(name) is not None and name not in self.problems

    def age_s(self, name: str) -> float:
        """Age [s] of the input's message at the step's stamp (inf: none)."""
        m = self.msgs.get(name)
        return math.inf if m is None else (self.stamp_ns - stamp_ns(m.header.stamp)) * 1e-9


class StepInputs:
    """The input policy of one node (see the module docstring)."""

    def __init__(self, node, clock: StepClock, inputs: Sequence[Input], compute: Callable[[StepView], Outputs],
                 timer: bool = False, keep: int = 4, keep_pending: int = 16,
                 observe: Optional[Callable[[str, Any], None]] = None) -> None:
        """``observe(name, msg)``, if given, sees every message first (e.g. to notice the end of the run)."""
        self.node = node
        self.observe = observe
        self.clock = clock
        self.specs = {i.name: i for i in inputs}
        self.compute = compute
        self.lockstep = node.mode == Mode.LOCKSTEP
        self.keep, self.keep_pending = keep, keep_pending
        self.invalid_wait = float(node.get_parameter("invalid_wait_s").value)
        self.log = ThrottledLog(node.get_logger())
        self.rejected: Counter[str] = Counter()      # "<input>: <kind>" -> count (invalid, conflict)
        self.latest: dict[str, Any] = {}             # latest usable message per input
        self.slots: dict[int, dict[str, _Slot]] = {}
        self.touched: dict[int, float] = {}
        self.outputs: dict[int, Outputs] = {}
        self.last_fired = -1
        self.absent: set[str] = set()
        self.rt_problem: dict[str, str] = {}
        self.rt_hold_until: dict[str, int] = {}
        for spec in (i for i in inputs if i.subscribe):
            node.create_subscription(spec.msg_type, spec.topic, lambda m, n=spec.name: self.put(n, m), spec.qos)
        if self.lockstep:
            period = float(node.get_parameter("input_poll_s").value)
            node.create_timer(period, self.poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.timer = not self.lockstep and timer
        if self.timer:
            node.create_timer(clock.dt, self.on_tick)

    # ------------------------------------------------------------------ bookkeeping
    def _reject(self, spec: Input, kind: str, text: str) -> None:
        self.rejected[f"{spec.name}: {kind}"] += 1
        self.log(f"{spec.name}:{kind}", f"{self.node.resolve_topic_name(spec.topic)}: {text}")

    def reject(self, name: str, kind: str, text: str) -> None:
        """Count and log (throttled) a message of input ``name`` refused by the node's own rule ``kind``."""
        self._reject(self.specs[name], kind, text)

    def _publish(self, outputs: Outputs) -> None:
        for out in outputs:
            out[0].publish(out[1])

    # ------------------------------------------------------------------ input
    def put(self, name: str, msg: Any) -> None:
        """A message of input ``name`` (the subscription callback)."""
        spec = self.specs[name]
        if self.observe is not None:
            self.observe(name, msg)
        problem = memo_check(msg, spec.check) if spec.check is not None else None
        if problem:
            where = f"step {self.clock.step_of(msg.header.stamp)}: " if self.lockstep else ""
            self._reject(spec, "unusable", f"{where}unusable message ({problem}): {spec.reaction}")
        if not self.lockstep:
            self._put_realtime(spec, msg, problem)
            return
        k = self.clock.step_of(msg.header.stamp)
        if not problem:
            self.latest[name] = msg
            if name in self.absent:
                self.absent.discard(name)
                self.node.get_logger().info(f"{self.node.resolve_topic_name(spec.topic)} heard again")
        if k <= self.last_fired:
            if spec.trigger and not problem and k in self.outputs:
                self._publish(self.outputs[k])          # a resent step: answer from the cache
            return
        slots = self.slots.setdefault(k, {})
        slot = slots.get(name)
        now = time.monotonic()
        if slot is None or (slot.problem and not problem):
            slots[name] = _Slot(msg, problem, now if slot is None else slot.since)
        elif not slot.problem and not problem and msg != slot.msg:
            self._reject(spec, "conflict", f"two different messages for step {k} (a second publisher?): "
                                           f"keeping the first")
            return
        else:
            return                                     # the same message again, or unusable after usable
        self.touched[k] = now
        if len(self.slots) > self.keep_pending:        # steps that will never complete
            for old in sorted(self.touched, key=self.touched.get)[: len(self.slots) - self.keep_pending]:
                self.slots.pop(old, None)
                self.touched.pop(old, None)
        self.try_fire(k, now)

    def poll(self) -> None:
        """Lockstep: run the pending steps whose waits are over."""
        now = time.monotonic()
        for k in sorted(self.slots):
            self.try_fire(k, now)

    def try_fire(self, k: int, now: Optional[float] = None) -> None:
        if k <= self.last_fired or k not in self.slots:
            return
        now = time.monotonic() if now is None else now
        slots = self.slots[k]
        first = min((s.since for s in slots.values()), default=now)
        msgs: dict[str, Any] = {}
        problems: dict[str, str] = {}
        own: dict[str, bool] = {}
        gone: list[str] = []
        for name, spec in self.specs.items():
            slot = slots.get(name)
            if slot is not None and not slot.problem:
                msgs[name], own[name] = slot.msg, True
                continue
            if spec.required:
                if slot is None or now - slot.since < self.invalid_wait:
                    return
                msgs[name], own[name], problems[name] = slot.msg, True, slot.problem or "unusable"
                continue
            if self.latest.get(name) is None:
                return                      # never heard: nothing to go on with, keep waiting
            if name not in self.absent and now - first < spec.wait_s:
                return
            msgs[name], own[name] = self.latest[name], False
            if name not in self.absent:
                gone.append(name)
        for name in gone:
            self.absent.add(name)
            self.node.get_logger().warning(f"no {name} for step {k} after {self.specs[name].wait_s:g} s: going on "
                                           f"with the last one until it is heard again")
        self._fire(StepView(k, self.clock.ns(k), msgs, problems, own))

    def _fire(self, view: StepView) -> None:
        k = view.k
        outputs = self.compute(view)
        if outputs is None:                 # the node cannot run this step yet: keep its inputs, retry later
            return
        outputs = list(outputs)
        self._publish(outputs)
        self.last_fired = max(self.last_fired, k)
        self.outputs[k] = [o for o in outputs if len(o) == 2 or o[2]]
        for old in [s for s in self.slots if s <= k]:
            del self.slots[old]
            self.touched.pop(old, None)
        for old in [s for s in self.outputs if s < k - self.keep]:
            del self.outputs[old]

    # ------------------------------------------------------------------ realtime
    def _put_realtime(self, spec: Input, msg: Any, problem: Optional[str]) -> None:
        name = spec.name
        stamp = stamp_ns(msg.header.stamp)
        if problem:
            self.rt_problem[name] = problem
            self.rt_hold_until[name] = max(self.rt_hold_until.get(name, 0), stamp + int(spec.invalid_hold_s * 1e9))
        elif stamp < self.rt_hold_until.get(name, 0):
            problem = self.rt_problem[name] = (f"within invalid_hold_s = {spec.invalid_hold_s:g} s of an unusable "
                                               f"message")
        else:
            self.latest[name] = msg
            self.rt_problem.pop(name, None)
        if spec.trigger and not self.timer:         # with a timer, only the timer runs the step
            view = self._latest_view(self.clock.step_of(msg.header.stamp), stamp)
            if view is not None:
                view.msgs[name] = msg
                if problem:
                    view.problems[name] = problem
                self._publish(list(self.compute(view) or ()))

    def _latest_view(self, k: int, stamp: int) -> Optional[StepView]:
        msgs: dict[str, Any] = {}
        for name, spec in self.specs.items():
            m = self.latest.get(name)
            if m is None and spec.required and not spec.trigger:
                return None                               # not heard yet: nothing to compute from
            msgs[name] = m
        return StepView(k, stamp, msgs, dict(self.rt_problem), {n: False for n in msgs})

    def on_tick(self) -> None:
        """Realtime with ``timer=True``: one step per dt of the node clock, on the latest inputs."""
        now = self.node.get_clock().now().nanoseconds
        view = self._latest_view(int(round(now / self.clock.dt_ns)), now)
        if view is not None and all(view.msgs.get(n) is not None for n, s in self.specs.items() if s.required):
            self._publish(list(self.compute(view) or ()))


__all__ = ["Input", "StepInputs", "StepView", "ThrottledLog", "Outputs"]
