"""Cut bags (what a SIGKILLed recorder leaves) without DDS: bounded flush, counts, reindex, repair.

The writer's flush rule is checked against its definition with a fake clock; what a
cut file holds against the complete file's own chunk index (an independent path
through the mcap library's seeking reader); reindex against the metadata the writer
wrote at close; repaired files with rosbags' rosbag2 reader and, when it is on PATH,
the official MCAP CLI (``mcap doctor``).
"""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from graph_util import REPO, import_ros_or_skip

import_ros_or_skip()
from mcap.reader import make_reader  # noqa: E402

from uav_ugv_formation.bag import metadata as md  # noqa: E402
from uav_ugv_formation.bag import typestore as ts  # noqa: E402
from uav_ugv_formation.bag.reader import count_messages, custom_data, integrity, open_bag  # noqa: E402
from uav_ugv_formation.bag.reindex import reindex  # noqa: E402
from uav_ugv_formation.bag.replay import out_topic  # noqa: E402
from uav_ugv_formation.bag.writer import BagWriter  # noqa: E402
from uav_ugv_formation.ros import topics as graph  # noqa: E402

PKG = REPO / "src" / "uav_ugv_formation"
MCAP_CLI = os.environ.get("MCAP_CLI") or shutil.which("mcap")
ODOM = "nav_msgs/msg/Odometry"


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def _held(path: Path) -> int:
    """Messages a copy of the file as it is now holds (what survives a SIGKILL at this instant)."""
    snap = path.with_name("snapshot.mcap")
    shutil.copyfile(path, snap)
    try:
        return sum(count_messages(snap).values())
    finally:
        snap.unlink()


def _odom(i: int) -> bytes:
    return ts.serialize(ODOM, {"child_frame_id": f"b{i}", "pose": {"pose": {"position": {"x": float(i)}}}})


def test_writer_closes_a_chunk_when_its_oldest_message_is_flush_period_old(tmp_path):
    clk = FakeClock()
    w = BagWriter(tmp_path / "b", {"case": "2"}, flush_period_s=0.1, flush_messages=50, clock=clk)
    w.add_topic("/ugv1/odom", ODOM)
    for i in range(5):                       # 5 messages within 0.06 s: not due yet
        w.write("/ugv1/odom", i, _odom(i))
        clk.t += 0.015
    assert _held(w.mcap_path) == 0 and w.seconds_until_flush() == pytest.approx(0.025)
    clk.t = 100.125                          # the first of them is now more than 0.1 s old
    w.write("/ugv1/odom", 5, _odom(5))
    assert _held(w.mcap_path) == 6 and w.seconds_until_flush() is None
    w.write("/ugv1/odom", 6, _odom(6))       # idle afterwards: flush_if_due does it once due
    assert not w.flush_if_due() and _held(w.mcap_path) == 6
    clk.t += 0.1
    assert w.flush_if_due() and _held(w.mcap_path) == 7
    for i in range(7, 7 + 50):               # the count bound: 50 messages in no time
        w.write("/ugv1/odom", i, _odom(i))
    assert _held(w.mcap_path) == 57
    w.close()
    assert sum(count_messages(tmp_path / "b").values()) == 57


def test_rosbag2_record_written_at_open_names_the_run_in_a_cut_file(tmp_path):
    w = BagWriter(tmp_path / "b", {"case": "2", "scenario": "sim_case2"})
    w.add_topic("/ugv1/odom", ODOM)
    w.write("/ugv1/odom", 7, _odom(0))
    w.flush()
    bag = open_bag(w.mcap_path)              # not closed: header, the open-time record, one chunk
    assert bag.truncated and custom_data(bag) == {"recorder": "uav_ugv_formation", "case": "2", "scenario": "sim_case2"}
    emb = bag.embedded_metadata
    # the fields and order of rosbag2 jazzy's YAML::convert<BagMetadata>::encode (rosbag2_storage/yaml.hpp)
    assert list(emb) == ["version", "storage_identifier", "duration", "starting_time", "message_count",
                         "topics_with_message_count", "compression_format", "compression_mode",
                         "relative_file_paths", "files", "custom_data", "ros_distro"]
    assert emb["version"] == 9 and emb["storage_identifier"] == "mcap" and emb["message_count"] == 0
    assert emb["starting_time"]["nanoseconds_since_epoch"] == 2**63 - 1 and emb["ros_distro"]
    assert emb["relative_file_paths"] == ["b_0.mcap"] and emb["topics_with_message_count"] == []
    w.close()
    with open(w.mcap_path, "rb") as f:       # open-time and close-time records, in that order
        recs = [m for m in make_reader(f).iter_metadata() if m.name == "rosbag2"]
    assert len(recs) == 2 and yaml.safe_load(recs[0].metadata["serialized_metadata"]) == emb
    final = yaml.safe_load(recs[-1].metadata["serialized_metadata"])
    assert final == yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


