"""Scenario files (YAML): one format for the batch simulator and the nodes.

Every key is declared once, typed, in :mod:`sections` (the schema; the table of
``docs/scenario.md`` is checked against it) and validated once, at load, by
:func:`schema.load`: an unknown key, a missing required key, a wrong length or
a non-finite number raises :class:`~.errors.ScenarioError` naming the dotted
key. What needs the maths follows here: a contour that is not closed or
crosses itself, a time-varying shape that crosses itself, an IPF whose zero
set misses the curve, the load-time bounds of :mod:`bounds`, and a deployment
field that cannot be certified over the workspace (``shape.ipf``, :mod:`field`).
:class:`Scenario` holds typed sections only; nothing downstream re-reads YAML.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping, Optional

import numpy as np

from .deployment import DeploymentParams
from .efd import EFD, DynamicEFD, fit_efd, read_contour_csv, self_intersection, validate_contour
from .enums import CompareWith, Fallback, FieldMethod
from .errors import ScenarioError
from .certify import OrbitSpec, Workspace
from .field import FieldChoice, FieldSettings, build_field
from .ipf import IPF, fit_ipf
from .kinematic import KinematicGains
from .leader_relay import LeaderAccess, leader_access
from .limits import RobotLimits
from .schema import load
from .sections import LeaderSpec, ScenarioFile, ShapeSection
from .torque import TorqueGains
from .ugv import UGVParams
from .bounds import check_bounds


@dataclass(frozen=True)
class ShapeSpec:
    """The formation shape: EFDs about the leader (centre 0, 0) and their variation."""

    dynamic: DynamicEFD
    ipf_degree: int
    ipf_samples: int
    ipf_max_curve_distance: float
    source: str
    ipf_method: FieldMethod = FieldMethod.AUTO
    ipf_max_degree: int = 16
    ipf_fallback: Fallback = Fallback.NONE
    ipf_certify: bool = True
    ipf_band_m: Optional[float] = None
    ipf_degree_given: bool = False

    @property
    def n_h(self) -> int:
        return self.dynamic.n_h


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: the typed sections (``spec``) and what the run derives from them."""

    name: str
    description: str
    path: Optional[Path]
    dt: float
    case: int
    seed: int
    shape: ShapeSpec
    leader: LeaderSpec
    robot_names: tuple[str, ...]
    initial_poses: np.ndarray
    ugv: UGVParams
    friction: tuple[float, float]
    disturbance: bool
    deployment: DeploymentParams
    deployment_gains: KinematicGains
    tolerance_m: float
    time_limit_s: float
    tvf_duration_s: float
    tvf_gains: KinematicGains
    torque: TorqueGains
    case1_servo: tuple[float, float]
    compare_with: CompareWith
    spec: ScenarioFile
    workspace: Optional[Workspace] = None          # deployment.workspace (None: Workspace.around the starts)
    workspace_margin_m: Optional[float] = None     # deployment.workspace.margin_m
    allow_partial: bool = False                    # deployment.allow_partial
    network: Optional[LeaderAccess] = None         # network.* (issue #12): who hears the leader; None: all
    # --- #13 (nodes): limits, error bound, footprint (core/limits.py, core/bounds.py) ---
    limits: RobotLimits = RobotLimits()
    max_error_m: float = math.inf          # tvf.max_error_m: a Task-2 error beyond it fails the run as diverged
    footprint_radius_m: float = 0.0        # robots.footprint_radius_m

    @property
    def n_robots(self) -> int:
        return len(self.robot_names)

    def with_case(self, case: int) -> "Scenario":
        if case not in (1, 2):
            raise ScenarioError("case", f"must be 1 or 2, got {case!r}")
        return replace(self, case=case)


def _base_efd(sh: ShapeSection, base_dir: Optional[Path]) -> tuple[EFD, str]:
    """The t = 0 EFDs about (0, 0): given (``shape.efd``) or fitted by (2) to ``shape.points_file``."""
    if sh.efd is not None:
        e = sh.efd
        return EFD(0.0, 0.0, np.array(e.A), np.array(e.B), np.array(e.C), np.array(e.D)), "efd"
    rel = sh.points_file
    path = Path(rel) if Path(rel).is_absolute() or base_dir is None else base_dir / rel
    pts = read_contour_csv(path, "shape.points_file")
    validate_contour(pts, "shape.points_file")
    try:
        fitted = fit_efd(pts, sh.n_h, m_s=None if sh.samples is None else int(sh.samples),
                         parametrisation=sh.parametrisation.value)
    except ValueError as exc:
        raise ScenarioError("shape.n_h", str(exc)) from None
    return fitted.translated(0.0, 0.0), f"points:{path.name}"


def _shape(sh: ShapeSection, base_dir: Optional[Path], tvf_duration: float) -> ShapeSpec:
    """The shape of the typed ``shape`` section; the curve must stay simple and closed over Task 2."""
    base, source = _base_efd(sh, base_dir)
    dynamic = DynamicEFD(base, {k: list(v) for k, v in sh.time_variation.given().items()})
    for t in np.linspace(0.0, tvf_duration, 41):
        efd = dynamic.at(float(t))
        if not all(math.isfinite(x) for v in (efd.A, efd.B, efd.C, efd.D) for x in v):
            raise ScenarioError("shape.time_variation", f"non-finite EFD at t={t:g} s")
        if self_intersection(efd.sample(400)) is not None:
            where = "shape.time_variation" if t > 0 else ("shape.efd" if source == "efd" else "shape.n_h")
            raise ScenarioError(where, f"the formation curve crosses itself at t={t:g} s")
    ipf = sh.ipf
    return ShapeSpec(dynamic, 2 * sh.n_h if ipf.degree is None else ipf.degree, int(ipf.samples),
                     ipf.max_curve_distance_m, source, ipf_method=ipf.method, ipf_max_degree=ipf.max_degree,
                     ipf_fallback=ipf.fallback, ipf_certify=ipf.certify, ipf_band_m=ipf.band_m,
                     ipf_degree_given=ipf.degree is not None)


