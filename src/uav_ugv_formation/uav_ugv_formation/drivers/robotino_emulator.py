"""An emulated Robotino: the robot's REST endpoints over a real HTTP/1.1 server on 127.0.0.1.

The drive behaves as :class:`core.robotino_firmware.RobotinoDrive` (per-axis
clipping, the 50 Hz ramp, HTTP 400 and stop beyond the REST bounds, the 500 ms
motor timeout, odometry seq counting 50 Hz updates).  Endpoints, as on the
robot (see :mod:`.robotino_rest`): ``POST /data/omnidrive``, ``GET
/data/odometry``, ``/data/bumper``, ``/data/distancesensorarray``,
``/data/powermanagement``.  With ``sid`` set, a request without
``?sid=<sid>`` is answered 401 (the robot's exact status is not documented;
the bridge treats 401 and 403 alike).  Every request is recorded with its
``time.monotonic()`` arrival time.

Faults for tests: ``slow_byte_s`` sends every answer one byte at a time with
that delay (issue #13's slow server); ``reject_above`` answers 400 to any
|vx| above it (a robot whose limits differ); :meth:`stop` closes the listening socket
*and* every open keep-alive connection (a robot that went away);
:meth:`start` binds the same port again.

Command line (one process, several robots)::

    robotino_emulator --port 18080 --port 18081 [--host 127.0.0.1] [--sid S] [--model robotino4]

prints one ``listening on HOST:PORT`` line per robot and serves until SIGINT
or SIGTERM (exit 0; 2 on a bad option or a port in use); ``--stats FILE``
writes per port the re-send figures (:meth:`RobotinoEmulator.post_statistics`)
and, under ``final``, the robot's state at exit (:meth:`RobotinoEmulator.final_state`).
"""
from __future__ import annotations

import argparse
import json
import math
import signal
import socket
import sys
import threading
import time
import urllib.parse
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any, Optional

from ..core.robotino import ROBOT_MODELS, RobotinoGeometry
from ..core.robotino_firmware import RobotinoDrive


