"""One HTTP connection to a Robotino's REST API (:class:`RobotinoRestClient`): one deadline per request, ``sid`` login.

Used by the loops of :mod:`.robotino_rest`, one client per loop thread (a connection is not shared).
"""
from __future__ import annotations

import json
import urllib.parse
from typing import Any, Callable, Optional

from .http_deadline import DeadlineExceeded, DeadlineHTTPConnection, HttpError

from .robotino_payloads import (BUMPER_PATH, DISTANCES_PATH, ODOMETRY_PATH, OMNIDRIVE_PATH, POWER_PATH,
                                OdometryReading, PowerReading, RestError, omnidrive_body, parse_bumper,
                                parse_distances, parse_odometry, parse_power)


class RobotinoRestClient:
    """Blocking client on one keep-alive connection, one deadline per request; one thread only."""

    def __init__(self, host: str, port: int = 80, timeout: float = 0.2, sid: str = "") -> None:
        self.host, self.port, self.timeout = host, int(port), float(timeout)
        self._query = ("?" + urllib.parse.urlencode({"sid": sid})) if sid else ""
        self._conn = DeadlineHTTPConnection(host, port)

    def close(self) -> None:
        self._conn.close()

    def request(self, method: str, path: str, body: Optional[bytes] = None,
                timeout: Optional[float] = None) -> Any:
        """One request; returns the decoded JSON body (None when empty); raises :class:`RestError`.

        Messages name the method and path, never the sid.
        """
        what = f"{method} {path}"
        headers = {"Accept": "application/json"}
        if body is not None:
            headers["Content-Type"] = "application/json"
        try:
            status, data = self._conn.request(method, path + self._query, body,
                                              self.timeout if timeout is None else timeout, headers)
        except DeadlineExceeded as exc:
            raise RestError(f"{what}: {exc} ({self.timeout:g} s)", "timeout") from None
        except HttpError as exc:
            raise RestError(f"{what}: {exc}", "network") from None
        if status == 400:
            shown = body.decode("ascii", "replace") if body else ""
            raise RestError(f"{what} {shown}: HTTP 400, command rejected by the robot", "rejected", 400)
        if status in (401, 403):
            raise RestError(f"{what}: HTTP {status}, login refused (set the bridge's sid parameter)",
                            "login", status)
        if not 200 <= status < 300:
            raise RestError(f"{what}: HTTP {status}", "http", status)
        if not data.strip():
            return None
        try:
            return json.loads(data)
        except ValueError:
            raise RestError(f"{what}: body is not JSON ({data[:60]!r})", "body") from None

    def _get(self, path: str, parse: Callable[[Any], Any]) -> Any:
        payload = self.request("GET", path)
        try:
            return parse(payload)
        except ValueError as exc:
            raise RestError(f"GET {path}: {exc}", "body") from None

    def post_omnidrive(self, vx: float, vy: float, omega: float, timeout: Optional[float] = None) -> None:
        self.request("POST", OMNIDRIVE_PATH, omnidrive_body(vx, vy, omega), timeout)

    def get_odometry(self) -> OdometryReading:
        return self._get(ODOMETRY_PATH, parse_odometry)

    def get_bumper(self) -> bool:
        return self._get(BUMPER_PATH, parse_bumper)

    def get_distances(self) -> list[float]:
        return self._get(DISTANCES_PATH, parse_distances)

    def get_power(self) -> PowerReading:
        return self._get(POWER_PATH, parse_power)