@pytest.fixture(scope="module")
def case2(tmp_path_factory):
    from uav_ugv_formation.bag.synthetic import write_bag
    from uav_ugv_formation.core.scenario import load_scenario
    from uav_ugv_formation.core.sim import simulate

    sc = load_scenario(REPO / "config" / "sim_case2.yaml")
    out = tmp_path_factory.mktemp("rec") / "case2"
    write_bag(sc, simulate(sc), out)
    return out


def test_count_messages_of_a_cut_file_equals_the_complete_chunks_before_the_cut(case2, tmp_path):
    import io

    from mcap.exceptions import EndOfFile
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    mcap = case2 / "case2_0.mcap"
    data = mcap.read_bytes()
    with open(mcap, "rb") as f:               # the complete file's chunk index (summary section)
        idx = make_reader(f).get_summary().chunk_indexes
    bounds, total = [], 0                     # (offset just past chunk i, messages in chunks 0..i)
    for ci in idx:
        end = ci.chunk_start_offset + ci.chunk_length
        try:
            for r in StreamReader(io.BytesIO(data[ci.chunk_start_offset:end]), skip_magic=True).records:
                total += isinstance(r, Message)
        except EndOfFile:                     # the chunk record alone, no footer after it
            pass
        bounds.append((end, total))
    assert len(bounds) > 5 and total == sum(count_messages(case2).values()) == open_bag(case2).message_count
    cut_dir = tmp_path / "cut"
    cut_dir.mkdir()

    def held(cut: int) -> int:
        (cut_dir / "cut_0.mcap").write_bytes(data[:cut])
        return sum(count_messages(cut_dir).values())

    for k, (end, n) in enumerate(bounds[:-1]):
        before = bounds[k - 1][1] if k else 0
        assert held(end - 1) == before, k                       # chunk k one byte short: none of it
        assert held(end) == n, k                                # chunk k complete, its message index cut
        assert held((end + bounds[k + 1][0]) // 2) == n, k      # half of chunk k+1


def test_reindex_of_a_complete_file_reproduces_the_writers_metadata(case2, tmp_path):
    bag = tmp_path / "b"
    shutil.copytree(case2, bag)
    want = yaml.safe_load((bag / "metadata.yaml").read_text())
    (bag / "metadata.yaml").unlink()
    os.rename(bag / "case2_0.mcap", bag / "b_0.mcap")
    want["rosbag2_bagfile_information"]["relative_file_paths"] = ["b_0.mcap"]
    want["rosbag2_bagfile_information"]["files"][0]["path"] = "b_0.mcap"
    line = reindex(bag)
    assert line.startswith(f"reindex: {bag}: wrote metadata.yaml (")
    assert yaml.safe_load((bag / "metadata.yaml").read_text()) == want
    assert not (bag / "b_0.mcap.truncated").exists() and open_bag(bag).clean


def _cut_bag(case2: Path, tmp_path: Path, frac: float) -> tuple[Path, int]:
    bag = tmp_path / "cut"
    bag.mkdir()
    data = (case2 / "case2_0.mcap").read_bytes()
    (bag / "cut_0.mcap").write_bytes(data[: int(len(data) * frac)])
    # no metadata.yaml, a summary saying "not closed": what a killed recorder leaves
    (bag / md.SUMMARY_FILE).write_text(json.dumps({"closed": False, "complete": False, "topics": {}}))
    return bag, sum(count_messages(bag).values())


def test_reindex_repairs_a_cut_bag_into_a_valid_mcap_with_the_same_messages(case2, tmp_path):
    bag, n = _cut_bag(case2, tmp_path, 0.6)
    before = open_bag(bag)
    assert before.truncated and set(integrity(before)) == {
        "no MCAP footer: cut short", "no metadata.yaml", f"{md.SUMMARY_FILE} says the recorder did not close it"}
    msgs = [(m.topic, m.log_time, m.publish_time, m.data) for m in before.messages()]
    assert 0 < n == len(msgs) < open_bag(case2).message_count
    p = subprocess.run([sys.executable, "-m", "uav_ugv_formation.bag.reindex", str(bag)], capture_output=True,
                       text=True, timeout=120, env=dict(os.environ, PYTHONPATH=str(PKG)))
    assert p.returncode == 0 and p.stdout.count("\n") == 1, p.stderr
    assert f"wrote metadata.yaml ({n} messages on 16 topics)" in p.stdout and "cut_0.mcap.truncated" in p.stdout
    assert (bag / "cut_0.mcap.truncated").read_bytes() == (case2 / "case2_0.mcap").read_bytes()[: (bag / "cut_0.mcap.truncated").stat().st_size]
    after = open_bag(bag)
    assert not after.truncated and not after.metadata_reconstructed
    assert integrity(after) == [f"{md.SUMMARY_FILE} says the recorder did not close it (reindexed since)"]
    assert [(m.topic, m.log_time, m.publish_time, m.data) for m in after.messages()] == msgs
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == n and meta["custom_data"]["case"] == "2"     # from the open-time record
    assert json.loads((bag / md.SUMMARY_FILE).read_text())["reindexed"] == {
        "messages": n, "mcap_was_cut": True, "mcap_repaired": True}
    from rosbags.rosbag2 import Reader        # an independent rosbag2 implementation reads the repaired bag
    with Reader(bag) as rb:
        assert rb.message_count == n
        assert [(c.topic, t, d) for c, t, d in rb.messages()] == [(m[0], m[1], m[3]) for m in msgs]
    with open(bag / "cut_0.mcap", "rb") as f:  # the seeking reader needs the summary the cut file lacked
        assert make_reader(f).get_summary().statistics.message_count == n
    assert reindex(bag).endswith("topics)")   # a second run: nothing left to repair


@pytest.mark.skipif(MCAP_CLI is None, reason="the official MCAP CLI (mcap) is not on PATH (see bags/README.md)")
def test_mcap_doctor_fails_on_the_cut_file_and_passes_after_reindex(case2, tmp_path):
    assert subprocess.run([MCAP_CLI, "doctor", str(case2 / "case2_0.mcap")], capture_output=True).returncode == 0
    bag, n = _cut_bag(case2, tmp_path, 0.4)
    cut = subprocess.run([MCAP_CLI, "doctor", str(bag / "cut_0.mcap")], capture_output=True, text=True)
    assert cut.returncode != 0 and "Footer" in cut.stdout + cut.stderr
    reindex(bag)
    ok = subprocess.run([MCAP_CLI, "doctor", str(bag / "cut_0.mcap")], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    info = subprocess.run([MCAP_CLI, "info", str(bag / "cut_0.mcap")], capture_output=True, text=True)
    assert info.returncode == 0 and f"messages:    {n}" in info.stdout, info.stdout


def test_a_cut_bags_report_names_its_case_from_the_open_time_record(tmp_path):
    w = BagWriter(tmp_path / "b", {"case": "2", "scenario": "sim_case2"}, flush_period_s=1e9)
    w.add_topic("/ugv1/tracking", graph.TYPES[graph.TRACKING])
    for i in range(40):
        w.write("/ugv1/tracking", i * 20_000_000, ts.serialize(graph.TYPES[graph.TRACKING], {
            "header": {"stamp": {"sec": 0, "nanosec": i * 20_000_000}}, "phase": 1 + (i >= 20), "e_x": 0.01 * i,
            "reentry_scale": 1.0}))               # not held, not ramping back in (#13): every sample counts
    w.flush()                                 # then the recorder dies: no summary, no footer, no metadata.yaml
    env = dict(os.environ, PYTHONPATH=str(PKG))
    p = subprocess.run([sys.executable, "-m", "uav_ugv_formation.bag.report", str(tmp_path / "b"), "--out",
                        str(tmp_path / "rep"), "--no-plots"], capture_output=True, text=True, timeout=120, env=env)
    assert p.returncode == 0, p.stderr
    warn = [ln for ln in p.stderr.splitlines() if "warning" in ln]
    assert len(warn) == 1 and "not closed cleanly" in warn[0] and "using the 40 message(s)" in warn[0]
    rep = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert rep["case"] == 2 and rep["bag"]["clean"] is False and rep["table2"]["ugv1"]["samples"] == 20
    assert rep["table2"]["ugv1"]["mean_abs_ex"] == pytest.approx(sum(0.01 * i for i in range(20, 40)) / 20)
    assert "TRUNCATED" in p.stdout and "Case 2" in p.stdout


def test_replay_keeps_command_topics_off_the_robots_unless_allowed():
    for t in ("/ugv1/cmd_vel", "/ugv1/wheel_torques", "/robotino2/estop", "/fleet/ugv7/cmd_vel"):
        assert graph.is_command_topic(t)
        assert out_topic(t, allow_commands=False) == "/replay" + t
        assert out_topic(t, allow_commands=True) == t
        assert out_topic(t, False, "/sim") == "/sim" + t
    for t in ("/ugv1/odom", "/ugv1/tracking", "/clock", "/leader/state", "/cmd_vel_stats", "/formation/shape"):
        assert not graph.is_command_topic(t) and out_topic(t, allow_commands=False) == t