@dataclass(frozen=True)
class Request:
    t: float
    method: str
    path: str
    body: Any
    status: int
    sid: Optional[str]


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class RobotinoEmulator:
    """One emulated robot on ``host:port`` (module docstring)."""

    def __init__(self, port: Optional[int] = None, host: str = "127.0.0.1", model: str = "robotino4",
                 sid: str = "", bumper_format: str = "object", odometry_start: tuple[float, float, float] = (0, 0, 0),
                 slow_byte_s: float = 0.0, reject_above: float = math.inf) -> None:
        m = ROBOT_MODELS[model]
        self.host, self.port = host, port or free_port()
        self.sid, self.bumper_format, self.slow_byte_s = sid, bumper_format, slow_byte_s
        self.reject_above = reject_above      # fault injection: HTTP 400 for |vx| above this [m/s]
        self.lock = threading.Lock()
        self.t0 = time.monotonic()
        self.drive = RobotinoDrive(RobotinoGeometry.of(m), m.gear_ratio)
        self.drive.pose = [float(v) for v in odometry_start]
        self.requests: list[Request] = []
        self.bumper = False
        self.distances_v = [0.25] * 9          # volts: nothing within 0.41 m
        self.power = {"voltage": 24.1, "current": 1.2, "ext_power": False, "num_chargers": 0,
                      "batteryType": "Pb", "batteryLow": False, "batteryLowShutdownCounter": 0}
        self._server: Optional[ThreadingHTTPServer] = None
        self._thread: Optional[threading.Thread] = None
        self._conns: set[socket.socket] = set()

    # -- state --------------------------------------------------------------------------------------
    def now(self) -> float:
        """Emulator time [s] since construction (the drive model's clock)."""
        return time.monotonic() - self.t0

    def advance(self) -> None:
        with self.lock:
            self.drive.advance_to(self.now())

    def pose_now(self) -> list[float]:
        with self.lock:
            self.drive.advance_to(self.now())
            return list(self.drive.pose)

    def set_bumper(self, pressed: bool) -> None:
        with self.lock:
            self.bumper = bool(pressed)

    def omnidrive_requests(self, since: float = -math.inf) -> list[Request]:
        with self.lock:
            return [r for r in self.requests if r.method == "POST" and r.t >= since]

    def post_statistics(self, moving_only: bool = True) -> dict[str, Any]:
        """Re-send figures of the omnidrive POSTs while commanded to move (or all): rate [Hz], gaps [ms].

        ``moving_only``: POSTs from the first to the last non-zero body, gaps after non-zero bodies.
        """
        with self.lock:
            posts = [r for r in self.requests if r.method in ("POST", "PUT")]
            rejected = sum(r.status != 200 for r in posts)
            timeouts = self.drive.timeouts
        if moving_only:     # from the first to the last non-zero body
            moving = [i for i, r in enumerate(posts) if isinstance(r.body, list) and any(r.body)]
            posts = posts[moving[0]:moving[-1] + 1] if moving else []
        # gaps after a non-zero body (the robot driving; after zeros the bridge may go quiet by design)
        gaps = [b.t - a.t for a, b in zip(posts, posts[1:]) if not moving_only or (isinstance(a.body, list)
                                                                                     and any(a.body))]
        span = posts[-1].t - posts[0].t if len(posts) > 1 else 0.0
        srt = sorted(gaps)
        return {"posts": len(posts), "span_s": span, "rate_hz": (len(posts) - 1) / span if span > 0 else None,
                "gap_median_ms": 1000 * srt[len(srt) // 2] if srt else None,
                "gap_p99_ms": 1000 * srt[min(len(srt) - 1, int(0.99 * len(srt)))] if srt else None,
                "gap_max_ms": 1000 * srt[-1] if srt else None, "gaps_over_200ms": sum(g > 0.2 for g in gaps),
                "gaps_over_500ms": sum(g > 0.5 for g in gaps), "rejected": rejected, "motor_timeouts": timeouts}

    def final_state(self) -> dict[str, Any]:
        """Where the robot is and what it does now: pose [m, m, rad], twist [m/s, m/s, rad/s], setpoint,
        motor timeouts, and (in Unix seconds) the last tick it moved and the last non-zero omnidrive POST."""
        with self.lock:
            self.drive.advance_to(self.now())
            d = self.drive
            nonzero = [r.t for r in self.requests if r.method in ("POST", "PUT") and isinstance(r.body, list)
                       and any(r.body)]
            last_body = next((r.body for r in reversed(self.requests) if r.method in ("POST", "PUT")), None)
        to_unix = time.time() - time.monotonic()
        return {"pose": list(d.pose), "twist": list(d.twist), "setpoint": list(d.setpoint),
                "motor_timeouts": d.timeouts, "last_post_body": last_body,
                "moving_until_unix_s": d.moving_until + self.t0 + to_unix if math.isfinite(d.moving_until) else None,
                "last_nonzero_post_unix_s": nonzero[-1] + to_unix if nonzero else None, "unix_s": time.time()}

    # -- HTTP -----------------------------------------------------------------------------------------
    def handle(self, method: str, target: str, raw: bytes) -> tuple[int, Any]:
        """Serve one request: (status, JSON payload)."""
        t = time.monotonic()
        url = urllib.parse.urlsplit(target)
        sid = urllib.parse.parse_qs(url.query).get("sid", [None])[0]
        body: Any = None
        if raw:
            try:
                body = json.loads(raw)
            except ValueError:
                body = raw
        with self.lock:
            status, payload = self._serve(method, url.path, body, sid, t - self.t0)
            self.requests.append(Request(t, method, url.path, body, status, sid))
        return status, payload

    def _serve(self, method: str, path: str, body: Any, sid: Optional[str], t: float) -> tuple[int, Any]:
        self.drive.advance_to(t)
        if self.sid and sid != self.sid:
            return 401, {"error": "login required"}
        if method in ("POST", "PUT") and path == "/data/omnidrive":
            if not (isinstance(body, list) and len(body) == 3 and all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in body)):
                self.drive.command(0.0, 0.0, 0.0, t)
                return 400, {"error": "expected [vx, vy, omega]"}
            if abs(body[0]) > self.reject_above or not self.drive.command(float(body[0]), float(body[1]),
                                                                          float(body[2]), t):
                self.drive.command(0.0, 0.0, 0.0, t)
                return 400, {"error": "out of range"}
            return 200, {}
        if method == "GET" and path == "/data/odometry":
            return 200, self.drive.odometry()
        if method == "GET" and path == "/data/bumper":
            return 200, (self.bumper if self.bumper_format == "bare" else {"value": self.bumper})
        if method == "GET" and path == "/data/distancesensorarray":
            return 200, list(self.distances_v)
        if method == "GET" and path == "/data/powermanagement":
            return 200, dict(self.power)
        return 404, {"error": "not found"}

    def start(self) -> "RobotinoEmulator":
        emu = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def setup(self) -> None:
                super().setup()
                # headers and body are separate writes: without this Nagle + delayed ACK add ~40 ms
                self.connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                with emu.lock:
                    emu._conns.add(self.connection)

            def finish(self) -> None:
                with emu.lock:
                    emu._conns.discard(self.connection)
                try:
                    super().finish()
                except OSError:
                    pass

            def _serve(self, method: str) -> None:
                n = int(self.headers.get("Content-Length") or 0)
                raw = self.rfile.read(n) if n else b""
                status, payload = emu.handle(method, self.path, raw)
                data = json.dumps(payload).encode()
                head = (f"HTTP/1.1 {status} {self.responses.get(status, ('',))[0]}\r\n"
                        f"Content-Type: application/json\r\nContent-Length: {len(data)}\r\n\r\n").encode()
                if emu.slow_byte_s > 0:
                    for i in range(len(head + data)):
                        self.wfile.write((head + data)[i:i + 1])
                        self.wfile.flush()
                        time.sleep(emu.slow_byte_s)
                else:
                    self.wfile.write(head + data)

            def do_GET(self) -> None:  # noqa: N802
                self._serve("GET")

            def do_POST(self) -> None:  # noqa: N802
                self._serve("POST")

            def do_PUT(self) -> None:  # noqa: N802
                self._serve("PUT")

            def log_message(self, *args: Any) -> None:
                pass

        class Server(ThreadingHTTPServer):
            allow_reuse_address = True
            daemon_threads = True

            def handle_error(self, request, client_address) -> None:
                # connections cut by stop() or by a client's deadline are expected: no traceback
                if not isinstance(sys.exc_info()[1], OSError):
                    super().handle_error(request, client_address)

        server = Server((self.host, self.port), Handler)
        self._server = server
        self._thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05},
                                        name=f"robotino-emulator-{self.port}", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        if self._server is None:
            return
        self._server.shutdown()
        self._server.server_close()
        with self.lock:
            conns = list(self._conns)
            self._conns.clear()
        for c in conns:
            for op in (lambda c=c: c.shutdown(socket.SHUT_RDWR), c.close):
                try:
                    op()
                except OSError:
                    pass
        if self._thread is not None:
            self._thread.join(timeout=5)
        self._server, self._thread = None, None


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="robotino_emulator", description=__doc__.split("\n\n")[0])
    ap.add_argument("--port", type=int, action="append", required=True, help="one robot per --port")
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--sid", default="", help="require ?sid=SID on every request")
    ap.add_argument("--model", default="robotino4", choices=sorted(ROBOT_MODELS))
    ap.add_argument("--stats", default="", help="write each robot's omnidrive statistics (JSON) here at exit")
    args = ap.parse_args(argv)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    emus = []
    try:
        for port in args.port:
            emus.append(RobotinoEmulator(port, args.host, args.model, args.sid).start())
            print(f"robotino_emulator: listening on {args.host}:{port}", flush=True)
    except OSError as exc:
        print(f"robotino_emulator: --port {port}: {exc}", file=sys.stderr)
        for e in emus:
            e.stop()
        return 2
    while not stop.wait(0.2):
        for e in emus:
            e.advance()
    for e in emus:
        e.stop()
    if args.stats:
        with open(args.stats, "w") as f:
            json.dump({str(e.port): {**e.post_statistics(), "final": e.final_state()} for e in emus}, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
