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

Inputs (:mod:`ros.inputs`): lockstep, the shape of step k is computed once
every robot's odometry of step k and the leader state of step k are in; the
leader is waited for ``leader_wait_s`` (wall), then the last leader state is
used until a leader message comes back. Realtime: a timer of period dt on the
node's clock (sim time under ``use_sim_time``, wall time on real robots)
publishes the shape from the latest odometry of every robot and the latest
leader state, with t counted from the first tick. An unusable odometry
(non-finite, out of range) is replaced by the robot's last usable position;
no shape is published before every robot has had one.

Leader loss: when the leader state used is older than ``leader_hold_s``
(simulated time, the controllers' rule), the mission clock holds
(:class:`core.formation.ShapeBroadcasterCore`): the formation resumes where
it stopped when the leader is back.

At start it logs the deployment field it chose (:mod:`core.field`: exact or
fitted IPF and its certificate, or the signed-distance fallback); a field that
does not certify without a fallback is a bad scenario (exit 2, one line naming
``shape.ipf``). At the task switch it logs the true distance of every robot
and one error line per robot still off the curve. At the end (PHASE_DONE) it
writes the run summary (Table 2 from the robots' tracking states over Task 2,
the deployment outcome: switch time, true and IPF distances, ``complete``,
``off_curve``; δ_j; ``diverged``) to ``summary_path`` if set, in the layout of
the batch simulator's JSON (:func:`core.status.summary_verdict` reads its exit
status from it), then exits 0 after ``linger_s``; a SIGINT/SIGTERM after
PHASE_DONE and before that still writes it (on shutdown). Table 2 (and so the
``tvf.max_error_m`` bound) leaves out the samples a robot was held at zero
(``leader_stale`` or ``odom_invalid``: no reference to be compared with) and
those of the re-entry ramp after a hold (``reentry_scale`` < 1: the robot is
coming back from where the hold left it, 4-7 m from its slot after a 3 s
leader pause at 5.7 m/s, which measures the fault, not the tracking); the
summary counts them per robot (``held_samples``, ``reentry_samples``), with
the samples where the command saturated (``saturated_samples``) and the
mission time held (``tvf.held_s``).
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
from ..core.sim import run_summary
from ..ros import topics
from ..ros.checks import odometry_problem
from ..ros.convert import StepClock, ipf_term_msgs, shape_msg, time_msg
from ..ros.inputs import Input, Outputs, StepInputs, StepView
from ..ros.node_base import GraphNode, run
from ..ros.qos import CONTROL_QOS, PHASE_QOS, RECORDED_QOS
from .formation_controller import LEADER_HOLD_S

LEADER = "leader"


