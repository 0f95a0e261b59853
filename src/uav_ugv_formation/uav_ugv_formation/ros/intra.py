"""Intra-process delivery between the nodes of one composed process (as rclcpp's intra-process comms).

When several graph nodes share a process (``nodes/composed.py``), every
message still went through Fast DDS to the subscribers in the same process:
serialised once, delivered, and deserialised into new Python objects by each
subscriber, about half of a composed lockstep step. With the bus a message
published in the process is handed, as the same Python object, to that
process's subscribers of its topic. The rules:

* decided once every node of the process is built: subscriptions a node makes
  while it is being built (rclpy's own ``/clock`` one under ``use_sim_time``
  included) are deferred; one whose topic (resolved, remaps
  applied) has a publisher in the process is served by the bus only; any
  other is made as an ordinary DDS subscription. A topic published in the
  process is therefore not heard from other processes by that process's
  subscribers: in this graph every topic has one publisher, so a second one
  elsewhere is a misconfiguration anyway.
* a publisher still writes to DDS whenever a subscription outside the process
  is matched (the recorder, rviz, another process), so the rest of the graph
  sees exactly what it saw before; with nobody outside, nothing is serialised.
* deliveries are queued and run by the executor (:class:`ros.executor.LeanExecutor`)
  in publication order, never inside ``publish()`` (no re-entrancy, no
  recursion across a lockstep loop). The queue is unbounded: nothing is
  dropped, as with the graph's reliable QoS.
* a delivered message is shared: a publisher must not modify a message after
  publishing it (the graph's nodes build a new one each time and re-send
  cached ones unchanged), a subscriber must not modify what it receives.
* publisher and subscriber types must agree (checked when resolving), and
  only plain message callbacks go by the bus (``raw`` or message-info
  callbacks get a DDS subscription).

Off unless a process builds more than one node (``ros.node_base.run_many``).
"""
from __future__ import annotations

import inspect
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable, Optional

from rclpy.node import Node


@dataclass
class _Deferred:
    node: Node
    msg_type: type
    topic: str          # resolved
    name: str           # as given
    callback: Callable
    qos: Any
    kwargs: dict


class IntraProcessBus:
    """Topic -> local subscriber callbacks; a FIFO of pending deliveries."""

    def __init__(self) -> None:
        self.publisher_types: dict[str, type] = {}
        self.subscribers: dict[str, list[tuple[Node, Callable]]] = {}
        self.deferred: list[_Deferred] = []
        self.queue: deque[tuple[Callable, Any]] = deque()
        self.resolved = False
        self.delivered = 0

    # ------------------------------------------------------------------ building
    def add_publisher(self, topic: str, msg_type: type) -> None:
        known = self.publisher_types.setdefault(topic, msg_type)
        if known is not msg_type:
            raise ValueError(f"topic {topic}: published as {known.__name__} and as {msg_type.__name__} in one process")

    def defer(self, node: Node, msg_type: type, topic: str, callback: Callable, qos, kwargs: dict) -> bool:
        """Keep a subscription for :meth:`resolve`; False if it must be an ordinary one now."""
        if self.resolved or kwargs.get("raw") or _takes_info(callback):
            return False
        self.deferred.append(_Deferred(node, msg_type, node.resolve_topic_name(topic), topic, callback, qos, kwargs))
        return True

    def resolve(self) -> dict[str, int]:
        """Wire each deferred subscription to the bus or to DDS; returns subscriptions per route."""
        routes = {"intra": 0, "dds": 0}
        for d in self.deferred:
            typ = self.publisher_types.get(d.topic)
            if typ is None:
                Node.create_subscription(d.node, d.msg_type, d.name, d.callback, d.qos, **d.kwargs)
                routes["dds"] += 1
                continue
            if typ is not d.msg_type:
                raise ValueError(f"topic {d.topic}: published as {typ.__name__}, subscribed as {d.msg_type.__name__} "
                                 f"by {d.node.get_fully_qualified_name()}")
            self.subscribers.setdefault(d.topic, []).append((d.node, d.callback))
            routes["intra"] += 1
        self.deferred.clear()
        self.resolved = True
        return routes

    # ------------------------------------------------------------------ running
    def publish(self, topic: str, msg: Any) -> None:
        for _, cb in self.subscribers.get(topic, ()):
            self.queue.append((cb, msg))

    def remove_node(self, node: Node) -> None:
        """A node that left the executor gets nothing more (queued deliveries to it are dropped)."""
        gone = set()
        for topic, subs in list(self.subscribers.items()):
            for n, cb in subs:
                if n is node:
                    gone.add(id(cb))
            subs[:] = [(n, cb) for n, cb in subs if n is not node]
            if not subs:
                del self.subscribers[topic]
        self.queue = deque((cb, m) for cb, m in self.queue if id(cb) not in gone)

    def has_local_subscribers(self, topic: str) -> bool:
        return topic in self.subscribers

    def drain(self, limit: int = 256) -> int:
        """Run queued deliveries, and those they queue, up to ``limit`` (then DDS gets its turn)."""
        n = 0
        queue = self.queue
        while queue and n < limit:
            cb, msg = queue.popleft()
            cb(msg)
            n += 1
        self.delivered += n
        return n


def _takes_info(callback: Callable) -> bool:
    try:
        params = [p for p in inspect.signature(callback).parameters.values()
                  if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.default is p.empty]
    except (TypeError, ValueError):
        return True
    return len(params) >= 2


_ACTIVE: Optional[IntraProcessBus] = None


def activate() -> IntraProcessBus:
    """Start a bus for the nodes built from now on in this process."""
    global _ACTIVE
    _ACTIVE = IntraProcessBus()
    return _ACTIVE


def active() -> Optional[IntraProcessBus]:
    return _ACTIVE


def deactivate() -> None:
    global _ACTIVE
    _ACTIVE = None
