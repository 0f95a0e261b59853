"""The formation controller's side of partial access to the leader (:mod:`core.leader_relay`).

Under a scenario whose ``network.leader_access`` leaves some robot out, every
formation controller holds a :class:`RelayInput`, which feeds the leader
input of the node's input policy (:mod:`ros.inputs`, declared with
``subscribe=False``). It subscribes to the relays of the robots its robot
listens to (``/<n>/leader_relay``, LeaderState, CONTROL_QOS) and, only if its
robot has access, to the leader's own ``/leader/state``. Every message is
judged by the leader input's own validity check first:

* unusable (non-finite fields, ...): handed to the policy, which logs, counts
  and marks the leader input unusable as for a directly heard leader (the
  robot commands zero); never relayed;
* stamped more than ``leader_hold_s`` ahead of this host's clock: refused
  (counted ``leader: future``, logged); a stamp from the future would win the
  max-consensus below for ever and freeze every relay behind it;
* not fresher (leader stamp) than the freshest already taken: ignored (an
  old sample that came the long way round);
* else it is the freshest: handed to the policy (its latest leader message)
  and re-published at once on this robot's ``leader_relay``, unchanged (the
  leader's stamp and values).

The controller's step then treats the freshest sample exactly as a directly
heard leader: fresh while its age (step stamp − the leader's stamp) is at most
``leader_hold_s``, extrapolated to the step's time at constant p̈, ψ̈
(:meth:`core.tvf.LeaderPlanar.extrapolated`, = :func:`core.leader_relay.predict`),
held at zero beyond. Realtime only (a lockstep step would wait for a message
that no robot without access gets).
"""
from __future__ import annotations

from typing import Any, Optional

from uav_ugv_msgs.msg import LeaderState as LeaderStateMsg

from ..core.enums import Mode
from ..core.errors import ScenarioError
from ..core.leader_relay import FUTURE, OLDER, UNUSABLE, judge_sample
from . import topics
from .checks import memo_check
from .convert import stamp_ns
from .qos import CONTROL_QOS, RECORDED_QOS

LEADER_RELAY = "leader_relay"     # relative: /<robot>/leader_relay, uav_ugv_msgs/msg/LeaderState


def partial_access(sc: Any) -> bool:
    """True when the scenario's ``network`` leaves some robot without the leader (the relays are on)."""
    return sc.network is not None and sc.network.partial


class RelayInput:
    """Freshest usable leader sample from the leader (with access) and the neighbours' relays; relays it on."""

    def __init__(self, node: Any, robot: str, inputs: Any, name: str) -> None:
        access = node.sc.network
        if node.mode != Mode.REALTIME:
            raise ScenarioError("network.leader_access", "partial access to the leader runs in realtime only "
                                                         "(a lockstep step would wait for /leader/state)")
        self.node, self.robot, self.inputs, self.name = node, robot, inputs, name
        self.spec = inputs.specs[name]
        self.direct = access.hears_leader(robot)
        self.hold_ns = int(float(node.get_parameter("leader_hold_s").value) * 1e9)
        self.relayed_ns = -1                      # leader stamp of the freshest sample taken [ns]
        self.sources: dict[str, int] = {}         # source -> samples taken from it (stats)
        # recorded (the robot's own recorder, the ground's): the writer history of every recorded topic (ros/qos.py);
        # a link back after a cut repairs a burst of leader samples at once, each fresher, each relayed: at depth 10
        # the robot's own recorder lost 4 of 1318 relays on the bed
        self.pub = node.create_publisher(LeaderStateMsg, LEADER_RELAY, RECORDED_QOS)
        if self.direct:
            node.create_subscription(LeaderStateMsg, topics.LEADER_STATE, lambda m: self.offer(m, "leader"),
                                     CONTROL_QOS)
        for n in access.listens_to(robot):
            node.create_subscription(LeaderStateMsg, topics.robot_topic(n, LEADER_RELAY),
                                     lambda m, n=n: self.offer(m, n), CONTROL_QOS)

    def offer(self, msg: LeaderStateMsg, source: str) -> bool:
        """A leader state from ``source`` ("leader" or a neighbour); True if it was taken (and relayed on)."""
        usable = self.spec.check is None or not memo_check(msg, self.spec.check)
        t = stamp_ns(msg.header.stamp)
        now = self.node.get_clock().now().nanoseconds
        verdict = judge_sample(t, now, self.relayed_ns, self.hold_ns, usable)
        if verdict == UNUSABLE:
            self.inputs.put(self.name, msg)        # the policy logs, counts and distrusts it; not relayed
            return False
        if verdict == FUTURE:
            self.inputs.reject(self.name, "future", f"from {source}: stamped {(t - now) * 1e-9:.3f} s ahead of "
                                                    f"this host's clock (> leader_hold_s): refused, not relayed")
            return False
        if verdict == OLDER:
            return False
        self.relayed_ns = t
        self.sources[source] = self.sources.get(source, 0) + 1
        self.inputs.put(self.name, msg)
        self.pub.publish(msg)
        return True


def relay_input(node: Any, robot: str, inputs: Any, name: str) -> Optional[RelayInput]:
    """A RelayInput feeding input ``name`` of ``inputs`` under partial access, else None (all hear the leader)."""
    return RelayInput(node, robot, inputs, name) if partial_access(node.sc) else None


__all__ = ["LEADER_RELAY", "RelayInput", "partial_access", "relay_input"]
