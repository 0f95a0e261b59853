"""Messages of the 3-D view: TFMessage, MarkerArray and DiagnosticArray from ``core.viz`` geometry.

No maths here (``core/viz.py`` has it). Marker namespaces and ids, stable over a
run so each publish replaces the previous one (lifetime 0):

| ns | id | type | frame | what |
|---|---|---|---|---|
| ``curve`` | 0 | LINE_STRIP | map | the formation curve of the step |
| ``ipf_zero_set`` | 0 | LINE_LIST | map | H = 0 during deployment (DELETE after) |
| ``leader_path`` | 0 | LINE_STRIP | map | the leader's reference path ξ_d(t) |
| ``leader_reference`` | 0 | SPHERE | map | ξ_d now |
| ``leader`` | 0, 1 | CUBE, TEXT_VIEW_FACING | leader/base_link | body and label (altitude) |
| ``robot`` | j | CUBE | <r>/base_link | body |
| ``label`` | j | TEXT_VIEW_FACING | <r>/base_link | name and phase |
| ``reference`` | j | SPHERE | map | p_jr |
| ``error`` | j | ARROW | map | p_j -> p_jr |
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, TransformStamped
from std_msgs.msg import ColorRGBA
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from ..core import viz

CURVE_COLOUR = (0.35, 0.55, 0.95, 1.0)
ZERO_SET_COLOUR = (0.95, 0.25, 0.6, 0.9)
PATH_COLOUR = (0.95, 0.75, 0.1, 0.9)
LEADER_COLOUR = (0.9, 0.9, 0.9, 1.0)
WHITE = (1.0, 1.0, 1.0, 1.0)


# ----------------------------------------------------------------------------- frames
def transform_msg(stamp: Time, t: viz.Transform) -> TransformStamped:
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = t.parent
    msg.child_frame_id = t.child
    tr, q = msg.transform.translation, msg.transform.rotation
    tr.x, tr.y, tr.z = (float(v) for v in t.translation)
    q.x, q.y, q.z, q.w = (float(v) for v in t.rotation)
    return msg


def tf_message(stamp: Time, transforms: Sequence[viz.Transform]) -> TFMessage:
    return TFMessage(transforms=[transform_msg(stamp, t) for t in transforms])


def pose_transform(parent: str, child: str, pose) -> viz.Transform:
    """A geometry_msgs/Pose as the transform parent -> child (the odometry / leader pose)."""
    p, o = pose.position, pose.orientation
    return viz.Transform(parent, child, (p.x, p.y, p.z), (o.x, o.y, o.z, o.w))


# ----------------------------------------------------------------------------- markers
def _colour(rgba: Sequence[float]) -> ColorRGBA:
    return ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))


def _points(xyz: np.ndarray) -> list[Point]:
    return [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]) if len(p) > 2 else 0.0) for p in xyz]


def marker(stamp: Time, frame: str, ns: str, mid: int, mtype: int, colour: Sequence[float],
           scale: tuple[float, float, float], points: Optional[np.ndarray] = None,
           position: tuple[float, float, float] = (0.0, 0.0, 0.0), text: str = "",
           frame_locked: bool = False) -> Marker:
    m = Marker()
    m.header.stamp = stamp
    m.header.frame_id = frame
    m.ns, m.id, m.type, m.action = ns, int(mid), int(mtype), Marker.ADD
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in position)
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = (float(v) for v in scale)
    m.color = _colour(colour)
    m.frame_locked = frame_locked
    if points is not None:
        m.points = _points(points)
    m.text = text
    return m


def delete(stamp: Time, frame: str, ns: str, mid: int) -> Marker:
    m = Marker()
    m.header.stamp = stamp
    m.header.frame_id = frame
    m.ns, m.id, m.action = ns, int(mid), Marker.DELETE
    return m


def robot_markers(stamp: Time, index: int, robot: str, phase: int, pose: Sequence[float],
                  reference: Sequence[float]) -> list[Marker]:
    """Body, label, reference point p_jr and error arrow p_j -> p_jr of robot ``index``."""
    c = viz.robot_colour(index)
    base = viz.base_frame(robot)
    ev = viz.error_vector(pose, reference)
    arrow = np.array([[pose[0], pose[1], 0.15], [pose[0] + ev[0], pose[1] + ev[1], 0.15]])
    return [
        marker(stamp, base, "robot", index, Marker.CUBE, c, (0.6, 0.45, 0.25), position=(0.0, 0.0, 0.125),
               frame_locked=True),
        marker(stamp, base, "label", index, Marker.TEXT_VIEW_FACING, WHITE, (0.0, 0.0, 0.8),
               position=(0.0, 0.0, 1.0), text=viz.robot_label(robot, phase), frame_locked=True),
        marker(stamp, viz.MAP, "reference", index, Marker.SPHERE, c, (0.4, 0.4, 0.4),
               position=(float(reference[0]), float(reference[1]), 0.2)),
        marker(stamp, viz.MAP, "error", index, Marker.ARROW, c, (0.08, 0.2, 0.25), points=arrow),
    ]


def leader_markers(stamp: Time, altitude: float, reference: Sequence[float]) -> list[Marker]:
    """Leader body and label in ``leader/base_link``, and its reference point ξ_d in map."""
    return [
        marker(stamp, viz.LEADER_FRAME, "leader", 0, Marker.CUBE, LEADER_COLOUR, (0.9, 0.9, 0.2), frame_locked=True),
        marker(stamp, viz.LEADER_FRAME, "leader", 1, Marker.TEXT_VIEW_FACING, WHITE, (0.0, 0.0, 0.8),
               position=(0.0, 0.0, 1.0), text=f"leader · z = {altitude:.2f} m", frame_locked=True),
        marker(stamp, viz.MAP, "leader_reference", 0, Marker.SPHERE, PATH_COLOUR, (0.5, 0.5, 0.5),
               position=tuple(float(v) for v in reference)),
    ]


def curve_marker(stamp: Time, points: np.ndarray) -> Marker:
    return marker(stamp, viz.MAP, "curve", 0, Marker.LINE_STRIP, CURVE_COLOUR, (0.12, 0.0, 0.0), points=points)


def zero_set_marker(stamp: Time, segments: np.ndarray, z: float = 0.03) -> Marker:
    pts = np.column_stack([segments.reshape(-1, 2), np.full(2 * len(segments), z)])
    return marker(stamp, viz.MAP, "ipf_zero_set", 0, Marker.LINE_LIST, ZERO_SET_COLOUR, (0.08, 0.0, 0.0),
                  points=pts)


def path_marker(stamp: Time, points: np.ndarray) -> Marker:
    return marker(stamp, viz.MAP, "leader_path", 0, Marker.LINE_STRIP, PATH_COLOUR, (0.08, 0.0, 0.0),
                  points=points)


def marker_array(markers: Sequence[Marker]) -> MarkerArray:
    return MarkerArray(markers=list(markers))


# ----------------------------------------------------------------------------- diagnostics
def robot_status(robot: str, phase: int, e: Sequence[float], curve_distance: float,
                 leader_stale: bool, odom_invalid: bool = False, reentry_scale: float = 1.0,
                 saturated: bool = False) -> DiagnosticStatus:
    """One robot's status from its TrackingState: e = (e_x, e_y, e_θ) [m, m, rad], curve distance [m].

    ERROR when an error is not finite or the step's odometry was unusable (``odom_invalid``: commanding
    zero, pose and errors the last valid ones); WARN when the leader state is stale (held at zero) or the
    law is ramping back in after a leader loss (``reentry_scale`` < 1); else OK. ``saturated``: the command
    was clipped to ``robots.limits`` (a value, not a level: Sec. 7.1 never saturates).
    """
    finite = all(math.isfinite(float(v)) for v in e)
    if not finite or odom_invalid:
        level = DiagnosticStatus.ERROR
        message = "error not finite" if not finite else "odometry unusable: commanding zero"
    elif leader_stale or reentry_scale < 1.0:
        level = DiagnosticStatus.WARN
        message = "leader state stale" if leader_stale else f"re-entering after a leader loss ({reentry_scale:.2f})"
    else:
        level, message = DiagnosticStatus.OK, viz.robot_label(robot, phase)
    values = {"phase": viz.PHASE_NAMES.get(int(phase), str(phase)), "e_x [m]": f"{e[0]:.4f}",
              "e_y [m]": f"{e[1]:.4f}", "e_theta [rad]": f"{e[2]:.4f}",
              "curve_distance [m]": f"{curve_distance:.4f}", "leader_stale": str(bool(leader_stale)).lower(),
              "odom_invalid": str(bool(odom_invalid)).lower(), "reentry_scale": f"{float(reentry_scale):.3f}",
              "saturated": str(bool(saturated)).lower()}
    return DiagnosticStatus(level=level, name=f"formation: {robot}", message=message, hardware_id=robot,
                            values=[KeyValue(key=k, value=v) for k, v in values.items()])


def leader_status(position: Sequence[float], reference: Sequence[float]) -> DiagnosticStatus:
    err = float(np.linalg.norm(np.asarray(position, dtype=float) - np.asarray(reference, dtype=float)))
    ok = math.isfinite(err)
    values = {"altitude [m]": f"{position[2]:.3f}", "reference altitude [m]": f"{reference[2]:.3f}",
              "position error [m]": f"{err:.3f}"}
    return DiagnosticStatus(level=DiagnosticStatus.OK if ok else DiagnosticStatus.ERROR, name="formation: leader",
                            message=f"z = {position[2]:.2f} m" if ok else "state not finite", hardware_id="leader",
                            values=[KeyValue(key=k, value=v) for k, v in values.items()])


def diagnostic_array(stamp: Time, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = list(statuses)
    return msg
