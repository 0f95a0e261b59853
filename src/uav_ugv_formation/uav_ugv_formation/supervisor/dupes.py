"""Duplicates in the ROS graph: two nodes of one name, two publishers of a one-writer topic.

Pure: the supervisor passes what the rclpy graph API reports
(``get_node_names_and_namespaces``, ``get_publishers_info_by_topic``).
A second ``/ugv1/formation_controller`` (today: no warning, realtime e_x
overshoot -570 m) shows up twice: as a duplicate node name, and as a second
publisher on ``/ugv1/cmd_vel`` and ``/ugv1/tracking``. Hidden nodes (a name
starting with ``_``, rclpy/ros2cli internals) are ignored, and so are the
publishers of nodes the operator names with ``--allow-publisher`` (reported once,
not a fault).
"""
from __future__ import annotations

from collections import Counter
from typing import Iterable, Mapping, Sequence


def fqn(name: str, namespace: str) -> str:
    """Fully qualified node name: ('formation_controller', '/ugv1') -> '/ugv1/formation_controller'."""
    return namespace.rstrip("/") + "/" + name


def duplicate_nodes(names_and_namespaces: Iterable[tuple[str, str]]) -> dict[str, int]:
    """Fully qualified names seen more than once, with their count."""
    c = Counter(fqn(n, ns) for n, ns in names_and_namespaces if not n.startswith("_"))
    return {name: k for name, k in sorted(c.items()) if k > 1}


def extra_publishers(publishers: Mapping[str, Sequence[str]], single_writer: Iterable[str],
                     allowed: Iterable[str] = ()) -> dict[str, list[str]]:
    """Topics of ``single_writer`` with more than one publisher, and the publishing nodes' names.

    ``allowed``: fully qualified names of nodes whose publishers are not counted (the
    supervisor's ``--allow-publisher``: a fault injector, a tool the operator starts on purpose).
    """
    ok = set(allowed)
    out = {}
    for t in single_writer:
        names = [n for n in publishers.get(t, ()) if n not in ok]
        if len(names) > 1:
            out[t] = sorted(names)
    return out


def allowed_publishers(publishers: Mapping[str, Sequence[str]], single_writer: Iterable[str],
                       allowed: Iterable[str]) -> dict[str, list[str]]:
    """Topics of ``single_writer`` on which an ``allowed`` node publishes, and those nodes."""
    ok = set(allowed)
    return {t: sorted(n for n in publishers.get(t, ()) if n in ok) for t in single_writer
            if any(n in ok for n in publishers.get(t, ()))}


__all__ = ["allowed_publishers", "duplicate_nodes", "extra_publishers", "fqn"]
