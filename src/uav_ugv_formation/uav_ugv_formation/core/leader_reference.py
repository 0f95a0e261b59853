"""Leader reference trajectory (Table 1 / Table 3), made continuous.

The paper gives the leader reference ``(x_{q,r}, y_{q,r}, z_{q,r}, psi_{q,r})``
as a table of time pieces: Table 1 (Sec. 7.1, quadrotor leader, t in [0, 20] s)
and Table 3 (Sec. 7.2, virtual leader of the Robotino experiments).  The
formation controller (25)-(33) and the torque law (45) need the leader's
velocity and acceleration (Sec. 6, "the dynamics information ...
xdd_q, xd_q, ydd_q, yd_q, psidd_q, psid_q"), so the reference must be at least
C1 (we make it C2).  This module builds that reference from a config section::

    reference:
      blend_s: 1.0          # width b of the C2 blending window at each join
      start_blend_s: 3.0    # optional, width of the start-from-hover window (default b)
      hold_blend_s: 3.0     # optional, width of the final-hold window (default b)
      pieces:
        - {until: 4.0,  x: "10 + 5*t", y: "20", z: "5", psi: "0"}
        - {until: 16.0, x: "30 + 15*cos(pi/12*t - 5*pi/6)",
                        y: "35 + 15*sin(pi/12*t - 5*pi/6)", z: "7",
                        psi: "pi/12*(t-4)"}
        - {until: 20.0, x: "30 - 5*(t-16)", y: "50", z: "6", psi: "pi"}

``t`` is the time since the start of Task 2 (TVF tracking).  Each piece is an
:class:`~uav_ugv_formation.core.expr.Expression` per coordinate, valid on
``[until_{k-1}, until_k]`` (piece 0 from t = 0).

Corrections to Table 1 as printed (the config above already contains them):

* y of piece 2 is printed ``30 + 15 sin(0.26 t - 2.61)``, which starts at
  y = 15 at t = 4 while piece 1 is at y = 20: the centre must be y = 35.
* With the printed rounded constants the circle does not meet the straight
  pieces; with omega = pi/12 = 0.2618 (printed 0.26) and phase -5*pi/6 = -2.618
  (printed -2.61) it passes exactly through (30, 20) at t = 4 and (30, 50) at
  t = 16, heading +x then -x, as the straight pieces do.
* Piece 3 printed ``x = 30 - 5t`` is -50 at t = 16; it must be
  ``30 - 5(t - 16)``.
* psi of piece 2 printed ``0.26 t`` is 1.04 rad at t = 4 (piece 1: 0); with
  ``pi/12 (t - 4)`` it goes from 0 to pi, joining pieces 1 and 3 exactly and
  matching the path tangent.
* What remains discontinuous is physical: speed (5 m/s on the lines vs
  15*omega = 3.93 m/s on the circle), and the altitude steps z: 5 -> 7 -> 6.
  These are removed by blending (below).

Table 3 as printed does not join either (at t = 10 piece 1 is at (0, 1.225),
piece 2 at (-1.07, 3)); blending would turn that into a ~2 m jump inside one
window, so a Table 3 scenario must give corrected expressions; this module
only guarantees continuity of what it is given.

Blending (our addition; the paper does not say how its MATLAB reference was
made continuous).  With the quintic smoothstep ``s(u) = 10u^3 - 15u^4 + 6u^5``
(s(0)=0, s(1)=1, s'=s''=0 at both ends) and b = ``blend_s``:

* join between piece k and k+1 at T = until_k, on [T - b/2, T + b/2],
  u = (t - T + b/2)/b:   p = (1 - s) p_k(t) + s p_{k+1}(t), i.e.
  p = a + s d with a = p_k, d = p_{k+1} - p_k, and exactly
  p' = a' + s' d + s d',   p'' = a'' + s'' d + 2 s' d' + s d''
  (piece derivatives from :meth:`Expression.derivative`);
* start from hover on [0, b_s]: the same formula between the constant hover
  point H = p_0(0) and p_0(t), u = t/b_s;
* after the last ``until`` T_N the reference holds p_last(T_N) (position and
  psi) with zero derivatives, blended the same way on [T_N - b_h/2, T_N + b_h/2];
* for t <= 0: the hover point H with zero derivatives (Task 1 / deployment).

b_s = ``start_blend_s`` and b_h = ``hold_blend_s`` default to b.  They exist
because the start and the stop are the hard windows: the blended reference
must go from rest to the piece's speed v *and* catch up with the piece (which
started at t = 0 at speed v) inside the window: with u = t/b_s the speed is
v (u s'(u) + s(u)), peaking at 16/9 v for u = 2/3, and the acceleration peaks
at 4.62 v / b_s (23 m/s^2 = 2.4 g for Table 1 with b_s = 1 s), and
symmetrically for the stop.  A quadrotor limited to 0.6 rad of tilt
(6.7 m/s^2) cannot follow that, so the Table 1 scenario uses b_s = 3 s and
b_h = 3 s (7.7 m/s^2 peak, so the leader lags its reference briefly, and a peak
speed of 8.9 m/s at t = 2 s, which the robots' references inherit; piece 0 is
still followed exactly on [3, 3.5] s; the stop window is [18.5, 21.5] s); see
:data:`TABLE1_CONFIG`. Keeping Table 1's timing forces the speed peak (20 m
by t = 4 s from rest); a time-warped start would avoid it but delay every
later piece.
The joins keep b = 1 s; there the altitude steps of Table 1 (5 -> 7 -> 6 m)
need up to 5.77 dz / b^2 = 11.5 m/s^2 vertically, which the leader follows
only approximately (thrust clipped, ~0.1 m altitude error).  The peak speed of the start
window is 16/9 v whatever b_s (tested).

Outside the windows the reference equals the pieces exactly.  The windows must
not overlap: with one piece until_0 >= b_s + b_h/2, else until_0 >= b_s + b/2,
until_{k+1} - until_k >= b for inner pieces and the last piece must be at
least b/2 + b_h/2 long.
psi is blended like the positions (pieces must be given unwrapped, as above).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping, Optional, Sequence

import numpy as np

from .errors import ScenarioError
from .expr import Expression

if TYPE_CHECKING:
    from .leader_spec import ReferenceSpec

DEFAULT_BLEND_S = 1.0


@dataclass(frozen=True)
class ReferenceSample:
    """Reference at one time: position/velocity/acceleration (3,) and yaw."""

    t: float
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    psi: float
    psi_dot: float
    psi_ddot: float


def smoothstep5(u: float) -> tuple[float, float, float]:
    """Quintic smoothstep s(u) and its first two u-derivatives, u clipped to [0, 1]."""
    u = min(max(u, 0.0), 1.0)
    s = u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u)
    ds = 30.0 * u * u * (1.0 - u) ** 2
    dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    return s, ds, dds


# A "jet" is an array of shape (3, 4): rows = derivative order 0..2,
# columns = x, y, z, psi.


@dataclass(frozen=True)
class _Piece:
    until: float
    exprs: tuple[Expression, Expression, Expression, Expression]

    def jet(self, t: float) -> np.ndarray:
        return np.array([[e.derivative(t, order) for e in self.exprs] for order in range(3)])


def _constant_jet(values: np.ndarray) -> np.ndarray:
    jet = np.zeros((3, 4))
    jet[0] = values
    return jet


def _blend(a: np.ndarray, b: np.ndarray, t: float, start: float, width: float) -> np.ndarray:
    """C2 blend from jet a to jet b over [start, start + width] (exact product rule)."""
    s, ds, dds = smoothstep5((t - start) / width)
    ds /= width
    dds /= width * width
    d = b - a
    out = np.empty((3, 4))
    out[0] = a[0] + s * d[0]
    out[1] = a[1] + ds * d[0] + s * d[1]
    out[2] = a[2] + dds * d[0] + 2.0 * ds * d[1] + s * d[2]
    return out


class LeaderReference:
    """Continuous (C2) piecewise leader reference; see the module docstring."""

    def __init__(self, pieces: Sequence[_Piece], blend_s: float = DEFAULT_BLEND_S,
                 start_blend_s: Optional[float] = None,
                 hold_blend_s: Optional[float] = None) -> None:
        if not pieces:
            raise ScenarioError("leader.reference.pieces", "at least one piece is required")
        self._pieces = tuple(pieces)
        self.blend_s = float(blend_s)
        self.start_blend_s = float(blend_s if start_blend_s is None else start_blend_s)
        self.hold_blend_s = float(blend_s if hold_blend_s is None else hold_blend_s)
        self._hover = self._pieces[0].jet(0.0)[0].copy()
        last = self._pieces[-1]
        self._hold = last.jet(last.until)[0].copy()

    # ------------------------------------------------------------------ config
    @classmethod
    def from_spec(cls, spec: "ReferenceSpec") -> "LeaderReference":
        """The reference of a typed ``leader.reference`` section (:class:`leader_spec.ReferenceSpec`, validated)."""
        pieces = [_Piece(p.until, (p.x, p.y, p.z, p.psi)) for p in spec.pieces]
        return cls(pieces, spec.blend_s, spec.start, spec.hold)

    @classmethod
    def from_config(cls, cfg: Mapping, key: str = "leader.reference") -> "LeaderReference":
        """The reference of a raw ``reference:`` mapping, validated by :class:`leader_spec.ReferenceSpec`."""
        from .schema import load
        from .leader_spec import ReferenceSpec
        return cls.from_spec(load(ReferenceSpec, cfg, key))

    # ---------------------------------------------------------------- queries
    @property
    def duration(self) -> float:
        """End of the last piece (s since Task 2 start)."""
        return self._pieces[-1].until

    @property
    def hover_point(self) -> np.ndarray:
        """(x, y, z, psi) of piece 0 at t = 0."""
        return self._hover.copy()

    def expression_windows(self) -> list[tuple[Expression, float, float]]:
        """(expression, t_from, t_to) for every piece's x, y, z, psi: the Task-2 times [s] at which
        :meth:`sample` evaluates it (the piece itself and the blend windows it takes part in)."""
        out = []
        last = len(self._pieces) - 1
        for k, piece in enumerate(self._pieces):
            lo = 0.0 if k == 0 else self._pieces[k - 1].until - 0.5 * self.blend_s
            hi = piece.until + 0.5 * (self.hold_blend_s if k == last else self.blend_s)
            out += [(e, lo, hi) for e in piece.exprs]
        return out

    def joins(self) -> tuple[float, ...]:
        """Times of the joins (every ``until``, the last one being the hold)."""
        return tuple(p.until for p in self._pieces)

    def _jet(self, t: float) -> np.ndarray:
        if t <= 0.0:
            return _constant_jet(self._hover)
        if t < self.start_blend_s:
            return _blend(_constant_jet(self._hover), self._pieces[0].jet(t), t, 0.0,
                          self.start_blend_s)
        last = len(self._pieces) - 1
        for k, piece in enumerate(self._pieces):
            b = self.hold_blend_s if k == last else self.blend_s
            T = piece.until
            if t < T - 0.5 * b:
                return piece.jet(t)
            if t < T + 0.5 * b:
                nxt = self._pieces[k + 1].jet(t) if k < last else _constant_jet(self._hold)
                return _blend(piece.jet(t), nxt, t, T - 0.5 * b, b)
        return _constant_jet(self._hold)

    def sample(self, t: float) -> ReferenceSample:
        """Reference at time ``t`` (s since Task 2 start)."""
        jet = self._jet(float(t))
        return ReferenceSample(
            t=float(t),
            position=jet[0, :3].copy(),
            velocity=jet[1, :3].copy(),
            acceleration=jet[2, :3].copy(),
            psi=float(jet[0, 3]),
            psi_dot=float(jet[1, 3]),
            psi_ddot=float(jet[2, 3]),
        )

    def piece_sample(self, index: int, t: float) -> ReferenceSample:
        """Unblended value of piece ``index`` at ``t`` (for tests/plots)."""
        jet = self._pieces[index].jet(float(t))
        return ReferenceSample(float(t), jet[0, :3].copy(), jet[1, :3].copy(), jet[2, :3].copy(),
                               float(jet[0, 3]), float(jet[1, 3]), float(jet[2, 3]))


TABLE1_CONFIG: dict = {
    "blend_s": 1.0,
    "start_blend_s": 3.0,
    "hold_blend_s": 3.0,
    "pieces": [
        {"until": 4.0, "x": "10 + 5*t", "y": "20", "z": "5", "psi": "0"},
        {"until": 16.0, "x": "30 + 15*cos(pi/12*t - 5*pi/6)",
         "y": "35 + 15*sin(pi/12*t - 5*pi/6)", "z": "7", "psi": "pi/12*(t-4)"},
        {"until": 20.0, "x": "30 - 5*(t-16)", "y": "50", "z": "6", "psi": "pi"},
    ],
}
"""Table 1 with the corrections listed in the module docstring."""
