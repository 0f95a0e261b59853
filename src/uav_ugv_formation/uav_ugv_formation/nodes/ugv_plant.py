"""Node ``ugv_plant``: simulates the UGVs (11)-(13) (all N, or the ``robots`` listed) and owns simulated time.

Publishes ``/clock`` and each ``/<robot>/odom``; applies each robot's
``/<robot>/wheel_torques`` (Case 2) or its ``/<robot>/cmd_vel`` through the
Case 1 velocity servo (:mod:`core.torque`), with the friction and disturbance
of Sec. 7.1 (δ_j from the scenario seed, as in the batch simulator).

Modes (parameter ``mode``):

* ``lockstep`` (simulation default): step k is published; the plant advances
  to k+1 only when the command of step k of every robot has arrived. While it
  waits it re-publishes step k every ``resend_s`` (so nodes that start late
  catch up; they answer duplicates from cache), and after ``step_timeout_s``
  it logs which robots are late and steps with their last command.
* ``realtime``: steps on a wall-clock timer at dt with the latest commands.

Commands (:class:`core.command_gate.CommandGate`): a command moves a robot
only if it is finite and of the right time: in lockstep of the current step
(one of the previous step is a late duplicate, dropped quietly); in realtime
at most ``command_max_age_s`` (0.5 s) older and ``command_max_future_s``
(0.1 s) newer than the plant's clock, and not older than the one in use; a
different command with the stamp of the one in use (a second publisher) is
refused. Every refusal is counted (``rejected_commands`` in the stats file,
and a summary line at the end) and logged at most once per second per robot
and reason. A robot whose last accepted command is older than
``command_max_age_s`` gets zero: zero wheel torques (Case 2), a zero
velocity set-point for the servo (Case 1). Torques are saturated to
``robots.limits.tau_max`` (the motors' limit; Case 1: the servo's torques
too, and its set-points to v_max, w_max).

Latency (realtime): at every tick the plant counts how many steps old each
applied command is (its stamp is that of the odometry it was computed from: the
steps are the odometries published since that one, on the stamps' own clock, k·dt
or the wall clock of a robot host), publishes it on ``/<robot>/actuation_latency`` (std_msgs/Float64, s) before the
next odometry (the controllers predict the pose forward by it), and writes
p50/p95/max per robot as ``actuation_latency_s`` to its stats file;
``run_scenario`` prints them. Without that prediction the Case-2 loop of
Sec. 7.1 diverges beyond about 0.1 s of it (``bench/latency.py``).

Divergence: if a robot's state becomes non-finite or leaves the range any
odometry is accepted in (|x|, |y| < 1e6 m, |v|, |w| < 100), the plant logs
one line per robot naming it, publishes nothing more and exits 6
(``ExitStatus.DIVERGED``).

The run ends when ``/formation/phase`` reports PHASE_DONE; the node then
logs its step count and wall time and exits 0. Parameters: ``scenario``,
``case``, ``mode``, ``step_timeout_s`` (5.0), ``resend_s`` (0.5),
``progress_every_s`` (2.0 simulated seconds between progress lines),
``wait_for_graph_s`` (30.0): before the first step, wait (at most this long)
until every topic of the graph has its publisher (``viz`` (true): the graph
includes the 3-D view's topics, ``ros.topics.VIZ_TOPICS``; false when no
``formation_visualizer`` runs, ``run_scenario.sh --viz none``), and, with
``wait_for_recorder`` (false), until the recorder reports on
``/recorder/matched`` that its subscription of every topic is matched, so a
recording starts with the very first message; then ``match_settle_s`` (0.5)
more: DDS matching is two-sided, each side learns of it on its own, and the
recorder can only report its readers' side; a writer that has not matched the
recorder's reader yet would publish its first message past the bag (seen once:
the leader's state of step 0).

Emergency stop: ``/<robot>/estop`` (std_msgs/Bool, reliable, transient local,
``ros.qos.ESTOP_QOS``) true brakes that robot, latched to the end of the run
and logged once: its commands are ignored, its velocities (v, w) are set to 0
at once and after every step and its pose is held, as a real robot's drive
stops on a zero command (the dynamics (11)-(13) with zero torque would coast
for minutes under the small friction of Sec. 7.1); its odometry then shows
zero velocity (in lockstep the current step is re-published at once). In
lockstep the plant no longer waits for an estopped robot's command; when
every robot is estopped it holds the current step. ``false`` does not release
a simulated robot (restart the run).

Across hosts (``scripts/run_host.sh``, docs/multihost.md): ``robots`` (string
list, default all of the scenario) names the robots this plant simulates, each
with its own friction and disturbance δ_j (rows of (11)-(13) are independent, so
a plant of one robot computes exactly that robot's row of the full plant);
``publish_clock`` (true) off leaves ``/clock`` to nobody (the hosts run on the
wall clock); ``stamps: wall`` (realtime only) stamps each step with the wall
(ROS) clock at the tick instead of k·dt, the time base every host shares
(chrony/PTP). ``state_file`` (path, default none): the simulated robots' state
(plant time t, (x, y, θ, v, w) per robot) is written there (atomically) every
``state_every_s`` (0.1 s, wall) and at exit; ``resume: true`` starts from that
file instead of ``robots.initial_poses``, at zero velocity: a robot computer
whose processes died leaves its robot standing where it was (its drive stops on
its motor timeout), and the restarted plant rejoins the run there.
With ``stamps: wall`` the command gate's clock is the wall (ROS) clock too: a
command's age is its age on this host's clock (hosts in sync to well under
``command_max_age_s``; docs/multihost.md).
"""
from __future__ import annotations

