"""The scenario schema: every section of a scenario file as a typed dataclass (:mod:`schema`).

One declaration per key: its type, default, unit, meaning and check (the table
of ``docs/scenario.md`` is checked against it by ``test/test_scenario_schema.py``).
The ``leader`` section is :mod:`leader_spec`. Sections the maths takes as they are
live beside their maths and carry the same metadata: ``leader.params`` :class:`quadrotor_model.QuadrotorParams`,
``leader.gains`` :class:`quadrotor_pid.QuadrotorGains`, ``torque``
:class:`torque.TorqueGains`, ``robots.params`` :class:`ugv.UGVParams`,
``robots.limits`` :class:`limits.RobotLimits`, the gains of (24)/(31)
:class:`KinematicGains`. Rules across keys are each section's ``_check``;
what needs the maths (fitting the EFDs, the self-intersection of the curve,
the load-time bounds of :mod:`bounds`, the deployment field) runs after, in
:func:`scenario.load_scenario`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional

from .enums import CompareWith, Fallback, FieldMethod, Parametrisation
from .bounds import ros_name_problem
from .certify import Workspace
from .deployment import DeploymentParams
from .errors import ScenarioError
from .expr import Expression
from .kinematic import KinematicGains
from .leader_spec import LeaderSpec, PieceSpec, ReferenceSpec, RemarkSixTwo
from .limits import RobotLimits
from .schema import key
from .torque import TorqueGains
from .ugv import UGVParams
from .validate import check_keys, number


# ----------------------------------------------------------------------------- shape
@dataclass(frozen=True)
class EfdSpec:
    """``shape.efd``: the EFD vectors of (1), n_h numbers each [m]."""

    A: tuple[float, ...] = key(unit="m", doc="a_n")
    B: tuple[float, ...] = key(unit="m", doc="b_n")
    C: tuple[float, ...] = key(unit="m", doc="c_n")
    D: tuple[float, ...] = key(unit="m", doc="d_n")


@dataclass(frozen=True)
class TimeVariationSpec:
    """``shape.time_variation``: expressions in t added to the EFD vectors in Task 2 (3) [m]."""

    A: Optional[tuple[Expression, ...]] = key(None, "m", "added to A")
    B: Optional[tuple[Expression, ...]] = key(None, "m", "added to B")
    C: Optional[tuple[Expression, ...]] = key(None, "m", "added to C")
    D: Optional[tuple[Expression, ...]] = key(None, "m", "added to D")

    def given(self) -> dict[str, tuple[Expression, ...]]:
        return {k: v for k in "ABCD" if (v := getattr(self, k)) is not None}


def _time_variation(value: Any, k: str) -> TimeVariationSpec:
    cfg = check_keys(value, k, "ABCD", none_ok=True)
    out = {}
    for letter, exprs in cfg.items():
        sub = f"{k}.{letter}"
        if not isinstance(exprs, (list, tuple)):
            raise ScenarioError(sub, "expected a list of expressions in t")
        out[letter] = tuple(Expression(e, f"{sub}[{i}]") for i, e in enumerate(exprs))
    return TimeVariationSpec(**out)


@dataclass(frozen=True)
class IpfSpec:
    """``shape.ipf``: the deployment field (:mod:`field`)."""

    method: FieldMethod = key(FieldMethod.AUTO, "", "exact, fit, auto or signed_distance")
    degree: Optional[int] = key(None, "", "IPF degree (default 2·n_h)", lo=1)
    max_degree: int = key(16, "", "highest degree fit tries", lo=2, hi=24)
    certify: bool = key(True, "", "certify each candidate over the workspace")
    fallback: Fallback = key(Fallback.NONE, "", "none or signed_distance")
    band_m: Optional[float] = key(None, "m", "half-width of the unchecked band (default auto)", positive=True)
    samples: float = key(400, "", "curve samples of the exact IPF", positive=True)
    max_curve_distance_m: float = key(0.01, "m", "largest curve-to-zero-set distance", positive=True)


@dataclass(frozen=True)
class ShapeSection:
    """``shape``: the formation curve as EFDs about the leader (25), given or fitted (2)."""

    n_h: int = key(unit="", doc="number of harmonics", lo=1)
    efd: Optional[EfdSpec] = key(None, "m", "the EFD vectors (one of efd, points_file)")
    points_file: Optional[str] = key(None, "m", "CSV contour relative to the YAML file (one of efd, points_file)")
    parametrisation: Parametrisation = key(Parametrisation.ARCLENGTH, "", "arclength or index")
    samples: Optional[float] = key(None, "", "samples M_s of the transform", positive=True)
    time_variation: TimeVariationSpec = key(factory=TimeVariationSpec, doc="Task-2 variation (3)",
                                            parse=_time_variation, section=TimeVariationSpec)
    ipf: IpfSpec = key(factory=IpfSpec, doc="the deployment field")

    def _check(self, k: str) -> None:
        n = self.n_h
        if (self.efd is None) == (self.points_file is None):
            raise ScenarioError("shape", "give exactly one of 'efd' or 'points_file'")
        if self.efd is not None:
            for letter in "ABCD":
                got = len(getattr(self.efd, letter))
                if got != n:
                    raise ScenarioError(f"shape.efd.{letter}", f"expected {n} values, got {got}")
        if self.samples is not None and int(self.samples) <= 2 * n:
            raise ScenarioError("shape.samples", f"needs more than 2·n_h = {2 * n} samples")
        for letter, exprs in self.time_variation.given().items():
            if len(exprs) != n:
                raise ScenarioError(f"shape.time_variation.{letter}", f"expected a list of {n} expressions in t")


# ----------------------------------------------------------------------------- robots
@dataclass(frozen=True)
class FrictionSpec:
    """``robots.friction``: F = [δ·v·v_coef, (1−δ)·w·w_coef] (Sec. 7.1)."""

    v: float = key(0.1, "N s/m", "linear coefficient", nonneg=True)
    w: float = key(0.12, "N m s/rad", "angular coefficient", nonneg=True)


def _poses(value: Any, k: str) -> tuple[tuple[float, float, float], ...]:
    if not isinstance(value, (list, tuple)) or not value:
        raise ScenarioError(k, "expected a list of [x, y, theta]")
    out = []
    for i, p in enumerate(value):
        sub = f"{k}[{i}]"
        if not isinstance(p, (list, tuple)):
            raise ScenarioError(sub, f"expected a list of numbers, got {p!r}")
        if len(p) != 3:
            raise ScenarioError(sub, f"expected 3 values, got {len(p)}")
        out.append(tuple(number(v, f"{sub}[{c}]") for c, v in enumerate(p)))
    return tuple(out)


def _names(value: Any, k: str) -> tuple[Any, ...]:
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(k, f"expected a list of distinct names, got {value!r}")
    return tuple(value)         # strings, distinct, one per robot: RobotsSection._check


@dataclass(frozen=True)
class RobotsSection:
    """``robots``: the UGVs, their model (11)-(13), friction, disturbance and limits."""

    initial_poses: tuple[tuple[float, float, float], ...] = key(unit="m, m, rad", doc="[x, y, θ] per robot",
                                                                  parse=_poses)
    count: Optional[int] = key(None, "", "number of robots (default: of poses)", lo=1, hi=20)
    names: Optional[tuple[str, ...]] = key(None, "", "ROS namespaces (default ugv1..N)", parse=_names)
    params: UGVParams = key(factory=UGVParams, doc="eq. (13) parameters")
    friction: FrictionSpec = key(factory=FrictionSpec, doc="friction model")
    disturbance: bool = key(True, "", "the τ_d(t) of Sec. 7.1")
    limits: RobotLimits = key(factory=RobotLimits, doc="command and torque saturation")
    footprint_radius_m: Optional[float] = key(None, "m", "radius about the axle (default hypot(L_w, R_w))",
                                              positive=True)

    def _check(self, k: str) -> None:
        n = len(self.initial_poses)
        count = n if self.count is None else self.count
        if n != count:
            raise ScenarioError("robots.initial_poses", f"expected {count} poses (robots.count), got {n}")
        if self.names is not None and (len(self.names) != count or not all(isinstance(n, str) for n in self.names)
                                       or len(set(self.names)) != count):
            raise ScenarioError("robots.names", f"expected {count} distinct names")
        for i, name in enumerate(self.robot_names):
            problem = ros_name_problem(name)
            if problem:
                raise ScenarioError(f"robots.names[{i}]", f"{name!r} {problem}")

    @property
    def robot_names(self) -> tuple[str, ...]:
        return self.names if self.names is not None else tuple(f"ugv{i + 1}" for i in range(len(self.initial_poses)))

    @property
    def footprint(self) -> float:
        """The footprint radius [m]: the key, or hypot(L_w, R_w) (docs/scenario.md)."""
        p = self.params
        return math.hypot(p.L_w, p.R_w) if self.footprint_radius_m is None else self.footprint_radius_m


# ----------------------------------------------------------------------------- deployment, tvf
@dataclass(frozen=True)
class FilterSpec:
    """``deployment.filter``: the second-order low-pass of the particle path."""

    omega: float = key(DeploymentParams.filter_omega, "rad/s", "ω", positive=True)
    zeta: float = key(DeploymentParams.filter_zeta, "", "ζ", positive=True)


def _workspace(cfg: Any, k: str) -> tuple[Optional[Workspace], Optional[float]]:
    """``deployment.workspace``: {center, radius} (a disc), {x, y} (a box) or {margin_m} (the default disc, wider)."""
    if cfg is None:
        return None, None
    check_keys(cfg, k, {"center", "radius", "x", "y", "margin_m"})
    kinds = [name for name, keys in (("disc", ("center", "radius")), ("box", ("x", "y")), ("margin", ("margin_m",)))
             if any(x in cfg for x in keys)]
    if len(kinds) != 1:
        raise ScenarioError(k, "give {center, radius} (a disc), {x, y} (a box) or {margin_m}")
    if kinds[0] == "margin":
        return None, number(cfg["margin_m"], f"{k}.margin_m", nonneg=True)
    pair = tuple[float, float]
    from .schema import KeyInfo, convert
    if kinds[0] == "disc":
        check_keys(cfg, k, {"center", "radius"}, {"center", "radius"})
        c = convert(cfg["center"], pair, KeyInfo(), f"{k}.center")
        return Workspace.disc(c, number(cfg["radius"], f"{k}.radius", positive=True)), None
    check_keys(cfg, k, {"x", "y"}, {"x", "y"})
    x = convert(cfg["x"], pair, KeyInfo(), f"{k}.x")
    y = convert(cfg["y"], pair, KeyInfo(), f"{k}.y")
    if not (x[0] < x[1] and y[0] < y[1]):
        raise ScenarioError(k, f"needs x[0] < x[1] and y[0] < y[1], got x {list(x)}, y {list(y)}")
    return Workspace.box(x[0], x[1], y[0], y[1]), None


@dataclass(frozen=True)
class DeploymentSection:
    """``deployment``: Task 1, (16)-(24)."""

    gains: KinematicGains = key(doc="gains of (24)")
    lambda1: float = key(unit="1/s", doc="λ₁ of (19)", positive=True)
    tolerance_m: float = key(unit="m", doc="Task 2 starts when every robot is this close to the curve", positive=True)
    time_limit_s: float = key(unit="s", doc="... or after this long", positive=True)
    filter: FilterSpec = key(factory=FilterSpec, doc="path filter")
    force_max: float = key(DeploymentParams.force_max, "m/s", "bound on the virtual force (22)", positive=True)
    grad_eps: float = key(DeploymentParams.grad_eps, "", "ε of 1/(‖∇H‖² + ε²), relative", positive=True)
    workspace: tuple[Optional[Workspace], Optional[float]] = key(
        (None, None), "m", "region the field is certified over (default auto)", parse=_workspace)
    allow_partial: bool = key(False, "", "a run ending Task 1 with robots off the curve exits 0")

    def params(self) -> DeploymentParams:
        return DeploymentParams(lambda1=self.lambda1, filter_omega=self.filter.omega, filter_zeta=self.filter.zeta,
                                force_max=self.force_max, grad_eps=self.grad_eps)


@dataclass(frozen=True)
class TvfSection:
    """``tvf``: Task 2, (25)-(33)."""

    duration_s: float = key(unit="s", doc="length of Task 2 (0: deployment only)", nonneg=True)
    gains: KinematicGains = key(doc="gains of (31)")
    max_error_m: Optional[float] = key(None, "m", "Task-2 error bound (default sqrt(area/π))", positive=True)


@dataclass(frozen=True)
class Case1Section:
    """``case1``: the Case 1 velocity servo τ = B⁻¹ M K_s (v_c − v)."""

    servo_gain: Optional[tuple[float, float]] = key(None, "1/s", "K_s (default torque.K4)", positive=True)


# ----------------------------------------------------------------------------- network (issue #12)
def _leader_access(value: Any, k: str) -> Optional[tuple[str, ...]]:
    """``network.leader_access``: ``all`` (None) or a non-empty list of robot names (checked against
    ``robots.names`` by :func:`leader_relay.leader_access`)."""
    if value == "all":
        return None
    if not isinstance(value, (list, tuple)) or not value or not all(isinstance(v, str) for v in value):
        raise ScenarioError(k, f"expected 'all' or a non-empty list of robot names, got {value!r}")
    return tuple(value)


def _neighbours(value: Any, k: str) -> Optional[dict[str, tuple[str, ...]]]:
    """``network.neighbours``: robot -> the robots it listens to (None: every other robot)."""
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ScenarioError(k, f"expected a mapping robot -> list of robots, got {value!r}")
    out: dict[str, tuple[str, ...]] = {}
    for r, lst in value.items():
        if not isinstance(lst, (list, tuple)) or not all(isinstance(m, str) for m in lst):
            raise ScenarioError(f"{k}.{r}", f"expected a list of other robots, got {lst!r}")
        out[str(r)] = tuple(lst)
    return out


@dataclass(frozen=True)
class NetworkSection:
    """``network``: partial access to the leader across hosts (:mod:`leader_relay`, docs/multihost.md).

    The names are checked against ``robots.names``, and every robot's relay path from
    the leader, by :func:`leader_relay.leader_access` (in :func:`scenario.load_scenario`).
    """

    leader_access: Optional[tuple[str, ...]] = key(None, "", "'all' (None) or the robots that hear /leader/state",
                                                   parse=_leader_access)
    neighbours: Optional[dict[str, tuple[str, ...]]] = key(None, "", "robot -> the robots it listens to "
                                                           "(default: every other robot)", parse=_neighbours)


# ----------------------------------------------------------------------------- the file
@dataclass(frozen=True)
class ScenarioFile:
    """A scenario file's top level (docs/scenario.md)."""

    dt: float = key(unit="s", doc="control period", positive=True)
    shape: ShapeSection = key(doc="the formation curve")
    leader: LeaderSpec = key(doc="the leader")
    robots: RobotsSection = key(doc="the UGVs")
    deployment: DeploymentSection = key(doc="Task 1")
    tvf: TvfSection = key(doc="Task 2")
    name: Optional[str] = key(None, "", "run name (default: file stem)")
    description: str = key("", "", "free text")
    case: int = key(2, "", "1: velocity servo, 2: robust torque loop (45)", lo=1, hi=2, message="must be 1 or 2")
    seed: int = key(0, "", "seed of the per-robot δ_j")
    compare_with: CompareWith = key(CompareWith.NONE, "", "table2: print the paper's Table 2 beside ours")
    torque: TorqueGains = key(factory=TorqueGains, doc="the Case 2 torque loop (45)")
    case1: Case1Section = key(factory=Case1Section, doc="the Case 1 servo")
    network: NetworkSection = key(factory=NetworkSection, doc="who hears the leader (partial access, issue #12)")


__all__ = ["ScenarioFile", "LeaderSpec", "RemarkSixTwo", "ShapeSection", "EfdSpec", "TimeVariationSpec", "IpfSpec",
           "RobotsSection", "FrictionSpec", "DeploymentSection", "FilterSpec", "KinematicGains", "TvfSection",
           "Case1Section", "ReferenceSpec", "PieceSpec", "NetworkSection"]
