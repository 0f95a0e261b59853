"""Bags: writer/reader cross-checks, metadata.yaml, report vs batch simulator, bad input.

Written with our writer (``bag/writer.py`` on ``mcap.writer.Writer``), read back
with the ``mcap`` library's readers, the ``mcap_ros2`` decoder (an independent
CDR/schema parser) and rosbags' rosbag2 reader. The DDS tests (recorder and replay
as real processes) are in test_bag_dds.py and test_bag_survival.py; cut bags,
reindex and repair in test_bag_recovery.py.
"""
import array
import importlib
import json
import os
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from graph_util import REPO, import_ros_or_skip

import_ros_or_skip()
from rclpy.serialization import serialize_message  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mcap.records import Message as McapMessage  # noqa: E402
from mcap.stream_reader import StreamReader  # noqa: E402
from mcap.exceptions import EndOfFile  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402

from uav_ugv_formation.bag import typestore as ts  # noqa: E402
from uav_ugv_formation.bag.reader import open_bag  # noqa: E402
from uav_ugv_formation.bag.writer import BagWriter  # noqa: E402
from uav_ugv_formation.core.sim import RobotLog  # noqa: E402
from uav_ugv_formation.ros import topics as graph  # noqa: E402

PKG = REPO / "src" / "uav_ugv_formation"
ALL_TYPES = sorted(set(graph.TYPES.values()) | {"uav_ugv_msgs/msg/IpfTerm"})


def _cls(t):
    pkg, ns, name = t.split("/")
    return getattr(importlib.import_module(f"{pkg}.{ns}"), name)


def _value(tn, rng):
    if tn.startswith("sequence<") or tn.endswith("]"):
        inner = tn[len("sequence<"):-1].split(",")[0] if tn.startswith("sequence<") else tn.split("[")[0]
        n = int(tn.split("[")[1][:-1]) if tn.endswith("]") else rng.randint(1, 4)
        return [_value(inner, rng) for _ in range(n)]
    if tn == "double":
        return rng.uniform(-1e3, 1e3)
    if tn == "float":       # float32 (ColorRGBA, UVCoordinate): a value float32 holds exactly
        return float(np.float32(rng.uniform(-1e3, 1e3)))
    if tn == "octet":
        return bytes([rng.randint(1, 200)])
    if tn in ("uint8", "uint16", "uint32", "uint64"):
        return rng.randint(1, 200)
    if tn.startswith("int"):
        return rng.randint(-100, 100)
    if tn == "boolean":
        return True
    if tn == "string":
        return "s%04d_δ" % rng.randint(0, 9999)
    return _filled(_cls(tn.replace("/", "/msg/", 1) if tn.count("/") == 1 else tn), rng)


def _filled(cls, rng):
    m = cls()
    for f, tn in m.get_fields_and_field_types().items():
        v = _value(tn, rng)
        if f == "nanosec":
            v = rng.randint(0, 999_999_999)
        cur = getattr(m, f)
        if isinstance(cur, array.array):
            v = array.array(cur.typecode, v)
        elif isinstance(cur, np.ndarray):
            v = np.array(v, dtype=cur.dtype)
        setattr(m, f, v)
    return m


