"""Node ``torque_controller`` (one per UGV, Case 2): the robust torque loop (45).

τ = B̄⁻¹[M̄ K₄ e_v + M̄ v̇_c + V̄_m v_c + F̄(v) + γ·sign(e_v)] with the sign of
(45) corrected (see :mod:`core.torque`), from the robot's ``cmd_vel``
(TwistStamped) and ``odom``; v̇_c is the backward difference of successive
commands, which carries the leader's dynamics (42)-(43) since the commands are
built from the leader's state. The torques are saturated to
``robots.limits.tau_max`` (``wheel_torques.saturated``). Publishes
``wheel_torques``. Case 1 runs without it (the plant applies its velocity
servo to ``cmd_vel``).

Inputs (:mod:`ros.inputs`): lockstep, the torques of step k once ``cmd_vel``
and ``odom`` of step k are in; realtime, on every command, with the latest
odometry. A non-finite command or non-finite / out-of-range odometry gives
zero torques (logged once per second with the count) and resets the v̇_c
memory, so the command that follows is not differentiated across the gap.
Exits when ``/formation/phase`` says PHASE_DONE.
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import UInt8
from uav_ugv_msgs.msg import WheelTorques

from ..core.errors import ScenarioError
from ..core.formation import PHASE_DONE
from ..core.torque import RobustTorqueController
from ..core.ugv import friction_models
from ..ros import topics
from ..ros.checks import odometry_problem
from ..ros.convert import StepClock, odometry_state, robot_from_namespace, wheel_torques_msg
from ..ros.inputs import Input, Outputs, StepInputs, StepView
from ..ros.node_base import GraphNode, run
from ..ros.qos import CONTROL_QOS, PHASE_QOS, RECORDED_QOS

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
        self.loop = RobustTorqueController(sc.ugv, friction_models(sc)[j], sc.torque, sc.limits)
        self.clock = StepClock(sc.dt)
        self.frame = f"{self.robot}/base_link"
        self.pub = self.create_publisher(WheelTorques, topics.WHEEL_TORQUES, RECORDED_QOS)
        self.inputs = StepInputs(self, self.clock, [
            Input(CMD, TwistStamped, topics.CMD_VEL, CONTROL_QOS, trigger=True, reaction="zero torque"),
            Input(ODOM, Odometry, topics.ODOM, CONTROL_QOS, check=odometry_problem,
                  invalid_hold_s=float(self.get_parameter("invalid_hold_s").value), reaction="zero torque"),
        ], self.step)
        self.create_subscription(UInt8, topics.FORMATION_PHASE, self.on_phase, PHASE_QOS)

    def extra_stats(self) -> dict:
        return {"rejected_inputs": dict(self.inputs.rejected)} if self.inputs.rejected else {}

    def on_phase(self, msg: UInt8) -> None:
        if msg.data == PHASE_DONE:
            self.request_exit(0)

    def step(self, view: StepView) -> Outputs:
        cmd = view.msg(CMD)
        if view.usable(CMD) and view.usable(ODOM):
            _, vel = odometry_state(view.msg(ODOM))
            v_c = np.array([cmd.twist.linear.x, cmd.twist.angular.z])
            tau, force, saturated = self.loop.command(v_c, vel, self.sc.dt)
        else:
            self.loop.reset()
            tau, force, saturated = np.zeros(2), np.zeros(2), False
        return [(self.pub, wheel_torques_msg(cmd.header.stamp, self.frame, tau, force, saturated))]


def main(argv=None) -> int:
    return run(TorqueControllerNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
