"""Scalar functions of time written as expressions in scenario files.

Scenario files give time-varying quantities (the leader reference of Table 1,
the dynamical EFDs of eq. (3)) as strings such as ``"30 + 15*cos(pi/12*t - 5*pi/6)"``.
This module parses them with :mod:`ast` into a closed, side-effect-free
evaluator (names: ``t``, ``pi``, ``e``; functions: sin, cos, tan, exp, log,
sqrt, abs, asin, acos, atan, atan2, sinh, cosh, tanh, min, max; operators
``+ - * / **``) and differentiates them with central differences of order 4,
which is exact to ~1e-9 for the smooth signals used here.

Limits: at most ``MAX_LENGTH`` characters and ``MAX_DEPTH`` nested operations
(unary, binary, function calls; the evaluator recurses once per level: 3000 nested operators overflowed
Python's stack while parsing); every value must be finite (an overflow to inf
is a failure like a domain error). Scenario loading evaluates every expression
over its whole time range (:mod:`bounds`).
"""
from __future__ import annotations

import ast
import math
from functools import reduce
from typing import Callable, Union

import numpy as np

from .errors import ScenarioError

_FUNCS: dict[str, Callable[..., float]] = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "exp": math.exp,
    "log": math.log, "sqrt": math.sqrt, "abs": abs, "asin": math.asin,
    "acos": math.acos, "atan": math.atan, "atan2": math.atan2,
    "sinh": math.sinh, "cosh": math.cosh, "tanh": math.tanh,
    "min": min, "max": max,
}
# The same functions on arrays, for checking an expression over a whole time range at once
# (domain errors and overflows give NaN/inf there instead of raising).
_NP_FUNCS: dict[str, Callable[..., np.ndarray]] = {
    "sin": np.sin, "cos": np.cos, "tan": np.tan, "exp": np.exp, "log": np.log, "sqrt": np.sqrt, "abs": np.abs,
    "asin": np.arcsin, "acos": np.arccos, "atan": np.arctan, "atan2": np.arctan2, "sinh": np.sinh,
    "cosh": np.cosh, "tanh": np.tanh,
    "min": lambda *a: reduce(np.minimum, a), "max": lambda *a: reduce(np.maximum, a),
}
_CONSTS = {"pi": math.pi, "e": math.e}
MAX_DEPTH = 100
MAX_LENGTH = 4000
_BINOPS = {
    ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a ** b,
}


def _compile(node: ast.AST, key: str, funcs: dict = _FUNCS) -> Callable[[float], float]:
    if isinstance(node, ast.Expression):
        return _compile(node.body, key, funcs)
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        value = float(node.value)
        return lambda t: value
    if isinstance(node, ast.Name):
        if node.id == "t":
            return lambda t: t
        if node.id in _CONSTS:
            value = _CONSTS[node.id]
            return lambda t: value
        raise ScenarioError(key, f"unknown name '{node.id}' (allowed: t, pi, e)")
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        inner = _compile(node.operand, key, funcs)
        if isinstance(node.op, ast.USub):
            return lambda t: -inner(t)
        return inner
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        op = _BINOPS[type(node.op)]
        left, right = _compile(node.left, key, funcs), _compile(node.right, key, funcs)
        return lambda t: op(left(t), right(t))
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
        if node.func.id not in funcs:
            raise ScenarioError(key, f"unknown function '{node.func.id}'")
        fn = funcs[node.func.id]
        args = [_compile(a, key, funcs) for a in node.args]
        return lambda t: fn(*(a(t) for a in args))
    raise ScenarioError(key, f"unsupported syntax in expression: {ast.dump(node)[:60]}")


def _short(source: str, n: int = 60) -> str:
    """The start of an expression, for one-line messages."""
    return source if len(source) <= n else source[:n] + "..."


def _depth(tree: ast.AST) -> int:
    """Nesting depth of the operations (unary, binary, calls) of a syntax tree; iterative, so a deep
    tree cannot overflow the checker itself."""
    deepest, stack = 0, [(tree, 0)]
    while stack:
        node, d = stack.pop()
        if isinstance(node, (ast.UnaryOp, ast.BinOp, ast.Call)):
            d += 1
        deepest = max(deepest, d)
        stack.extend((child, d) for child in ast.iter_child_nodes(node))
    return deepest


