"""The Robotino REST client and its loops against the emulated robot (a real HTTP server on 127.0.0.1),
without ROS: bodies, login, HTTP 400, one deadline per request, idle courtesy, stop within its deadline."""
from __future__ import annotations

import json
import math
import socket
import threading
import time

import graph_util
import pytest

from uav_ugv_formation.drivers.http_deadline import DeadlineExceeded, DeadlineHTTPConnection
from uav_ugv_formation.drivers.robotino_client import RobotinoRestClient
from uav_ugv_formation.drivers.robotino_payloads import (RestError, ir_distance, omnidrive_body, parse_bumper,
                                                         parse_distances, parse_odometry, parse_power)
from uav_ugv_formation.drivers.robotino_rest import Backoff, RobotinoRestDriver


def wait_for(pred, timeout=20.0):
    return graph_util.wait_for(pred, timeout, period=0.01)


# ------------------------------------------------------------------------------------ payloads
def test_parsers():
    r = parse_odometry([1.0, -2.0, 0.5, 0.1, 0.0, 0.2, 17])
    assert (r.x, r.y, r.phi, r.vx, r.vy, r.omega, r.seq) == (1.0, -2.0, 0.5, 0.1, 0.0, 0.2, 17)
    assert parse_odometry({"x": 1, "y": 2, "rot": 3, "vx": 4, "vy": 5, "omega": 6}).phi == 3.0
    for bad in ([1, 2, 3], "x", [1, 2, float("nan"), 0, 0, 0, 1], [True, 0, 0, 0, 0, 0, 1]):
        with pytest.raises(ValueError):
            parse_odometry(bad)
    assert parse_bumper({"value": True}) is True and parse_bumper(False) is False
    with pytest.raises(ValueError):
        parse_bumper("yes")
    assert parse_distances([0.3] * 9) == [0.3] * 9
    with pytest.raises(ValueError):
        parse_distances([0.3] * 8)
    p = parse_power({"voltage": 24.1, "current": 1.5, "ext_power": True, "batteryType": "NiMH", "batteryLow": False})
    assert (p.voltage, p.current, p.ext_power, p.battery_type) == (24.1, 1.5, True, "NiMH")
    assert math.isnan(parse_power({"voltage": 23.0}).current)


def test_ir_distance_is_the_api2_table():
    assert ir_distance(0.3) == pytest.approx(0.41) and ir_distance(2.55) == pytest.approx(0.04)
    assert ir_distance(1.3) == pytest.approx(0.10)
    assert ir_distance((1.3 + 1.4) / 2) == pytest.approx(0.095)       # linear between table points
    assert ir_distance(0.1) == math.inf and ir_distance(3.0) == pytest.approx(0.04)
    assert ir_distance(0.2, "metres") == 0.2 and ir_distance(0.6, "metres") == math.inf


def test_omnidrive_body_refuses_what_the_robot_refuses():
    assert json.loads(omnidrive_body(0.3, 0.0, -0.5)) == [0.3, 0.0, -0.5]
    for bad in ((float("inf"), 0, 0), (2.01, 0, 0), (0, -2.5, 0), (0, 0, 3.01)):
        with pytest.raises(ValueError):
            omnidrive_body(*bad)
    assert json.loads(omnidrive_body(2.0, -2.0, 3.0)) == [2.0, -2.0, 3.0]


def test_backoff_doubles_and_caps():
    b = Backoff(0.05, 0.4)
    assert [b.failure() for _ in range(6)] == [0.05, 0.1, 0.2, 0.4, 0.4, 0.4]
    b.success()
    assert b.failure() == 0.05


# ------------------------------------------------------------------------------------ HTTP framing
def _raw_server(answers: list[bytes]):
    """A server that answers each request on one connection with the next canned bytes."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)

    def serve():
        conn, _ = srv.accept()
        with conn:
            for a in answers:
                buf = b""
                while b"\r\n\r\n" not in buf:
                    buf += conn.recv(4096)
                conn.sendall(a)
            time.sleep(0.2)
    threading.Thread(target=serve, daemon=True).start()
    return srv


def test_http_framings_on_one_connection():
    srv = _raw_server([b"HTTP/1.1 200 OK\r\nContent-Length: 2\r\n\r\n{}",
                       b"HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n3\r\n[1,\r\n2\r\n2]\r\n0\r\n\r\n",
                       b"HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\n\r\n",
                       b"HTTP/1.1 200 OK\r\nConnection: close\r\n\r\n[true]"])
    c = DeadlineHTTPConnection("127.0.0.1", srv.getsockname()[1])
    assert c.request("GET", "/a", None, 5.0) == (200, b"{}")
    assert c.request("GET", "/b", None, 5.0) == (200, b"[1,2]")
    assert c.request("GET", "/c", None, 5.0) == (404, b"")
    assert c.request("GET", "/d", None, 5.0) == (200, b"[true]")
    srv.close()


def test_one_deadline_per_request_on_a_server_that_trickles(emulator):
    """Issue #13: one byte per 0.15 s kept a POST busy for 10.8 s; now the request ends at its deadline."""
    emu = emulator(slow_byte_s=0.15)
    c = RobotinoRestClient("127.0.0.1", emu.port, timeout=0.2)
    t0 = time.monotonic()
    with pytest.raises(RestError) as info:
        c.post_omnidrive(0.1, 0.0, 0.0)
    took = time.monotonic() - t0
    assert info.value.kind == "timeout"
    print(f"\n[robotino_rest] trickling server (1 byte / 0.15 s): POST gave up after {1000 * took:.0f} ms "
          f"(deadline 200 ms)")
    with pytest.raises(DeadlineExceeded):
        DeadlineHTTPConnection("127.0.0.1", emu.port).request("GET", "/data/bumper", None, 0.3)


