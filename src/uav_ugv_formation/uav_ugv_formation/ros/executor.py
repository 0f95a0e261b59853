"""A lean single-threaded executor: one wait per wake-up, every ready entity served.

rclpy's ``SingleThreadedExecutor.spin_once`` (rclpy 7.1, Jazzy) builds a new
wait set, a timeout timer and one ``Task`` per callback, and serves a single
callback per wait: with ~10 entities per node that costs 150-300 µs per
callback, which was most of the graph's CPU per lockstep step (see
``bench/README.md``). :class:`LeanExecutor` keeps one ``rcl`` wait set (made
again only when the number of entities changes), and after each wait serves every ready
timer, subscription (one message each: more queued ones wake the next wait at
once), service, client and guard condition, in that order, node by node,
then the intra-process deliveries queued so far (:mod:`ros.intra`, composed
processes; while any are queued the wait does not block).
Waitables (the QoS event handlers rclpy gives every publisher and
subscription, ~4 per topic end) are waited on only every ``events_period_s``
(0.25 s): an rcl event stays pending until taken, so none is lost, it is just
served up to that much later, and the per-wake cost stays independent of the
number of event handlers.

Same semantics as the single-threaded executor for what the graph uses:
callbacks run in this thread, one at a time, so callback groups need no
locking; a coroutine callback runs to its end at once (one that awaits a
future is refused with a RuntimeError naming it, rather than spun on). Entities created or destroyed
inside a callback take effect at the next wake-up. Not thread-safe: spin it
from one thread, destroy its nodes only after spinning.

It is an ``rclpy.executors.Executor`` subclass: nodes are added, removed and listed
through the base class (``node.executor`` is this executor, so a node's new
entities and the context's shutdown wake a blocking wait through the base
class's guard condition, which is in the wait set), ``spin()`` and
``spin_until_future_complete()`` are the base class's, over :meth:`spin_once`.
Tasks of ``create_task`` are not run (nothing in the graph makes them).

Private rclpy API, where it pays, against rclpy 7.1.5 (Jazzy; the ros-rclpy 7.1.6 wheel; README, and
``RCLPY_VERSION`` below, which test/test_executor.py pins):

* ``_rclpy.WaitSet`` (rclpy's C extension): the one wait set kept across waits
  (rclpy has no public wait-set API; its own executors use the same class). This
  is the win: ``bench/perf.py --parts rtf``, N = 3, composed, lockstep.
* ``Subscription._callback_type``: whether the callback takes the message info
  (rclpy decides it from the callback's signature when the subscription is made;
  its own executor reads the same attribute).

On an rclpy upgrade re-check: ``WaitSet``'s constructor (entity counts, context),
``add_*``, ``wait``, ``get_ready_entities``, ``clear_entities``; the handles'
``take_message``, ``call_timer``/``is_timer_ready``, ``service_take_request``,
``take_response``; ``Subscription.CallbackType``/``_callback_type``; ``Waitable``
``add_to_wait_set``/``is_ready``/``take_data``/``execute``; the base class's
``add_node``/``remove_node``/``get_nodes``/``_guard``; then run test_executor.py
and bench/perf.py --parts rtf.
"""
from __future__ import annotations

import inspect
import time
from typing import Any, Callable, Optional

import rclpy
from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.subscription import Subscription

from .intra import IntraProcessBus

RCLPY_VERSION = "7.1.5"     # rclpy's package.xml version the private API above was checked against (wheel ros-rclpy 7.1.6)

_IS_COROUTINE: dict[Callable, bool] = {}   # keyed by the callback itself (an id could be reused)


def _call(callback: Callable, *args) -> Any:
    """Call a callback; drive a coroutine callback to its end."""
    try:
        coro = _IS_COROUTINE.get(callback)
        if coro is None:
            coro = _IS_COROUTINE[callback] = inspect.iscoroutinefunction(callback)
    except TypeError:                           # an unhashable callable
        coro = inspect.iscoroutinefunction(callback)
    if coro:
        return _drive(callback(*args))
    return callback(*args)


def _drive(coro) -> Any:
    """Run a coroutine that completes without waiting (what the graph's callbacks do)."""
    try:
        coro.send(None)
    except StopIteration as stop:
        return stop.value
    coro.close()
    raise RuntimeError(f"{getattr(coro, '__qualname__', coro)}: a coroutine callback that awaits a future "
                       "is not supported by LeanExecutor (use rclpy's executors for that)")


def _ready(ws, kind: str, entities: list) -> list:
    """The entities of one kind that the last wait reported ready (decided before any is served)."""
    ready = set(ws.get_ready_entities(kind))
    return [e for e in entities if e.handle.pointer in ready]


