"""Node ``formation_controller`` (one per UGV, in namespace ``/<robot>``).

Task 1: deployment (16)-(22) and (24); Task 2: TVF (25)-(27), (31)-(33); the
logic is :class:`core.formation.FormationControllerCore` (commands saturated
to ``robots.limits``). Subscribes ``odom``, ``/leader/state``,
``/formation/shape``; publishes the pseudo-velocity command on ``cmd_vel``
(geometry_msgs/TwistStamped, or Twist with ``cmd_vel_stamped: false``, as
Jazzy's diff_drive_controller and Nav2 accept) and its tracking state on
``tracking``.

Inputs (the policy of :mod:`ros.inputs`): lockstep, the command of step k is
computed when odometry, shape and leader state of step k are in; the leader is
waited for ``leader_wait_s`` (wall), then the step goes on with the last
leader state (until it is heard again). Realtime: on every odometry message,
with the latest shape and leader state.

Faults, each with a zero command (and the re-entry ramp of
:mod:`core.formation` when it ends):

* leader state older than ``leader_hold_s`` (simulated time; in realtime also
  a shape that old): stale, ``tracking.leader_stale`` is true; fresh messages
  resume control. A fresh leader state not of this very step is carried to
  the step's time first (``core.tvf.LeaderPlanar.extrapolated``: a frozen
  leader made the robots overrun and turn round before the hold);
* odometry non-finite or out of range (``ros.checks.odometry_problem``):
  ``tracking.odom_invalid`` is true, pose and errors are the last valid ones;
  logged once per second with the count. In lockstep a usable odometry of the
  same step replaces an unusable one (``invalid_wait_s``); in realtime the
  odometry stays distrusted for ``invalid_hold_s`` after an unusable message.

Partial access to the leader (scenario ``network``, realtime only,
:mod:`ros.leader_relay`): the leader input is the freshest (largest leader
stamp) usable leader state among ``/leader/state`` (robots of
``network.leader_access`` only) and the neighbours' ``/<n>/leader_relay``;
the controller relays it on its own ``leader_relay`` and judges it by the
same rules (validity, ``leader_hold_s`` from the leader's own stamp, the
extrapolation to the step's time; :mod:`core.leader_relay`).

Latency compensation (realtime only): the controller acts on the pose
predicted forward (:func:`core.kinematic.predict_pose`, (11) at the
odometry's v, w) by the odometry-to-torque latency the plant measured at its
last tick (``/<robot>/actuation_latency``; 0 until heard, e.g. behind a
Robotino bridge, which does not publish it). Without it the Case-2 loop of
Sec. 7.1 diverges beyond about 0.1 s of latency (``bench/latency.py``: with
it, stable to 0.16 s). The errors in ``tracking`` stay those of the
odometry's pose; the horizons used are in the stats file
(``latency_compensation_s``). Lockstep has no latency and never predicts.

Exits on the shape's PHASE_DONE; with ``exit_on_phase`` (false; true on
``run_host.sh``'s robot computers) on ``/formation/phase`` DONE too.

Plain Twist output carries no stamp, so it is for realtime use (a real robot
bridge), not lockstep.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Optional

import numpy as np
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64, UInt8
from uav_ugv_msgs.msg import FormationShape, LeaderState as LeaderStateMsg, TrackingState

from ..core.enums import Mode
from ..core.errors import ScenarioError
from ..core.formation import PHASE_DONE, ControlOutput, FormationControllerCore
from ..core.kinematic import predict_pose, tracking_error
from ..ros import topics
from ..ros.checks import odometry_problem, shape_problem
from ..ros.convert import (StepClock, cmd_vel, leader_planar, odometry_state, robot_from_namespace, shape_sample,
                           time_msg, tracking_msg)
from ..ros.inputs import Input, Outputs, StepInputs, StepView
from ..ros.leader_relay import partial_access, relay_input
from ..ros.node_base import GraphNode, run
from ..ros.qos import CONTROL_QOS, PHASE_QOS, RECORDED_QOS

ODOM, SHAPE, LEADER = "odom", "shape", "leader"
LEADER_HOLD_S = 0.5      # default leader_hold_s (the broadcaster holds the formation's time on the same rule)
LATENCY_HORIZON_MAX_S = 0.5   # the plant's command_max_age_s default: older commands are not applied


class FormationController(GraphNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("formation_controller", **kwargs)
        self.declare_parameter("robot", "")
        self.declare_parameter("cmd_vel_stamped", True)
        self.declare_parameter("leader_hold_s", LEADER_HOLD_S)
        self.declare_parameter("leader_wait_s", 0.5)
        self.declare_parameter("base_frame", "")
        self.declare_parameter("exit_on_phase", False)
        sc = self.sc
        self.robot = robot_from_namespace(self.get_namespace(), str(self.get_parameter("robot").value))
        if self.robot not in sc.robot_names:
            raise ScenarioError("robots.names", f"robot '{self.robot}' (from the namespace or the 'robot' "
                                                f"parameter) is not in {list(sc.robot_names)}")
        self.index = sc.robot_names.index(self.robot)
        self.stamped = bool(self.get_parameter("cmd_vel_stamped").value)
        self.hold_s = float(self.get_parameter("leader_hold_s").value)
        self.frame = str(self.get_parameter("base_frame").value) or f"{self.robot}/base_link"
        self.clock = StepClock(sc.dt)
        self.core = FormationControllerCore(sc, self.index)
        self.last_out: Optional[ControlOutput] = None
        self.last_q, self.last_vel = np.zeros(3), np.zeros(2)
        self.was_stale = False
        self.horizon_s = 0.0                 # realtime: latency the plant measured at its last tick [s]
        self.horizon_used: list[float] = []
        if self.mode == Mode.REALTIME:
            self.create_subscription(Float64, topics.ACTUATION_LATENCY, self.on_latency, CONTROL_QOS)
        self.cmd_pub = self.create_publisher(TwistStamped if self.stamped else Twist, topics.CMD_VEL, RECORDED_QOS)
        self.tracking_pub = self.create_publisher(TrackingState, topics.TRACKING, RECORDED_QOS)
        partial = partial_access(sc)          # the relay feeds the leader input (ros.leader_relay)
        self.inputs = StepInputs(self, self.clock, [
            Input(ODOM, Odometry, topics.ODOM, CONTROL_QOS, trigger=True, check=odometry_problem,
                  invalid_hold_s=float(self.get_parameter("invalid_hold_s").value), reaction="commanding zero"),
            Input(SHAPE, FormationShape, topics.FORMATION_SHAPE, CONTROL_QOS, check=shape_problem,
                  reaction="commanding zero"),
            Input(LEADER, LeaderStateMsg, topics.LEADER_STATE, CONTROL_QOS, required=False,
                  wait_s=float(self.get_parameter("leader_wait_s").value), reaction="ignored (stale leader)",
                  subscribe=not partial),
        ], self.step, observe=self.observe)
        self.relay = relay_input(self, self.robot, self.inputs, LEADER)   # None: every robot hears the leader
        # exit_on_phase (run_host.sh's robot computers): the end of the run also from the latched phase, as the
        # plant and the torque loop take it; on a starved link it gets through when the last shape does not
        if bool(self.get_parameter("exit_on_phase").value):
            self.create_subscription(UInt8, topics.FORMATION_PHASE, self.on_phase, PHASE_QOS)

    def on_phase(self, msg: UInt8) -> None:
        if msg.data == PHASE_DONE:
            self.request_exit(0)

    def on_latency(self, msg: Float64) -> None:
        """The plant's measured odometry-to-torque latency (realtime): the horizon the pose is predicted by,
        within [0, LATENCY_HORIZON_MAX_S] (a command older than the plant's command_max_age_s is not applied)."""
        if math.isfinite(msg.data):
            self.horizon_s = min(max(float(msg.data), 0.0), LATENCY_HORIZON_MAX_S)

    def observe(self, name: str, msg) -> None:
        if name == SHAPE and msg.phase == PHASE_DONE:
            self.request_exit(0)

    def extra_stats(self) -> dict:
        out = {"rejected_inputs": dict(self.inputs.rejected)} if self.inputs.rejected else {}
        if self.relay is not None:
            out["leader_samples_from"] = dict(self.relay.sources)     # partial access: samples taken per source
        if self.horizon_used:
            h = np.asarray(self.horizon_used)
            out["latency_compensation_s"] = {"mean": float(h.mean()), "max": float(h.max()), "steps": int(h.size)}
        return out

    def step(self, view: StepView) -> Outputs:
        """Command and tracking state of one step (lockstep k·dt; realtime at the odometry's stamp)."""
        shape_msg = view.msg(SHAPE)
        if shape_msg is None:
            return []
        stamp = self.clock.stamp(view.k) if self.inputs.lockstep else time_msg(view.stamp_ns)
        fresh = view.usable(LEADER) and view.age_s(LEADER) <= self.hold_s
        shape_ok = view.usable(SHAPE) and (self.inputs.lockstep or view.age_s(SHAPE) <= self.hold_s)
        if fresh != (not self.was_stale):
            self.get_logger().warning("leader state stale: commanding zero" if not fresh else "leader state fresh again")
            self.was_stale = not fresh
        shape = shape_sample(shape_msg)
        odom_ok = view.usable(ODOM)
        if odom_ok and shape_ok:
            q, vel = odometry_state(view.msg(ODOM))
            leader = leader_planar(view.msg(LEADER)).extrapolated(view.age_s(LEADER)) if fresh else None
            if self.inputs.lockstep:
                out = self.core.step(q, leader, shape)
            else:   # act on the pose the command will meet: predicted by the latency the plant measured
                self.horizon_used.append(self.horizon_s)
                out = self.core.step(predict_pose(q, vel[0], vel[1], self.horizon_s, self.sc.ugv.d), leader, shape)
                out = replace(out, e=tracking_error(q, out.ref))    # the errors reported: of the odometry's pose
            self.core.advance(self.sc.dt)
            self.last_out, self.last_q, self.last_vel = out, q, vel
        else:
            out = self.core.held_output(self.last_out, not fresh)
            q, vel = self.last_q, self.last_vel
        cmd = cmd_vel(stamp, self.frame, out.v_c, out.w_c, self.stamped)
        track = tracking_msg(stamp, "map", self.robot, shape.phase, q, vel, out, odom_invalid=not odom_ok)
        return [(self.cmd_pub, cmd), (self.tracking_pub, track)]


def main(argv=None) -> int:
    return run(FormationController, argv)


if __name__ == "__main__":
    raise SystemExit(main())
