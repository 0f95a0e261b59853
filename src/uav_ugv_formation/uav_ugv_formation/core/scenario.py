"""Scenario files (YAML): one format for the batch simulator and the nodes.

Every key is documented in ``docs/scenario.md``. Loading is strict: an unknown
key, a missing required key, a wrong length, a non-finite number, a contour
that is not closed or crosses itself, a time-varying shape that crosses
itself, an IPF whose zero set misses the curve, or a deployment field that
cannot be certified over the workspace (``shape.ipf``, :mod:`field`) raises
:class:`~.errors.ScenarioError` naming the dotted key.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from .deployment import DeploymentParams
from .efd import EFD, DynamicEFD, fit_efd, read_contour_csv, self_intersection, validate_contour
from .errors import ScenarioError
from .expr import Expression
from .certify import OrbitSpec, Workspace
from .field import FALLBACKS, METHODS, FieldChoice, FieldSettings, build_field
from .ipf import IPF, fit_ipf
from .kinematic import KinematicGains
from .leader_relay import LeaderAccess, parse_network
from .limits import RobotLimits
from .torque import TorqueGains
from .ugv import UGVParams
from .validate import check_keys, number
from .bounds import check_bounds, ros_name_problem

TOP_KEYS = {"name", "description", "dt", "case", "seed", "compare_with", "shape", "leader", "robots",
            "deployment", "tvf", "torque", "case1", "network"}


def _vector(value: Any, key: str, length: Optional[int] = None, positive: bool = False) -> np.ndarray:
    if not isinstance(value, Sequence) or isinstance(value, str):
        raise ScenarioError(key, f"expected a list of numbers, got {value!r}")
    if length is not None and len(value) != length:
        raise ScenarioError(key, f"expected {length} values, got {len(value)}")
    return np.array([number(v, f"{key}[{i}]", positive=positive) for i, v in enumerate(value)])


@dataclass(frozen=True)
class ShapeSpec:
    """The formation shape: EFDs about the leader (centre 0, 0) and their variation."""

    dynamic: DynamicEFD
    ipf_degree: int
    ipf_samples: int
    ipf_max_curve_distance: float
    source: str
    ipf_method: str = "auto"
    ipf_max_degree: int = 16
    ipf_fallback: str = "none"
    ipf_certify: bool = True
    ipf_band_m: Optional[float] = None
    ipf_degree_given: bool = False

    @property
    def n_h(self) -> int:
        return self.dynamic.n_h


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    path: Optional[Path]
    dt: float
    case: int
    seed: int
    shape: ShapeSpec
    leader: Mapping[str, Any]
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
    compare_with: str
    raw: Mapping[str, Any]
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
        from dataclasses import replace
        if case not in (1, 2):
            raise ScenarioError("case", f"must be 1 or 2, got {case!r}")
        return replace(self, case=case)


def _shape(cfg: Mapping[str, Any], base_dir: Optional[Path], tvf_duration: float) -> ShapeSpec:
    key = "shape"
    check_keys(cfg, key, {"n_h", "efd", "points_file", "parametrisation", "samples", "time_variation", "ipf"},
                {"n_h"})
    n_h = cfg["n_h"]
    if isinstance(n_h, bool) or not isinstance(n_h, int) or n_h < 1:
        raise ScenarioError("shape.n_h", f"must be an integer >= 1, got {n_h!r}")
    if ("efd" in cfg) == ("points_file" in cfg):
        raise ScenarioError("shape", "give exactly one of 'efd' or 'points_file'")
    if "efd" in cfg:
        check_keys(cfg["efd"], "shape.efd", {"A", "B", "C", "D"}, {"A", "B", "C", "D"})
        vec = {k: _vector(cfg["efd"][k], f"shape.efd.{k}", n_h) for k in "ABCD"}
        base = EFD(0.0, 0.0, vec["A"], vec["B"], vec["C"], vec["D"])
        source = "efd"
    else:
        rel = cfg["points_file"]
        if not isinstance(rel, str):
            raise ScenarioError("shape.points_file", "expected a file path")
        path = Path(rel) if Path(rel).is_absolute() or base_dir is None else base_dir / rel
        pts = read_contour_csv(path, "shape.points_file")
        validate_contour(pts, "shape.points_file")
        par = cfg.get("parametrisation", "arclength")
        if par not in ("arclength", "index"):
            raise ScenarioError("shape.parametrisation", f"must be 'arclength' or 'index', got {par!r}")
        samples = cfg.get("samples")
        m_s = None if samples is None else int(number(samples, "shape.samples", positive=True))
        if m_s is not None and m_s <= 2 * n_h:
            raise ScenarioError("shape.samples", f"needs more than 2·n_h = {2 * n_h} samples")
        try:
            fitted = fit_efd(pts, n_h, m_s=m_s, parametrisation=par)
        except ValueError as exc:
            raise ScenarioError("shape.n_h", str(exc)) from None
        base = fitted.translated(0.0, 0.0)
        source = f"points:{path.name}"
    variation: dict[str, list[Expression]] = {}
    tv = cfg.get("time_variation", {}) or {}
    check_keys(tv, "shape.time_variation", {"A", "B", "C", "D"})
    for letter, exprs in tv.items():
        k = f"shape.time_variation.{letter}"
        if not isinstance(exprs, Sequence) or isinstance(exprs, str) or len(exprs) != n_h:
            raise ScenarioError(k, f"expected a list of {n_h} expressions in t")
        variation[letter] = [Expression(e, f"{k}[{i}]") for i, e in enumerate(exprs)]
    dynamic = DynamicEFD(base, variation)
    ipf_cfg = cfg.get("ipf", {}) or {}
    check_keys(ipf_cfg, "shape.ipf", {"degree", "samples", "max_curve_distance_m", "method", "max_degree",
                                      "fallback", "certify", "band_m"})
    degree = ipf_cfg.get("degree", 2 * n_h)
    if isinstance(degree, bool) or not isinstance(degree, int) or degree < 1:
        raise ScenarioError("shape.ipf.degree", f"must be an integer >= 1, got {degree!r}")
    samples = int(number(ipf_cfg.get("samples", 400), "shape.ipf.samples", positive=True))
    tol = number(ipf_cfg.get("max_curve_distance_m", 0.01), "shape.ipf.max_curve_distance_m", positive=True)
    method = ipf_cfg.get("method", "auto")
    if method not in METHODS:
        raise ScenarioError("shape.ipf.method", f"must be one of {', '.join(METHODS)}, got {method!r}")
    max_degree = ipf_cfg.get("max_degree", 16)
    if isinstance(max_degree, bool) or not isinstance(max_degree, int) or not 2 <= max_degree <= 24:
        raise ScenarioError("shape.ipf.max_degree", f"must be an integer from 2 to 24, got {max_degree!r}")
    fallback = ipf_cfg.get("fallback", "none")
    if fallback not in FALLBACKS:
        raise ScenarioError("shape.ipf.fallback", f"must be one of {', '.join(FALLBACKS)}, got {fallback!r}")
    certify = ipf_cfg.get("certify", True)
    if not isinstance(certify, bool):
        raise ScenarioError("shape.ipf.certify", f"must be true or false, got {certify!r}")
    band = ipf_cfg.get("band_m")
    band = None if band is None else number(band, "shape.ipf.band_m", positive=True)
    # The shape must stay a simple closed curve over Task 2.
    for t in np.linspace(0.0, tvf_duration, 41):
        efd = dynamic.at(float(t))
        if not all(math.isfinite(x) for v in (efd.A, efd.B, efd.C, efd.D) for x in v):
            raise ScenarioError("shape.time_variation", f"non-finite EFD at t={t:g} s")
        hit = self_intersection(efd.sample(400))
        if hit is not None:
            where = "shape.time_variation" if t > 0 else ("shape.efd" if source == "efd" else "shape.n_h")
            raise ScenarioError(where, f"the formation curve crosses itself at t={t:g} s")
    return ShapeSpec(dynamic, degree, samples, tol, source, ipf_method=method, ipf_max_degree=max_degree,
                     ipf_fallback=fallback, ipf_certify=certify, ipf_band_m=band, ipf_degree_given="degree" in ipf_cfg)


def _workspace(cfg: Any) -> tuple[Optional[Workspace], Optional[float]]:
    """``deployment.workspace``: {center, radius} (a disc), {x, y} (a box) or {margin_m} (the default disc, wider)."""
    key = "deployment.workspace"
    if cfg is None:
        return None, None
    check_keys(cfg, key, {"center", "radius", "x", "y", "margin_m"})
    kinds = [k for k, keys in (("disc", ("center", "radius")), ("box", ("x", "y")), ("margin", ("margin_m",)))
             if any(x in cfg for x in keys)]
    if len(kinds) != 1:
        raise ScenarioError(key, "give {center, radius} (a disc), {x, y} (a box) or {margin_m}")
    if kinds[0] == "margin":
        return None, number(cfg["margin_m"], f"{key}.margin_m", nonneg=True)
    if kinds[0] == "disc":
        check_keys(cfg, key, {"center", "radius"}, {"center", "radius"})
        c = _vector(cfg["center"], f"{key}.center", 2)
        return Workspace.disc(c, number(cfg["radius"], f"{key}.radius", positive=True)), None
    check_keys(cfg, key, {"x", "y"}, {"x", "y"})
    x = _vector(cfg["x"], f"{key}.x", 2)
    y = _vector(cfg["y"], f"{key}.y", 2)
    if not (x[0] < x[1] and y[0] < y[1]):
        raise ScenarioError(key, f"needs x[0] < x[1] and y[0] < y[1], got x {list(x)}, y {list(y)}")
    return Workspace.box(float(x[0]), float(x[1]), float(y[0]), float(y[1])), None


def _kin_gains(cfg: Mapping[str, Any], key: str) -> KinematicGains:
    check_keys(cfg, key, {"K_x", "K_y", "K_theta", "K_v", "xi_w"}, {"K_x", "K_y", "K_theta", "K_v"})
    xi = cfg.get("xi_w", "off")
    if xi not in ("off", "paper"):
        raise ScenarioError(f"{key}.xi_w", f"must be 'off' or 'paper', got {xi!r}")
    return KinematicGains(*(number(cfg[k], f"{key}.{k}", positive=True) for k in ("K_x", "K_y", "K_theta", "K_v")),
                          xi_w=xi)


def load_scenario(source: str | Path | Mapping[str, Any], case: Optional[int] = None,
                  deployment_field: bool = True) -> Scenario:
    """Parse and validate a scenario from a YAML path or an already-loaded mapping.

    ``deployment_field``: also choose and certify the Task-1 deployment field for the
    initial poses (:func:`build_deployment_field`, cached per process, so the
    simulator's later call is free): a field that cannot be certified and has no
    fallback is a bad scenario here, before anything runs. The graph's nodes pass
    False (only the shape broadcaster needs the field, and builds it itself).
    """
    import yaml

    path: Optional[Path] = None
    if isinstance(source, Mapping):
        raw = dict(source)
    else:
        path = Path(source)
        if not path.is_file():
            raise ScenarioError("scenario", f"no such file: {path}")
        try:
            raw = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise ScenarioError("scenario", f"not valid YAML: {str(exc).splitlines()[0]}") from None
    check_keys(raw, "", TOP_KEYS, {"dt", "shape", "leader", "robots", "deployment", "tvf"})
    base_dir = path.parent if path else None
    dt = number(raw["dt"], "dt", positive=True)
    c = raw.get("case", 2) if case is None else case
    if c not in (1, 2):
        raise ScenarioError("case", f"must be 1 or 2, got {c!r}")
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ScenarioError("seed", f"must be an integer, got {seed!r}")

    tvf = raw["tvf"]
    check_keys(tvf, "tvf", {"duration_s", "gains", "max_error_m"}, {"duration_s", "gains"})
    tvf_duration = number(tvf["duration_s"], "tvf.duration_s", nonneg=True)
    tvf_gains = _kin_gains(tvf["gains"], "tvf.gains")

    shape = _shape(raw["shape"], base_dir, tvf_duration)

    leader = raw["leader"]
    check_keys(leader, "leader", {"model", "reference", "params", "gains", "remark_6_2", "substeps"},
                {"model", "reference"})
    from .quadrotor import leader_from_config
    leader0 = leader_from_config(leader, dt).state   # validates every leader key now, not at the first step

    robots = raw["robots"]
    check_keys(robots, "robots", {"count", "names", "initial_poses", "params", "friction", "disturbance",
                                  "limits", "footprint_radius_m"}, {"initial_poses"})
    poses_raw = robots["initial_poses"]
    if not isinstance(poses_raw, Sequence) or isinstance(poses_raw, str) or not poses_raw:
        raise ScenarioError("robots.initial_poses", "expected a list of [x, y, theta]")
    count = robots.get("count", len(poses_raw))
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 20:
        raise ScenarioError("robots.count", f"must be an integer from 1 to 20, got {count!r}")
    if len(poses_raw) != count:
        raise ScenarioError("robots.initial_poses", f"expected {count} poses (robots.count), got {len(poses_raw)}")
    poses = np.array([_vector(p, f"robots.initial_poses[{i}]", 3) for i, p in enumerate(poses_raw)])
    names = robots.get("names", [f"ugv{i + 1}" for i in range(count)])
    if (not isinstance(names, Sequence) or isinstance(names, str) or len(names) != count
            or not all(isinstance(n, str) for n in names) or len(set(names)) != count):
        raise ScenarioError("robots.names", f"expected {count} distinct names")
    for i, n in enumerate(names):
        problem = ros_name_problem(n)
        if problem:
            raise ScenarioError(f"robots.names[{i}]", f"{n!r} {problem}")
    params_cfg = robots.get("params", {}) or {}
    allowed = set(UGVParams.__dataclass_fields__)
    check_keys(params_cfg, "robots.params", allowed)
    ugv = UGVParams(**{k: number(v, f"robots.params.{k}", positive=k != "d", nonneg=k == "d")
                       for k, v in params_cfg.items()})
    fr = robots.get("friction", {"v": 0.1, "w": 0.12}) or {}
    check_keys(fr, "robots.friction", {"v", "w"})
    friction = (number(fr.get("v", 0.1), "robots.friction.v", nonneg=True),
                number(fr.get("w", 0.12), "robots.friction.w", nonneg=True))
    dist = robots.get("disturbance", True)
    if not isinstance(dist, bool):
        raise ScenarioError("robots.disturbance", "must be true or false")

    dep = raw["deployment"]
    check_keys(dep, "deployment", {"gains", "lambda1", "filter", "force_max", "grad_eps", "tolerance_m",
                                    "time_limit_s", "workspace", "allow_partial"},
               {"gains", "lambda1", "tolerance_m", "time_limit_s"})
    workspace, ws_margin = _workspace(dep.get("workspace"))
    allow_partial = dep.get("allow_partial", False)
    if not isinstance(allow_partial, bool):
        raise ScenarioError("deployment.allow_partial", f"must be true or false, got {allow_partial!r}")
    filt = dep.get("filter", {}) or {}
    check_keys(filt, "deployment.filter", {"omega", "zeta"})
    dparams = DeploymentParams(
        lambda1=number(dep["lambda1"], "deployment.lambda1", positive=True),
        filter_omega=number(filt.get("omega", 3.0), "deployment.filter.omega", positive=True),
        filter_zeta=number(filt.get("zeta", 1.0), "deployment.filter.zeta", positive=True),
        force_max=number(dep.get("force_max", 5.0), "deployment.force_max", positive=True),
        grad_eps=number(dep.get("grad_eps", 0.05), "deployment.grad_eps", positive=True))

    tq = raw.get("torque", {}) or {}
    check_keys(tq, "torque", {"K4", "gamma", "switching", "boundary", "vc_dot_max"})
    sw = tq.get("switching", "sign")
    if sw not in ("sign", "sat"):
        raise ScenarioError("torque.switching", f"must be 'sign' or 'sat', got {sw!r}")
    torque = TorqueGains(
        K4=tuple(_vector(tq.get("K4", [1.5, 1.5]), "torque.K4", 2, positive=True)),
        gamma=tuple(_vector(tq.get("gamma", [1.15, 0.435]), "torque.gamma", 2, positive=True)),
        switching=sw,
        boundary=tuple(_vector(tq.get("boundary", [0.02, 0.02]), "torque.boundary", 2, positive=True)),
        vc_dot_max=tuple(_vector(tq.get("vc_dot_max", [20.0, 40.0]), "torque.vc_dot_max", 2, positive=True)))
    c1 = raw.get("case1", {}) or {}
    check_keys(c1, "case1", {"servo_gain"})
    servo = tuple(_vector(c1.get("servo_gain", list(torque.K4)), "case1.servo_gain", 2, positive=True))

    compare = raw.get("compare_with", "none")
    if compare not in ("none", "table2"):
        raise ScenarioError("compare_with", f"must be 'table2' or 'none', got {compare!r}")
    name = raw.get("name", path.stem if path else "scenario")
    sc = Scenario(
        name=str(name), description=str(raw.get("description", "")), path=path, dt=dt, case=int(c), seed=seed,
        shape=shape, leader=leader, robot_names=tuple(names), initial_poses=poses, ugv=ugv, friction=friction,
        disturbance=dist, deployment=dparams, deployment_gains=_kin_gains(dep["gains"], "deployment.gains"),
        tolerance_m=number(dep["tolerance_m"], "deployment.tolerance_m", positive=True),
        time_limit_s=number(dep["time_limit_s"], "deployment.time_limit_s", positive=True),
        tvf_duration_s=tvf_duration, tvf_gains=tvf_gains, torque=torque, case1_servo=servo,
        compare_with=compare, raw=raw, workspace=workspace, workspace_margin_m=ws_margin,
        allow_partial=allow_partial, network=parse_network(raw.get("network"), names))
    sc = check_bounds(sc)       # limits, error bound, dt, step count, poses, expressions over their range
    if deployment_field:
        build_deployment_field(sc, deployment_curve(shape, np.array([leader0.x, leader0.y]), float(leader0.psi)))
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
