"""src/tf2_msgs: the workspace's build of Jazzy's tf2_msgs has Jazzy's type hash.

RViz, Foxglove and a Jazzy install match ``/tf`` by type name and RIHS01 type
hash (rmw puts it in every endpoint's user data; rosbag2 writes it as
``type_description_hash``). The hash of ``tf2_msgs/msg/TFMessage`` published
by ROS 2 Jazzy is

    RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087

as found in independent public sources: CARLA's hand-kept CDR topic table
(carla-simulator/carla, LibCarla ``CdrTopicInfo<tf2_msgs::msg::TFMessage>``,
generated from a ROS 2 install), Zenoh liveliness keys captured from a live
Jazzy graph (``0/tf/tf2_msgs::msg::dds_::TFMessage_/RIHS01_e369d0f0...``), and
rosbags' own RIHS01 implementation over its Jazzy typestore (rosbags 0.11.9,
computed below, not taken from rosidl). The geometry_msgs and std_msgs parts
(TransformStamped RIHS01_0a241f87..., Header RIHS01_f49fb3ae...) come from the
wheels. Checked three ways: the JSON type description rosidl installed, the
hash a real DDS endpoint announces, and a CDR round trip of a filled message.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

JAZZY_TFMESSAGE_RIHS01 = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
JAZZY_TF2ERROR_RIHS01 = "RIHS01_db2485e7d6a0ec75bf087e058ee45df682acc3a621ca7780503d10aac141809a"  # CARLA's table too

if os.environ.get("UAV_UGV_REQUIRE_ROS") == "1":
    import rclpy
    from tf2_msgs.msg import TF2Error, TFMessage
else:
    rclpy = pytest.importorskip("rclpy")
    tf2 = pytest.importorskip("tf2_msgs.msg")
    TFMessage, TF2Error = tf2.TFMessage, tf2.TF2Error


def _installed_json(name: str) -> dict:
    from ament_index_python.packages import get_package_share_directory
    return json.loads((Path(get_package_share_directory("tf2_msgs")) / "msg" / f"{name}.json").read_text())


def test_installed_type_description_has_the_jazzy_hash():
    hashes = {h["type_name"]: h["hash_string"] for h in _installed_json("TFMessage")["type_hashes"]}
    assert hashes["tf2_msgs/msg/TFMessage"] == JAZZY_TFMESSAGE_RIHS01
    assert hashes["geometry_msgs/msg/TransformStamped"] == \
        "RIHS01_0a241f87d04668d94099cbb5ba11691d5ad32c2f29682e4eb5653424bd275206"
    err = {h["type_name"]: h["hash_string"] for h in _installed_json("TF2Error")["type_hashes"]}
    assert err["tf2_msgs/msg/TF2Error"] == JAZZY_TF2ERROR_RIHS01


def test_rosbags_jazzy_typestore_agrees():
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    assert store.hash_rihs01("tf2_msgs/msg/TFMessage") == JAZZY_TFMESSAGE_RIHS01
    assert store.hash_rihs01("tf2_msgs/msg/TF2Error") == JAZZY_TF2ERROR_RIHS01


def test_dds_endpoint_announces_the_jazzy_hash():
    """The hash the compiled type support gives rmw, read back from the graph."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=231)
    try:
        node = rclpy.create_node("tf_hash_probe", context=ctx)
        node.create_publisher(TFMessage, "/tf_hash_probe", 1)
        infos = node.get_publishers_info_by_topic("/tf_hash_probe")
        assert [i.topic_type for i in infos] == ["tf2_msgs/msg/TFMessage"]
        assert str(infos[0].topic_type_hash) == JAZZY_TFMESSAGE_RIHS01
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_cdr_round_trip_with_rosbags():
    """Bytes rclpy serialises decode with rosbags' independent Jazzy definition, and back."""
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import deserialize_message, serialize_message
    from rosbags.typesys import Stores, get_typestore

    t = TransformStamped()
    t.header.stamp.sec, t.header.stamp.nanosec, t.header.frame_id = 12, 60_000_000, "map"
    t.child_frame_id = "ugv1/odom"
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = 1.5, -2.25, 0.125
    t.transform.rotation.z, t.transform.rotation.w = 0.6, 0.8
    msg = TFMessage(transforms=[t, t])
    data = serialize_message(msg)
    store = get_typestore(Stores.ROS2_JAZZY)
    decoded = store.deserialize_cdr(data, "tf2_msgs/msg/TFMessage")
    assert len(decoded.transforms) == 2
    d = decoded.transforms[1]
    assert (d.header.stamp.sec, d.header.stamp.nanosec, d.header.frame_id, d.child_frame_id) == \
        (12, 60_000_000, "map", "ugv1/odom")
    assert (d.transform.translation.x, d.transform.translation.y, d.transform.rotation.z) == (1.5, -2.25, 0.6)
    again = deserialize_message(bytes(store.serialize_cdr(decoded, "tf2_msgs/msg/TFMessage")), TFMessage)
    assert again == msg
    assert TF2Error.TRANSFORM_ERROR == 6


def test_a_ros_install_with_tf2_msgs_is_not_shadowed(tmp_path):
    """System mode: setup.sh builds src/tf2_msgs only when no other prefix provides tf2_msgs."""
    import subprocess

    repo = Path(__file__).resolve().parents[1]
    jazzy = tmp_path / "opt_ros_jazzy"
    (jazzy / "share" / "tf2_msgs").mkdir(parents=True)
    (jazzy / "share" / "tf2_msgs" / "package.xml").write_text("<package><name>tf2_msgs</name></package>")

    def provider(prefixes: list) -> str:
        cmd = 'source scripts/_common.sh; tf2_msgs_provider'
        env = dict(os.environ, AMENT_PREFIX_PATH=":".join(str(p) for p in prefixes))
        return subprocess.run(["bash", "-c", cmd], cwd=repo, env=env, capture_output=True, text=True,
                              check=True).stdout.strip()

    assert provider([repo / "install", tmp_path / "none", jazzy]) == str(jazzy)
    assert provider([repo / "install", repo / ".venv"]) == ""            # wheels: ours is the only one
    setup = (repo / "scripts" / "setup.sh").read_text()
    assert 'tf2_prefix="$(tf2_msgs_provider)"' in setup and "SKIP_ARGS=(--packages-skip tf2_msgs)" in setup