def read_yaml(source: str | Path | Mapping[str, Any]) -> tuple[Any, Optional[Path]]:
    """The raw mapping of a YAML path (ScenarioError "scenario" naming a missing file or bad YAML), or ``source``."""
    import yaml

    if isinstance(source, Mapping):
        return dict(source), None
    path = Path(source)
    if not path.is_file():
        raise ScenarioError("scenario", f"no such file: {path}")
    try:
        return yaml.safe_load(path.read_text()), path
    except yaml.YAMLError as exc:
        raise ScenarioError("scenario", f"not valid YAML: {str(exc).splitlines()[0]}") from None


def load_scenario(source: str | Path | Mapping[str, Any], case: Optional[int] = None,
                  deployment_field: bool = True) -> Scenario:
    """Parse and validate a scenario from a YAML path or an already-loaded mapping.

    ``case`` overrides the file's. ``deployment_field``: also choose and certify the
    Task-1 deployment field for the initial poses (:func:`build_deployment_field`,
    cached per process, so the simulator's later call is free): a field that cannot
    be certified and has no fallback is a bad scenario here, before anything runs.
    The graph's nodes pass False (only the shape broadcaster needs the field, and
    builds it itself).
    """
    raw, path = read_yaml(source)
    if case is not None and isinstance(raw, Mapping):
        raw = {**raw, "case": case}
    spec = load(ScenarioFile, raw, "")
    shape = _shape(spec.shape, path.parent if path else None, spec.tvf.duration_s)
    rb, dep, tq = spec.robots, spec.deployment, spec.torque
    workspace, ws_margin = dep.workspace
    sc = Scenario(
        name=spec.name if spec.name is not None else (path.stem if path else "scenario"),
        description=spec.description, path=path, dt=spec.dt, case=spec.case, seed=spec.seed, shape=shape,
        leader=spec.leader, robot_names=rb.robot_names, initial_poses=np.array(rb.initial_poses, dtype=float),
        ugv=rb.params, friction=(rb.friction.v, rb.friction.w), disturbance=rb.disturbance,
        deployment=dep.params(), deployment_gains=dep.gains, tolerance_m=dep.tolerance_m,
        time_limit_s=dep.time_limit_s, tvf_duration_s=spec.tvf.duration_s, tvf_gains=spec.tvf.gains, torque=tq,
        case1_servo=tq.K4 if spec.case1.servo_gain is None else spec.case1.servo_gain,
        compare_with=spec.compare_with, spec=spec, workspace=workspace, workspace_margin_m=ws_margin,
        allow_partial=dep.allow_partial, limits=rb.limits, footprint_radius_m=rb.footprint,
        network=leader_access(spec.network.leader_access, spec.network.neighbours, rb.robot_names))
    sc = check_bounds(sc)       # dt, step count, poses, expressions over their range, the error bound
    if deployment_field:
        hover = spec.leader.hover_point
        build_deployment_field(sc, deployment_curve(shape, hover[:2], float(hover[3])))
    return sc


def deployment_curve(shape: ShapeSpec, center: np.ndarray, psi: float) -> EFD:
    """The Task-1 curve: the t = 0 shape about the hovering leader, rotated by its yaw (25)."""
    return shape.dynamic.at(0.0).rotated(psi).translated(float(center[0]), float(center[1]))


def field_settings(sc: Scenario) -> FieldSettings:
    """The shape.ipf.* and deployment.workspace keys of ``sc`` as :class:`field.FieldSettings`."""
    sh = sc.shape
    return FieldSettings(method=sh.ipf_method, degree=sh.ipf_degree if sh.ipf_degree_given else None,
                         max_degree=sh.ipf_max_degree, fallback=sh.ipf_fallback, certify=sh.ipf_certify,
                         band_m=sh.ipf_band_m, samples=sh.ipf_samples, max_curve_distance_m=sh.ipf_max_curve_distance,
                         workspace=sc.workspace, workspace_margin_m=sc.workspace_margin_m)


def build_deployment_field(sc: Scenario, curve: EFD) -> FieldChoice:
    """The certified deployment field of the Task-1 ``curve`` for the scenario's initial poses (:mod:`field`).

    ScenarioError("shape.ipf", ...) when no IPF certifies and no fallback is set.
    """
    dep = sc.deployment
    orbits = OrbitSpec(dep.lambda1, dep.grad_eps, dep.force_max, sc.dt, sc.time_limit_s)
    return build_field(curve, field_settings(sc), sc.initial_poses[:, :2], orbits)


def build_ipf(shape: ShapeSpec, curve: EFD) -> IPF:
    """Exact IPF of the deployment curve; ScenarioError if its zero set misses the curve."""
    try:
        ipf = fit_ipf(curve, degree=shape.ipf_degree, samples=shape.ipf_samples)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ScenarioError("shape.ipf", f"IPF fit failed: {exc}") from None
    if not ipf.max_curve_distance <= shape.ipf_max_curve_distance:
        raise ScenarioError("shape.ipf", f"the IPF zero set misses the curve by {ipf.max_curve_distance:.3g} m "
                                         f"(limit max_curve_distance_m = {shape.ipf_max_curve_distance:g})")
    return ipf