import json
import os
import time
from collections import Counter
from pathlib import Path

import numpy as np
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool, Float64, String, UInt8
from rosgraph_msgs.msg import Clock as ClockMsg
from uav_ugv_msgs.msg import WheelTorques

from ..core.enums import Mode
from ..core.command_gate import LATE_DUPLICATE, CommandGate, latency_summary
from ..core.errors import ScenarioError
from ..core.formation import PHASE_DONE
from ..core.limits import MAX_SPEED, saturate_command, saturate_torques
from ..core.sim import make_plant, velocity_loops
from ..core.ugv import friction_models
from ..core.status import ExitStatus
from ..ros import topics
from ..ros.checks import MAX_ABS_POSITION
from ..ros.convert import StepClock, odometry, stamp_ns
from ..ros.node_base import GraphNode, run
from ..ros.qos import CONTROL_QOS, ESTOP_QOS, PHASE_QOS, RECORDED_QOS


class UgvPlant(GraphNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("ugv_plant", **kwargs)
        self.declare_parameter("step_timeout_s", 5.0)
        self.declare_parameter("resend_s", 0.5)
        self.declare_parameter("progress_every_s", 2.0)
        self.declare_parameter("wait_for_graph_s", 30.0)
        self.declare_parameter("wait_for_recorder", False)
        self.declare_parameter("match_settle_s", 0.5)
        self.declare_parameter("command_max_age_s", 0.5)
        self.declare_parameter("command_max_future_s", 0.1)
        self.declare_parameter("viz", True)
        self.declare_parameter("robots", [""])
        self.declare_parameter("publish_clock", True)
        self.declare_parameter("stamps", "sim")
        self.declare_parameter("state_file", "")
        self.declare_parameter("state_every_s", 0.1)
        self.declare_parameter("resume", False)
        self.step_timeout = float(self.get_parameter("step_timeout_s").value)
        self.resend = float(self.get_parameter("resend_s").value)
        self.progress_every = float(self.get_parameter("progress_every_s").value)
        sc = self.sc
        self.clock = StepClock(sc.dt)
        self.names = self._own_robots()
        rows = [sc.robot_names.index(n) for n in self.names]
        models = [friction_models(sc)[j] for j in rows]
        self.plant = make_plant(sc, models, rows)
        self.case1_servo = velocity_loops(sc, models) if sc.case == 1 else None
        self.wall_stamps = self._stamps()
        self.state_file = str(self.get_parameter("state_file").value)
        self.state_every = float(self.get_parameter("state_every_s").value)
        self.state_saved = 0.0
        if bool(self.get_parameter("resume").value):
            self._resume()
        self.clock_pub = (self.create_publisher(ClockMsg, topics.CLOCK, RECORDED_QOS)   # recorded: ros/qos.py
                          if bool(self.get_parameter("publish_clock").value) else None)
        self.odom_pubs = [self.create_publisher(Odometry, topics.robot_topic(n, topics.ODOM), RECORDED_QOS)
                          for n in self.names]
        ages = {}
        for p in ("command_max_age_s", "command_max_future_s"):
            v = self.get_parameter(p).value
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= float(v) < 3600.0:
                raise ScenarioError(p, f"parameter '{p}' must be a number of seconds in [0, 3600), got {v!r}")
            ages[p] = int(float(v) * 1e9)
        self.gate = CommandGate(len(self.names), self.clock.dt_ns, self.mode == Mode.LOCKSTEP,
                                ages["command_max_age_s"], ages["command_max_future_s"])
        self.stale_robots: set[int] = set()                  # robots currently held at zero (no fresh command)
        self.diverged: list[str] = []
        self.latency_steps: list[Counter] = [Counter() for _ in self.names]   # realtime: command age in steps
        self.latency_pubs = ([self.create_publisher(Float64, topics.robot_topic(n, topics.ACTUATION_LATENCY),
                                                    CONTROL_QOS, recorded=False) for n in self.names]
                             if self.mode == Mode.REALTIME else [])
        self.received: dict[int, set[int]] = {}             # step -> robots whose command arrived
        for j, n in enumerate(self.names):
            if sc.case == 2:
                self.create_subscription(WheelTorques, topics.robot_topic(n, topics.WHEEL_TORQUES),
                                         lambda m, j=j: self.on_torques(j, m), CONTROL_QOS)
            else:
                self.create_subscription(TwistStamped, topics.robot_topic(n, topics.CMD_VEL),
                                         lambda m, j=j: self.on_cmd_vel(j, m), CONTROL_QOS)
        self.create_subscription(UInt8, topics.FORMATION_PHASE, self.on_phase, PHASE_QOS)
        self.estopped: set[int] = set()
        for j, n in enumerate(self.names):
            self.create_subscription(Bool, topics.robot_topic(n, topics.ESTOP), lambda m, j=j: self.on_estop(j, m),
                                     ESTOP_QOS)
        self.k = 0
        self.done = False
        self.wall0 = time.monotonic()
        self.step_started = time.monotonic()
        self.last_sent = 0.0
        self.odom_stamp_ns = 0               # the stamp of the odometry last published (the state being stepped)
        self.late_logged = False
        self.next_progress = 0.0
        self.phase = 1
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.graph_deadline = time.monotonic() + float(self.get_parameter("wait_for_graph_s").value)
        self.settle = float(self.get_parameter("match_settle_s").value)
        self.complete_since: float | None = None     # when the graph was first seen complete
        self.wait_recorder = bool(self.get_parameter("wait_for_recorder").value)
        expected = topics.graph_topics(self.names, viz=bool(self.get_parameter("viz").value))
        if sc.case == 1:
            expected = {t: v for t, v in expected.items() if not t.endswith("/" + topics.WHEEL_TORQUES)}
        if sc.network is not None and sc.network.partial:     # every controller relays the leader's state
            expected.update({topics.robot_topic(n, "leader_relay"): topics.TYPES[topics.LEADER_STATE]
                             for n in self.names})
        self.expected_topics = sorted(expected)
        # the recorder must hold every topic of the graph from the first step; a plant of some robots
        # (across hosts) answers for its own robots' topics only (the ground station gates the rest)
        own = [n for n in self.get_parameter("robots").value if n]
        self.recorded_topics = set(expected) if not own else {
            t for t in expected if any(t.startswith(f"/{n}/") for n in self.names)}
        self.recorder_matched: set[str] = set()
        if self.wait_recorder:
            latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.create_subscription(String, "/recorder/matched",
                                     lambda m: setattr(self, "recorder_matched", set(json.loads(m.data))), latched)
        self.started = False
        self.start_timer = self.create_timer(0.1, self.on_start_check, clock=self.wall)
        self.get_logger().info(f"{len(self.names)} robots ({', '.join(self.names)}), case {sc.case}, dt {sc.dt} s, "
                               f"{self.mode}" + (", wall-clock stamps" if self.wall_stamps else ""))

    # ------------------------------------------------------------------ hosts (docstring: across hosts)
    def _own_robots(self) -> list[str]:
        own = [n for n in self.get_parameter("robots").value if n]
        unknown = [n for n in own if n not in self.sc.robot_names]
        if unknown or len(set(own)) != len(own):
            raise ScenarioError("robots", f"parameter 'robots' must list distinct robots of {list(self.sc.robot_names)}"
                                          f", got {own}")
        return [n for n in self.sc.robot_names if n in own] if own else list(self.sc.robot_names)

    def _stamps(self) -> bool:
        kind = str(self.get_parameter("stamps").value)
        if kind not in ("sim", "wall"):
            raise ScenarioError("stamps", f"parameter 'stamps' must be 'sim' or 'wall', got {kind!r}")
        if kind == "wall" and self.mode != Mode.REALTIME:
            raise ScenarioError("stamps", "parameter 'stamps' = 'wall' needs mode 'realtime' (lockstep steps are k*dt)")
        return kind == "wall"

    def _resume(self) -> None:
        """Start from ``state_file``: the plant time and each robot's pose, at zero velocity."""
        try:
            saved = json.loads(Path(self.state_file).read_text())
            t, robots = float(saved["t"]), saved["robots"]
            state = np.array([[float(v) for v in robots[n][:3]] + [0.0, 0.0] for n in self.names])
        except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
            raise ScenarioError("resume", f"cannot resume from state_file {self.state_file!r}: {exc}") from None
        if not np.isfinite(state).all() or not np.isfinite(t):
            raise ScenarioError("resume", f"state_file {self.state_file!r} holds a non-finite state")
        self.plant.state[:] = state
        self.plant.t = t
        self.get_logger().warning(f"resumed from {self.state_file} at plant time {t:.2f} s: "
                                  + ", ".join(f"{n} at ({s[0]:.3f}, {s[1]:.3f}, {s[2]:.3f})"
                                              for n, s in zip(self.names, state)) + ", standing")

    def save_state(self, force: bool = False) -> None:
        now = time.monotonic()
        if not self.state_file or (not force and now - self.state_saved < self.state_every):
            return
        self.state_saved = now
        data = {"t": self.plant.t, "k": self.k,
                "robots": {n: [float(v) for v in row] for n, row in zip(self.names, self.plant.state)}}
        tmp = f"{self.state_file}.tmp"
        Path(tmp).parent.mkdir(parents=True, exist_ok=True)
        Path(tmp).write_text(json.dumps(data))
        os.replace(tmp, self.state_file)

    def step_stamp(self):
        """The stamp of the current step: k·dt, or the wall (ROS) clock now (``stamps: wall``)."""
        return self.get_clock().now().to_msg() if self.wall_stamps else self.clock.stamp(self.k)

    def now_ns(self) -> int:
        """The command gate's clock [ns]: k·dt of the current step, or the wall (ROS) clock now (``stamps: wall``)."""
        return self.get_clock().now().nanoseconds if self.wall_stamps else self.clock.ns(self.k)

    def on_shutdown(self) -> None:
        self.save_state(force=True)
        super().on_shutdown()

    def missing_from_graph(self) -> list[str]:
        """Topics still without a publisher (or without the recorder's subscription)."""
        missing = []
        for t in self.expected_topics:
            if t != topics.CLOCK and t not in (topics.robot_topic(n, topics.ODOM) for n in self.names) \
                    and self.count_publishers(t) == 0:
                missing.append(f"{t} (publisher)")
            elif self.wait_recorder and t in self.recorded_topics and t not in self.recorder_matched:
                missing.append(f"{t} (recorder)")
        return missing

    def on_start_check(self) -> None:
        missing = self.missing_from_graph()
        now = time.monotonic()
        if missing and now < self.graph_deadline:
            self.complete_since = None
            return
        if not missing and self.wait_recorder:      # let the writers' side of the matches catch up
            self.complete_since = now if self.complete_since is None else self.complete_since
            if now - self.complete_since < self.settle and now < self.graph_deadline:
                return
        if missing:
            self.get_logger().warning(f"starting without: {', '.join(missing)}")
        self.start_timer.cancel()
        self.started = True
        self.wall0 = time.monotonic()
        self.step_started = time.monotonic()
        if self.mode == Mode.LOCKSTEP:
            self.create_timer(0.05, self.on_watchdog, clock=self.wall)
        else:
            self.create_timer(self.sc.dt, self.on_realtime_tick, clock=self.wall)
        self.publish_step()

    # ------------------------------------------------------------------ I/O
    def publish_step(self) -> None:
        stamp = self.step_stamp()
        self.odom_stamp_ns = stamp_ns(stamp)
        for j, (n, pub) in enumerate(zip(self.names, self.odom_pubs)):   # odometry first: it starts the loop
            pub.publish(odometry(stamp, n, self.plant.state[j], self.sc.ugv.d))
        if self.clock_pub is not None:
            self.clock_pub.publish(ClockMsg(clock=stamp))
        self.last_sent = time.monotonic()
        self.save_state()
        t = self.clock.t(self.k)
        if t >= self.next_progress:
            self.get_logger().info(f"t = {t:7.2f} s  phase {self.phase}")
            self.next_progress = t + self.progress_every

    def _command(self, j: int, stamp: int, value: np.ndarray, topic: str) -> None:
        if not self.started or self.done:
            return
        now = self.now_ns()
        reason = self.gate.offer(j, stamp, value, now)
        if reason is not None:
            if reason != LATE_DUPLICATE:
                self.throttled(f"{j}:{reason}", f"{topic}: {reason} command refused (stamp {stamp * 1e-9:.3f} s, "
                                                f"plant at {now * 1e-9:.3f} s, value {value.tolist()})")
            return
        if self.mode == Mode.REALTIME:
            return
        self.received.setdefault(self.k, set()).add(j)
        if self.step_complete(self.k):
            self.advance()

    def step_complete(self, k: int) -> bool:
        """Every robot's command of step k is in (an estopped robot's is not awaited; all estopped: hold)."""
        return len(self.estopped) < len(self.names) and \
            len(self.received.get(k, set()) | self.estopped) == len(self.names)

    def on_estop(self, j: int, msg: Bool) -> None:
        if not msg.data or j in self.estopped:
            return
        self.estopped.add(j)
        self.plant.state[j, 3:5] = 0.0
        self.get_logger().warning(f"estop: {self.names[j]} braked to zero velocity at step {self.k} (latched)")
        if self.started and not self.done and self.mode == Mode.LOCKSTEP:
            if self.step_complete(self.k):
                self.advance()
            else:
                self.publish_step()        # its zero velocity, now

    def step_plant(self) -> None:
        """One dt of (11)-(13) with the current commands; estopped robots held still."""
        if not self.estopped:
            self.plant.step(self.torques(), self.sc.dt)
            return
        held = sorted(self.estopped)
        pose = self.plant.state[held, :3].copy()
        torques = self.torques()
        torques[held] = 0.0
        self.plant.step(torques, self.sc.dt)
        self.plant.state[held, :3] = pose
        self.plant.state[held, 3:5] = 0.0

    def on_torques(self, j: int, msg: WheelTorques) -> None:
        self._command(j, stamp_ns(msg.header.stamp), np.array([msg.tau_right, msg.tau_left]), self._topic(j))

    def on_cmd_vel(self, j: int, msg: TwistStamped) -> None:
        self._command(j, stamp_ns(msg.header.stamp), np.array([msg.twist.linear.x, msg.twist.angular.z]),
                      self._topic(j))

    def _topic(self, j: int) -> str:
        return topics.robot_topic(self.names[j], topics.WHEEL_TORQUES if self.sc.case == 2 else topics.CMD_VEL)

    def extra_stats(self) -> dict:
        refused = {f"{self.names[j]}: {r}": n for (j, r), n in sorted(self.gate.refused.items())}
        latency = ({"actuation_latency_s": {n: latency_summary(c, self.sc.dt) for n, c in zip(self.names,
                                                                                        self.latency_steps)}}
                   if self.mode == Mode.REALTIME else {})
        return {"rejected_commands": refused, **latency, **({"diverged": self.diverged} if self.diverged else {})}

    def on_phase(self, msg: UInt8) -> None:
        self.phase = int(msg.data)
        if msg.data == PHASE_DONE and not self.done:
            self.done = True
            wall = time.monotonic() - self.wall0
            t = self.clock.t(self.k)
            self.get_logger().info(f"done: {self.k} steps, {t:.2f} s simulated in {wall:.2f} s wall "
                                   f"(real-time factor {t / max(wall, 1e-9):.1f})")
            refused = {k: v for k, v in self.extra_stats()["rejected_commands"].items()
                       if not k.endswith(LATE_DUPLICATE)}
            if refused:
                self.get_logger().warning("refused commands: " + ", ".join(f"{k} {v}" for k, v in refused.items()))
            self.request_exit(0)

    # ------------------------------------------------------------------ stepping
    def torques(self) -> np.ndarray:
        """Wheel torques to apply now: the gate's commands (zero where stale), within the limits."""
        now = self.now_ns()
        commands = self.gate.applied(now)
        stale = set(np.flatnonzero(~self.gate.fresh(now)).tolist()) - self.estopped   # estopped: braked anyway
        for j in stale - self.stale_robots:
            self.get_logger().warning(f"{self.names[j]}: no command within command_max_age_s "
                                      f"({self.gate.max_age_ns * 1e-9:g} s): zero "
                                      + ("torques" if self.case1_servo is None else "velocity set-point"))
        for j in self.stale_robots - stale:
            self.get_logger().info(f"{self.names[j]}: commanded again")
        self.stale_robots = stale
        lim = self.sc.limits
        if self.case1_servo is None:
            return np.array([saturate_torques(c, lim)[0] for c in commands])
        return np.array([loop.torques(np.array(saturate_command(c[0], c[1], lim)[:2]), self.plant.state[j, 3:5],
                                      self.sc.dt) for j, (c, loop) in enumerate(zip(commands, self.case1_servo))])

    def check_state(self) -> bool:
        """False (and exit DIVERGED, naming each robot) once any robot's state is non-finite or out of range."""
        s = self.plant.state
        ok = np.isfinite(s).all(axis=1) & (np.abs(s[:, :2]) < MAX_ABS_POSITION).all(axis=1) & \
            (np.abs(s[:, 3:5]) < MAX_SPEED).all(axis=1)
        if ok.all():
            return True
        t = self.clock.t(self.k)
        for j in np.flatnonzero(~ok):
            line = (f"{self.names[j]}: the simulation diverged at t = {t:.2f} s: state (x, y, theta, v, w) = "
                    f"({', '.join(f'{v:.4g}' for v in s[j])})")
            self.diverged.append(line)
            self.get_logger().error(line)
        self.done = True
        self.request_exit(int(ExitStatus.DIVERGED))
        return False

    def advance(self) -> None:
        if self.done:
            return
        self.step_plant()
        self.received.pop(self.k, None)
        self.k += 1
        self.step_started = time.monotonic()
        self.late_logged = False
        if self.check_state():
            self.publish_step()

    def on_watchdog(self) -> None:
        if self.done:
            return
        now = time.monotonic()
        waited = now - self.step_started
        if waited > self.step_timeout:
            late = [n for j, n in enumerate(self.names) if j not in self.received.get(self.k, set()) | self.estopped]
            self.get_logger().warning(f"step {self.k}: no command from {', '.join(late)} after "
                                      f"{self.step_timeout:.1f} s; stepping with their last command "
                                      f"(zero once older than command_max_age_s)")
            self.advance()
        elif now - self.last_sent > self.resend:
            self.publish_step()

    def on_realtime_tick(self) -> None:
        if not self.done:
            # how old each applied command is: odometries published since the one it was computed from (the
            # state about to be stepped is the last one published). Stamps: k*dt or the wall clock (robot hosts),
            # the gate judges freshness on the same clock (now_ns); wall stamps against k*dt gave -1.8e9 s here
            for j in np.flatnonzero(self.gate.fresh(self.now_ns())):
                steps = max(0, int(round((self.odom_stamp_ns - int(self.gate.stamp[j])) / self.clock.dt_ns)))
                self.latency_steps[j][steps] += 1
                self.latency_pubs[j].publish(Float64(data=steps * self.sc.dt))   # before the next odometry
            self.step_plant()
            self.k += 1
            if self.check_state():
                self.publish_step()


def main(argv=None) -> int:
    return run(UgvPlant, argv)


if __name__ == "__main__":
    raise SystemExit(main())
