"""Time stamps: builtin_interfaces/Time (sec, nanosec) <-> integer nanoseconds <-> seconds.

The one place the graph, the bag readers, the supervisor and the benches convert
stamps. A stamp is anything with integer ``sec`` and ``nanosec`` attributes (an
rclpy message, a rosbags-deserialised one); nothing here imports ROS.

``stamp_s`` is sec + 1e-9 nanosec (not 1e-9 of the integer nanoseconds): the
reports of the shipped bags were computed that way, and the two differ in the
last bit.
"""
from __future__ import annotations

from typing import Any

NS_PER_S = 1_000_000_000


def split_ns(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of ``ns`` nanoseconds, 0 <= nanosec < 1e9."""
    return int(ns // NS_PER_S), int(ns % NS_PER_S)


def join_ns(sec: int, nanosec: int) -> int:
    """Nanoseconds of (sec, nanosec)."""
    return int(sec) * NS_PER_S + int(nanosec)


def stamp_ns(stamp: Any) -> int:
    """Nanoseconds of a Time-like ``stamp`` (``.sec``, ``.nanosec``)."""
    return join_ns(stamp.sec, stamp.nanosec)


def stamp_s(stamp: Any) -> float:
    """Seconds [s] of a Time-like ``stamp``: sec + 1e-9 nanosec."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def ns_of_s(t: float) -> int:
    """``t`` seconds as whole nanoseconds (rounded)."""
    return int(round(t * 1e9))


__all__ = ["NS_PER_S", "join_ns", "ns_of_s", "split_ns", "stamp_ns", "stamp_s"]
