"""Robotino REST client and its background loops (standard library only, no ROS).

:class:`RobotinoRestDriver` takes plain callbacks, so it is tested against a
local HTTP server without ROS; :mod:`uav_ugv_formation.nodes.robotino_bridge`
wraps it.  Endpoints (the robot's web server, port 80; wiki.openrobotino.org
"Rest api"; formats checked against the robot daemons where noted):

* ``POST /data/omnidrive`` ``[vx, vy, omega]`` (m/s, m/s, rad/s, robot
  frame).  The wiki asks for a re-send at least every 200 ms; the 2.0.17
  drive daemon stops the motors after 500 ms without one (controld3
  ``_motorTimer`` 500 ms).  |vx|, |vy| > 2 m/s or |omega| > 3 rad/s are
  answered with HTTP 400 and the robot is set to 0: :func:`omnidrive_body`
  refuses to build such a body.
* ``GET /data/odometry`` -> ``[x, y, rot, vx, vy, omega, seq]``: pose in the
  odometry frame, twist in the robot frame (controld3 ``Odometry.cpp``:
  ``unprojectVelocity`` gives the body twist, the pose integrates it rotated
  by phi), rot wrapped to [-pi, pi), seq + 1 per update.
* ``GET /data/bumper`` -> ``{"value": bool}`` (a bare bool is accepted too).
* ``GET /data/distancesensorarray`` -> nine readings, sensor i at heading
  2 pi i / 9 (api2 ``DistanceSensorArrayImpl``); see :func:`ir_distance` for
  the unit.
* ``GET /data/powermanagement`` -> ``{"voltage", "current", "ext_power",
  "num_chargers", "batteryType", "batteryLow", "batteryLowShutdownCounter"}``
  (the fields of api2 ``PowerManagement::readingsEvent``; ``current`` may be
  missing).

Login: with web passwords set, every request needs ``?sid=<session id>``;
``sid`` is appended to every request and never logged.

Each request has one deadline (``request_timeout``) covering connect, send
and receive (:mod:`.http_deadline`).  Failures never raise out of the loops:
each is classified (:class:`RestError` ``kind``: ``network``, ``timeout``,
``rejected`` for HTTP 400, ``login`` for 401/403, ``http``, ``body``), counted
in :class:`RestStats`, reported through ``on_error`` and retried after an
exponential backoff.  Three daemon threads, each on its own connection:
``drive`` (omnidrive), ``bumper`` (safety, at its own rate), ``sensors``
(odometry, distance sensors, battery).
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

from .robotino_client import RobotinoRestClient
from .robotino_payloads import MIN_SEND_RATE_HZ, RestError


class Backoff:
    """Exponential backoff: initial, initial*factor, ... capped at maximum; reset on success."""

    def __init__(self, initial: float = 0.05, maximum: float = 1.0, factor: float = 2.0) -> None:
        if not (initial > 0 and maximum >= initial and factor >= 1):
            raise ValueError("backoff needs 0 < initial <= maximum and factor >= 1")
        self.initial, self.maximum, self.factor = initial, maximum, factor
        self._next = initial

    def failure(self) -> float:
        delay = self._next
        self._next = min(self.maximum, self._next * self.factor)
        return delay

    def success(self) -> None:
        self._next = self.initial


@dataclass
class RestStats:
    """Counters of the loops (read them from any thread; written under ``lock``)."""

    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    omnidrive_sent: int = 0
    reads: dict[str, int] = field(default_factory=dict)
    errors: int = 0
    consecutive_errors: int = 0
    rejected: int = 0
    reconnects: int = 0
    stale_zeroed: int = 0
    idle_skipped: int = 0
    idle: bool = False
    last_error: str = ""
    last_error_kind: str = ""
    connected: bool = False
    last_sent: tuple[float, float, float] = (0.0, 0.0, 0.0)
    last_sent_time: float = float("nan")

    def snapshot(self) -> dict[str, Any]:
        with self.lock:
            return {k: (dict(v) if isinstance(v, dict) else v) for k, v in self.__dict__.items() if k != "lock"}


ErrorCallback = Callable[[str, RestError, int], None]   # (channel, error, total errors)
RecoverCallback = Callable[[str, float], None]          # (channel, seconds it was down)
SentCallback = Callable[[tuple[float, float, float], float], None]   # (body, monotonic time)


@dataclass(frozen=True)
class Channel:
    """One polled endpoint: name, period [s] and what to do with a reading."""

    name: str
    period: float
    read: Callable[[RobotinoRestClient], Any]
    deliver: Optional[Callable[[Any], None]]


class RobotinoRestDriver:
    """The drive, bumper and sensor loops of one robot (module docstring).

    :meth:`set_command` is cheap and thread-safe.  Idle courtesy: after
    ``idle_after`` consecutive zero POSTs acknowledged the drive loop stops posting, so the
    robot's own timeout holds it still and other clients (the web joystick) are
    not overridden; the first non-zero command resumes at once.  A safety stop
    (``stop=True``) goes quiet after ``stop_after`` zeros instead: the robot's
    motor timeout (500 ms) then sets the motors to 0 at once, a shorter stop
    than its 0.4 m/s^2 ramp from speeds above about 0.3 m/s.  :meth:`stop` ends every loop and sends zero, all
    within its deadline.
    """

    def __init__(self, host: str, port: int = 80, *, send_rate_hz: float = 20.0, sid: str = "",
                 request_timeout: float = 0.2, hold_timeout: float = 0.25, idle_after: int = 20,
                 stop_after: int = 3,
                 backoff_initial: float = 0.05, backoff_max: float = 1.0,
                 bumper_rate_hz: float = 50.0, on_bumper: Optional[Callable[[bool], None]] = None,
                 sensors: tuple[tuple[str, float, Optional[Callable[[Any], None]]], ...] = (),
                 on_error: Optional[ErrorCallback] = None, on_recovered: Optional[RecoverCallback] = None,
                 on_sent: Optional[SentCallback] = None, clock: Callable[[], float] = time.monotonic) -> None:
        if not send_rate_hz >= MIN_SEND_RATE_HZ:
            raise ValueError(f"send_rate_hz must be >= {MIN_SEND_RATE_HZ:g} (the robot stops after 200 ms)")
        if not 0 < request_timeout < 1.0:
            raise ValueError("request_timeout must be in (0, 1) s")
        self.host, self.port, self.sid = host, int(port), sid
        self.send_period = 1.0 / send_rate_hz
        self.request_timeout, self.hold_timeout, self.idle_after = request_timeout, hold_timeout, int(idle_after)
        self.stop_after = max(1, int(stop_after))
        self._backoff_args = (backoff_initial, backoff_max)
        Backoff(*self._backoff_args)  # validate now
        readers = {"odometry": RobotinoRestClient.get_odometry, "distances": RobotinoRestClient.get_distances,
                   "power": RobotinoRestClient.get_power}
        self.sensor_channels = [Channel(n, 1.0 / r, readers[n], cb) for n, r, cb in sensors if r > 0]
        self.bumper_channels = ([Channel("bumper", 1.0 / bumper_rate_hz, RobotinoRestClient.get_bumper, on_bumper)]
                                if bumper_rate_hz > 0 else [])
        self.on_error, self.on_recovered, self.on_sent = on_error, on_recovered, on_sent
        self.clock = clock
        self.stats = RestStats()
        self._cmd_lock = threading.Lock()
        self._cmd: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._stopping = False
        self._cmd_time = -math.inf
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    def client(self) -> RobotinoRestClient:
        return RobotinoRestClient(self.host, self.port, self.request_timeout, self.sid)

    # -- owner side ---------------------------------------------------------------------------------
    def set_command(self, vx: float, vy: float, omega: float, stop: bool = False) -> None:
        """Set (and refresh) the command; a changed command is sent at once. ``stop``: a safety stop."""
        cmd = (float(vx), float(vy), float(omega))
        with self._cmd_lock:
            changed = cmd != self._cmd or stop != self._stopping
            self._cmd, self._stopping, self._cmd_time = cmd, bool(stop), self.clock()
        if changed:
            self._wake.set()

    def start(self) -> None:
        if self._threads:
            return
        self._stop.clear()
        self._threads = [threading.Thread(target=self._drive_loop, name="robotino-drive", daemon=True)]
        for name, channels in (("robotino-bumper", self.bumper_channels), ("robotino-sensors", self.sensor_channels)):
            if channels:
                self._threads.append(threading.Thread(target=self._poll_loop, args=(channels,), name=name,
                                                      daemon=True))
        for t in self._threads:
            t.start()

    def stop(self, send_zero: bool = True, deadline_s: float = 0.6) -> bool:
        """End the loops and POST zero, all within ``deadline_s``; True when zero was acknowledged.

        The drive loop is joined first (its in-flight POST ends by its own deadline), so no
        older command can reach the robot after the zero; the sensor loops end meanwhile.
        """
        end = time.monotonic() + deadline_s
        with self._cmd_lock:
            self._cmd, self._stopping, self._cmd_time = (0.0, 0.0, 0.0), True, self.clock()
        self._stop.set()
        self._wake.set()
        threads, self._threads = self._threads, []
        if threads:
            threads[0].join(timeout=max(0.0, min(end - time.monotonic(), self.request_timeout + 0.05)))
        ok = self._post_zero(end) if send_zero else False
        for t in threads[1:]:
            t.join(timeout=max(0.0, end - time.monotonic()))
        return ok

    def _post_zero(self, end: float) -> bool:
        client = self.client()
        try:
            while True:
                left = end - time.monotonic()
                if left <= 0.01:
                    return False
                try:
                    client.post_omnidrive(0.0, 0.0, 0.0, timeout=min(self.request_timeout, left))
                    self._record_sent((0.0, 0.0, 0.0))
                    return True
                except RestError as exc:
                    self._record_error("drive", exc)
                    time.sleep(min(0.05, max(0.0, end - time.monotonic())))
        finally:
            client.close()

    # -- bookkeeping --------------------------------------------------------------------------------
    def _record_sent(self, cmd: tuple[float, float, float]) -> None:
        now = self.clock()
        with self.stats.lock:
            self.stats.omnidrive_sent += 1
            self.stats.last_sent, self.stats.last_sent_time = cmd, now
        if self.on_sent is not None:
            try:
                self.on_sent(cmd, now)
            except Exception:  # noqa: BLE001 - a reporting callback must not kill the loop
                pass

    def _record_error(self, channel: str, exc: RestError) -> None:
        with self.stats.lock:
            self.stats.errors += 1
            self.stats.consecutive_errors += 1
            self.stats.rejected += exc.kind == "rejected"
            self.stats.last_error, self.stats.last_error_kind = f"{channel}: {exc}", exc.kind
            self.stats.connected = exc.kind not in ("network", "timeout")
            total = self.stats.errors
        if self.on_error is not None:
            try:
                self.on_error(channel, exc, total)
            except Exception:  # noqa: BLE001
                pass

    def _record_ok(self, channel: str, down_since: Optional[float]) -> None:
        with self.stats.lock:
            self.stats.consecutive_errors = 0
            self.stats.connected = True
            if down_since is not None:
                self.stats.reconnects += 1
        if down_since is not None and self.on_recovered is not None:
            try:
                self.on_recovered(channel, self.clock() - down_since)
            except Exception:  # noqa: BLE001
                pass

    def _current_command(self) -> tuple[tuple[float, float, float], bool]:
        with self._cmd_lock:
            cmd, stop, t = self._cmd, self._stopping, self._cmd_time
        if cmd != (0.0, 0.0, 0.0) and self.clock() - t > self.hold_timeout:
            with self.stats.lock:
                self.stats.stale_zeroed += 1
            return (0.0, 0.0, 0.0), stop
        return cmd, stop

    # -- loops ----------------------------------------------------------------------------------------
    def _drive_loop(self) -> None:
        client = self.client()
        backoff = Backoff(*self._backoff_args)
        down_since: Optional[float] = None
        next_due = self.clock()
        zeros = 0
        try:
            while not self._stop.is_set():
                delay = next_due - self.clock()
                changed = False
                if delay > 0:
                    changed = self._wake.wait(timeout=delay)
                    if self._stop.is_set():
                        break
                    if changed and down_since is not None:   # while backing off, a change does not shorten it
                        self._wake.clear()
                        continue
                self._wake.clear()
                cmd, stop = self._current_command()
                zero = cmd == (0.0, 0.0, 0.0)
                zeros = zeros if zero else 0                   # zeros: consecutive zero POSTs acknowledged
                quiet_after = self.stop_after if stop else self.idle_after
                if zero and zeros >= quiet_after > 0:          # the robot's timeout holds it (or cuts its motors)
                    with self.stats.lock:
                        self.stats.idle, self.stats.idle_skipped = True, self.stats.idle_skipped + 1
                    next_due = self.clock() + self.send_period
                    continue
                with self.stats.lock:
                    self.stats.idle = False
                try:
                    client.post_omnidrive(*cmd)
                except RestError as exc:
                    if down_since is None:
                        down_since = self.clock()
                    self._record_error("drive", exc)
                    next_due = self.clock() + backoff.failure()
                    continue
                self._record_sent(cmd)
                zeros += zero
                recovered = down_since is not None
                self._record_ok("drive", down_since)
                down_since = None
                backoff.success()
                now = self.clock()
                if changed or recovered:
                    next_due = now + self.send_period
                else:   # fixed rate: no drift from the request time; after a stall, no burst
                    next_due += self.send_period
                    if next_due <= now:
                        next_due = now + self.send_period
        finally:
            client.close()

    def _poll_loop(self, channels: list[Channel]) -> None:
        client = self.client()
        backoff = Backoff(*self._backoff_args)
        down_since: Optional[float] = None
        now = self.clock()
        due = {c.name: now for c in channels}
        by_name = {c.name: c for c in channels}
        try:
            while not self._stop.is_set():
                name = min(due, key=due.get)
                delay = due[name] - self.clock()
                if delay > 0 and self._stop.wait(timeout=delay):
                    break
                ch = by_name[name]
                try:
                    value = ch.read(client)
                except RestError as exc:
                    if down_since is None:
                        down_since = self.clock()
                    self._record_error(name, exc)
                    retry = self.clock() + backoff.failure()
                    due = {k: max(v, retry) for k, v in due.items()}
                    continue
                with self.stats.lock:
                    self.stats.reads[name] = self.stats.reads.get(name, 0) + 1
                if ch.deliver is not None:
                    try:
                        ch.deliver(value)
                    except Exception as exc:  # noqa: BLE001 - the loop must survive the owner's bugs
                        with self.stats.lock:
                            self.stats.last_error = f"callback {name}: {exc!r}"
                self._record_ok(name, down_since)
                down_since = None
                backoff.success()
                due[name] = max(due[name] + ch.period, self.clock())
        finally:
            client.close()