# ------------------------------------------------------------------------------------ client vs emulator
def test_client_login_rejection_and_errors(emulator):
    emu = emulator(sid="s3cret")
    anon = RobotinoRestClient("127.0.0.1", emu.port, timeout=1.0)
    with pytest.raises(RestError) as info:
        anon.post_omnidrive(0.1, 0.0, 0.0)
    assert info.value.kind == "login" and info.value.status == 401 and "s3cret" not in str(info.value)
    c = RobotinoRestClient("127.0.0.1", emu.port, timeout=1.0, sid="s3cret")
    c.post_omnidrive(0.1, 0.0, 0.2)
    assert emu.requests[-1].body == [0.1, 0.0, 0.2] and emu.requests[-1].sid == "s3cret"
    assert c.get_bumper() is False and c.get_odometry().seq >= 0 and len(c.get_distances()) == 9
    assert c.get_power().voltage == 24.1
    with pytest.raises(RestError, match="HTTP 404") as info:
        c.request("GET", "/data/nothing")
    assert info.value.kind == "http"
    # a body the robot rejects: HTTP 400 names the body, and the robot is set to zero
    with pytest.raises(RestError) as info:
        c.request("POST", "/data/omnidrive", b"[2.5, 0.0, 0.0]")
    assert info.value.kind == "rejected" and "[2.5, 0.0, 0.0]" in str(info.value)
    assert emu.drive.setpoint == [0.0, 0.0, 0.0]
    emu.stop()
    with pytest.raises(RestError) as info:
        c.get_bumper()
    assert info.value.kind == "network"
    c.close()


def test_driver_idle_courtesy_and_resume(emulator):
    emu = emulator()
    d = RobotinoRestDriver("127.0.0.1", emu.port, send_rate_hz=20.0, idle_after=10, bumper_rate_hz=0,
                           hold_timeout=5.0)
    d.start()
    try:
        assert wait_for(lambda: d.stats.snapshot()["idle"])
        quiet = len(emu.omnidrive_requests())
        assert quiet == 10 and all(r.body == [0.0, 0.0, 0.0] for r in emu.omnidrive_requests())
        t = time.monotonic()
        assert wait_for(lambda: d.stats.snapshot()["idle_skipped"] >= 10)     # half a second of quiet
        assert len(emu.omnidrive_requests()) == quiet
        d.set_command(0.2, 0.0, 0.1)                                         # resumes at once
        assert wait_for(lambda: any(r.body == [0.2, 0.0, 0.1] for r in emu.omnidrive_requests(t)))
        t_stop, base = time.monotonic(), d.stats.snapshot()["idle_skipped"]
        d.set_command(0.0, 0.0, 0.0, stop=True)               # a safety stop: 3 zeros, then quiet
        assert wait_for(lambda: d.stats.snapshot()["idle"] and d.stats.snapshot()["idle_skipped"] > base + 5)
        assert [r.body for r in emu.omnidrive_requests(t_stop)] == [[0.0, 0.0, 0.0]] * 3
    finally:
        d.stop(send_zero=False)


def test_driver_zeroes_a_command_that_is_not_refreshed(emulator):
    emu = emulator()
    d = RobotinoRestDriver("127.0.0.1", emu.port, send_rate_hz=20.0, bumper_rate_hz=0, hold_timeout=0.25)
    d.start()
    try:
        t0 = time.monotonic()
        d.set_command(0.2, 0.0, 0.1)          # set once, never refreshed (a stalled owner)
        assert wait_for(lambda: any(p.body == [0.2, 0.0, 0.1] for p in emu.omnidrive_requests(t0))
                        and emu.omnidrive_requests(t0)[-1].body == [0.0, 0.0, 0.0])
        posts = emu.omnidrive_requests(t0)
        first = next(p.t for p in posts if p.body == [0.2, 0.0, 0.1])
        assert next(p.t for p in posts if p.t > first and p.body == [0.0, 0.0, 0.0]) - t0 >= 0.25 - 0.01
        assert d.stats.snapshot()["stale_zeroed"] >= 1
    finally:
        d.stop(send_zero=False)


def test_driver_stop_sends_zero_and_keeps_its_deadline_on_a_stuck_server(emulator):
    emu = emulator()
    d = RobotinoRestDriver("127.0.0.1", emu.port, send_rate_hz=20.0, bumper_rate_hz=50.0,
                           sensors=(("odometry", 20.0, None),))
    d.start()
    d.set_command(0.3, 0.0, 0.0)
    assert wait_for(lambda: any(r.body == [0.3, 0.0, 0.0] for r in emu.omnidrive_requests()))
    assert d.stop(deadline_s=0.6) is True and emu.omnidrive_requests()[-1].body == [0.0, 0.0, 0.0]
    slow = emulator(slow_byte_s=0.15)
    d2 = RobotinoRestDriver("127.0.0.1", slow.port, send_rate_hz=20.0, bumper_rate_hz=50.0,
                            sensors=(("odometry", 20.0, None),))
    d2.start()
    assert wait_for(lambda: d2.stats.snapshot()["errors"] >= 2)
    assert d2.stats.snapshot()["last_error_kind"] == "timeout"
    t0 = time.monotonic()
    assert d2.stop(deadline_s=0.6) is False                    # zero could not be delivered: said so
    print(f"\n[robotino_rest] stop on a trickling server took {1000 * (time.monotonic() - t0):.0f} ms "
          f"(deadline 600 ms)")
    loops = ("robotino-drive", "robotino-bumper", "robotino-sensors")
    assert wait_for(lambda: not any(t.is_alive() and t.name in loops for t in threading.enumerate()))
