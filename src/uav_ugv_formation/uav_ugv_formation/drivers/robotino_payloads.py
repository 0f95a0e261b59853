"""What the Robotino's REST API carries (standard library only, no ROS): paths, limits, payload parsing.

``POST /data/omnidrive`` bodies (:func:`omnidrive_body`, within the daemon's HTTP 400 bounds), the
readings of ``/data/odometry``, ``/data/bumper``, ``/data/distancesensorarray`` (:func:`ir_distance`)
and ``/data/powermanagement``, and :class:`RestError`, the one exception of the REST driver
(:mod:`.robotino_rest` has the endpoints' formats and where they were checked).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any, Optional

from ..core.robotino import REST_MAX_ANGULAR, REST_MAX_LINEAR


OMNIDRIVE_PATH = "/data/omnidrive"
ODOMETRY_PATH = "/data/odometry"
BUMPER_PATH = "/data/bumper"
DISTANCES_PATH = "/data/distancesensorarray"
POWER_PATH = "/data/powermanagement"

ROBOT_REFRESH_LIMIT_S = 0.2   # the wiki's rule; the 2.0.17 daemon's own motor timeout is 0.5 s
MIN_SEND_RATE_HZ = 10.0
N_DISTANCE_SENSORS = 9

# api2 DistanceSensorImpl: the sensors' voltage [V] -> distance [m] table (linear in between).
IR_VOLTAGE_TO_DISTANCE = ((0.3, 0.41), (0.39, 0.35), (0.41, 0.30), (0.5, 0.25), (0.75, 0.18), (0.8, 0.16),
                          (0.95, 0.14), (1.05, 0.12), (1.3, 0.10), (1.4, 0.09), (1.55, 0.08), (1.8, 0.07),
                          (2.35, 0.05), (2.55, 0.04))
IR_RANGE_M = (0.04, 0.41)


class RestError(Exception):
    """A request that did not give a usable answer; ``kind`` classifies it, ``status`` is the HTTP status."""

    def __init__(self, message: str, kind: str, status: Optional[int] = None) -> None:
        super().__init__(message)
        self.kind, self.status = kind, status


@dataclass(frozen=True)
class OdometryReading:
    """One ``/data/odometry`` answer: pose in the odom frame [m, m, rad], twist in the robot frame."""

    x: float
    y: float
    phi: float
    vx: float
    vy: float
    omega: float
    seq: Optional[int] = None


@dataclass(frozen=True)
class PowerReading:
    """One ``/data/powermanagement`` answer: voltage [V], current [A] (nan if absent), flags."""

    voltage: float
    current: float
    ext_power: bool
    battery_low: bool
    battery_type: str


def _finite(values: list[Any], what: str) -> list[float]:
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{what}: {v!r} is not a finite number")
        out.append(float(v))
    return out


def parse_odometry(payload: Any) -> OdometryReading:
    """``[x, y, rot, vx, vy, omega, seq]`` (seq optional) or an object with those keys."""
    if isinstance(payload, dict):
        rot_key = "rot" if "rot" in payload else "phi"
        try:
            vals = [payload[k] for k in ("x", "y", rot_key, "vx", "vy", "omega")]
        except KeyError as exc:
            raise ValueError(f"odometry object lacks key {exc}") from None
        seq = payload.get("seq")
    elif isinstance(payload, (list, tuple)) and len(payload) >= 6:
        vals, seq = list(payload[:6]), (payload[6] if len(payload) > 6 else None)
    else:
        raise ValueError(f"odometry: expected [x, y, rot, vx, vy, omega, seq], got {payload!r}")
    x, y, phi, vx, vy, omega = _finite(vals, "odometry")
    if seq is not None:
        if isinstance(seq, bool) or not isinstance(seq, (int, float)):
            raise ValueError(f"odometry: seq {seq!r} is not a number")
        seq = int(seq)
    return OdometryReading(x, y, phi, vx, vy, omega, seq)


def parse_bumper(payload: Any) -> bool:
    """``{"value": bool}`` (the documented form) or a bare ``bool``."""
    if isinstance(payload, dict):
        if "value" not in payload:
            raise ValueError(f"bumper object lacks 'value': {payload!r}")
        payload = payload["value"]
    if isinstance(payload, bool):
        return payload
    if isinstance(payload, int) and payload in (0, 1):
        return bool(payload)
    raise ValueError(f"bumper: expected true/false, got {payload!r}")


def parse_distances(payload: Any) -> list[float]:
    """Nine finite readings of ``/data/distancesensorarray``."""
    if not isinstance(payload, (list, tuple)) or len(payload) != N_DISTANCE_SENSORS:
        raise ValueError(f"distancesensorarray: expected {N_DISTANCE_SENSORS} numbers, got {payload!r}")
    return _finite(list(payload), "distancesensorarray")


def parse_power(payload: Any) -> PowerReading:
    """``/data/powermanagement``: ``voltage`` required; ``current`` (or ``system_current``) optional."""
    if not isinstance(payload, dict) or "voltage" not in payload:
        raise ValueError(f"powermanagement: expected an object with 'voltage', got {payload!r}")
    (voltage,) = _finite([payload["voltage"]], "powermanagement.voltage")
    cur = payload.get("current", payload.get("system_current"))
    current = _finite([cur], "powermanagement.current")[0] if cur is not None else float("nan")
    return PowerReading(voltage, current, bool(payload.get("ext_power", False)),
                        bool(payload.get("batteryLow", False)), str(payload.get("batteryType", "")))


def ir_distance(reading: float, unit: str = "volts") -> float:
    """One distance sensor reading -> distance [m]; +inf when nothing is within range.

    ``unit="volts"``: the daemons' distance-sensor topic carries the sensors'
    voltages, which api2 turns into metres with :data:`IR_VOLTAGE_TO_DISTANCE`
    (linear in between); below 0.3 V nothing is within 0.41 m (+inf, REP 117),
    above 2.55 V the object is at 0.04 m or closer.  ``unit="metres"``: the
    reading is a distance already (clipped to ``IR_RANGE_M``, +inf beyond).
    The REST page does not name the unit: check one reading against a ruler.
    """
    if unit == "metres":
        return reading if reading <= IR_RANGE_M[1] else math.inf
    table = IR_VOLTAGE_TO_DISTANCE
    if reading < table[0][0]:
        return math.inf
    for (v0, d0), (v1, d1) in zip(table, table[1:]):
        if reading <= v1:
            return d0 + (d1 - d0) * (reading - v0) / (v1 - v0)
    return table[-1][1]


def omnidrive_body(vx: float, vy: float, omega: float) -> bytes:
    """The JSON body of ``POST /data/omnidrive``; ValueError outside the robot's REST bounds."""
    vals = _finite([vx, vy, omega], "omnidrive")
    if abs(vals[0]) > REST_MAX_LINEAR or abs(vals[1]) > REST_MAX_LINEAR or abs(vals[2]) > REST_MAX_ANGULAR:
        raise ValueError(f"omnidrive {vals}: beyond the robot's bounds ({REST_MAX_LINEAR} m/s, "
                         f"{REST_MAX_ANGULAR} rad/s): it would answer HTTP 400 and stop")
    return json.dumps(vals).encode("ascii")
