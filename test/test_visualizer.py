"""formation_visualizer in the real graph: /tf, /tf_static, markers and diagnostics, read back from the bag.

A short Sec. 7.1 run (real processes over Fast DDS, recorded by the recorder,
read with the ``mcap`` stream reader and decoded with rosbags' Jazzy typestore,
neither of which wrote the bag). Each frame and marker is checked against the
message it was made from at the same stamp, and against closed forms: the
curve marker against eq. (1) evaluated here from the shape message's own EFD
fields, the error arrow against p_jr − p_j of the tracking state.
"""
from __future__ import annotations

import copy
import json
import math
from collections import defaultdict

import numpy as np
import pytest
import yaml

from graph_util import REPO, graph_env, require_graph, run_scenario
from uav_ugv_formation.bag.reader import open_bag
from uav_ugv_formation.core.stamps import stamp_ns

CONFIG = REPO / "config"
ROBOTS = ("ugv1", "ugv2", "ugv3")


@pytest.fixture(autouse=True)
def _graph():
    require_graph()


def _short(tmp_path):
    cfg = copy.deepcopy(yaml.safe_load((CONFIG / "sim_case2.yaml").read_text()))
    cfg["deployment"]["tolerance_m"] = 0.5
    cfg["tvf"]["duration_s"] = 3.0
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def _stamp(h) -> int:
    return stamp_ns(h.stamp)


def _curve(shape, delta):
    """Eq. (1) with R(ψ) of (25), from the message fields."""
    k = np.arange(1, shape.n_h + 1)
    kd = np.outer(k, delta)
    ox = np.asarray(shape.a) @ np.cos(kd) + np.asarray(shape.b) @ np.sin(kd)
    oy = np.asarray(shape.c) @ np.cos(kd) + np.asarray(shape.d) @ np.sin(kd)
    c, s = math.cos(shape.psi), math.sin(shape.psi)
    return np.column_stack([shape.a0 + c * ox - s * oy, shape.c0 + s * ox + c * oy])


