"""Certificate that an IPF (5) deploys robots onto the EFD curve (1) from a workspace, by (16)-(22).

What is proved. Let W be the workspace box, C the curve, s the signed distance
to C (positive outside, :mod:`projection`), b the band half-width and
D = {p ∈ W : s(p) ≤ −b} the deep interior. The deployment particle moves with
F = −λ₁ H ∇H / (|∇H|² + ε²), clipped to ``force_max`` (22): a positive multiple
of −∇H where H > 0 and of +∇H where H < 0, so its orbits are those of the
gradient flow descending H outside the zero set and ascending it inside. The
certificate holds when, on every box of a quadtree cover of W:

(C1) sign: H > 0 on boxes outside the curve and H < 0 on boxes inside it,
     for every box that does not meet the band {|s| < b} (so every zero of H
     in W lies within b + one box diagonal of C: no spurious branch);
(C2) no stationary point outside the deep interior: on every box not inside
     D, ∂H/∂u or ∂H/∂v keeps one sign (∇H ≠ 0), so the flow has no
     equilibrium there, in the band included. With (C1) the zero set in the
     band is one closed curve around C (an extra oval, or a second parallel
     branch, would enclose an extremum of H, i.e. a point where ∇H = 0);
(C3) no trap inside: on every box inside D, ∇H ≠ 0 as in (C2), or the
     Laplacian of H, or a second directional derivative of H along one of 8
     directions (0°, 22.5°, ..., 157.5°), is > 0 on the whole box, so the
     Hessian is nowhere negative semi-definite and H has no local maximum there. Local
     minima of H (repelling for the ascending flow) and saddles (a stable
     manifold of measure zero) are allowed inside and counted;
(C4) invariance: for every start p₀ outside C, the connected component of
     {H ≤ H(p₀)} holding p₀ stays inside W (checked on a raster of cells with
     the Bernstein lower bound of H: the 8-connected union of cells whose
     bound is ≤ H(p₀) around p₀ holds no cell reaching out of W), so a
     descending orbit from a start never leaves W. Where that is not proved
     (anisotropic fields: the sublevel sets of the thin ellipse's quadric
     reach far along its axis), the particle orbit of that start, which is a
     function of the start alone, is integrated with the deployment's own RK4
     (``integrate_particles``) and must enter the band within the time limit
     without leaving W (``invariance: integrated``).

Then every orbit from a start outside C decreases H without stopping inside
the compact sublevel set it cannot leave, hence converges to the zero set,
which is the branch around C; every orbit from inside ascends H in the region
bounded by that branch and, apart from starts on a stable manifold of an
interior minimum or saddle (measure zero), converges to it too.

How it is proved. H is a bivariate polynomial; on a box [u₀, u₁] × [v₀, v₁]
(scaled coordinates) it is rewritten in the tensor Bernstein basis of degree
(d, d) after the affine substitution u = u₀ + (u₁ − u₀)σ, v = v₀ + (v₁ − v₀)τ;
the range of H over the box lies between the smallest and the largest
Bernstein coefficient (convex-hull property). The same is done for ∂H/∂u,
∂H/∂v and the directional second derivatives (all linear in the coefficient
matrix). A box whose test is not proved is split in four, down to a smallest
size (a box diagonal ≤ b/2 near the curve, ``min_box_m`` elsewhere); a box
still unproved at that size is a failure, reported with its centre (e.g.
"H < 0 near (x, y), outside the curve": a spurious zero set). A relative
margin of 1e-9 of the largest Bernstein coefficient guards against rounding.
The side of a box (inside or outside C) and whether it meets the band come
from the true signed distance at its centre and its half-diagonal r: a box
with |s(centre)| ≥ b + r lies entirely on one side, beyond the band.

Not proved, measured: the zero-set deviation (curve samples projected onto
the zero set by Newton along ∇H and back onto the curve), reported as
``zero_set_deviation_m``; the caller compares it with
``shape.ipf.max_curve_distance_m``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .efd import TWO_PI
from .ipf import IPF
from .bernstein import _bernstein_bounds, _coeff_matrices
from .projection import CurveProjector
from .workspace import Workspace, curve_reach

ROUNDING_MARGIN = 1e-9


@dataclass(frozen=True)
class OrbitSpec:
    """What (C4) needs to integrate particle orbits: the law (22) and the Task-1 time limit."""

    lambda1: float
    eps: float
    force_max: float
    dt: float
    time_limit_s: float


@dataclass
class Certificate:
    """Result of :func:`certify_ipf`; ``certified`` is the conjunction of (C1)-(C4) and the deviation check."""

    certified: bool
    workspace: Workspace
    band_m: float
    boxes: int
    failures: list[str] = field(default_factory=list)
    spurious_zero_near: list[tuple[float, float]] = field(default_factory=list)
    stationary_near: list[tuple[float, float]] = field(default_factory=list)
    interior_critical_boxes: int = 0
    zero_set_deviation_m: float = float("nan")
    zero_set_within_m: float = float("nan")
    invariance: str = ""
    starts_integrated: int = 0

    def summary(self) -> dict:
        """JSON-ready record (run summary ``ipf.certificate``)."""
        return {"certified": self.certified, "workspace": self.workspace.as_dict(), "band_m": self.band_m,
                "boxes": self.boxes, "failures": list(self.failures),
                "spurious_zero_near": [list(p) for p in self.spurious_zero_near],
                "stationary_near": [list(p) for p in self.stationary_near],
                "interior_critical_boxes": self.interior_critical_boxes,
                "zero_set_deviation_m": self.zero_set_deviation_m, "zero_set_within_m": self.zero_set_within_m,
                "invariance": self.invariance, "starts_integrated": self.starts_integrated}

    def reason(self) -> str:
        """One line saying why it failed (empty when certified)."""
        return "; ".join(self.failures[:3]) + (f" (+{len(self.failures) - 3} more)" if len(self.failures) > 3 else "")


def zero_set_deviation(ipf: IPF, projector: CurveProjector, samples: int = 1000) -> float:
    """Largest distance between curve samples and the zero set, both ways [m] (inf: no zero set reached).

    Each sample is projected onto the zero set by 20 Newton steps along ∇H (:meth:`IPF.project`);
    the distance moved and the true distance of the landing point back to the curve are both
    counted. A landing point where H is not zero (no zero set nearby) makes it inf.
    """
    chk = projector.curve.point(TWO_PI * (np.arange(samples) + 0.5) / samples).T
    z = ipf.project(chk)
    there = np.linalg.norm(z - chk, axis=1)
    if not np.all(np.isfinite(z)):
        return math.inf
    h = np.abs(ipf.value(z))
    if np.any(h > 1e-9 * max(1.0, float(np.max(np.abs(ipf.value(chk)))))):
        return math.inf                 # Newton did not reach a zero (no zero set nearby)
    back = projector.distance(z)
    dev = np.maximum(there, back)
    return float(np.max(dev)) if np.all(np.isfinite(dev)) else math.inf


def _invariance(mats: np.ndarray, ipf: IPF, projector: CurveProjector, ws: Workspace, starts: np.ndarray,
                raster: int) -> np.ndarray:
    """(C4) by sublevel sets: per start, True when its component of {H <= H(p0)} is proved inside W.

    A raster of ``raster`` × ``raster`` cells covers W's bounding box; a cell is open for
    p0 when the Bernstein lower bound of H on it is <= H(p0). The component of p0 lies in
    the 8-connected union of open cells holding p0; it is proved inside W when that union
    holds no cell reaching out of W. Starts inside the curve (s < 0) are True (they ascend
    H inside the zero-set branch around the curve).
    """
    from scipy import ndimage

    st = np.array(starts, dtype=float, ndmin=2).reshape(-1, 2)
    ok = np.ones(len(st), dtype=bool)
    if not st.size:
        return ok
    h0 = ipf.value(st)
    outside = projector.signed_distance(st) > 0
    if not np.any(outside):
        return ok
    bx0, bx1, by0, by1 = ws.bounds
    wx, wy = (bx1 - bx0) / raster, (by1 - by0) / raster
    X0, Y0 = np.meshgrid(bx0 + wx * np.arange(raster), by0 + wy * np.arange(raster))   # [row = y, col = x]
    x0, y0 = X0.ravel(), Y0.ravel()
    s, cx, cy = ipf.scale, float(ipf.center[0]), float(ipf.center[1])
    lo = np.empty(len(x0))
    for k in range(0, len(x0), 2048):
        sl = slice(k, k + 2048)
        n = len(x0[sl])
        lo[sl] = _bernstein_bounds(mats[:1], (x0[sl] - cx) / s, np.full(n, wx / s), (y0[sl] - cy) / s,
                                   np.full(n, wy / s))[0][:, 0]
    lo = lo.reshape(raster, raster)
    _, inside = ws.classify_boxes(x0, y0, np.full(len(x0), wx), np.full(len(x0), wy))
    exit_cell = ~inside.reshape(raster, raster)
    structure = np.ones((3, 3), dtype=bool)
    for n in np.flatnonzero(outside):
        p, h = st[n], h0[n]
        labels, _ = ndimage.label(lo <= h, structure=structure)
        i = min(max(int((p[1] - by0) / wy), 0), raster - 1)
        j = min(max(int((p[0] - bx0) / wx), 0), raster - 1)
        lab = labels[i, j]
        ok[n] = not (lab and np.any(exit_cell & (labels == lab)))
    return ok


def _orbits_stay(ipf: IPF, projector: CurveProjector, ws: Workspace, starts: np.ndarray, band: float,
                 spec: OrbitSpec) -> list[str]:
    """(C4) by integration: each orbit enters the band within the time limit without leaving W."""
    from .deployment import integrate_particles

    steps = int(math.ceil(spec.time_limit_s / spec.dt))
    path = integrate_particles(ipf, starts, spec.lambda1, spec.eps, spec.force_max, spec.dt, steps)
    lines = []
    for n in range(path.shape[1]):
        inside = ws.contains(path[:, n])
        near = projector.distance(path[:, n]) < band
        first_near = int(np.argmax(near)) if near.any() else steps + 1
        left = np.flatnonzero(~inside[:first_near])
        p0 = path[0, n]
        if left.size:
            q = path[left[0], n]
            lines.append(f"the orbit of the start ({p0[0]:.2f}, {p0[1]:.2f}) leaves the workspace at ({q[0]:.2f}, {q[1]:.2f})")
        elif not near.any():
            q = path[-1, n]
            lines.append(f"the orbit of the start ({p0[0]:.2f}, {p0[1]:.2f}) is still {projector.distance(q):.3g} m "
                         f"from the curve after {spec.time_limit_s:g} s")
    return lines


def certify_ipf(ipf: IPF, projector: CurveProjector, workspace: Workspace, starts: np.ndarray,
                band_m: float, min_box_m: Optional[float] = None, max_boxes: int = 60000,
                initial_split: int = 8, raster: int = 128, max_report: int = 5,
                orbits: Optional[OrbitSpec] = None, stop_early: bool = False) -> Certificate:
    """Check (C1)-(C4) of the module docstring over ``workspace`` for robots starting at ``starts`` (N, 2) [m].

    ``band_m``: half-width b of the band about the curve where H's sign is not
    checked [m]; boxes meeting the band are split down to b/2, boxes failing a
    test down to ``min_box_m`` (default min(b/8, 1/256 of the workspace half-size)).
    ``orbits``: when the sublevel argument of (C4) does not prove a start, its
    particle orbit is integrated (:func:`deployment.integrate_particles`) and must
    enter the band within ``orbits.time_limit_s`` without leaving W. ``stop_early``:
    return at the first failed box (a search over candidate fits needs only the verdict).
    """
    b = float(band_m)
    ws = workspace
    fine = 0.5 * b
    smallest = float(min_box_m) if min_box_m is not None else min(0.25 * fine, ws.half_size / 256.0)
    mats = _coeff_matrices(ipf)
    s = ipf.scale
    cx, cy = float(ipf.center[0]), float(ipf.center[1])
    st = np.array(starts, dtype=float, ndmin=2).reshape(-1, 2)
    cert = Certificate(False, ws, b, 0)
    if st.size and not np.all(ws.contains(st)):
        out = st[~ws.contains(st)][0]
        cert.failures.append(f"start ({out[0]:.2f}, {out[1]:.2f}) is outside the workspace ({ws.describe()})")
    bx0, bx1, by0, by1 = ws.bounds
    nx = initial_split
    gx = np.linspace(bx0, bx1, nx + 1)
    gy = np.linspace(by0, by1, nx + 1)
    X0, Y0 = np.meshgrid(gx[:-1], gy[:-1])
    boxes = np.column_stack([X0.ravel(), Y0.ravel(), np.full(nx * nx, gx[1] - gx[0]), np.full(nx * nx, gy[1] - gy[0])])
    failed_sign: list[np.ndarray] = []
    failed_stat: list[np.ndarray] = []
    band_diag = 0.0
    eval_count = 0
    while len(boxes):
        meets, _ = ws.classify_boxes(*boxes.T)
        boxes = boxes[meets]
        if not len(boxes):
            break
        if eval_count + len(boxes) > max_boxes:
            cen = boxes[:, :2] + 0.5 * boxes[:, 2:]
            sd = projector.signed_distance(cen)
            wrong = (np.abs(sd) > b) & (np.sign(ipf.value(cen)) != np.sign(sd))
            pick = cen[wrong][:max_report] if wrong.any() else cen[:max_report]
            where = ", ".join(f"({p[0]:.2f}, {p[1]:.2f})" for p in pick[:3])
            if wrong.any():
                cert.spurious_zero_near = [(float(p[0]), float(p[1])) for p in pick]
                cert.failures.append(f"H has the wrong sign (a spurious zero set) near {where} (certification stopped "
                                     f"after {max_boxes} boxes)")
            else:
                cert.failures.append(f"certification budget of {max_boxes} boxes exhausted, unresolved near {where}")
            break
        eval_count += len(boxes)
        x0, y0, wx, wy = boxes.T
        cen = np.column_stack([x0 + 0.5 * wx, y0 + 0.5 * wy])
        r = 0.5 * np.hypot(wx, wy)
        sd = projector.signed_distance(cen)
        outside = sd >= b + r                    # s is 1-Lipschitz: s >= b on the whole box
        deep = sd <= -(b + r)
        in_band = ~outside & ~deep               # the box meets the band {|s| < b}
        bu0, bhu, bv0, bhv = (x0 - cx) / s, wx / s, (y0 - cy) / s, wy / s
        lo, hi = _bernstein_bounds(mats[:3], bu0, bhu, bv0, bhv)
        margin = ROUNDING_MARGIN * np.maximum(np.abs(lo), np.abs(hi)).max(axis=1)
        pos = lo > margin[:, None]
        neg = hi < -margin[:, None]
        grad_ok = pos[:, 1] | neg[:, 1] | pos[:, 2] | neg[:, 2]
        no_max = grad_ok.copy()
        need = deep & ~grad_ok
        if np.any(need):
            lo2, hi2 = _bernstein_bounds(mats[3:], bu0[need], bhu[need], bv0[need], bhv[need])
            m2 = ROUNDING_MARGIN * np.maximum(np.abs(lo2), np.abs(hi2)).max(axis=1)
            no_max[need] = np.any(lo2 > m2[:, None], axis=1)
        sign_ok = np.where(outside, pos[:, 0], np.where(deep, neg[:, 0], True))      # (C1)
        stat_ok = np.where(deep, no_max, grad_ok)                                    # (C2), (C3)
        ok = sign_ok & stat_ok
        size = np.maximum(wx, wy)
        split = (in_band & (size > fine)) | (~ok & (size > smallest))
        final = ~split
        if np.any(final & in_band):
            band_diag = max(band_diag, float(np.max(2.0 * r[final & in_band])))
        cert.interior_critical_boxes += int(np.sum(final & deep & ~grad_ok & no_max))
        bad = final & ~ok
        if np.any(bad & ~sign_ok):
            failed_sign.append(cen[bad & ~sign_ok])
        if np.any(bad & sign_ok & ~stat_ok):
            failed_stat.append(cen[bad & sign_ok & ~stat_ok])
        if stop_early and (failed_sign or failed_stat):
            break
        sb = boxes[split]
        hx, hy = 0.5 * sb[:, 2], 0.5 * sb[:, 3]
        boxes = np.vstack([np.column_stack([sb[:, 0] + ox * hx, sb[:, 1] + oy * hy, hx, hy])
                           for ox in (0, 1) for oy in (0, 1)]) if len(sb) else np.empty((0, 4))
    cert.boxes = eval_count
    cert.zero_set_within_m = b + band_diag
    fs = np.vstack(failed_sign) if failed_sign else np.empty((0, 2))
    fst = np.vstack(failed_stat) if failed_stat else np.empty((0, 2))
    if len(fs):
        hv = ipf.value(fs)
        sdv = projector.signed_distance(fs)
        wrong = np.sign(hv) != np.sign(sdv)
        pick = fs[np.argsort(~wrong, kind="stable")][:max_report]
        cert.spurious_zero_near = [(float(p[0]), float(p[1])) for p in pick]
        where = ", ".join(f"({p[0]:.2f}, {p[1]:.2f})" for p in pick[:3])
        kind = "H has the wrong sign (a spurious zero set)" if wrong.any() else "H not proved sign-definite"
        cert.failures.append(f"{kind} in {len(fs)} box(es) beyond {b:.3g} m of the curve, near {where}")
    if len(fst):
        pick = fst[:max_report]
        cert.stationary_near = [(float(p[0]), float(p[1])) for p in pick]
        where = ", ".join(f"({p[0]:.2f}, {p[1]:.2f})" for p in pick[:3])
        cert.failures.append(f"the virtual force (22) may vanish (grad H = 0) in {len(fst)} box(es) near {where}")
    if stop_early and cert.failures:
        cert.certified = False
        return cert
    proved = _invariance(mats, ipf, projector, ws, st, raster)
    cert.invariance = "proved" if proved.all() else ("integrated" if orbits is not None else "not proved")
    if not proved.all():
        todo = st[~proved]
        if orbits is None:
            p = todo[0]
            cert.failures.append(f"the sublevel set of H at the start ({p[0]:.2f}, {p[1]:.2f}) is not proved to stay "
                                 f"inside the workspace ({len(todo)} start(s))")
        else:
            cert.failures += _orbits_stay(ipf, projector, ws, todo, b, orbits)
    cert.starts_integrated = int(np.sum(~proved)) if orbits is not None else 0
    cert.zero_set_deviation_m = zero_set_deviation(ipf, projector)
    cert.certified = not cert.failures
    return cert


__all__ = ["Workspace", "Certificate", "certify_ipf", "curve_reach", "zero_set_deviation"]