class ShapeBroadcaster(GraphNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("efd_shape_broadcaster", **kwargs)
        self.declare_parameter("frame_id", "map")
        self.declare_parameter("leader_wait_s", 0.5)
        self.declare_parameter("leader_hold_s", LEADER_HOLD_S)
        self.declare_parameter("summary_path", "")
        self.declare_parameter("linger_s", 1.0)
        self.frame = str(self.get_parameter("frame_id").value)
        self.hold_s = float(self.get_parameter("leader_hold_s").value)
        self.summary_path = str(self.get_parameter("summary_path").value)
        self.linger = float(self.get_parameter("linger_s").value)
        sc = self.sc
        self.clock = StepClock(sc.dt)
        hover = sc.leader.hover_point                         # where the leader starts, as in the batch simulator
        self.core = ShapeBroadcasterCore(sc, hover[:2], float(hover[3]))
        self.ipf_terms = ipf_term_msgs(self.core.ipf.terms())     # constant: built once
        self.names = list(sc.robot_names)
        self.errors: dict[str, dict[int, tuple[float, float]]] = {n: {} for n in self.names}
        self.held: dict[str, set[int]] = {n: set() for n in self.names}
        self.reentering: dict[str, set[int]] = {n: set() for n in self.names}
        self.saturated: dict[str, set[int]] = {n: set() for n in self.names}
        self.positions: dict[str, np.ndarray] = {}             # last usable position per robot
        self.done_at: Optional[float] = None
        self.summary_written = False
        self.pub = self.create_publisher(FormationShape, topics.FORMATION_SHAPE, RECORDED_QOS)
        self.phase_pub = self.create_publisher(UInt8, topics.FORMATION_PHASE, PHASE_QOS)
        self.phase_sent: Optional[int] = None
        for n in self.names:
            self.create_subscription(TrackingState, topics.robot_topic(n, topics.TRACKING),
                                     lambda m, n=n: self.on_tracking(n, m), CONTROL_QOS)
        self.inputs = StepInputs(self, self.clock, [
            *(Input(n, Odometry, topics.robot_topic(n, topics.ODOM), CONTROL_QOS, trigger=True,
                    check=odometry_problem, reaction="using the robot's last usable position") for n in self.names),
            Input(LEADER, LeaderStateMsg, topics.LEADER_STATE, CONTROL_QOS, required=False,
                  wait_s=float(self.get_parameter("leader_wait_s").value), reaction="ignored (stale leader)"),
        ], self.step, timer=True)
        self.create_timer(0.1, self.on_linger, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.t0_ns: Optional[int] = None
        self.was_fresh = True
        for line in [*self.core.field_choice.log, self.core.field_choice.describe()]:
            self.get_logger().info(line)

    def extra_stats(self) -> dict:
        return {"rejected_inputs": dict(self.inputs.rejected)} if self.inputs.rejected else {}

    # ------------------------------------------------------------------ inputs
    def on_tracking(self, name: str, msg: TrackingState) -> None:
        if msg.phase != PHASE_TVF:
            return
        k = self.clock.step_of(msg.header.stamp)     # keyed by step: resent duplicates count once
        if msg.leader_stale or msg.odom_invalid or msg.reentry_scale < 1.0:
            (self.held if msg.reentry_scale == 0.0 or msg.leader_stale or msg.odom_invalid
             else self.reentering)[name].add(k)
            self.errors[name].pop(k, None)
        elif k not in self.held[name] and k not in self.reentering[name]:
            self.errors[name][k] = (msg.e_x, msg.e_y)
        if msg.saturated:
            self.saturated[name].add(k)

    def on_linger(self) -> None:
        if self.done_at is not None and time.monotonic() - self.done_at > self.linger:   # late tracking states in
            self.write_summary()
            self.request_exit(0)

    # ------------------------------------------------------------------ the step
    def step(self, view: StepView) -> Outputs:
        """The shape of one step: lockstep t = k·dt; realtime t from the first tick."""
        leader = view.msg(LEADER)
        if self.done_at is not None:
            return []
        if leader is None:
            return None                               # nothing known about the leader yet: not now
        for n in self.names:
            if view.usable(n):
                p = view.msg(n).pose.pose.position
                self.positions[n] = np.array([p.x, p.y])
        if len(self.positions) < len(self.names):
            return None                               # some robot has had no usable odometry yet
        if self.inputs.lockstep:
            t, stamp = self.clock.t(view.k), self.clock.ns(view.k)
        else:
            self.t0_ns = view.stamp_ns if self.t0_ns is None else self.t0_ns
            t, stamp = (view.stamp_ns - self.t0_ns) * 1e-9, view.stamp_ns
        fresh = view.usable(LEADER) and view.age_s(LEADER) <= self.hold_s
        if fresh != self.was_fresh:
            self.get_logger().warning("leader lost: holding the mission clock" if not fresh else
                                      f"leader back: mission resumes (held {self.core.held_s:.2f} s so far)")
            self.was_fresh = fresh
        sample = self.core.step(t, [self.positions[n] for n in self.names],
                                np.array([leader.pose.position.x, leader.pose.position.y]), float(leader.euler.z),
                                leader_fresh=fresh)
        msg = shape_msg(time_msg(stamp), self.frame, sample, self.ipf_terms, self.core.ipf.degree,
                        self.core.ipf.max_curve_distance, self.names)
        out: list = [(self.pub, msg)]
        if sample.phase != PHASE_DEPLOYMENT and self.phase_sent == PHASE_DEPLOYMENT:
            self.log_deployment_end()
        if sample.phase != self.phase_sent:        # latched, on change: never replayed with the step
            self.phase_sent = int(sample.phase)
            out.append((self.phase_pub, UInt8(data=self.phase_sent), False))
        if sample.phase == PHASE_DONE and self.done_at is None:
            self.done_at = time.monotonic()
        return out

    def log_deployment_end(self) -> None:
        """Say how Task 1 ended: one line, plus one line per robot off the curve (true distance)."""
        o, tol = self.core.outcome, self.sc.tolerance_m
        self.get_logger().info(f"task switch at {o.switch_time_s:.2f} s ({o.switched_by}); true distance to the curve "
                               + ", ".join(f"{n} {d:.3f} m" for n, d in o.final_distance_m.items()))
        for n, d in o.off_curve.items():
            how = "allowed by deployment.allow_partial" if o.partial_allowed else "deployment incomplete"
            self.get_logger().error(f"{n} is {d:.3f} m from the curve when Task 1 ends (tolerance {tol:g} m): {how}")

    def summary(self) -> dict:
        core = self.core
        rows = []
        for n in self.names:
            e = np.array([self.errors[n][k] for k in sorted(self.errors[n])] or [(np.nan, np.nan)])
            rows.append({**table2(e[:, 0], e[:, 1]), "samples": len(self.errors[n]),
                         "held_samples": len(self.held[n]), "reentry_samples": len(self.reentering[n]),
                         "saturated_samples": len(self.saturated[n])})
        s = run_summary(self.sc, core.field_choice, core.outcome, core.deltas, rows)
        s["tvf"]["held_s"] = core.held_s
        return {**s, "source": "ros_graph"}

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
