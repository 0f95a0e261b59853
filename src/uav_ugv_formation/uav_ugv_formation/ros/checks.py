"""Numeric safety of messages: which field of a message is not finite, and input checks per topic.

:func:`nonfinite_field` walks every floating-point field of any ROS message
(nested messages, fixed arrays, sequences, sequences of messages) with a
checker compiled once per message class, and returns the dotted name of the
first non-finite one (None when all are finite). Every node's publishers go
through it (``ros.node_base.GraphNode``: a non-finite message is never
published) and every input of the input policy (``ros.inputs``) does.

The ``*_problem`` functions are the input checks of the graph's topics: None
for a usable message, else one line saying why not (a non-finite field, or a
value out of the range a robot can have: |x|, |y| >= 1e6 m, |v|, |w| >= 100
m/s or rad/s (``core.limits.MAX_SPEED``), an orientation quaternion whose norm
is not 1 ± 0.1, a shape whose arrays disagree with n_h).
"""
from __future__ import annotations

import importlib
import math
from typing import Any, Callable, Optional

import numpy as np

from ..core.limits import MAX_SPEED

MAX_ABS_POSITION = 1e6
_FLOAT = ("double", "float")
_Checker = Callable[[Any], Optional[str]]
_CHECKERS: dict[type, _Checker] = {}


def _element_class(typ: str) -> type:
    pkg, _, name = typ.rpartition("/")
    return getattr(importlib.import_module(f"{pkg.split('/')[0]}.msg"), name)


def _compile(cls: type) -> _Checker:
    parts: list[_Checker] = []
    default = cls()
    for name, typ in cls.get_fields_and_field_types().items():
        inner = typ[len("sequence<"):-1] if typ.startswith("sequence<") else typ.split("[")[0]
        is_array = typ.startswith("sequence<") or typ.endswith("]")
        if inner in _FLOAT and not is_array:
            parts.append(lambda m, n=name: None if math.isfinite(getattr(m, n)) else n)
        elif inner in _FLOAT:
            def arr(m, n=name):
                v = getattr(m, n)
                if len(v) == 0:
                    return None
                a = np.asarray(v, dtype=float)         # array.array ('d'): the buffer, no copy
                if np.isfinite(a).all():
                    return None
                return f"{n}[{int(np.argmin(np.isfinite(a)))}]"
            parts.append(arr)
        elif "/" in inner:
            sub_cls = type(getattr(default, name)) if not is_array else _element_class(inner)
            if not is_array:
                parts.append(lambda m, n=name, c=sub_cls: _prefix(n, _walker(c)(getattr(m, n))))
            else:
                def seq(m, n=name, c=sub_cls):
                    check = _walker(c)
                    for i, item in enumerate(getattr(m, n)):
                        bad = check(item)
                        if bad:
                            return f"{n}[{i}].{bad}"
                    return None
                parts.append(seq)
    def check(msg) -> Optional[str]:
        for p in parts:
            bad = p(msg)
            if bad:
                return bad
        return None
    return check


def _prefix(name: str, bad: Optional[str]) -> Optional[str]:
    return f"{name}.{bad}" if bad else None


_WALKERS: dict[type, _Checker] = {}


def _walker(cls: type) -> _Checker:
    w = _WALKERS.get(cls)
    if w is None:
        w = _WALKERS[cls] = _compile(cls)
    return w


def _sum_terms(cls: type, ref: str, depth: int = 0, arrays: Optional[list[str]] = None) -> list[str]:
    """Python expressions whose sum is the sum of every floating-point field of a ``cls`` at ``ref``,
    fixed-size (numpy) arrays excepted: their expressions go to ``arrays``."""
    arrays = [] if arrays is None else arrays
    terms: list[str] = []
    default = cls()
    for name, typ in cls.get_fields_and_field_types().items():
        inner = typ[len("sequence<"):-1] if typ.startswith("sequence<") else typ.split("[")[0]
        is_array = typ.startswith("sequence<") or typ.endswith("]")
        field = f"{ref}.{name}"
        if inner in _FLOAT and not is_array:
            terms.append(field)
        elif inner in _FLOAT and typ.endswith("]"):
            arrays.append(field)                      # numpy: checked apart (a sum could overflow and warn)
        elif inner in _FLOAT:
            terms.append(f"sum({field})")
        elif "/" in inner and not is_array:
            terms += _sum_terms(type(getattr(default, name)), field, depth + 1, arrays)
        elif "/" in inner:
            var = f"e{depth}"
            sub = _sum_terms(_element_class(inner), var, depth + 1, [])   # (no fixed arrays in our sequences)
            if sub:
                terms.append(f"sum({' + '.join(sub)} for {var} in {field})")
    return terms


