"""ugv_plant honours /<r>/estop: the robot is braked (zero velocity, pose held), latched, logged once.

The plant runs as a real process over DDS; a probe node in this process
drives every robot with wheel torques, estops ugv1 only, and reads the
odometry: ugv1 at exactly zero velocity with a constant pose from then on,
ugv2 still driven. In lockstep the plant then steps on the commands of ugv2 and
ugv3 alone (its step timeout is set far out of reach, so only the estop can
make it advance without ugv1).
"""
from __future__ import annotations

import subprocess

import pytest

from graph_util import REPO, executable, graph_env, require_graph, wait_for
from fault_util import ProbeNode

CASE2 = REPO / "config" / "sim_case2.yaml"
ROBOTS = ("ugv1", "ugv2", "ugv3")


@pytest.fixture(autouse=True)
def _graph():
    require_graph()


class Probe(ProbeNode):
    """Drives every robot with wheel torques (lockstep: answers each step), estops ugv1 on request."""

    def __init__(self, env: dict, lockstep: bool) -> None:
        self.lockstep = lockstep
        super().__init__(env, "estop_plant_probe")

    def setup(self) -> None:
        from nav_msgs.msg import Odometry
        from std_msgs.msg import Bool
        from uav_ugv_formation.ros.qos import CONTROL_QOS, ESTOP_QOS
        from uav_ugv_msgs.msg import WheelTorques

        self.odom: dict[str, list[tuple[int, tuple]]] = {r: [] for r in ROBOTS}
        self.WheelTorques, self.Bool = WheelTorques, Bool
        self.torque_pubs = {r: self.node.create_publisher(WheelTorques, f"/{r}/wheel_torques", CONTROL_QOS) for r in ROBOTS}
        self.estop_pub = self.node.create_publisher(Bool, "/ugv1/estop", ESTOP_QOS)
        self.estopped = False
        for r in ROBOTS:
            self.node.create_subscription(Odometry, f"/{r}/odom", lambda m, r=r: self.on_odom(r, m), CONTROL_QOS)

    def on_odom(self, robot: str, m) -> None:
        k = round((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) / 20_000_000)
        p, t = m.pose.pose, m.twist.twist
        self.odom[robot].append((k, (p.position.x, p.position.y, p.orientation.z, p.orientation.w,
                                     t.linear.x, t.angular.z)))
        if self.lockstep and self.estopped and robot == "ugv1":
            return                                   # ugv1 no longer answers
        msg = self.WheelTorques()
        msg.header.stamp = m.header.stamp
        msg.tau_right, msg.tau_left = 0.4, 0.3      # drive forward and turn
        self.torque_pubs[robot].publish(msg)

    def estop(self) -> None:
        self.estopped = True
        self.estop_pub.publish(self.Bool(data=True))


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_estop_brakes_one_robot_and_the_others_go_on(tmp_path, mode):
    env = graph_env()
    log = tmp_path / "plant.log"
    probe = Probe(env, lockstep=mode == "lockstep")
    with open(log, "w") as f:
        plant = subprocess.Popen([str(executable("ugv_plant")), "--ros-args", "-p", f"scenario:={CASE2}",
                                  "-p", f"mode:={mode}", "-p", "wait_for_graph_s:=1.0", "-p", "step_timeout_s:=1000.0"],
                                 stdout=f, stderr=subprocess.STDOUT, env=env)
    try:
        assert wait_for(lambda: len(probe.odom["ugv1"]) > 60, 120), log.read_text()
        assert abs(probe.odom["ugv1"][-1][1][4]) > 1e-3            # driven: it moves
        probe.estop()
        assert wait_for(lambda: "estop: ugv1 braked" in log.read_text(), 60), log.read_text()
        n1 = len(probe.odom["ugv1"])
        n2 = len(probe.odom["ugv2"])
        assert wait_for(lambda: len(probe.odom["ugv2"]) > n2 + 60, 120), log.read_text()   # the others go on
        assert wait_for(lambda: len(probe.odom["ugv1"]) > n1 + 1, 60)
    finally:
        plant.terminate()
        plant.wait(30)
        probe.close()
    text = log.read_text()
    assert text.count("estop: ugv1 braked") == 1 and "ugv2 braked" not in text        # latched, logged once
    ugv1 = probe.odom["ugv1"]
    braked = [i for i, (_, o) in enumerate(ugv1) if o[4] == 0.0 and o[5] == 0.0 and i > 10]
    assert braked, ugv1[-5:]
    after = [o for _, o in ugv1[braked[0]:]]
    assert all(o[4] == 0.0 and o[5] == 0.0 for o in after)                    # zero velocity from then on
    assert all(o[:4] == after[0][:4] for o in after)                          # pose held
    k_brake = ugv1[braked[0]][0]
    ugv2_after = [o for k, o in probe.odom["ugv2"] if k > k_brake + 5]
    assert ugv2_after and all(abs(o[4]) > 1e-3 for o in ugv2_after)           # ugv2 still driven
    assert len({k for k, _ in probe.odom["ugv2"] if k > k_brake}) > 50       # steps advanced without ugv1
