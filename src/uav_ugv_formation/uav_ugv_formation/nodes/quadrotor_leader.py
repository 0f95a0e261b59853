"""Node ``quadrotor_leader``: the leader of (6)-(9) with its PID cascade (47)-(48).

Publishes its full state on ``/leader/state`` (pose, Euler angles, velocities,
accelerations, yaw rate and acceleration, inputs u_z, u_φ, u_θ, u_ψ, reference).
It hovers during Task 1 and follows the scenario's reference (Table 1 made
continuous, :mod:`core.leader_reference`) in Task-2 time, which it reads from
``/formation/shape``: after the shape of step k it advances to step k+1
tracking ``task_time_k + dt`` (0 in Task 1), exactly as the batch simulator.
State k+1 is published as soon as it is computed; when ``/clock`` announces
step k the state of step k is published if it has not been yet (step 0), or
re-published if that was ``resend_s`` (0.25 s, wall) ago or more (the plant is
resending step k for a node that missed it), not on every step. With
``model: virtual`` the state is the reference (Sec. 7.2). If shapes of several steps were missed
(the process was paused), it catches up one dt at a time.

Realtime (``mode: realtime``): a timer of period dt on the node's clock (the
plant's ``/clock`` under ``use_sim_time``, the wall clock on real robots, where
no plant runs) advances the leader by one dt per tick, tracking the Task-2 time
extrapolated from the latest shape, and publishes the state stamped with the
current time. With ``wait_for_recorder_topics`` set (a run through Robotino
bridges, where no plant holds the start) the first tick waits until the
recorder records every listed topic (:mod:`ros.recorder_gate`).

Remark 6.2 (parameter ``remark_6_2``, off by default; the scenario's
``leader.remark_6_2`` enables it too): the leader adds k·Σ_j e_j|e_j| of the
robots' latest tracking errors (rotated to the world frame) to its own x, y
errors. The latest available tracking states are used, so a run with it on is
not step-for-step deterministic.
"""
from __future__ import annotations

import math
import time

import numpy as np
from rosgraph_msgs.msg import Clock as ClockMsg
from uav_ugv_msgs.msg import FormationShape, LeaderState as LeaderStateMsg, TrackingState

from ..core.formation import PHASE_DEPLOYMENT, PHASE_DONE
from ..core.quadrotor import leader_from_config
from ..ros import recorder_gate, topics
from ..ros.convert import StepClock, leader_msg, stamp_ns
from ..ros.node_base import GraphNode, run
from ..ros.qos import CLOCK_QOS, CONTROL_QOS, RECORDED_QOS


class QuadrotorLeaderNode(GraphNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("quadrotor_leader", **kwargs)
        self.declare_parameter("frame_id", "map")
        self.declare_parameter("remark_6_2", False)
        self.declare_parameter("resend_s", 0.25)
        self.frame = str(self.get_parameter("frame_id").value)
        self.resend_ns = int(float(self.get_parameter("resend_s").value) * 1e9)
        self.sent_k = -1                # step of the last published state, and when (steady ns)
        self.sent_at = 0
        sc = self.sc
        self.clock = StepClock(sc.dt)
        self.leader = leader_from_config(sc.leader, sc.dt)
        self.k = 0                      # step of self.leader.state
        self.pub = self.create_publisher(LeaderStateMsg, topics.LEADER_STATE, RECORDED_QOS)
        self.create_subscription(FormationShape, topics.FORMATION_SHAPE, self.on_shape, CONTROL_QOS)
        self.create_subscription(ClockMsg, topics.CLOCK, self.on_clock, CLOCK_QOS)
        enabled = bool((sc.leader.get("remark_6_2") or {}).get("enabled", False))
        self.feedback_on = bool(self.get_parameter("remark_6_2").value) or enabled
        self.errors: dict[str, tuple[float, float]] = {}
        if self.feedback_on:
            for n in sc.robot_names:
                self.create_subscription(TrackingState, topics.robot_topic(n, topics.TRACKING),
                                         self.on_tracking, CONTROL_QOS)
        self.last_shape: FormationShape | None = None
        self.gate = recorder_gate.declare(self) if self.mode == "realtime" else None
        if self.mode == "realtime":
            self.create_timer(sc.dt, self.on_realtime_tick)

    def publish_state(self) -> None:
        self.pub.publish(leader_msg(self.clock.stamp(self.k), self.frame, self.leader.state))
        self.sent_k, self.sent_at = self.k, time.monotonic_ns()

    def feedback(self):
        if not self.feedback_on or not self.errors:
            return None
        xi = np.sum([[ex * abs(ex), ey * abs(ey)] for ex, ey in self.errors.values()], axis=0)
        return float(xi[0]), float(xi[1])

    def on_tracking(self, msg: TrackingState) -> None:
        c, s = math.cos(msg.pose.theta), math.sin(msg.pose.theta)
        self.errors[msg.robot_name] = (c * msg.e_x - s * msg.e_y, s * msg.e_x + c * msg.e_y)

    def on_clock(self, msg: ClockMsg) -> None:
        if self.mode == "lockstep" and self.clock.step_of(msg.clock) == self.k and \
                (self.sent_k != self.k or time.monotonic_ns() - self.sent_at >= self.resend_ns):
            self.publish_state()

    def on_realtime_tick(self) -> None:
        if self.gate is not None and not self.gate.is_open():
            return                      # the recording is not ready: the run has not begun
        now = self.get_clock().now()
        shape = self.last_shape
        if shape is None or shape.phase == PHASE_DEPLOYMENT:
            t_task = 0.0
        else:
            age = (now.nanoseconds - stamp_ns(shape.header.stamp)) * 1e-9
            t_task = max(0.0, shape.task_time + age + self.sc.dt)
        state = self.leader.step(t_task, self.feedback())
        self.k += 1
        self.pub.publish(leader_msg(now.to_msg(), self.frame, state))

    def on_shape(self, msg: FormationShape) -> None:
        self.last_shape = msg
        if msg.phase == PHASE_DONE:
            self.request_exit(0)
            return
        if self.mode == "realtime":
            return
        k = self.clock.step_of(msg.header.stamp)
        if k + 1 > self.k:
            self._advance_to(k + 1, msg)
        elif k + 1 == self.k:
            self.publish_state()        # duplicate shape: answer from the current state

    def _advance_to(self, k_target: int, shape: FormationShape | None) -> None:
        dt = self.sc.dt
        k_shape = self.clock.step_of(shape.header.stamp) if shape is not None else k_target - 1
        while self.k < k_target:
            if shape is None or shape.phase == PHASE_DEPLOYMENT:
                t_task = 0.0
            else:   # Task-2 time at the end of the step from self.k to self.k + 1
                t_task = max(0.0, shape.task_time + (self.k - k_shape) * dt + dt)
            self.leader.step(t_task, self.feedback())
            self.k += 1
        self.publish_state()


def main(argv=None) -> int:
    return run(QuadrotorLeaderNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
