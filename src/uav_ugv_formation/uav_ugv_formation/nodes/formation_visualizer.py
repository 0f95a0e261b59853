"""Node ``formation_visualizer``: frames, markers and diagnostics of the run, for RViz and Foxglove.

Only listens to the graph (odometry, leader state, shape, tracking) and
publishes its own topics, so the lockstep run and its numbers are unchanged:

* ``/tf_static`` (latched, with the first odometry: the plant starts only once
  the recorder is matched; again whenever more subscribers are matched than at
  the last send, because in a composed process a publisher writes to DDS only
  while a subscriber outside is matched, so a live view that joins later would
  otherwise never get it): ``map -> <r>/odom`` per robot (identity: the
  odometry is in the world frame, REP 105);
* ``/tf``: ``<r>/odom -> <r>/base_link`` on each robot's odometry (its pose) and
  ``map -> leader/base_link`` on each leader state (ξ and attitude η), one
  TFMessage per input message, each step once (a resent step is not repeated);
* ``/formation/markers`` (MarkerArray, table in ``ros/markers.py``), every
  ``marker_period_s`` of simulated time, once every robot's tracking state of
  that step is in: the formation curve (1)/(3)/(25), the IPF zero set of (5)
  during deployment, each robot's reference point p_jr and error vector, the
  leader and its reference path ξ_d, labels with name and phase. The leader's
  path and the zero set, which do not change during a run (a phase), go out
  every ``static_period_s`` only;
* ``/diagnostics`` with the markers: one status per robot (OK; WARN when its
  leader state is stale or it is re-entering after a leader loss; ERROR when its
  odometry was unusable, ``TrackingState.odom_invalid``, or an error is not
  finite) and one for the leader.

Parameter ``viz_output``: ``all`` (default), ``tf`` (frames only), ``none``
(publishers only, nothing sent: the graph and its topic list stay the same,
for measuring what the view costs, ``run_scenario.sh --viz``).

Nothing waits for it: its inputs are keep-last 10 like every node's, so a
visualizer that falls more than 10 steps behind (a stalled process on a loaded
machine) skips those steps' frames and markers; it never sends a step twice, and
in lockstep never a step's frame or markers from another step's messages.

Inputs (:mod:`ros.inputs`, the part of the policy that applies to a node nobody
waits for): every message is checked as the graph's nodes check it
(``ros.checks``: odometry finite, in range, a rotation; the shape finite and
well formed; leader and tracking states finite); an unusable one is dropped
before it can take its step's frame or markers, logged (throttled, naming the
topic) and counted in the stats file (``rejected_inputs``, ``<input>:
unusable``). So a second publisher's garbage (a fault injector's NaN odometry)
neither hides the plant's frame of that step nor reaches a published message
(:class:`ros.node_base.GraphNode` would refuse it). Of two usable messages of
one step the first is shown (the policy's conflict rule). The policy's waits and
replay do not apply: no step of the graph waits for the visualizer and it
answers no resent step (a resent step is not repeated).

Geometry in ``core/viz.py``; messages in ``ros/markers.py``. Markers are
stamped with the step's time, so the view of a recorded bag is the run's.
Exits 0 ``linger_s`` (wall) after ``/formation/phase`` or ``/formation/shape``
reports PHASE_DONE, whichever comes first (a fresh-clone run once lost the end:
the visualizer never exited, a node failure 30 s after the end of the run).
"""
from __future__ import annotations

import time
from collections import Counter
from typing import Optional

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from std_msgs.msg import UInt8
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage
from uav_ugv_msgs.msg import FormationShape, LeaderState as LeaderStateMsg, TrackingState
from visualization_msgs.msg import MarkerArray

from ..core import viz
from ..core.enums import Mode
from ..core.errors import ScenarioError
from ..core.formation import PHASE_DEPLOYMENT, PHASE_DONE
from ..ros import markers as mk
from ..ros import topics
from ..ros.checks import finite_problem, memo_check, odometry_problem, shape_problem
from ..ros.convert import StepClock, shape_sample
from ..ros.node_base import GraphNode, run
from ..ros.qos import CONTROL_QOS, PHASE_QOS, recorded_qos

# tf2's own static profile (tf2_ros StaticTransformBroadcaster); /tf: tf2_ros's reliable volatile, deeper
TF_STATIC_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