class Expression:
    """A scalar function of time ``t`` (seconds) parsed from text or a number."""

    def __init__(self, source: Union[str, float, int], key: str = "expression") -> None:
        self.key = key
        if isinstance(source, bool) or not isinstance(source, (str, int, float)):
            raise ScenarioError(key, f"expected a number or an expression string, got {type(source).__name__}")
        self.source = str(source)
        self.constant = not isinstance(source, str)
        if len(self.source) > MAX_LENGTH:
            raise ScenarioError(key, f"expression longer than {MAX_LENGTH} characters ({len(self.source)})")
        try:
            tree = ast.parse(self.source.strip(), mode="eval")
        except SyntaxError as exc:
            raise ScenarioError(key, f"cannot parse expression '{_short(self.source)}': {exc.msg}") from None
        except (RecursionError, MemoryError):
            raise ScenarioError(key, f"expression '{_short(self.source)}' is nested deeper than Python can "
                                     f"parse (limit: {MAX_DEPTH} levels)") from None
        depth = _depth(tree)
        if depth > MAX_DEPTH:
            raise ScenarioError(key, f"expression '{_short(self.source)}' is nested {depth} levels deep "
                                     f"(limit: {MAX_DEPTH})")
        self._fn = _compile(tree, key)
        self._tree = tree
        self._np_fn: Callable | None = None
        if not isinstance(source, str) or "t" not in {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}:
            self.constant = True
        self(0.0)                      # finite at t = 0, or ScenarioError naming the key

    def __call__(self, t: float) -> float:
        try:
            value = float(self._fn(float(t)))
        except (ValueError, ZeroDivisionError, OverflowError, TypeError) as exc:
            raise ScenarioError(self.key, f"expression '{_short(self.source)}' fails at t={t:g}: {exc}") from None
        if not math.isfinite(value):
            raise ScenarioError(self.key, f"expression '{_short(self.source)}' is not finite at t={t:g}")
        return value

    def values(self, ts: np.ndarray) -> np.ndarray:
        """The expression at every time of ``ts`` [s] at once (NaN/inf where it fails)."""
        ts = np.asarray(ts, dtype=float)
        if self._np_fn is None:
            self._np_fn = _compile(self._tree, self.key, _NP_FUNCS)
        with np.errstate(all="ignore"):
            out = self._np_fn(ts)
        return np.broadcast_to(np.asarray(out, dtype=float), ts.shape)

    def check_range(self, ts: np.ndarray, h: float = 1e-3) -> None:
        """ScenarioError naming the key and the first time of ``ts`` where the expression or one of the
        derivative stencil points ``derivative`` uses (t ± h, t ± 2h) fails or is not finite."""
        if self.constant:
            return
        ts = np.asarray(ts, dtype=float)
        grid = ts[:, None] + h * np.array([0.0, -1.0, 1.0, -2.0, 2.0])[None, :]
        bad = ~np.isfinite(self.values(grid))
        if bad.any():
            i, j = np.argwhere(bad)[0]
            self(float(grid[i, j]))                  # raises with the exact reason
            raise ScenarioError(self.key, f"expression '{_short(self.source)}' is not finite at "
                                          f"t={float(grid[i, j]):g}")

    def derivative(self, t: float, order: int = 1, h: float = 1e-3) -> float:
        """d^order/dt^order at t (0 <= order <= 3), 4th-order central differences."""
        if self.constant:
            return self(t) if order == 0 else 0.0
        f = self
        if order == 0:
            return f(t)
        if order == 1:
            return (f(t - 2 * h) - 8 * f(t - h) + 8 * f(t + h) - f(t + 2 * h)) / (12 * h)
        if order == 2:
            return (-f(t - 2 * h) + 16 * f(t - h) - 30 * f(t) + 16 * f(t + h) - f(t + 2 * h)) / (12 * h * h)
        if order == 3:
            return (f(t - 3 * h) - 8 * f(t - 2 * h) + 13 * f(t - h) - 13 * f(t + h)
                    + 8 * f(t + 2 * h) - f(t + 3 * h)) / (8 * h ** 3)
        raise ValueError("order must be 0..3")

    def __repr__(self) -> str:
        return f"Expression({self.source!r})"
