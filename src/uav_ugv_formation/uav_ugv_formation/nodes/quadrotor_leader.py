"""Node ``quadrotor_leader``: the leader of (6)-(9) with its PID cascade (47)-(48).

Publishes its full state on ``/leader/state`` (pose, Euler angles, velocities,
accelerations, yaw rate and acceleration, inputs u_z, u_φ, u_θ, u_ψ, reference).
It hovers during Task 1 and follows the scenario's reference (Table 1 made
continuous, :mod:`core.leader_reference`) in Task-2 time, which it reads from
``/formation/shape``: after the shape of step k it advances to step k+1
tracking ``task_time_k + dt`` (0 in Task 1), exactly as the batch simulator.
State k+1 is published as soon as it is computed (a duplicate shape k replays
it, :mod:`ros.inputs`); when ``/clock`` announces step k the state of step k
is published if it has not been yet (step 0), or re-published if that was
``resend_s`` (0.25 s, wall) ago or more (the plant is resending step k for a
node that missed it), not on every step. With ``model: virtual`` the state is
the reference (Sec. 7.2).

Pause and restart. If the graph went on without the leader (it was paused,
or restarted), the next shape is several steps ahead of the leader's state:
the leader does not replay the steps it missed (the rest of the graph used
its last state for them, as if it had been frozen, and held the mission clock
once that state was ``leader_hold_s`` old), it re-anchors its step index to
the shape's and advances from the state it has. A restarted leader (its first
shape is of Task 2) first takes the formation's centre and yaw from that shape
(:meth:`core.quadrotor.QuadrotorLeader.resume_at`), at rest: it does not
reappear at the hover point of Task 1.

Realtime (``mode: realtime``): a timer of period dt on the node's clock (the
plant's ``/clock`` under ``use_sim_time``, the wall clock on real robots, where
no plant runs) advances the leader by one dt per tick (never more: after a
pause it goes on from the state it had), tracking the Task-2 time of
:func:`core.task_clock.track_task_time`: the latest shape's, carried to the
tick, while that shape is at most ``shape_max_age_s`` (0.5 s) old, else its
own clock's; never backwards, and catching up at most ``task_time_max_rate``
(1.5) times real time, so the reference never jumps. It publishes the state
stamped with the current time. With ``wait_for_recorder_topics`` set (a run through Robotino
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

from rosgraph_msgs.msg import Clock as ClockMsg
from uav_ugv_msgs.msg import FormationShape, LeaderState as LeaderStateMsg, TrackingState

from ..core.enums import Mode
from ..core.errors import ScenarioError
from ..core.formation import PHASE_DEPLOYMENT, PHASE_DONE
from ..core.leader import build_leader, remark_6_2_feedback, world_error
from ..core.task_clock import track_task_time
from ..ros import recorder_gate, topics
from ..ros.checks import shape_problem
from ..ros.convert import StepClock, leader_msg, stamp_ns, time_msg
from ..ros.inputs import Input, Outputs, StepInputs, StepView
from ..ros.node_base import GraphNode, run
from ..ros.qos import CLOCK_QOS, CONTROL_QOS, RECORDED_QOS

SHAPE = "shape"


class QuadrotorLeaderNode(GraphNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("quadrotor_leader", **kwargs)
        self.declare_parameter("frame_id", "map")
        self.declare_parameter("remark_6_2", False)
        self.declare_parameter("resend_s", 0.25)
        self.declare_parameter("shape_max_age_s", 0.5)
        self.declare_parameter("task_time_max_rate", 1.5)
        self.shape_max_age = float(self.get_parameter("shape_max_age_s").value)
        self.task_time_max_rate = float(self.get_parameter("task_time_max_rate").value)
        if not (math.isfinite(self.task_time_max_rate) and self.task_time_max_rate >= 1.0):
            raise ScenarioError("task_time_max_rate", "parameter 'task_time_max_rate' must be a number >= 1 (below, "
                                                      f"the leader could never catch up), got {self.task_time_max_rate!r}")
        self.t_task = None              # realtime: the Task-2 time tracked at the last tick (core.task_clock)
        self.frame = str(self.get_parameter("frame_id").value)
        self.resend_ns = int(float(self.get_parameter("resend_s").value) * 1e9)
        self.sent_k = -1                # step of the last published state, and when (steady ns)
        self.sent_at = 0
        sc = self.sc
        self.clock = StepClock(sc.dt)
        self.leader = build_leader(sc.leader, sc.dt)
        self.k = 0                      # step of self.leader.state
        self.stepped = False            # has this process advanced the leader yet (restart detection)
        self.pub = self.create_publisher(LeaderStateMsg, topics.LEADER_STATE, RECORDED_QOS)
        self.inputs = StepInputs(self, self.clock, [
            Input(SHAPE, FormationShape, topics.FORMATION_SHAPE, CONTROL_QOS, required=self.mode == Mode.LOCKSTEP,
                  trigger=True, check=shape_problem, reaction="not advancing on it"),
        ], self.step, timer=True, observe=self.observe)
        self.create_subscription(ClockMsg, topics.CLOCK, self.on_clock, CLOCK_QOS)
        self.feedback_on = bool(self.get_parameter("remark_6_2").value) or sc.leader.remark_6_2.enabled
        self.errors: dict[str, tuple[float, float]] = {}
        if self.feedback_on:
            for n in sc.robot_names:
                self.create_subscription(TrackingState, topics.robot_topic(n, topics.TRACKING),
                                         self.on_tracking, CONTROL_QOS)
        self.gate = recorder_gate.declare(self) if self.mode == Mode.REALTIME else None

    def state_msg(self) -> LeaderStateMsg:
        return leader_msg(self.clock.stamp(self.k), self.frame, self.leader.state)

    def publish_state(self) -> None:
        self.pub.publish(self.state_msg())
        self.sent_k, self.sent_at = self.k, time.monotonic_ns()

    def feedback(self):
        return remark_6_2_feedback(self.errors.values()) if self.feedback_on else None

    def on_tracking(self, msg: TrackingState) -> None:
        self.errors[msg.robot_name] = world_error(msg.e_x, msg.e_y, msg.pose.theta)

    def on_clock(self, msg: ClockMsg) -> None:
        if self.mode == Mode.LOCKSTEP and self.clock.step_of(msg.clock) == self.k and \
                (self.sent_k != self.k or time.monotonic_ns() - self.sent_at >= self.resend_ns):
            self.publish_state()

    def observe(self, name: str, msg: FormationShape) -> None:
        if msg.phase == PHASE_DONE:
            self.request_exit(0)

    def _resume(self, shape: FormationShape, why: str) -> None:
        """A restarted leader takes the formation's centre (see the module docstring)."""
        if not self.stepped and shape.phase != PHASE_DEPLOYMENT:
            self.leader.resume_at(shape.a0, shape.c0, shape.psi)
            self.get_logger().warning(f"{why}: started in Task 2, resuming at the formation's centre "
                                      f"({shape.a0:.2f}, {shape.c0:.2f}), yaw {shape.psi:.2f}")
        self.stepped = True

    def step(self, view: StepView) -> Outputs:
        shape = view.msg(SHAPE)
        if shape is not None and (shape.phase == PHASE_DONE or not view.usable(SHAPE)):
            return []
        dt = self.sc.dt
        if not self.inputs.lockstep:           # one dt per tick of the node clock, never more
            if self.gate is not None and not self.gate.is_open():
                return []                       # the recording is not ready: the run has not begun
            if shape is None or shape.phase == PHASE_DEPLOYMENT:
                t_task = 0.0
            else:
                self._resume(shape, "first shape")
                age = (view.stamp_ns - stamp_ns(shape.header.stamp)) * 1e-9
                # continuous, monotone, at most task_time_max_rate x real time (core.task_clock: a stale
                # shape's time froze the reference for 2.5 s after a pause, then it jumped 12.6 m)
                t_task = track_task_time(self.t_task, shape.task_time, age, dt, self.shape_max_age,
                                         self.task_time_max_rate)
                self.t_task = t_task
            self.stepped = True
            state = self.leader.step(t_task, self.feedback())
            self.k += 1
            return [(self.pub, leader_msg(time_msg(view.stamp_ns), self.frame, state))]
        k = view.k
        if k != self.k:                         # the graph went on without us (paused, restarted)
            self.get_logger().warning(f"shape of step {k} while at step {self.k}: the graph went on without the "
                                      f"leader; re-anchoring to step {k} from the state it has")
            self._resume(shape, "restart")
            self.k = k
        self.stepped = True
        t_task = 0.0 if shape.phase == PHASE_DEPLOYMENT else max(0.0, shape.task_time + dt)
        self.leader.step(t_task, self.feedback())
        self.k = k + 1
        self.sent_k, self.sent_at = self.k, time.monotonic_ns()
        return [(self.pub, self.state_msg())]


def main(argv=None) -> int:
    return run(QuadrotorLeaderNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