class LeanExecutor(Executor):
    """Single-threaded executor that serves every ready entity per wait (see module doc)."""

    def __init__(self, context: Optional[rclpy.context.Context] = None, events_period_s: float = 0.25,
                 intra: Optional[IntraProcessBus] = None) -> None:
        super().__init__(context=context)
        self._intra = intra
        self._order: list[Node] = []               # the base class keeps a set: serve nodes in the order added
        self._wait_sets: dict[tuple, Any] = {}     # by entity counts: with and without events
        self._events_period = events_period_s
        self._events_next = 0.0

    # ------------------------------------------------------------------ nodes
    def add_node(self, node: Node) -> bool:
        if not super().add_node(node):
            return False
        self._order.append(node)
        return True

    def remove_node(self, node: Node) -> None:
        super().remove_node(node)
        if node in self._order:
            self._order.remove(node)

    def get_nodes(self) -> list[Node]:
        return list(self._order)

    # ------------------------------------------------------------------ spinning
    def spin_once_until_future_complete(self, future, timeout_sec=None) -> None:
        """One :meth:`spin_once` (the base class's ``spin_until_future_complete`` loops on it)."""
        self.spin_once(getattr(timeout_sec, "timeout", timeout_sec))

    def spin_once(self, timeout_sec: Optional[float] = None) -> int:
        """Wait up to timeout_sec (None: forever) and serve everything ready; return callbacks run."""
        subs, timers, services, clients, guards, waitables = [], [], [], [], [], []
        if self._guard is not None:
            guards.append(self._guard)            # wake(): new entities, context shutdown
        for node in self._order:
            subs += node.subscriptions
            timers += node.timers
            services += node.services
            clients += node.clients
            guards += node.guards
            waitables += node.waitables
        now = time.monotonic()
        with_events = now >= self._events_next
        if with_events:
            self._events_next = now + self._events_period
        else:
            waitables = []
        n_events = sum(w.get_num_entities().num_events for w in waitables)
        sizes = (len(subs), len(guards), len(timers), len(clients), len(services), n_events)
        ws = self._wait_sets.get(sizes)
        if ws is None:
            if len(self._wait_sets) > 8:
                self._wait_sets.clear()
            with self._context.handle:
                ws = self._wait_sets[sizes] = _rclpy.WaitSet(*sizes, self._context.handle)
        ws.clear_entities()
        for s in subs:
            ws.add_subscription(s.handle)
        for t in timers:
            ws.add_timer(t.handle)
        for srv in services:
            ws.add_service(srv.handle)
        for c in clients:
            ws.add_client(c.handle)
        for g in guards:
            ws.add_guard_condition(g.handle)
        for w in waitables:
            w.add_to_wait_set(ws)
        if self._intra is not None and self._intra.queue:
            timeout_sec = 0.0                     # intra-process deliveries are waiting
        ws.wait(-1 if timeout_sec is None else int(timeout_sec * 1e9))
        if not self._context.ok():
            return 0
        served = 0
        for t in _ready(ws, 'timer', timers):
            try:
                if not t.handle.is_timer_ready():
                    continue              # cancelled meanwhile (rcl reports those as ready)
                t.handle.call_timer()
            except InvalidHandle:
                continue
            _call(t.callback)
            served += 1
        for s in _ready(ws, 'subscription', subs):
            served += self._take(s)
        for srv in _ready(ws, 'service', services):
            try:
                request, header = srv.handle.service_take_request(srv.srv_type.Request)
            except InvalidHandle:
                continue
            if header is not None:
                srv.send_response(_call(srv.callback, request, srv.srv_type.Response()), header)
                served += 1
        for c in _ready(ws, 'client', clients):
            try:
                header, response = c.handle.take_response(c.srv_type.Response)
            except InvalidHandle:
                continue
            if header is not None:
                try:
                    future = c.get_pending_request(header.request_id.sequence_number)
                except KeyError:
                    continue              # the request was cancelled
                future.set_result(response)
                served += 1
        for g in _ready(ws, 'guard_condition', guards):
            if g.callback is not None:
                _call(g.callback)
                served += 1
        for w in waitables:
            if w.is_ready(ws):
                _drive(w.execute(w.take_data()))
                served += 1
        if self._intra is not None:
            served += self._intra.drain()
        return served

    @staticmethod
    def _take(sub: Subscription) -> int:
        """Take one message from the subscription and serve it."""
        try:
            taken = sub.handle.take_message(sub.msg_type, sub.raw)
        except InvalidHandle:
            return 0
        if taken is None:
            return 0
        if sub._callback_type is Subscription.CallbackType.WithMessageInfo:
            _call(sub.callback, *taken)
        else:
            _call(sub.callback, taken[0])
        return 1
