"""foxglove_bridge: a WebSocket client gets live graph messages per the Foxglove protocol.

A short Sec. 7.1 run started by ``run_scenario.sh --foxglove`` (real processes
over Fast DDS); a ``websocket-client`` connection to the bridge on 127.0.0.1
with subprotocol ``foxglove.sdk.v1``: it reads the ``advertise`` operations,
subscribes to three channels, and decodes the binary MessageData frames
(opcode 1, uint32 subscription id, uint64 log time, CDR payload) with rosbags'
Jazzy typestore, which shares no code with rclpy or the SDK.
"""
from __future__ import annotations

import json
import re
import socket
import struct
import subprocess
import threading
import time
from typing import Any, Optional

import pytest
import yaml

from fault_util import ProbeNode
from graph_util import SCRIPTS, graph_env, require_graph, stop, wait_for
from test_visualizer import _short

from uav_ugv_formation.bag import typestore as ts

WANT = {"/ugv1/tracking": "uav_ugv_msgs/msg/TrackingState", "/tf": "tf2_msgs/msg/TFMessage",
        "/formation/markers": "visualization_msgs/msg/MarkerArray"}


@pytest.fixture(autouse=True)
def _graph():
    require_graph()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _connect(port: int, deadline: float):
    import websocket

    while True:
        try:
            return websocket.create_connection(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], timeout=5)
        except (ConnectionError, OSError, websocket.WebSocketException):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def _transform(child: str, x: float):
    """A static transform map -> ``child`` at (x, 0, 0), no rotation."""
    from geometry_msgs.msg import TransformStamped

    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = "map", child
    t.transform.translation.x, t.transform.rotation.w = x, 1.0
    return t


def _first_static(ws, sub: int, deadline: float) -> tuple[bool, Optional[Any]]:
    """Subscribe (id ``sub``) to /tf_static once it is advertised, then read until its first message or
    ``deadline`` (monotonic s): (subscribed, that TFMessage or None)."""
    import websocket

    subscribed = False
    while time.monotonic() < deadline:
        try:
            opcode, frame = ws.recv_data()
        except websocket.WebSocketTimeoutException:
            continue
        if opcode == websocket.ABNF.OPCODE_TEXT and not subscribed:
            op = json.loads(frame)
            ch = next((c for c in op["channels"] if c["topic"] == "/tf_static"), None) \
                if op["op"] == "advertise" else None
            if ch is not None:
                ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sub, "channelId": ch["id"]}]}))
                subscribed = True
        elif opcode == websocket.ABNF.OPCODE_BINARY and struct.unpack_from("<I", frame, 1)[0] == sub:
            return True, ts.deserialize("tf2_msgs/msg/TFMessage", bytes(frame[13:]))
    return subscribed, None


