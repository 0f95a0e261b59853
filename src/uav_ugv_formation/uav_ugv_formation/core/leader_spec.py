"""The scenario schema's ``leader`` section (:mod:`schema`): model, reference (Tables 1, 3), quadrotor keys.

``leader.params`` is :class:`quadrotor_model.QuadrotorParams` and ``leader.gains``
:class:`quadrotor_pid.QuadrotorGains` (their keys are their fields); the
reference's pieces are checked here once (until increasing from 0, each piece
as long as its blend windows, every expression finite at its ends) and become
a :class:`leader_reference.LeaderReference` at load, so the leader, the
bounds, the broadcaster and the visualizer share one typed reference.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

from .enums import LeaderModel
from .errors import ScenarioError
from .expr import Expression
from .leader_reference import DEFAULT_BLEND_S, LeaderReference
from .quadrotor_model import QuadrotorParams
from .quadrotor_pid import QuadrotorGains
from .schema import key, load


def _expression(value: Any, k: str) -> Expression:
    return Expression(value, k)


def _reference(value: Any, k: str) -> LeaderReference:
    return LeaderReference.from_spec(load(ReferenceSpec, value, k))


# ----------------------------------------------------------------------------- leader.reference
_AXES = ("x", "y", "z", "psi")


@dataclass(frozen=True)
class PieceSpec:
    """One piece of ``leader.reference.pieces``: expressions in Task-2 time t, valid up to ``until``."""

    until: float = key(unit="s", doc="end of the piece (Task-2 time)")
    x: Expression = key(unit="m", doc="x_q,r(t)", parse=_expression)
    y: Expression = key(unit="m", doc="y_q,r(t)", parse=_expression)
    z: Expression = key(unit="m", doc="z_q,r(t)", parse=_expression)
    psi: Expression = key(unit="rad", doc="ψ_q,r(t), unwrapped", parse=_expression)


@dataclass(frozen=True)
class ReferenceSpec:
    """``leader.reference``: the pieces of Table 1/3 and the widths of the C² blends (:mod:`leader_reference`)."""

    pieces: tuple[PieceSpec, ...] = key(doc="list of {until, x, y, z, psi}",
                                        message="expected a non-empty list of pieces")
    blend_s: float = key(DEFAULT_BLEND_S, "s", "width of the blend at each join", positive=True)
    start_blend_s: Optional[float] = key(None, "s", "width of the start-from-hover window (default blend_s)",
                                         positive=True)
    hold_blend_s: Optional[float] = key(None, "s", "width of the final-hold window (default blend_s)", positive=True)

    @property
    def start(self) -> float:
        return self.blend_s if self.start_blend_s is None else self.start_blend_s

    @property
    def hold(self) -> float:
        return self.blend_s if self.hold_blend_s is None else self.hold_blend_s

    def _check(self, k: str) -> None:
        """until increases from 0, every piece covers its blend windows, every expression is finite at its ends."""
        if not self.pieces:
            raise ScenarioError(f"{k}.pieces", "expected a non-empty list of pieces")
        previous, last = 0.0, len(self.pieces) - 1
        for i, piece in enumerate(self.pieces):
            pkey = f"{k}.pieces[{i}].until"
            if piece.until <= previous:
                raise ScenarioError(pkey, f"must be > {previous:g} (until must increase from 0)")
            before = self.start if i == 0 else 0.5 * self.blend_s
            after = 0.5 * (self.hold if i == last else self.blend_s)
            if piece.until - previous < before + after - 1e-12:
                raise ScenarioError(pkey, f"piece shorter ({piece.until - previous:g} s) than its "
                                          f"blend windows need ({before + after:g} s)")
            previous = piece.until
        for i, piece in enumerate(self.pieces):
            start = 0.0 if i == 0 else self.pieces[i - 1].until
            for a in _AXES:
                e = getattr(piece, a)
                for t in (start, piece.until, start - 0.5 * self.blend_s, piece.until + 0.5 * self.blend_s):
                    if not math.isfinite(e(max(t, 0.0))):
                        raise ScenarioError(f"{k}.pieces[{i}].{a}", f"not finite at t={t:g}")


# ----------------------------------------------------------------------------- leader
@dataclass(frozen=True)
class RemarkSixTwo:
    """``leader.remark_6_2``: the formation-error feedback of Remark 6.2 (:mod:`leader`)."""

    enabled: bool = key(False, "", "shift the leader's x/y position errors by the robots' errors")
    gain: float = key(0.05, "1/m", "k of the shift −k xi", nonneg=True)
    max_correction: float = key(0.5, "m", "clip of the shift", nonneg=True)


_QUADROTOR_ONLY = ("params", "gains", "remark_6_2", "substeps")


@dataclass(frozen=True)
class LeaderSpec:
    """``leader``: the leader model and its reference (Tables 1, 3)."""

    reference: LeaderReference = key(unit="", doc="the reference trajectory (pieces, blends)", parse=_reference,
                                     section=ReferenceSpec)
    model: LeaderModel = key(LeaderModel.QUADROTOR, "", "quadrotor (6)-(9) with (47)-(48), or virtual (Sec. 7.2)")
    params: QuadrotorParams = key(factory=QuadrotorParams, doc="quadrotor parameters")
    gains: QuadrotorGains = key(factory=QuadrotorGains, doc="PID gains and limits")
    remark_6_2: RemarkSixTwo = key(factory=RemarkSixTwo, doc="formation-error feedback (off)")
    substeps: int = key(5, "", "RK4 sub-steps per dt", lo=1)

    @staticmethod
    def _check_raw(cfg: Any, k: str) -> None:
        if cfg.get("model") == LeaderModel.VIRTUAL.value:
            for name in _QUADROTOR_ONLY:
                if name in cfg:
                    raise ScenarioError(f"{k}.{name}", "only meaningful with model: quadrotor")

    @property
    def hover_point(self):
        """(x, y, z, ψ) [m, m, m, rad] where the leader hovers during Task 1: the reference at t = 0."""
        return self.reference.hover_point


__all__ = ["LeaderSpec", "RemarkSixTwo", "ReferenceSpec", "PieceSpec"]