@pytest.mark.parametrize("compose", ["none", "all"])
def test_frames_markers_and_diagnostics_in_the_bag(tmp_path, compose):
    out = tmp_path / "run"
    proc = run_scenario(_short(tmp_path), out, "--compose", compose, env=graph_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    counts = json.loads((out / "counts.json").read_text())
    for t in ("/tf", "/tf_static", "/formation/markers", "/diagnostics"):
        assert counts[t]["published"] == counts[t]["recorded"] > 0, (t, counts[t])
    bag = open_bag(out / "bag")
    assert bag.topics["/tf"].msgtype == "tf2_msgs/msg/TFMessage"
    assert bag.topics["/tf"].type_description_hash == \
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
    msgs = defaultdict(list)
    for m in bag.messages():
        msgs[m.topic].append(bag.decode(m))

    # /tf_static: map -> <r>/odom, identity (sent again only if a reader joins later)
    assert 1 <= len(msgs["/tf_static"]) <= 3
    for static in msgs["/tf_static"]:
        assert sorted((t.header.frame_id, t.child_frame_id) for t in static.transforms) == \
            [("map", f"{r}/odom") for r in ROBOTS]
        assert all(t.transform.rotation.w == 1.0 and t.transform.translation.x == 0.0 for t in static.transforms)

    # /tf: each robot's odometry pose and the leader's pose, once per step, same stamp
    tf = defaultdict(dict)
    for m in msgs["/tf"]:
        for t in m.transforms:
            key = (t.header.frame_id, t.child_frame_id)
            assert _stamp(t.header) not in tf[key], f"{key} sent twice for one step"
            tf[key][_stamp(t.header)] = t.transform
    # Nobody waits for the visualizer: on a loaded machine it may fall more than its inputs' keep-last 10
    # behind and skip steps (never send a wrong or repeated one); each frame is its step's odometry.
    for r in ROBOTS:
        odom = {_stamp(o.header): o.pose.pose for o in msgs[f"/{r}/odom"]}
        frames = tf[(f"{r}/odom", f"{r}/base_link")]
        # (frames of steps whose odometry the recorder lost are not checked: test_graph checks the recording)
        both = set(frames) & set(odom)
        assert len(both) > len(odom) / 2
        for s in both:
            f, p = frames[s], odom[s]
            assert (f.translation.x, f.translation.y, f.rotation.z, f.rotation.w) == \
                (p.position.x, p.position.y, p.orientation.z, p.orientation.w)
    leader = {_stamp(l.header): l for l in msgs["/leader/state"]}
    lf = tf[("map", "leader/base_link")]
    both = set(lf) & set(leader)
    assert len(both) > len(leader) / 2
    for s in both:
        l = leader[s]
        assert (lf[s].translation.z, lf[s].rotation.x, lf[s].rotation.w) == \
            (l.pose.position.z, l.pose.orientation.x, l.pose.orientation.w)
    assert min(f.translation.z for f in lf.values()) > 4.0        # flying at 5-7 m

    # markers, 5 Hz of simulated time (every 10th step), stamped with their step
    shapes = {_stamp(s.header): s for s in msgs["/formation/shape"]}
    tracking = {r: {_stamp(t.header): t for t in msgs[f"/{r}/tracking"]} for r in ROBOTS}
    arrays = msgs["/formation/markers"]
    stamps = [_stamp(a.markers[0].header) for a in arrays]
    assert all(s % 200_000_000 == 0 for s in stamps) and stamps == sorted(set(stamps))     # every 0.2 s, once
    saw_zero_set = saw_delete = saw_tvf_label = False
    for a, s in zip(arrays, stamps):
        by = {(m.ns, m.id): m for m in a.markers}
        if s not in shapes or any(s not in tracking[r] for r in ROBOTS):
            continue                                                # its sources not in the bag (recorder lost them)
        shape = shapes[s]                                           # the shape of that very step
        curve = by[("curve", 0)]
        pts = np.array([[p.x, p.y] for p in curve.points])
        assert len(pts) == 121 and np.array_equal(pts[0], pts[-1])
        np.testing.assert_allclose(pts[:-1], _curve(shape, 2 * np.pi * np.arange(120) / 120), atol=1e-9)
        if ("ipf_zero_set", 0) in by:
            z = by[("ipf_zero_set", 0)]
            if z.action == 0:       # ADD: only while deploying, every point near the curve
                assert shape.phase == 1
                saw_zero_set = True
                zp = np.array([[p.x, p.y] for p in z.points])
                dense = _curve(shape, np.linspace(0, 2 * np.pi, 3000))
                d = np.min(np.linalg.norm(zp[:, None] - dense[None], axis=2), axis=1)
                assert len(zp) > 50 and np.max(d) < 0.1
            else:
                assert z.action == 2 and shape.phase == 2
                saw_delete = True
        for j, r in enumerate(ROBOTS):
            t = tracking[r][s]
            ref = by[("reference", j)].pose.position
            assert (ref.x, ref.y) == (t.reference_pose.x, t.reference_pose.y)
            arrow = by[("error", j)].points
            assert (arrow[0].x, arrow[0].y) == (t.pose.x, t.pose.y)
            assert (arrow[1].x - arrow[0].x, arrow[1].y - arrow[0].y) == \
                pytest.approx((t.reference_pose.x - t.pose.x, t.reference_pose.y - t.pose.y), abs=1e-12)
            label = by[("label", j)]
            assert label.header.frame_id == f"{r}/base_link" and label.frame_locked
            assert label.text == f"{r} · " + {1: "deployment", 2: "TVF", 3: "done"}[t.phase]
            saw_tvf_label |= t.phase == 2
        assert by[("leader", 1)].text.startswith("leader · z = ")
    assert saw_zero_set and saw_delete and saw_tvf_label
    paths = [m for a in arrays for m in a.markers if m.ns == "leader_path"]
    assert paths and all(len(p.points) == 31 for p in paths)       # 3 s of Task 2 every 0.1 s
    assert len(paths) >= len(arrays) // 5                          # at least once a simulated second

    # diagnostics with the markers: one status per robot and the leader, numbers from the tracking state
    diags = msgs["/diagnostics"]
    assert len(diags) == len(arrays)
    for d in diags:
        s = _stamp(d.header)
        names = [st.name for st in d.status]
        assert names == [f"formation: {r}" for r in ROBOTS] + ["formation: leader"]
        for st, r in zip(d.status, ROBOTS):
            values = {kv.key: kv.value for kv in st.values}
            if s not in tracking[r]:
                continue
            t = tracking[r][s]
            assert float(values["e_x [m]"]) == pytest.approx(t.e_x, abs=1e-4)
            # the nodes' fault fields of the same tracking state (#13): never set on Sec. 7.1
            assert (values["odom_invalid"], values["saturated"]) == ("false", "false")
            assert float(values["reentry_scale"]) == pytest.approx(t.reentry_scale, abs=1e-3) == 1.0
            assert st.level == 0

    if compose != "none":
        return
    # The layout's renderer draws the scene from the bag's markers and /tf alone.
    from uav_ugv_formation.bag import scene as render

    layout = REPO / "config" / "foxglove" / "formation.json"
    for when in (2.0, max(stamps) * 1e-9 - 0.5):            # during deployment, during TVF
        png = tmp_path / f"scene_{when:.1f}.png"
        sc = render.render(out / "bag", layout, when, png)
        assert png.stat().st_size > 50_000
        prims = {(p.ns, p.id): p for p in sc.primitives}
        for j, r in enumerate(ROBOTS):
            # body cube: in <r>/base_link at z 0.125, placed through /tf_static and /tf at `when`
            frames = tf[(f"{r}/odom", f"{r}/base_link")]        # = the odometry of their steps (checked above)
            at = frames[max(k for k in frames if k <= when * 1e9)].translation
            body = prims[("robot", j)].points[0]
            np.testing.assert_allclose(body, [at.x, at.y, 0.125], atol=1e-9)
            np.testing.assert_allclose(prims[("label", j)].points[0][2], 1.0, atol=1e-12)
        phase_then = shapes[max(s for s in shapes if s <= when * 1e9)].phase
        assert (("ipf_zero_set", 0) in prims) == (phase_then == 1)
        assert ("curve", 0) in prims and ("leader_path", 0) in prims
        assert {"ugv1/base_link", "leader/base_link"} <= set(sc.frames)
    # a layout naming a topic the bag lacks: exit 2, one line naming it
    bad = json.loads(layout.read_text())
    bad["configById"]["Plot!ex"]["paths"][0]["value"] = "/ugv9/tracking.e_x"
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    assert render.main([str(out / "bag"), "--layout", str(tmp_path / "bad.json"), "--out", str(tmp_path / "x.png")]) == 2


def test_viz_tf_sends_frames_only(tmp_path):
    """run_scenario.sh --viz tf: frames, no markers; the run and its recording complete."""
    out = tmp_path / "run"
    proc = run_scenario(_short(tmp_path), out, "--viz", "tf", env=graph_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    counts = json.loads((out / "counts.json").read_text())
    n_odom = counts["/ugv1/odom"]["published"]           # steps, plus the plant's resends (sent once as frames)
    assert counts["/tf"]["published"] == counts["/tf"]["recorded"]
    assert 4 * (n_odom - 5) <= counts["/tf"]["published"] <= 4 * n_odom     # 3 robots + the leader per step
    assert counts["/tf_static"]["published"] == counts["/tf_static"]["recorded"] >= 1
    assert "/formation/markers" not in counts and "/diagnostics" not in counts
    assert all(c["published"] == c["recorded"] for c in counts.values())
    bad = run_scenario(_short(tmp_path), tmp_path / "bad", "--viz", "some", env=graph_env())
    assert bad.returncode == 2 and "argument --viz: invalid choice: 'some'" in bad.stderr, bad.stderr


@pytest.mark.parametrize("kw, level, message", [
    ({}, 0, "ugv1"),
    ({"leader_stale": True}, 1, "leader state stale"),
    ({"reentry_scale": 0.25}, 1, "re-entering after a leader loss (0.25)"),
    ({"odom_invalid": True}, 2, "odometry unusable: commanding zero"),
    ({"odom_invalid": True, "leader_stale": True}, 2, "odometry unusable: commanding zero"),
    ({"e": (math.nan, 0.0, 0.0)}, 2, "error not finite"),
    ({"saturated": True}, 0, "ugv1"),
])
def test_robot_status_levels_from_the_tracking_state_fields(kw, level, message):
    """OK / WARN (leader stale, re-entry ramp) / ERROR (odometry unusable, error not finite), and the values."""
    from uav_ugv_formation.ros import markers as mk
    args = {"e": (0.1, -0.2, 0.03), "leader_stale": False, **kw}
    st = mk.robot_status("ugv1", 2, args.pop("e"), 0.5, **args)
    values = {kv.key: kv.value for kv in st.values}
    got = st.level if isinstance(st.level, int) else ord(st.level)      # octet: bytes in rclpy
    assert got == level and message in st.message, (got, st.message)
    assert values["odom_invalid"] == str(bool(kw.get("odom_invalid", False))).lower()
    assert values["saturated"] == str(bool(kw.get("saturated", False))).lower()
    assert float(values["reentry_scale"]) == kw.get("reentry_scale", 1.0)
    assert values["curve_distance [m]"] == "0.5000"
