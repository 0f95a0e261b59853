"""QoS for the control loop: reliable, keep-last, small depth, volatile; deeper writer history for recorded topics.

Every message of a step is needed (lockstep), so reliable; depth 10 leaves room for
a resend burst without letting a stalled subscriber queue seconds of stale data.
Subscriptions of the graph use :data:`CONTROL_QOS`.

Publishers of recorded topics use :func:`recorded_qos` (same policies, deeper
history). A reliable keep-last writer keeps only its last ``depth`` samples: when a
reader stops acknowledging (the recorder's process stalled, or SIGSTOPped), the
writer overwrites samples that reader has not acknowledged, and they are lost to it
for good (measured: ``--compose all``, N = 3, recorder SIGSTOPped for 1 s at RTF ~4.6:
222 of ~232 steps lost on every per-step topic at depth 10, 827 on ``/tf`` at depth
100; 0 lost at :data:`RECORD_DEPTH_STEPS` = 1000). The writer never blocks (KEEP_ALL
would: a stalled or SIGKILLed recorder would stall the plant until its lease expires),
memory is bounded (about 1000 steps of each topic, ~6 MB for N = 3), and the
subscribers' own depth 10 still bounds what a slow node queues. Figures in
bench/README.md ("Writer history and a stalled recorder").
"""
import math
import os

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

CONTROL_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10,
                         durability=DurabilityPolicy.VOLATILE)
# Steps of history a writer of a recorded topic keeps for a reader that does not acknowledge
# (the recorder stalled): 1000 steps = 20 s simulated at dt = 0.02 s, a stall of ~2 s wall at RTF 10.
# UAV_UGV_RECORD_DEPTH_STEPS overrides it for bench/bag.py's comparison (--parts stall) only.
RECORD_DEPTH_STEPS = int(os.environ.get("UAV_UGV_RECORD_DEPTH_STEPS", "1000"))


def recorded_qos(per_step: float = 1.0) -> QoSProfile:
    """:data:`CONTROL_QOS` with a writer history of :data:`RECORD_DEPTH_STEPS` steps.

    ``per_step``: messages the writer sends per step (``/tf``: one per robot and one for
    the leader; markers: 1/steps between two marker arrays); depth = ceil(1000·per_step), at least 10.
    """
    depth = max(10, int(math.ceil(RECORD_DEPTH_STEPS * per_step)))
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=depth,
                      durability=DurabilityPolicy.VOLATILE)


RECORDED_QOS = recorded_qos()
# The phase (published on change): late joiners get the current one.
PHASE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
CLOCK_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
# Emergency stop (/<robot>/estop, std_msgs/Bool): reliable and latched, so a node that starts
# (or restarts) after the stop was commanded still gets it.
ESTOP_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