def _plain(x):
    """rclpy / mcap_ros2 message -> nested plain python (for comparison)."""
    if hasattr(x, "get_fields_and_field_types"):     # rclpy: a single `byte` (octet) is bytes of length 1
        return {f: (getattr(x, f)[0] if tn == "octet" else _plain(getattr(x, f)))
                for f, tn in x.get_fields_and_field_types().items()}
    if hasattr(x, "__slots__") and not isinstance(x, (str, bytes)):
        return {f: _plain(getattr(x, f)) for f in x.__slots__ if not f.startswith("_")}
    if isinstance(x, (list, tuple, array.array, np.ndarray, bytes)):
        return [_plain(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


def test_every_graph_type_round_trips_through_the_mcap_ros2_decoder(tmp_path):
    rng = random.Random(4)
    sent = {}
    bag = BagWriter(tmp_path / "b", {"case": "0"})
    for k, t in enumerate(ALL_TYPES):
        topic = f"/t{k}"
        bag.add_topic(topic, t)
        sent[topic] = []
        for i in range(3):
            m = _filled(_cls(t), rng)
            sent[topic].append(m)
            bag.write(topic, 1_000 + 10 * i + k, serialize_message(m))
    bag.close()
    got = {t: [] for t in sent}
    with open(bag.mcap_path, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        assert r.get_header().profile == "ros2"
        for schema, channel, _msg, dec in r.iter_decoded_messages():
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            got[channel.topic].append(_plain(dec))
    for topic, msgs in sent.items():
        assert got[topic] == [_plain(m) for m in msgs], topic


def test_schema_text_is_rosbag2_full_text():
    text = ts.message_definition("uav_ugv_msgs/msg/FormationShape")
    own = (REPO / "src/uav_ugv_msgs/msg/FormationShape.msg").read_text()
    assert text.startswith(own)
    sections = [ln for ln in text.splitlines() if ln.startswith("MSG: ")]
    assert sections == ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time", "MSG: uav_ugv_msgs/IpfTerm"]
    assert "\n" + "=" * 80 + "\nMSG: uav_ugv_msgs/IpfTerm\n" in text


@pytest.fixture(scope="module")
def case2(tmp_path_factory):
    from uav_ugv_formation.bag.synthetic import write_bag
    from uav_ugv_formation.core.scenario import load_scenario
    from uav_ugv_formation.core.sim import simulate

    sc = load_scenario(REPO / "config" / "sim_case2.yaml")
    res = simulate(sc)
    out = tmp_path_factory.mktemp("syn") / "case2"
    write_bag(sc, res, out)
    return sc, res, out


def test_metadata_yaml_matches_file(case2):
    import yaml

    sc, res, out = case2
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == [f"{out.name}_0.mcap"] == [meta["files"][0]["path"]]
    assert meta["compression_format"] == "" and meta["compression_mode"] == ""
    assert meta["ros_distro"] == "jazzy" and meta["custom_data"]["case"] == "2"
    with open(out / meta["relative_file_paths"][0], "rb") as f:
        r = make_reader(f)
        summ = r.get_summary()
        md = {m.name: m.metadata for m in r.iter_metadata()}
    st = summ.statistics
    assert meta["message_count"] == st.message_count == sum(t["message_count"] for t in meta["topics_with_message_count"])
    phases = res.robots[sc.robot_names[0]][:, RobotLog.COLUMNS.index("phase")]
    changes = 1 + int(np.count_nonzero(np.diff(phases)))       # /formation/phase: at step 0 and on change
    assert changes == 2                                          # deployment, then TVF
    assert meta["message_count"] == len(res.t) * (3 + 4 * sc.n_robots) + changes
    assert meta["starting_time"]["nanoseconds_since_epoch"] == st.message_start_time
    assert meta["duration"]["nanoseconds"] == st.message_end_time - st.message_start_time
    by_topic = {c.topic: (c, st.channel_message_counts[c.id]) for c in summ.channels.values()}
    assert set(by_topic) == set(graph.graph_topics(list(sc.robot_names), viz=False))
    share = {p: Path(ts.share_msg_dir(p.split("/")[0])) for p in set(graph.TYPES.values())}
    for t in meta["topics_with_message_count"]:
        tm = t["topic_metadata"]
        ch, n = by_topic[tm["name"]]
        assert n == t["message_count"] == (changes if tm["name"] == graph.FORMATION_PHASE else len(res.t))
        assert summ.schemas[ch.schema_id].name == tm["type"] and tm["serialization_format"] == "cdr"
        assert ch.metadata["topic_type_hash"] == tm["type_description_hash"]
        desc = json.loads((share[tm["type"]] / (tm["type"].split("/")[-1] + ".json")).read_text())
        assert tm["type_description_hash"] == next(h["hash_string"] for h in desc["type_hashes"]
                                                   if h["type_name"] == tm["type"])
        q = tm["offered_qos_profiles"]
        assert isinstance(q, list) and q[0]["reliability"] == "reliable" and q[0]["history"] == "keep_last"
        assert yaml.safe_load(ch.metadata["offered_qos_profiles"]) == q
    assert "serialized_metadata" in md["rosbag2"]
    # and an independent rosbag2 implementation (rosbags' reader) agrees
    from rosbags.rosbag2 import Reader
    with Reader(out) as rb:
        assert rb.message_count == meta["message_count"]


def test_report_equals_batch_simulator(case2, tmp_path):
    from uav_ugv_formation.bag import report

    sc, res, out = case2
    assert report.main([str(out), "--out", str(tmp_path)]) == 0
    rep = json.loads((tmp_path / "report.json").read_text())
    for j, name in enumerate(sc.robot_names):
        for k, v in res.table2()[j].items():
            assert rep["table2"][name][k] == pytest.approx(v, abs=1e-9), (name, k)
        fd = rep["deployment"]["final_distance_m"][name]
        assert fd["true"] == pytest.approx(res.final_distance_m[name], abs=1e-9)
        i = int(np.flatnonzero(res.tvf_mask())[0])
        assert fd["curve_distance_ipf"] == pytest.approx(res.column(name, "ipf_distance")[i], abs=1e-12)
        assert fd["tracking_true"] == pytest.approx(res.column(name, "curve_distance")[i], abs=1e-12)
        assert fd["tracking_true"] == pytest.approx(fd["true"], abs=1e-9)      # the controller's = the report's
    assert rep["deployment"]["switch_time_s"] == pytest.approx(res.switch_time_s, abs=1e-9)
    L = res.leader
    eh = np.hypot(L[:, 7] - L[:, 1], L[:, 8] - L[:, 2])
    assert rep["leader"]["all"]["horizontal_m"]["max_abs"] == pytest.approx(eh.max(), abs=1e-9)
    figs = sorted(Path(p).name for p in rep["figures"])
    assert figs == ["deployment.png", "fig11_paths.png", "fig12_h_deployment.png", "fig13_leader.png",
                    "fig14_tracking_errors.png", "fig15_velocities.png", "fig16_torques.png"]


def _report(*args):
    env = dict(os.environ, PYTHONPATH=str(PKG) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "uav_ugv_formation.bag.report", *map(str, args)],
                          capture_output=True, text=True, env=env, timeout=120)


def _one_line_exit2(p, word):
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and word in lines[0], p.stderr


def test_report_bad_inputs(tmp_path, case2):
    _one_line_exit2(_report(tmp_path / "nope"), "does not exist")
    (tmp_path / "text.mcap").write_text("hello, not a bag\n")
    _one_line_exit2(_report(tmp_path / "text.mcap"), "not an MCAP")
    (tmp_path / "empty").mkdir()
    _one_line_exit2(_report(tmp_path / "empty"), "not a bag")
    (tmp_path / "cut.mcap").write_bytes(b"\x89MCA")
    _one_line_exit2(_report(tmp_path / "cut.mcap"), "truncated")
    # a bag without the topics the report needs
    b = BagWriter(tmp_path / "clock_only")
    b.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    b.write("/clock", 1, ts.serialize("rosgraph_msgs/msg/Clock"))
    b.close()
    _one_line_exit2(_report(tmp_path / "clock_only"), "/tracking")
    # an unknown message type (no schema text, not in the typestore)
    from mcap.writer import Writer
    with open(tmp_path / "unknown.mcap", "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("foo_msgs/msg/Bar", "ros2msg", b"")
        cid = w.register_channel("/ugv1/tracking", "cdr", sid)
        w.add_message(cid, 1, b"\x00\x01\x00\x00", 1)
        w.finish()
    _one_line_exit2(_report(tmp_path / "unknown.mcap"), "unknown message type foo_msgs/msg/Bar")
    # a truncated MCAP (no summary, no metadata.yaml) still reports what it holds
    _, _, out = case2
    cut = tmp_path / "cut_bag"
    cut.mkdir()
    data = (out / f"{out.name}_0.mcap").read_bytes()
    (cut / "cut_bag_0.mcap").write_bytes(data[: len(data) * 2 // 3])
    p = _report(cut, "--out", tmp_path / "rep", "--no-plots")
    assert p.returncode == 0, p.stderr
    assert "TRUNCATED" in p.stdout and "Table 2" in p.stdout
    bag = open_bag(cut)
    assert bag.truncated and bag.metadata_reconstructed and 0 < bag.message_count < open_bag(out).message_count
    n = 0
    with open(cut / "cut_bag_0.mcap", "rb") as f:  # the mcap library's streaming reader reads it too
        try:
            for rec in StreamReader(f).records:
                n += isinstance(rec, McapMessage)
        except EndOfFile:
            pass
    assert n == bag.message_count
