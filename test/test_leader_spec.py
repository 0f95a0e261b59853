"""The typed leader section and what moved into the core with it: Remark 6.2's feedback, the hover point, enums."""
from __future__ import annotations

import copy
import dataclasses
import math
import re
from pathlib import Path
from typing import Mapping, get_type_hints

import numpy as np
import pytest
import yaml

from uav_ugv_formation.core.enums import LeaderModel, Mode, Phase, Switching, XiW
from uav_ugv_formation.core.errors import ScenarioError
from uav_ugv_formation.core.leader import (QuadrotorLeader, VirtualLeader, build_leader, position_correction,
                                           remark_6_2_feedback, world_error)
from uav_ugv_formation.core.leader_reference import TABLE1_CONFIG
from uav_ugv_formation.core.leader_spec import LeaderSpec
from uav_ugv_formation.core.schema import load
from uav_ugv_formation.core.scenario import Scenario, load_scenario

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = sorted(p for p in (REPO / "config").glob("*.yaml") if "dt" in (yaml.safe_load(p.read_text()) or {}))
BASE = yaml.safe_load((REPO / "config" / "sim_case2.yaml").read_text())


# ----------------------------------------------------------------------------- Remark 6.2
def test_world_error_rotates_the_robot_frame_error_by_its_heading():
    assert world_error(1.0, 0.0, math.pi / 2) == pytest.approx((0.0, 1.0), abs=1e-16)
    assert world_error(0.3, -0.4, math.pi) == pytest.approx((-0.3, 0.4), abs=1e-16)
    ex, ey = world_error(0.3, -0.4, 0.7)
    assert math.hypot(ex, ey) == pytest.approx(0.5, rel=1e-15)          # a rotation keeps the length


def test_remark_6_2_feedback_is_the_signed_sum_of_squares():
    # xi = sum_j (e_x|e_x|, e_y|e_y|): (1 + 0.25, -4 + 9)
    assert remark_6_2_feedback([(1.0, -2.0), (0.5, 3.0)]) == (1.25, 5.0)
    assert remark_6_2_feedback([(-1.0, 0.0), (1.0, 0.0)]) == (0.0, 0.0)    # opposite errors cancel, unlike the paper's
    assert remark_6_2_feedback([]) is None


def test_position_correction_is_minus_k_xi_clipped():
    np.testing.assert_array_equal(position_correction((1.25, 5.0), 0.2, 0.5), [-0.25, -0.5])
    np.testing.assert_array_equal(position_correction((-1.0, 0.5), 0.2, 0.5), [0.2, -0.1])
    np.testing.assert_array_equal(position_correction(None, 0.2, 0.5), [0.0, 0.0])
    np.testing.assert_array_equal(position_correction((9.0, 9.0), 0.0, 0.5), [0.0, 0.0])


def test_the_feedback_moves_the_leader_against_the_robots_error():
    """A robot error of +1 m in x (xi_x = 1 m²) with k = 0.2 shifts the leader's x error by −0.2 m: it moves back."""
    on = build_leader(load(LeaderSpec, {"reference": TABLE1_CONFIG, "remark_6_2": {"enabled": True, "gain": 0.2}},
                           "leader"), 0.02)
    off = build_leader(load(LeaderSpec, {"reference": TABLE1_CONFIG}, "leader"), 0.02)
    for _ in range(50):
        s_on = on.step(0.0, (1.0, 0.0))
        s_off = off.step(0.0, (1.0, 0.0))
    assert s_off.x == pytest.approx(off.reference.hover_point[0], abs=1e-9)
    assert s_on.x < s_off.x - 0.1 and s_on.y == pytest.approx(s_off.y, abs=1e-3)    # y only by the coupling


# ----------------------------------------------------------------------------- the typed section
@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_hover_point_is_where_the_built_leader_starts(path):
    """The broadcaster reads the hover point off the section, no longer by building a leader: the same floats."""
    sc = load_scenario(path, deployment_field=False)
    hover = sc.leader.hover_point
    s = build_leader(sc.leader, sc.dt).state
    assert (hover[0], hover[1], hover[3]) == (s.x, s.y, s.psi)


