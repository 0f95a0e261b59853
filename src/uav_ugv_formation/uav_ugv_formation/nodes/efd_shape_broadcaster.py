"""Node ``efd_shape_broadcaster``: the desired shape on ``/formation/shape``, and the task switch.

Each control step it publishes on ``/formation/shape`` the EFD vectors (3)
with their first two time derivatives, the IPF terms (5) of the deployment
curve, the phase, the Task-2 time and, from the switch on, each robot's δ_j
(Fig. 8); on ``/formation/phase`` (latched) it publishes the phase when it
changes, for the nodes that only need to know when the run ends (the plant,
the torque loops), so they need not take the whole shape each step. The logic
is :class:`core.formation.ShapeBroadcasterCore`: the switch is decided from every
robot's odometry of the same step (see that docstring for why not from the
tracking states, which it still watches for the run summary).

Lockstep: the shape of step k is computed once every robot's odometry of
step k and the leader state of step k are in. If the leader is silent for
``leader_wait_s`` (wall clock) it uses the last leader state it has and stops
waiting for the leader until a leader message comes back. Realtime: a timer
of period dt on the node's clock (sim time under ``use_sim_time``, wall time on
real robots) publishes the shape from the latest odometry of every robot and
the latest leader state, with t counted from the first tick.

At start it logs the deployment field it chose (:mod:`core.field`: exact or
fitted IPF and its certificate, or the signed-distance fallback); a field that
does not certify without a fallback is a bad scenario (exit 2, one line naming
``shape.ipf``). At the task switch it logs the true distance of every robot
and one error line per robot still off the curve. At the end (PHASE_DONE) it
writes the run summary (Table 2 from the robots' tracking states over Task 2,
the deployment outcome: switch time, true and IPF distances, ``complete``,
``off_curve``; δ_j) to ``summary_path`` if set, in the layout of the batch
simulator's JSON (:func:`core.status.summary_verdict` reads its exit status
from it), then exits 0 after ``linger_s``; a SIGINT/SIGTERM after PHASE_DONE and before that
still writes it (on shutdown).
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Optional

import numpy as np
from nav_msgs.msg import Odometry
from std_msgs.msg import UInt8
from rclpy.clock import Clock, ClockType
from uav_ugv_msgs.msg import FormationShape, LeaderState as LeaderStateMsg, TrackingState

from ..core.formation import PHASE_DEPLOYMENT, PHASE_DONE, PHASE_TVF, ShapeBroadcasterCore
from ..core.metrics import table2
from ..core.quadrotor import leader_from_config
from ..core.sim import run_summary
from ..ros import topics
from ..ros.convert import StepClock, ipf_term_msgs, shape_msg, time_msg
from ..ros.node_base import GraphNode, run
from ..ros.qos import CONTROL_QOS, PHASE_QOS, RECORDED_QOS
from ..ros.sync import StepInbox

LEADER = "leader"


class ShapeBroadcaster(GraphNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("efd_shape_broadcaster", **kwargs)
        self.declare_parameter("frame_id", "map")
        self.declare_parameter("leader_wait_s", 0.5)
        self.declare_parameter("summary_path", "")
        self.declare_parameter("linger_s", 1.0)
        self.frame = str(self.get_parameter("frame_id").value)
        self.leader_wait = float(self.get_parameter("leader_wait_s").value)
        self.summary_path = str(self.get_parameter("summary_path").value)
        self.linger = float(self.get_parameter("linger_s").value)
        sc = self.sc
        self.clock = StepClock(sc.dt)
        l0 = leader_from_config(sc.leader, sc.dt).state       # the hover point, as in the batch simulator
        self.core = ShapeBroadcasterCore(sc, np.array([l0.x, l0.y]), float(l0.psi))
        self.ipf_terms = ipf_term_msgs(self.core.ipf.terms())     # constant: built once
        self.names = list(sc.robot_names)
        self.inbox: StepInbox[FormationShape] = StepInbox()
        self.leader_last: Optional[LeaderStateMsg] = None
        self.leader_present = True
        self.waiting_since: dict[int, float] = {}
        self.errors: dict[str, dict[int, tuple[float, float]]] = {n: {} for n in self.names}
        self.done_at: Optional[float] = None
        self.summary_written = False
        self.pub = self.create_publisher(FormationShape, topics.FORMATION_SHAPE, RECORDED_QOS)
        self.phase_pub = self.create_publisher(UInt8, topics.FORMATION_PHASE, PHASE_QOS)
        self.phase_sent: Optional[int] = None
        for n in self.names:
            self.create_subscription(Odometry, topics.robot_topic(n, topics.ODOM),
                                     lambda m, n=n: self.on_odom(n, m), CONTROL_QOS)
            self.create_subscription(TrackingState, topics.robot_topic(n, topics.TRACKING),
                                     lambda m, n=n: self.on_tracking(n, m), CONTROL_QOS)
        self.create_subscription(LeaderStateMsg, topics.LEADER_STATE, self.on_leader, CONTROL_QOS)
        self.create_timer(0.02, self.on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.latest: dict[str, Odometry] = {}
        self.t0_ns: Optional[int] = None
        if self.mode == "realtime":
            self.create_timer(sc.dt, self.on_realtime_tick)
        for line in [*self.core.field_choice.log, self.core.field_choice.describe()]:
            self.get_logger().info(line)

    # ------------------------------------------------------------------ inputs
    def on_odom(self, name: str, msg: Odometry) -> None:
        self.latest[name] = msg
        if self.mode == "realtime":
            return
        k = self.clock.step_of(msg.header.stamp)
        cached = self.inbox.cached(k)
        if cached is not None:
            self.pub.publish(cached)          # a resent step: answer from cache
            return
        self.inbox.put(k, name, msg)
        self.waiting_since.setdefault(k, time.monotonic())
        self.try_fire(k)

    def on_leader(self, msg: LeaderStateMsg) -> None:
        self.leader_last = msg
        if not self.leader_present:
            self.get_logger().info("leader state is back")
        self.leader_present = True
        k = self.clock.step_of(msg.header.stamp)
        if self.mode == "lockstep":
            self.inbox.put(k, LEADER, msg)
            self.try_fire(k)

    def on_tracking(self, name: str, msg: TrackingState) -> None:
        if msg.phase == PHASE_TVF:   # keyed by step: resent duplicates count once
            self.errors[name][self.clock.step_of(msg.header.stamp)] = (msg.e_x, msg.e_y)

    def on_timer(self) -> None:
        if self.done_at is not None:
            if time.monotonic() - self.done_at > self.linger:   # late tracking states are in by now
                self.write_summary()
                self.request_exit(0)
            return
        for k in self.inbox.pending():
            if (self.inbox.has(k, self.names) and not self.inbox.has(k, [LEADER])
                    and time.monotonic() - self.waiting_since.get(k, time.monotonic()) > self.leader_wait):
                if self.leader_present:
                    self.get_logger().warning(f"no leader state for step {k}: holding the last one")
                self.leader_present = False
                self.try_fire(k, force=True)

    def on_realtime_tick(self) -> None:
        if self.done_at is not None or self.leader_last is None or len(self.latest) < len(self.names):
            return
        now = self.get_clock().now().nanoseconds
        self.t0_ns = now if self.t0_ns is None else self.t0_ns
        self.publish_shape((now - self.t0_ns) * 1e-9, now, [self.latest[n] for n in self.names], self.leader_last)

    # ------------------------------------------------------------------ output
    def publish_shape(self, t: float, stamp_ns_: int, odoms: list, leader: LeaderStateMsg) -> FormationShape:
        """Shape of run time t [s] (k·dt exactly in lockstep), stamped stamp_ns_."""
        positions = [np.array([o.pose.pose.position.x, o.pose.pose.position.y]) for o in odoms]
        sample = self.core.step(t, positions, np.array([leader.pose.position.x, leader.pose.position.y]),
                                float(leader.euler.z))
        msg = shape_msg(time_msg(stamp_ns_), self.frame, sample, self.ipf_terms, self.core.ipf.degree,
                        self.core.ipf.max_curve_distance, self.names)
        self.pub.publish(msg)
        if sample.phase != PHASE_DEPLOYMENT and self.phase_sent == PHASE_DEPLOYMENT:
            self.log_deployment_end()
        if sample.phase != self.phase_sent:
            self.phase_pub.publish(UInt8(data=int(sample.phase)))
            self.phase_sent = int(sample.phase)
        if sample.phase == PHASE_DONE and self.done_at is None:
            self.done_at = time.monotonic()
        return msg

    def log_deployment_end(self) -> None:
        """Say how Task 1 ended: one line, plus one line per robot off the curve (true distance)."""
        o, tol = self.core.outcome, self.sc.tolerance_m
        self.get_logger().info(f"task switch at {o.switch_time_s:.2f} s ({o.switched_by}); true distance to the curve "
                               + ", ".join(f"{n} {d:.3f} m" for n, d in o.final_distance_m.items()))
        for n, d in o.off_curve.items():
            how = "allowed by deployment.allow_partial" if o.partial_allowed else "deployment incomplete"
            self.get_logger().error(f"{n} is {d:.3f} m from the curve when Task 1 ends (tolerance {tol:g} m): {how}")

    def try_fire(self, k: int, force: bool = False) -> None:
        if k <= self.inbox.last_fired or not self.inbox.has(k, self.names):
            return
        leader = self.inbox.get(k, LEADER)
        if leader is None:
            waiting_leader = self.mode == "lockstep" and self.leader_present and not force
            if waiting_leader:
                return
            leader = self.leader_last
        if leader is None:
            return                            # nothing known about the leader yet
        msg = self.publish_shape(self.clock.t(k), self.clock.ns(k), [self.inbox.get(k, n) for n in self.names], leader)
        self.inbox.fired(k, msg)
        self.waiting_since = {s: w for s, w in self.waiting_since.items() if s > k}

    def summary(self) -> dict:
        core = self.core
        rows = []
        for n in self.names:
            e = np.array([self.errors[n][k] for k in sorted(self.errors[n])] or [(np.nan, np.nan)])
            rows.append({**table2(e[:, 0], e[:, 1]), "samples": len(self.errors[n])})
        return {**run_summary(self.sc, core.field_choice, core.outcome, core.deltas, rows), "source": "ros_graph"}

    def on_shutdown(self) -> None:
        if self.done_at is not None and not self.summary_written:    # stopped during the linger: still write it
            self.write_summary()
        super().on_shutdown()

    def write_summary(self) -> None:
        if not self.summary_path or self.summary_written:
            return
        self.summary_written = True
        path = Path(self.summary_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.summary(), indent=2))
        self.get_logger().info(f"summary written to {path}")


def main(argv=None) -> int:
    return run(ShapeBroadcaster, argv)


if __name__ == "__main__":
    raise SystemExit(main())
