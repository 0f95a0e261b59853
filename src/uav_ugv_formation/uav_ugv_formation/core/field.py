"""The deployment potential H of (16)-(22) for one curve: which field, why, and its certificate.

Choice (``shape.ipf.method``, docs/scenario.md):

* ``exact``: the exact implicitisation of eq. (5) (:func:`ipf.fit_ipf`, degree
  2 n_h), the paper's IPF;
* ``fit``: the faithful fit of :mod:`ipf_fit`: the first of the candidates
  (d, w_c), d = 4, 6, ..., ``max_degree`` (or only the given ``degree``),
  w_c = 1e4, 1e5, that passes (a degree below 2 n_h cannot vanish on the whole
  curve, but may follow it within ``max_curve_distance_m``);
* ``auto`` (default): ``exact`` (degree 2 n_h, or the given ``degree``) when it
  passes, else ``fit``;
* ``signed_distance``: H = s, the signed distance to the EFD curve
  (:mod:`projection`), directly.

A candidate passes when its zero set lies within ``max_curve_distance_m`` of
the curve (both ways, :func:`certify.zero_set_deviation`) and, unless
``shape.ipf.certify`` is false, it is certified over the workspace
(:func:`certify.certify_ipf`: sign, no stationary point outside the interior,
no interior trap, orbits stay in the workspace). When none passes, the loader
raises ``ScenarioError("shape.ipf", ...)`` naming where the spurious zero set
or stationary point is (exit 2), unless ``shape.ipf.fallback: signed_distance``
asks for the signed distance, which is then logged at start.

The signed-distance field needs no certificate: H = s changes sign exactly on
the curve; where s is differentiable ∇s = (p − x*)/s is a unit vector, and
where it is not (the medial axis, where the nearest point x* is not unique)
the projector picks one nearest point, so (22) becomes
F = −λ₁ (p − x*)/(1 + ε²): the particle runs straight to x* (which stays its
nearest point along that segment) with H = s decaying as e^{−λ₁ t/(1 + ε²)},
and F ≠ 0 everywhere off the curve. Its price: a nearest-point search per
evaluation (tens of µs, see bench/README.md) and no algebraic form to broadcast.

:class:`FieldDescriptor` is what /formation/shape carries so that every
controller evaluates the very field the broadcaster chose (same floats, so the
graph still equals the batch simulator); :func:`field_from_descriptor` rebuilds
it, cached per process.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from .certify import Certificate, OrbitSpec, Workspace, certify_ipf, curve_reach, zero_set_deviation
from .efd import EFD
from .enums import Fallback, FieldMethod
from .errors import ScenarioError
from .ipf import IPF, fit_ipf, monomial_exponents
from .ipf_fit import fit_ipf_distance
from .projection import CurveProjector

METHODS = tuple(m.value for m in FieldMethod)      # shape.ipf.method
FALLBACKS = tuple(m.value for m in Fallback)       # shape.ipf.fallback
FIT_CURVE_WEIGHTS = (1.0e4, 1.0e5)


@dataclass(frozen=True)
class SignedDistanceField:
    """H = signed distance to the curve [m]: the fallback field (module docstring); IPF-like interface."""

    projector: CurveProjector
    degree: int = 0
    max_curve_distance: float = 0.0

    def value(self, xy: np.ndarray) -> np.ndarray | float:
        return self.projector.signed_distance(xy)

    def gradient(self, xy: np.ndarray) -> np.ndarray:
        _, g = self.projector.signed_distance_and_gradient(xy)
        return g[0] if np.ndim(xy) == 1 else g

    def value_and_gradient(self, xy: np.ndarray) -> tuple[float, np.ndarray]:
        return self.projector.signed_and_gradient_one(float(xy[0]), float(xy[1]))

    @staticmethod
    def distance_from(h: float, grad: np.ndarray) -> float:
        return abs(h) / max(math.hypot(grad[0], grad[1]), 1e-300)

    def distance(self, xy: np.ndarray) -> np.ndarray | float:
        return self.projector.distance(xy)

    def terms(self) -> list[tuple[int, int, float]]:
        return []


@dataclass(frozen=True)
class FieldDescriptor:
    """The chosen field as /formation/shape carries it: ``kind`` "ipf" (H of (5) in the scaled
    monomials u = (x − x_c)/S, v = (y − y_c)/S, ``frame`` = (x_c, y_c, S), ``coeffs`` in
    :func:`ipf.monomial_exponents` order) or "signed_distance" (no coefficients)."""

    kind: str
    degree: int = 0
    frame: tuple[float, float, float] = (0.0, 0.0, 1.0)
    coeffs: tuple[float, ...] = ()

    @classmethod
    def of(cls, fld: Any) -> "FieldDescriptor":
        if isinstance(fld, IPF):
            return cls("ipf", int(fld.degree), (float(fld.center[0]), float(fld.center[1]), float(fld.scale)),
                       tuple(float(c) for c in fld.coeffs))
        return cls("signed_distance")


_FIELD_CACHE: dict[tuple, Any] = {}


def _curve_key(curve: EFD) -> tuple:
    return (float(curve.a0), float(curve.c0), *(tuple(float(x) for x in v) for v in (curve.A, curve.B, curve.C, curve.D)))


def field_from_descriptor(desc: FieldDescriptor, curve: EFD) -> Any:
    """The field a descriptor names, for ``curve`` (the Task-1 curve of the same message); cached."""
    key = (desc, _curve_key(curve)) if desc.kind == "signed_distance" else (desc,)
    hit = _FIELD_CACHE.get(key)
    if hit is not None:
        return hit
    if desc.kind == "ipf":
        exps = tuple(monomial_exponents(desc.degree))
        if len(exps) != len(desc.coeffs):
            raise ValueError(f"IPF of degree {desc.degree} needs {len(exps)} coefficients, got {len(desc.coeffs)}")
        fld: Any = IPF(desc.degree, np.array(desc.frame[:2]), float(desc.frame[2]), np.array(desc.coeffs), exps)
    elif desc.kind == "signed_distance":
        fld = SignedDistanceField(CurveProjector(curve))
    else:
        raise ValueError(f"unknown deployment field kind {desc.kind!r}")
    if len(_FIELD_CACHE) > 64:
        _FIELD_CACHE.clear()
    _FIELD_CACHE[key] = fld
    return fld


@dataclass(frozen=True)
class FieldSettings:
    """The ``shape.ipf.*`` keys and the deployment data the certificate needs (docs/scenario.md)."""

    method: FieldMethod = FieldMethod.AUTO
    degree: Optional[int] = None          # exact: its degree (default 2 n_h); fit: the one degree to fit
    max_degree: int = 16
    fallback: Fallback = Fallback.NONE
    certify: bool = True
    band_m: Optional[float] = None
    samples: int = 400
    max_curve_distance_m: float = 0.01
    workspace: Optional[Workspace] = None
    workspace_margin_m: Optional[float] = None


@dataclass
class Attempt:
    """One candidate tried: method, degree, w_c, verdict and why."""

    method: str
    degree: int
    curve_weight: Optional[float]
    passed: bool
    zero_set_deviation_m: float
    reason: str = ""

    def summary(self) -> dict:
        return {"method": self.method, "degree": self.degree, "curve_weight": self.curve_weight,
                "passed": self.passed, "zero_set_deviation_m": self.zero_set_deviation_m, "reason": self.reason}


@dataclass
class FieldChoice:
    """The deployment field chosen for one curve and how (summary JSON ``ipf``)."""

    field: Any
    method: str                            # "exact", "fit" or "signed_distance"
    workspace: Workspace
    band_m: float
    certificate: Optional[Certificate]
    attempts: list[Attempt] = field(default_factory=list)
    fallback_used: bool = False
    log: list[str] = field(default_factory=list)

    @property
    def certified(self) -> bool:
        return self.certificate is not None and self.certificate.certified

    @property
    def descriptor(self) -> FieldDescriptor:
        return FieldDescriptor.of(self.field)

    def describe(self) -> str:
        """One line for the start-up log."""
        f = self.field
        if self.method == "signed_distance":
            why = "shape.ipf.fallback: no IPF certifies" if self.fallback_used else "shape.ipf.method"
            return f"deployment field: signed distance to the EFD curve ({why}); workspace {self.workspace.describe()}"
        cert = ("certified" if self.certified else "NOT certified (shape.ipf.certify: false)")
        inv = f", invariance {self.certificate.invariance}" if self.certificate is not None else ""
        return (f"deployment field: IPF {self.method} degree {f.degree}, zero set within {f.max_curve_distance:.1e} m "
                f"of the curve, {cert} over the {self.workspace.describe()} (band {self.band_m:.3g} m{inv})")

    def summary(self) -> dict:
        f = self.field
        return {"method": self.method, "degree": int(f.degree), "terms": [[i, j, a] for i, j, a in f.terms()],
                "max_curve_distance_m": float(f.max_curve_distance), "certified": self.certified,
                "fallback_used": self.fallback_used, "band_m": self.band_m,
                "workspace": self.workspace.as_dict(),
                "certificate": self.certificate.summary() if self.certificate is not None else None,
                "attempts": [a.summary() for a in self.attempts]}


def default_band(curve: EFD, max_curve_distance_m: float) -> float:
    """b = min(reach/2, max(3 × max_curve_distance_m, 0.03 R)) [m]."""
    c = np.array([curve.a0, curve.c0])
    R = float(np.max(np.linalg.norm(curve.sample(512) - c, axis=1)))
    return float(min(0.5 * curve_reach(curve), max(3.0 * max_curve_distance_m, 0.03 * R)))


def _candidates(curve: EFD, st: FieldSettings) -> list[tuple[str, int, Optional[float]]]:
    """(method, degree, w_c) in the order tried; a given ``degree`` is the only degree tried."""
    exact = [("exact", int(st.degree or 2 * curve.n_h), None)]
    degrees = [int(st.degree)] if st.degree is not None else list(range(4, st.max_degree + 1, 2))
    fits = [("fit", d, w) for d in degrees for w in FIT_CURVE_WEIGHTS]
    return {"exact": exact, "fit": fits, "auto": exact + fits}[st.method]


def build_field(curve: EFD, settings: FieldSettings, starts: np.ndarray, orbits: Optional[OrbitSpec]) -> FieldChoice:
    """Choose and certify the deployment field of ``curve`` for robots starting at ``starts`` (N, 2) [m].

    ``orbits`` (for (C4)): its ``eps`` is the relative ``deployment.grad_eps``; each candidate
    scales it by its smallest |∇H| on the curve, as :meth:`DeploymentReference.start` does.
    Raises ScenarioError("shape.ipf", ...) when no candidate passes and no fallback is set.
    Results are cached per process (the same inputs give the same choice).
    """
    st_arr = np.array(starts, dtype=float).reshape(-1, 2)
    key = (_curve_key(curve), settings, st_arr.tobytes(), orbits)
    hit = _CHOICE_CACHE.get(key)
    if hit is not None:
        return hit
    choice = _build(curve, settings, st_arr, orbits)
    if len(_CHOICE_CACHE) > 32:
        _CHOICE_CACHE.clear()
    _CHOICE_CACHE[key] = choice
    return choice


_CHOICE_CACHE: dict[tuple, FieldChoice] = {}


def _build(curve: EFD, st: FieldSettings, starts: np.ndarray, orbits: Optional[OrbitSpec]) -> FieldChoice:
    pr = CurveProjector(curve)
    ws = st.workspace or Workspace.around(curve, starts, st.workspace_margin_m)
    band = float(st.band_m) if st.band_m is not None else default_band(curve, st.max_curve_distance_m)
    if st.method == FieldMethod.SIGNED_DISTANCE:
        return FieldChoice(SignedDistanceField(pr), "signed_distance", ws, band, None)
    attempts: list[Attempt] = []
    certs: list[tuple[Attempt, Optional[Certificate]]] = []
    for method, deg, wc in _candidates(curve, st):
        try:
            ipf = (fit_ipf(curve, degree=deg, samples=st.samples) if method == "exact"
                   else fit_ipf_distance(curve, deg, ws, pr, curve_weight=float(wc)))
        except (ValueError, np.linalg.LinAlgError) as exc:
            attempts.append(Attempt(method, deg, wc, False, math.inf, f"fit failed: {exc}"))
            continue
        dev = zero_set_deviation(ipf, pr)
        if not dev <= st.max_curve_distance_m:
            attempts.append(Attempt(method, deg, wc, False, dev, f"the zero set misses the curve by {dev:.3g} m "
                                                                  f"(limit max_curve_distance_m = {st.max_curve_distance_m:g})"))
            continue
        if not st.certify:
            attempts.append(Attempt(method, deg, wc, True, dev, "not certified (shape.ipf.certify: false)"))
            return FieldChoice(ipf, method, ws, band, None, attempts)
        orb = orbits
        if orb is not None:
            from .deployment import gradient_scale
            orb = OrbitSpec(orb.lambda1, orb.eps * gradient_scale(ipf, curve), orb.force_max, orb.dt, orb.time_limit_s)
        cert = certify_ipf(ipf, pr, ws, starts, band, orbits=orb, stop_early=True)
        att = Attempt(method, deg, wc, cert.certified, dev, cert.reason())
        attempts.append(att)
        certs.append((att, cert))
        if cert.certified:
            cert.zero_set_deviation_m = dev
            return FieldChoice(ipf, method, ws, band, cert, attempts)
    if st.fallback == Fallback.SIGNED_DISTANCE:
        why = _why_not(attempts)
        choice = FieldChoice(SignedDistanceField(pr), "signed_distance", ws, band, None, attempts, fallback_used=True)
        choice.log.append(f"no IPF certifies ({why}): using shape.ipf.fallback signed_distance")
        return choice
    raise ScenarioError("shape.ipf", f"no IPF certifies over the workspace ({ws.describe()}): {_why_not(attempts)}; "
                                     "set shape.ipf.fallback: signed_distance to deploy on the signed distance "
                                     "to the curve instead")


def _why_not(attempts: list[Attempt]) -> str:
    """The exact IPF's reason (where its spurious zero set is) and the best fit's, in one clause."""
    parts = []
    ex = [a for a in attempts if a.method == "exact"]
    if ex:
        parts.append(f"exact degree {ex[0].degree}: {ex[0].reason}")
    fits = [a for a in attempts if a.method == "fit"]
    if fits:
        best = min(fits, key=lambda a: (a.reason.startswith("the zero set misses"), a.zero_set_deviation_m))
        parts.append(f"{len(fits)} fits up to degree {max(a.degree for a in fits)}, e.g. degree {best.degree}: "
                     f"{best.reason}")
    return "; ".join(parts) if parts else "no candidate"


__all__ = ["SignedDistanceField", "FieldDescriptor", "field_from_descriptor", "FieldSettings", "FieldChoice",
           "Attempt", "build_field", "default_band", "METHODS", "FALLBACKS"]