def test_scenario_holds_typed_sections_only():
    hints = get_type_hints(Scenario)
    assert "raw" not in hints
    assert not [name for name, tp in hints.items() if tp is Mapping or getattr(tp, "__origin__", None) is Mapping]
    sc = load_scenario(REPO / "config" / "sim_case2.yaml", deployment_field=False)
    assert isinstance(sc.leader, LeaderSpec) and sc.leader.model is LeaderModel.QUADROTOR
    assert sc.tvf_gains.xi_w is XiW.OFF and sc.torque.switching is Switching.SIGN
    assert sc.torque.gamma == (1.15, 0.435) and all(type(g) is float for g in sc.torque.gamma)
    assert dataclasses.is_dataclass(sc.spec) and sc.spec.leader is sc.leader


def test_leader_model_defaults_to_quadrotor_and_virtual_refuses_quadrotor_keys():
    assert isinstance(build_leader(load(LeaderSpec, {"reference": TABLE1_CONFIG}, "leader"), 0.02), QuadrotorLeader)
    v = load(LeaderSpec, {"model": "virtual", "reference": TABLE1_CONFIG}, "leader")
    assert isinstance(build_leader(v, 0.02), VirtualLeader)
    for k, value in (("params", {}), ("gains", {}), ("remark_6_2", {}), ("substeps", 3)):
        with pytest.raises(ScenarioError) as err:
            load(LeaderSpec, {"model": "virtual", "reference": TABLE1_CONFIG, k: value}, "leader")
        assert err.value.key == f"leader.{k}" and "only meaningful with model: quadrotor" in str(err.value)


def test_nested_pid_keys_keep_the_axis_defaults():
    spec = load(LeaderSpec, {"reference": TABLE1_CONFIG, "gains": {"z": {"td": 1.0}}}, "leader")
    assert (spec.gains.z.kp, spec.gains.z.ti, spec.gains.z.td, spec.gains.z.i_limit) == (9.0, 6.0, 1.0, 2.0)
    assert spec.gains.x.kp == 4.0


@pytest.mark.parametrize("mutate, key, words", [
    (lambda c: c["tvf"]["gains"].update(xi_w="on"), "tvf.gains.xi_w", "must be 'off' or 'paper', got 'on'"),
    (lambda c: c.setdefault("torque", {}).update(switching="tanh"), "torque.switching",
     "must be 'sign' or 'sat', got 'tanh'"),
    (lambda c: c["shape"].setdefault("ipf", {}).update(method="spline"), "shape.ipf.method",
     "must be one of auto, exact, fit, signed_distance, got 'spline'"),
    (lambda c: c.update(compare_with="paper"), "compare_with", "must be 'table2' or 'none', got 'paper'"),
    (lambda c: c.update(case=3), "case", "must be 1 or 2, got 3"),
    (lambda c: c["leader"].update(model="blimp"), "leader.model", "must be 'quadrotor' or 'virtual'"),
    (lambda c: c["robots"].update(limits={"w_max": 100.0}), "robots.limits.w_max", "< 100"),
    (lambda c: c["leader"].update(gains={"max_thrust_ratio": 1.0}), "leader.gains.max_thrust_ratio", "hover"),
])
def test_bad_choices_name_the_key_and_the_choices(mutate, key, words):
    cfg = copy.deepcopy(BASE)
    mutate(cfg)
    with pytest.raises(ScenarioError) as err:
        load_scenario(cfg, deployment_field=False)
    assert err.value.key == key and words in str(err.value)


# ----------------------------------------------------------------------------- enums
def test_phase_keeps_the_wire_values_of_the_messages():
    for msg in ("FormationShape", "TrackingState"):
        text = (REPO / "src" / "uav_ugv_msgs" / "msg" / f"{msg}.msg").read_text()
        consts = {m.group(1): int(m.group(2)) for m in re.finditer(r"uint8 PHASE_(\w+)=(\d+)", text)}
        assert consts == {p.name: p.value for p in Phase}


def test_string_choices_compare_and_print_as_their_spelling():
    assert Mode.LOCKSTEP == "lockstep" and f"{Mode.REALTIME}" == "realtime" and str(XiW.PAPER) == "paper"
    assert Mode("realtime") is Mode.REALTIME and {"sat": 1}[Switching.SAT] == 1