class FormationVisualizer(GraphNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("formation_visualizer", **kwargs)
        self.declare_parameter("marker_period_s", 0.2)
        self.declare_parameter("static_period_s", 1.0)
        self.declare_parameter("curve_points", 120)
        self.declare_parameter("zero_set_cells", 64)
        self.declare_parameter("linger_s", 0.5)
        self.declare_parameter("viz_output", "all")
        self.output = str(self.get_parameter("viz_output").value)
        if self.output not in ("all", "tf", "none"):
            raise ScenarioError("viz_output", f"must be 'all', 'tf' or 'none', got {self.output!r}")
        sc = self.sc
        self.clock = StepClock(sc.dt)
        self.names = list(sc.robot_names)
        self.marker_steps = max(1, int(round(float(self.get_parameter("marker_period_s").value) / sc.dt)))
        self.static_steps = max(self.marker_steps,
                                int(round(float(self.get_parameter("static_period_s").value) / sc.dt)))
        self.n_curve = int(self.get_parameter("curve_points").value)
        self.cells = int(self.get_parameter("zero_set_cells").value)
        self.linger = float(self.get_parameter("linger_s").value)
        self.path = viz.leader_reference_path(sc.leader.reference, sc.tvf_duration_s)
        # recorded: the writers keep RECORD_DEPTH_STEPS steps for a stalled recorder (ros/qos.py); /tf
        # carries one message per robot and one for the leader per step, markers one per marker period
        self.tf_pub = self.create_publisher(TFMessage, topics.TF, recorded_qos(len(self.names) + 1))
        self.static_pub = self.create_publisher(TFMessage, topics.TF_STATIC, TF_STATIC_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, topics.MARKERS, recorded_qos(1.0 / self.marker_steps))
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, recorded_qos(1.0 / self.marker_steps))
        self.static_sent = False
        self.static_readers = 0
        self.last_tf: dict[str, int] = {}                 # frame -> last step sent
        self.tracking: dict[str, TrackingState] = {}
        self.shapes: dict[int, FormationShape] = {}       # by step: the markers of step k use the shape of k
        self.leaders: dict[int, LeaderStateMsg] = {}
        self.next_marker = 0
        self.last_static = -self.static_steps
        self.zero_set_key: Optional[tuple] = None
        self.zero_set = None
        self.zero_set_shown = False
        self.done_at: Optional[float] = None
        self.rejected: Counter[str] = Counter()          # "<input>: unusable" -> count (ros.inputs' keys)
        self.create_subscription(UInt8, topics.FORMATION_PHASE, self.on_phase, PHASE_QOS)
        if self.output in ("all", "tf"):
            for n in self.names:
                self.create_subscription(Odometry, topics.robot_topic(n, topics.ODOM),
                                         lambda m, n=n: self.on_odom(n, m), CONTROL_QOS)
            self.create_subscription(LeaderStateMsg, topics.LEADER_STATE, self.on_leader, CONTROL_QOS)
        if self.output == "all":
            for n in self.names:
                self.create_subscription(TrackingState, topics.robot_topic(n, topics.TRACKING),
                                         lambda m, n=n: self.on_tracking(n, m), CONTROL_QOS)
            self.create_subscription(FormationShape, topics.FORMATION_SHAPE, self.on_shape, CONTROL_QOS)
        self.create_timer(0.05, self.on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ------------------------------------------------------------------ inputs
    def usable(self, name: str, topic: str, msg, check) -> bool:
        """False (logged, throttled, and counted) for a message the graph's nodes would not use."""
        problem = memo_check(msg, check)
        if problem is None:
            return True
        self.rejected[f"{name}: unusable"] += 1
        self.throttled(f"unusable:{name}", f"{topic}: unusable message ({problem}): not shown")
        return False

    def extra_stats(self) -> dict:
        return {"rejected_inputs": dict(self.rejected)} if self.rejected else {}

    # ------------------------------------------------------------------ frames
    def _send_tf(self, child: str, parent: str, stamp, pose) -> None:
        k = self.clock.step_of(stamp)
        if k <= self.last_tf.get(child, -1):
            return                                         # a resent step: already sent
        self.last_tf[child] = k
        self.tf_pub.publish(mk.tf_message(stamp, [mk.pose_transform(parent, child, pose)]))

    def send_static(self, stamp) -> None:
        self.static_pub.publish(mk.tf_message(stamp, viz.static_frames(self.names)))
        self.static_sent = True
        self.static_readers = self.static_pub.get_subscription_count()

    def on_odom(self, name: str, msg: Odometry) -> None:
        if not self.usable(f"{name}/odom", topics.robot_topic(name, topics.ODOM), msg, odometry_problem):
            return
        if not self.static_sent:    # with the first odometry: the plant has seen the recorder matched
            self.send_static(msg.header.stamp)
        self._send_tf(viz.base_frame(name), viz.odom_frame(name), msg.header.stamp, msg.pose.pose)

    def on_leader(self, msg: LeaderStateMsg) -> None:
        if not self.usable("leader", topics.LEADER_STATE, msg, finite_problem):
            return
        _keep(self.leaders, self.clock.step_of(msg.header.stamp), msg)
        self._send_tf(viz.LEADER_FRAME, viz.MAP, msg.header.stamp, msg.pose)

    # ------------------------------------------------------------------ markers
    def on_shape(self, msg: FormationShape) -> None:
        if msg.phase == PHASE_DONE and self.done_at is None:    # the end, as the controllers learn it
            self.done_at = time.monotonic()
        if not self.usable("shape", topics.FORMATION_SHAPE, msg, shape_problem):
            return
        _keep(self.shapes, self.clock.step_of(msg.header.stamp), msg)

    def on_phase(self, msg: UInt8) -> None:
        if msg.data == PHASE_DONE and self.done_at is None:
            self.done_at = time.monotonic()

    def on_tracking(self, name: str, msg: TrackingState) -> None:
        if not self.usable(f"{name}/tracking", topics.robot_topic(name, topics.TRACKING), msg, finite_problem):
            return
        self.tracking[name] = msg
        if len(self.tracking) < len(self.names):
            return
        steps = {self.clock.step_of(t.header.stamp) for t in self.tracking.values()}
        k = min(steps)
        on_grid = k % self.marker_steps == 0 if self.mode == Mode.LOCKSTEP else k >= self.next_marker
        if len(steps) == 1 and on_grid and k >= self.next_marker:     # every robot's state of step k is in
            # lockstep: only from the shape and leader state of that very step (a visualizer that fell
            # behind and lost them skips this marker period); realtime: the newest ones
            if self.mode != Mode.LOCKSTEP or (k in self.shapes and k in self.leaders):
                self.publish_markers(k)
            self.next_marker = (k // self.marker_steps + 1) * self.marker_steps

    def on_timer(self) -> None:
        if self.static_sent and self.static_pub.get_subscription_count() > self.static_readers:
            self.send_static(self.clock.stamp(max(self.last_tf.values(), default=0)))
        if self.done_at is not None and time.monotonic() - self.done_at > self.linger:
            self.request_exit(0)

    def _zero_set(self, shape: FormationShape):
        key = tuple((t.i, t.j, t.a_ij) for t in shape.ipf_terms)
        if key != self.zero_set_key:                       # the IPF changes only with the deployment curve
            curve = shape_sample(shape).curve()
            self.zero_set = viz.ipf_zero_set(key, viz.curve_box(curve), self.cells)
            self.zero_set_key = key
        return self.zero_set

    def publish_markers(self, k: int) -> None:
        stamp = self.clock.stamp(k)
        out = []
        shape, leader = _at(self.shapes, k), _at(self.leaders, k)
        phase = int(shape.phase) if shape is not None else PHASE_DEPLOYMENT
        if shape is not None:
            out.append(mk.curve_marker(stamp, viz.curve_points(shape_sample(shape).curve(), self.n_curve, z=0.02)))
        static_due = k - self.last_static >= self.static_steps
        if static_due:
            self.last_static = k
            out.append(mk.path_marker(stamp, self.path))
        if phase == PHASE_DEPLOYMENT and shape is not None:
            if static_due or not self.zero_set_shown:
                out.append(mk.zero_set_marker(stamp, self._zero_set(shape)))
                self.zero_set_shown = True
        elif self.zero_set_shown:
            out.append(mk.delete(stamp, viz.MAP, "ipf_zero_set", 0))
            self.zero_set_shown = False
        statuses = []
        for j, n in enumerate(self.names):
            t = self.tracking.get(n)
            if t is None:
                continue
            pose = (t.pose.x, t.pose.y, t.pose.theta)
            out += mk.robot_markers(stamp, j, n, t.phase, pose, (t.reference_pose.x, t.reference_pose.y))
            statuses.append(mk.robot_status(n, t.phase, (t.e_x, t.e_y, t.e_theta), t.curve_distance,
                                            t.leader_stale, t.odom_invalid, t.reentry_scale, t.saturated))
        if leader is not None:
            p, r = leader.pose.position, leader.reference_position
            out += mk.leader_markers(stamp, p.z, (r.x, r.y, r.z))
            statuses.append(mk.leader_status((p.x, p.y, p.z), (r.x, r.y, r.z)))
        self.marker_pub.publish(mk.marker_array(out))
        self.diag_pub.publish(mk.diagnostic_array(stamp, statuses))


def _keep(by_step: dict, k: int, msg, keep: int = 64) -> None:
    """File ``msg`` under step k (the first of a step stays: a resend is the same, another is a conflict),
    keeping the ``keep`` newest steps."""
    if k in by_step:
        return
    by_step[k] = msg
    if len(by_step) > keep:
        del by_step[min(by_step)]


def _at(by_step: dict, k: int):
    """The message of step k, else the newest one before it (realtime), else the oldest one, else None."""
    if k in by_step:
        return by_step[k]
    before = [s for s in by_step if s <= k]
    if before:
        return by_step[max(before)]
    return by_step[min(by_step)] if by_step else None


def main(argv=None) -> int:
    return run(FormationVisualizer, argv)


if __name__ == "__main__":
    raise SystemExit(main())