def checker(cls: type) -> _Checker:
    """The compiled non-finite checker of a message class.

    Fast path: one generated expression sums every floating-point field (NaN or
    ±inf anywhere makes the sum non-finite, x − x != 0); only then (or when
    finite values overflowed the sum) the field-by-field walk names the field.
    """
    c = _CHECKERS.get(cls)
    if c is None:
        arrays: list[str] = []
        terms = _sum_terms(cls, "m", arrays=arrays)
        total = eval("lambda m: " + (" + ".join(terms) if terms else "0.0"))   # noqa: S307 - our own field names
        walk = _compile(cls)
        if arrays:
            finite_arrays = eval("lambda m: " + " and ".join(f"_isfinite({a}).all()" for a in arrays),  # noqa: S307
                                 {"_isfinite": np.isfinite})

            def c(msg) -> Optional[str]:
                s = total(msg)
                return None if s - s == 0.0 and finite_arrays(msg) else walk(msg)
        else:
            def c(msg) -> Optional[str]:
                s = total(msg)
                return None if s - s == 0.0 else walk(msg)
        _CHECKERS[cls] = c
    return c


def nonfinite_field(msg) -> Optional[str]:
    """Dotted name of the first non-finite floating-point field of ``msg``, or None."""
    return checker(type(msg))(msg)


# ----------------------------------------------------------------------------- input checks
def _nonfinite(msg) -> Optional[str]:
    bad = nonfinite_field(msg)
    return f"{bad} is not finite" if bad else None


def odometry_problem(msg) -> Optional[str]:
    """nav_msgs/Odometry of a robot: finite, within range, unit quaternion."""
    bad = _nonfinite(msg)
    if bad:
        return bad
    p, o, tw = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    if abs(p.x) >= MAX_ABS_POSITION or abs(p.y) >= MAX_ABS_POSITION:
        return f"position ({p.x:.3g}, {p.y:.3g}) out of range (|x|, |y| < {MAX_ABS_POSITION:g} m)"
    if abs(tw.linear.x) >= MAX_SPEED or abs(tw.angular.z) >= MAX_SPEED:
        return f"velocity ({tw.linear.x:.3g}, {tw.angular.z:.3g}) out of range (< {MAX_SPEED:g})"
    norm = math.sqrt(o.x * o.x + o.y * o.y + o.z * o.z + o.w * o.w)
    if abs(norm - 1.0) > 0.1:
        return f"orientation quaternion of norm {norm:.3g} (not a rotation)"
    return None


def shape_problem(msg) -> Optional[str]:
    """uav_ugv_msgs/FormationShape: finite, phase known, arrays of length n_h."""
    bad = _nonfinite(msg)
    if bad:
        return bad
    if msg.phase not in (1, 2, 3):
        return f"unknown phase {msg.phase}"
    n = msg.n_h
    for f in ("a", "b", "c", "d", "a_dot", "b_dot", "c_dot", "d_dot", "a_ddot", "b_ddot", "c_ddot", "d_ddot"):
        if len(getattr(msg, f)) != n:
            return f"{f} has {len(getattr(msg, f))} values, n_h = {n}"
    if msg.phase != 1 and len(msg.delta) != len(msg.robot_names):
        return f"{len(msg.delta)} delta for {len(msg.robot_names)} robots"
    return None


def finite_problem(msg) -> Optional[str]:
    """Any message: every floating-point field finite (leader state, commands, torques)."""
    return _nonfinite(msg)


_MEMO: dict[int, tuple[Any, Callable, Optional[str]]] = {}


def memo_check(msg, check: Callable[[Any], Optional[str]]) -> Optional[str]:
    """``check(msg)``, computed once per message object: in a composed process one published message
    reaches several subscribers as the same object (``ros.intra``). The memo holds the message itself,
    so its id cannot be reused while it is remembered; it is emptied beyond 512 entries."""
    key = id(msg)
    hit = _MEMO.get(key)
    if hit is not None and hit[0] is msg and hit[1] is check:
        return hit[2]
    result = check(msg)
    if len(_MEMO) >= 512:
        _MEMO.clear()
    _MEMO[key] = (msg, check, result)
    return result


__all__ = ["nonfinite_field", "checker", "odometry_problem", "shape_problem", "finite_problem", "memo_check",
           "MAX_ABS_POSITION"]