def test_live_messages_over_the_foxglove_protocol(tmp_path):
    import websocket

    port = _free_port()
    out = tmp_path / "run"
    config = _short(tmp_path)
    cfg = yaml.safe_load(config.read_text())
    cfg["tvf"]["duration_s"] = 20.0          # outlasts a bridge that starts slowly on a loaded machine
    config.write_text(yaml.safe_dump(cfg))
    proc = subprocess.Popen([str(SCRIPTS / "run_scenario.sh"), str(config), "--out", str(out), "--quiet",
                             "--foxglove", "--foxglove-port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=graph_env())
    lines: list[str] = []
    threading.Thread(target=lambda: [lines.append(line) for line in proc.stdout], daemon=True).start()
    try:
        ws = _connect(port, time.monotonic() + 120)
        assert ws.getsubprotocol() == "foxglove.sdk.v1"
        channels: dict[str, dict] = {}
        subscribed: dict[int, str] = {}
        got: dict[str, list] = {t: [] for t in WANT}
        statuses: list[dict] = []
        retries = 0
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and min(len(v) for v in got.values()) < 20:
            try:
                opcode, frame = ws.recv_data()
            except websocket.WebSocketTimeoutException:
                continue
            except websocket.WebSocketConnectionClosedException:
                break                                                     # the run ended: the bridge stopped
            if opcode == websocket.ABNF.OPCODE_TEXT:
                op = json.loads(frame)
                if op["op"] == "advertise":
                    for ch in op["channels"]:
                        channels[ch["topic"]] = ch
                    new = [ch for t, ch in channels.items() if t in WANT and t not in subscribed.values()]
                    if new:
                        subs = [{"id": 100 + ch["id"], "channelId": ch["id"]} for ch in new]
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                        subscribed.update({100 + ch["id"]: ch["topic"] for ch in new})
                elif op["op"] == "status":
                    statuses.append(op)
                    # the SDK refused a subscription to a channel it had advertised ("Unknown channel ID", seen
                    # once in 13 runs, at start-up): subscribe again, as a client retries a refused request
                    refused = re.fullmatch(r"Unknown channel ID: (\d+)", op.get("message", ""))
                    if refused and retries < 3 and 100 + int(refused[1]) in subscribed:
                        retries += 1
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": 100 + int(refused[1]), "channelId": int(refused[1])}]}))
            elif opcode == websocket.ABNF.OPCODE_BINARY:
                assert frame[0] == 0x01                                   # MessageData
                sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                topic = subscribed[sub_id]
                got[topic].append((log_time, ts.deserialize(WANT[topic], bytes(frame[13:]))))
        ws.close()
    finally:
        if proc.poll() is None:
            try:
                proc.wait(timeout=300)
            except subprocess.TimeoutExpired:
                stop(proc)
    assert proc.returncode == 0, "".join(lines)
    assert min(len(v) for v in got.values()) >= 20, ({t: len(v) for t, v in got.items()}, statuses)
    if retries:
        print(f"\nfoxglove: {retries} subscription(s) refused as unknown channel and retried: {statuses}")
    for topic, typ in WANT.items():       # the bag's schema: the same layout works live and on a bag
        ch = channels[topic]
        assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == ("cdr", typ, "ros2msg")
        assert ch["schema"] == ts.message_definition(typ)
    track = [m for _, m in got["/ugv1/tracking"]]
    assert all(m.robot_name == "ugv1" for m in track)
    ns = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in track]
    # steps in order (one writer); a step twice only when the plant resent it (the controller answers again).
    # Best effort: under load the bridge may miss a step, so no claim that every step arrives.
    assert all(n % 20_000_000 == 0 for n in ns) and ns == sorted(ns) and len(ns) - len(set(ns)) <= 5
    frames = {(t.header.frame_id, t.child_frame_id) for _, m in got["/tf"] for t in m.transforms}
    assert ("ugv1/odom", "ugv1/base_link") in frames and ("map", "leader/base_link") in frames
    curves = [mk for _, m in got["/formation/markers"] for mk in m.markers if mk.ns == "curve"]
    assert curves and all(len(c.points) == 121 for c in curves)
    # log time is the bridge's sim clock: within a few steps of the message's own stamp
    for log_time, m in got["/ugv1/tracking"]:
        stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        assert abs(log_time - stamp) < 1_000_000_000
    # the live view listened only: the recording is complete
    counts = json.loads((out / "counts.json").read_text())
    assert all(c["published"] == c["recorded"] for c in counts.values()), counts
    log = (out / "logs" / "foxglove_bridge.log").read_text()
    assert f"ws://127.0.0.1:{port}" in log and "forwarded" in log


def test_a_bridge_that_cannot_serve_fails_the_run_with_status_4(tmp_path):
    """Port taken: the run itself completes (recorded), run_scenario.sh exits 4 naming the bridge and the port.

    Run inside the test's network namespace: the port is taken in the namespace the run uses."""
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        out = tmp_path / "run"
        proc = subprocess.run([str(SCRIPTS / "run_scenario.sh"), str(_short(tmp_path)), "--out", str(out), "--quiet",
                               "--foxglove", "--foxglove-port", str(port)],
                              capture_output=True, text=True, env=graph_env(), timeout=600)
    assert proc.returncode == 4, proc.stdout + proc.stderr
    # one verdict line naming the bridge, its own status and its last words (the port); the run was not stopped
    line = [ln for ln in proc.stderr.splitlines() if ln.startswith("[run] NODE_FAILURE (exit 4): /foxglove_bridge:")]
    assert len(line) == 1 and "status 2" in line[0] and f"ws://127.0.0.1:{port}" in line[0] and "port" in line[0], \
        proc.stderr
    verdict = json.loads((out / "run.json").read_text())
    assert [(f["node"], f["status"], f["stopped_run"]) for f in verdict["faults"]] == [("/foxglove_bridge", 4, False)]
    assert verdict["estop"] is None                      # the run was not stopped for it
    counts = json.loads((out / "counts.json").read_text())
    assert all(c["published"] == c["recorded"] for c in counts.values())     # nothing recorded was lost
    assert (out / "summary.json").exists()


def test_the_held_static_frames_are_the_newest_per_child_frame_and_the_phase_its_last_sample():
    from rclpy.serialization import deserialize_message, serialize_message
    from tf2_msgs.msg import TFMessage
    from uav_ugv_formation.nodes.foxglove_bridge import LatchedState

    def tf(*frames) -> bytes:
        return serialize_message(TFMessage(transforms=[_transform(child, x) for child, x in frames]))

    held = LatchedState()
    assert held.get("/tf_static") is None
    assert held.hold("/tf_static", tf(("a", 1.0), ("b", 2.0))) is True
    assert held.hold("/tf_static", tf(("b", 3.0))) is False            # no new frame: b moved
    assert held.hold("/tf_static", tf(("c", 4.0))) is True
    merged = deserialize_message(held.get("/tf_static"), TFMessage)
    assert sorted((t.child_frame_id, t.transform.translation.x) for t in merged.transforms) == \
        [("a", 1.0), ("b", 3.0), ("c", 4.0)]
    assert held.hold("/formation/phase", b"one") is True and held.hold("/formation/phase", b"two") is False
    assert held.get("/formation/phase") == b"two"


class _StaticFrames(ProbeNode):
    """Two latched /tf_static publishers in this test process, as a graph with a second static-frame source has:
    ``first`` sends frames a and b, then both again with b moved (as tf2's StaticTransformBroadcaster resends its
    whole set: a depth-1 writer keeps its last sample only); ``second`` sends frame c."""

    def setup(self) -> None:
        from tf2_msgs.msg import TFMessage
        from uav_ugv_formation.nodes.formation_visualizer import TF_STATIC_QOS

        first = self.node.create_publisher(TFMessage, "/tf_static", TF_STATIC_QOS)
        second = self.node.create_publisher(TFMessage, "/tf_static", TF_STATIC_QOS)
        first.publish(TFMessage(transforms=[_transform("a", 1.0), _transform("b", 2.0)]))
        first.publish(TFMessage(transforms=[_transform("a", 1.0), _transform("b", 3.0)]))
        second.publish(TFMessage(transforms=[_transform("c", 4.0)]))
        self.pubs = (first, second)


def test_a_client_that_subscribes_after_the_latched_samples_came_gets_them(tmp_path):
    """The bridge's reader takes the latched /tf_static samples when it matches their writers, before any client
    is there (waited for: the bridge's log says it holds the three frames of both writers). A client that subscribes then
    still gets the static frames, the newest of each child frame over both writers, in one TFMessage, and the
    same again on a second subscription (a second client)."""
    env = graph_env()
    port = _free_port()
    frames = _StaticFrames(env, "static_frames")
    log = tmp_path / "bridge.log"
    with open(log, "w") as out:
        bridge = subprocess.Popen([str(SCRIPTS / "run_foxglove_bridge.sh"), "--scenario", str(_short(tmp_path)),
                                   "-p", f"port:={port}", "-p", "topics:=['/tf_static']"],
                                  stdout=out, stderr=subprocess.STDOUT, env=env)
    got: list = []
    try:
        assert wait_for(lambda: "/tf_static: holding 3 static frames" in log.read_text()
                        or bridge.poll() is not None, 120), log.read_text()
        assert bridge.poll() is None, log.read_text()
        for sub in (1, 2):                       # two clients, one after the other
            ws = _connect(port, time.monotonic() + 60)
            # the deadline bounds a failing test, it is no timing claim
            subscribed, msg = _first_static(ws, sub, time.monotonic() + 60)
            ws.close()
            assert msg is not None, (sub, subscribed, log.read_text())
            got.append(msg)
    finally:
        stop(bridge)
        frames.close()
    for msg in got:
        assert sorted((t.child_frame_id, t.transform.translation.x) for t in msg.transforms) == \
            [("a", 1.0), ("b", 3.0), ("c", 4.0)]
    assert "re-sent 2 latched states" in log.read_text(), log.read_text()


def test_a_late_live_view_of_a_composed_graph_gets_the_static_frames(tmp_path):
    """--compose all, nothing recorded, the bridge started once the run is under way: /tf_static (sent at step 0,
    when no reader outside the process was matched, so not written to DDS) still reaches it. Realtime mode, so
    the run outlasts a bridge that starts slowly on a loaded machine."""
    port = _free_port()
    env = graph_env()
    out = tmp_path / "run"
    config = _short(tmp_path)
    cfg = yaml.safe_load(config.read_text())
    cfg["tvf"]["duration_s"] = 180.0         # realtime: alive while a slow bridge starts; stopped once the frames are in
    config.write_text(yaml.safe_dump(cfg))
    proc = subprocess.Popen([str(SCRIPTS / "run_scenario.sh"), str(config), "--out", str(out),
                             "--no-record", "--compose", "all", "--mode", "realtime"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    lines: list[str] = []
    threading.Thread(target=lambda: [lines.append(line) for line in proc.stdout], daemon=True).start()
    bridge = None
    static = None
    subscribed = False
    try:
        deadline = time.monotonic() + 240
        while not any(re.search(r"t = +[1-9][0-9.]* s", ln) for ln in lines) and time.monotonic() < deadline:
            time.sleep(0.1)                                        # the plant is past step 0
        assert proc.poll() is None, "".join(lines)
        bridge_log = open(tmp_path / "bridge.log", "w")
        bridge = subprocess.Popen([str(SCRIPTS / "run_foxglove_bridge.sh"), "--scenario", str(config),
                                   "-p", f"port:={port}", "-p", "use_sim_time:=true"],
                                  stdout=bridge_log, stderr=subprocess.STDOUT, env=env)
        ws = _connect(port, time.monotonic() + 120)
        assert proc.poll() is None, "the run ended before the bridge was up: " + "".join(lines[-3:])
        subscribed, static = _first_static(ws, 7, deadline)
        ws.close()
    finally:
        if bridge is not None:
            stop(bridge)
            bridge_log.close()
        stop(proc, timeout=60)          # SIGINT: run_scenario stops the graph (130), or it had ended (0)
    assert proc.returncode in (0, 130), "".join(lines)
    assert static is not None, ("no /tf_static reached the live view; "
                                f"{'subscribed' if subscribed else 'never advertised'}; bridge log: "
                                + (tmp_path / "bridge.log").read_text()[-3000:] + "\nrun: " + "".join(lines[-20:]))
    assert sorted(t.child_frame_id for t in static.transforms) == ["ugv1/odom", "ugv2/odom", "ugv3/odom"]
