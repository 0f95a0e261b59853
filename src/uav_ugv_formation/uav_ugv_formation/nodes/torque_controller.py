"""Node ``torque_controller`` (one per UGV, Case 2): the robust torque loop (45).

τ = B̄⁻¹[M̄ K₄ e_v + M̄ v̇_c + V̄_m v_c + F̄(v) + γ·sign(e_v)] with the sign of
(45) corrected (see :mod:`core.torque`), from the robot's ``cmd_vel``
(TwistStamped) and ``odom``; v̇_c is the backward difference of successive
commands, which carries the leader's dynamics (42)-(43) since the commands are
built from the leader's state. Publishes ``wheel_torques``. Case 1 runs
without it (the plant applies its velocity servo to ``cmd_vel``).

Lockstep: the torques of step k once ``cmd_vel`` and ``odom`` of step k are in;
realtime: on every command, with the latest odometry. Exits when
``/formation/phase`` says PHASE_DONE.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import UInt8
from uav_ugv_msgs.msg import WheelTorques

from ..core.errors import ScenarioError
from ..core.formation import PHASE_DONE
from ..core.sim import friction_models
from ..core.torque import RobustTorqueController
from ..ros import topics
from ..ros.convert import StepClock, odometry_state, robot_from_namespace, wheel_torques_msg
from ..ros.node_base import GraphNode, run
from ..ros.qos import CONTROL_QOS, PHASE_QOS, RECORDED_QOS
from ..ros.sync import StepInbox

CMD, ODOM = "cmd", "odom"


class TorqueControllerNode(GraphNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("torque_controller", **kwargs)
        self.declare_parameter("robot", "")
        sc = self.sc
        self.robot = robot_from_namespace(self.get_namespace(), str(self.get_parameter("robot").value))
        if self.robot not in sc.robot_names:
            raise ScenarioError("robots.names", f"robot '{self.robot}' is not in {list(sc.robot_names)}")
        j = sc.robot_names.index(self.robot)
        self.loop = RobustTorqueController(sc.ugv, friction_models(sc)[j], sc.torque)
        self.clock = StepClock(sc.dt)
        self.frame = f"{self.robot}/base_link"
        self.inbox: StepInbox[WheelTorques] = StepInbox()
        self.odom_last: Optional[Odometry] = None
        self.pub = self.create_publisher(WheelTorques, topics.WHEEL_TORQUES, RECORDED_QOS)
        self.create_subscription(TwistStamped, topics.CMD_VEL, self.on_cmd, CONTROL_QOS)
        self.create_subscription(Odometry, topics.ODOM, self.on_odom, CONTROL_QOS)
        self.create_subscription(UInt8, topics.FORMATION_PHASE, self.on_phase, PHASE_QOS)

    def on_phase(self, msg: UInt8) -> None:
        if msg.data == PHASE_DONE:
            self.request_exit(0)

    def on_odom(self, msg: Odometry) -> None:
        self.odom_last = msg
        if self.mode == "lockstep":
            self._input(self.clock.step_of(msg.header.stamp), ODOM, msg)

    def on_cmd(self, msg: TwistStamped) -> None:
        k = self.clock.step_of(msg.header.stamp)
        if self.mode == "realtime":
            if self.odom_last is not None:
                self.fire(k, msg, self.odom_last)
            return
        self._input(k, CMD, msg)

    def _input(self, k: int, source: str, msg) -> None:
        cached = self.inbox.cached(k)
        if cached is not None:
            if source == CMD:
                self.pub.publish(cached)
            return
        self.inbox.put(k, source, msg)
        if self.inbox.has(k, (CMD, ODOM)):
            self.fire(k, self.inbox.get(k, CMD), self.inbox.get(k, ODOM))

    def fire(self, k: int, cmd: TwistStamped, odom: Odometry) -> None:
        _, vel = odometry_state(odom)
        v_c = np.array([cmd.twist.linear.x, cmd.twist.angular.z])
        force, _ = self.loop.generalized_force(v_c, vel, self.sc.dt)
        tau = self.loop.params.B_inv @ force
        msg = wheel_torques_msg(cmd.header.stamp, self.frame, tau, force)
        self.pub.publish(msg)
        if self.mode == "lockstep":
            self.inbox.fired(k, msg)


def main(argv=None) -> int:
    return run(TorqueControllerNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
