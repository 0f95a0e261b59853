"""Start-up and shutdown shared by every node.

``run(NodeClass)``: rclpy.init, build the node (a bad scenario or parameter prints
one line naming the key and exits 2: ``mode`` and ``case`` are checked before
the scenario is loaded, the robot names with rclpy's own validators after),
spin a :class:`ros.executor.LeanExecutor` (after ``gc.freeze()`` of everything
built at start-up) until the node asks to stop or SIGINT/SIGTERM arrives, then
destroy cleanly and return the node's exit code (``core.status.ExitStatus``). The DDS teardown after
the nodes' ``on_shutdown`` is bounded (:mod:`ros.teardown`: Fast DDS's participant deletion can spin
for tens of seconds): past 2 s the process prints one line and exits with that same code.

Numeric safety: every publisher of a :class:`GraphNode` refuses a message with a
non-finite field (``ros.checks.nonfinite_field``): it is not published, the
refusal is logged (throttled, naming the topic and the field) and counted in
``refused``. The nodes build finite fallbacks (zero commands) themselves; this
is the guarantee that none slips through.

Parameters every node has: ``scenario``, ``case`` (0: the scenario's), ``mode``
(lockstep | realtime), ``stats_dir``, and the input policy's (``ros.inputs``)
``input_poll_s`` (0.02 s), ``invalid_wait_s`` (0.5 s) and ``invalid_hold_s`` (0.5 s),
and ``recorder_node``, ``recorder_match_s`` (below).
``run_many``: the same for several nodes in one process (composition), with
:mod:`ros.intra` between them.

Published counts (what the supervisor compares with the bag): every message a
:class:`GraphNode`'s publisher sends (not one refused as non-finite) is counted per topic. With parameter ``recorder_node``
(e.g. ``/recorder``; default ``''``: no wait), the first message of each publisher
waits (at most ``recorder_match_s``, 3 s, for all of the node's topics together, then one warning per topic) until this writer has
matched that node's subscription of the topic: DDS matching is two-sided and the
recorder can only report its readers' side (``/recorder/matched``); a writer that
learns of the recorder's reader later than the plant's 0.5 s settle time sent its
first messages past the bag (seen: steps 0-4 of the shape and three robots' commands
lost, a run whose live-view process started at the same time). The wait reads the
graph (the reader is known to this participant, which pairs it with the writer in the
same discovery step) and then the writer's matched count; it needs no spinning.
"""
from __future__ import annotations

import gc
import math
import signal
import sys
import time
from collections import Counter
from typing import Any, Callable, Optional, Protocol

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.publisher import Publisher

from ..core.errors import ScenarioError
from ..core.scenario import Scenario, load_scenario
from ..core.status import ExitStatus, most_severe
from . import intra
from .checks import nonfinite_field
from .executor import LeanExecutor
from .inputs import ThrottledLog
from .recorder_gate import write_published
from .teardown import bounded_teardown


class CountingPublisher(Publisher):
    """An rclpy Publisher whose ``publish`` passes through ``gate`` once it is set (:meth:`GraphNode.create_publisher`:
    non-finite refusal, the recorder wait, the intra-process bus, the count). Made through ``create_publisher``'s
    public ``publisher_class`` argument; :meth:`send` is rclpy's own publish, past the gate."""

    gate: Optional[Callable[[Any], None]] = None

    def publish(self, msg) -> None:
        gate = self.gate
        if gate is None:
            super().publish(msg)
        else:
            gate(msg)

    def send(self, msg) -> None:
        super().publish(msg)


class GraphNode(Node):
    """A node of the graph: loads the scenario, knows its mode, can request exit."""

    def __init__(self, name: str, **kwargs) -> None:
        self.published: Counter[str] = Counter()     # per topic, our own publishers only
        self._counting = False
        super().__init__(name, **kwargs)
        self._counting = True
        self.refused: Counter[str] = Counter()      # per topic: non-finite messages not published
        self.declare_parameter("scenario", "")
        self.declare_parameter("case", 0)           # 0: the scenario's own case
        self.declare_parameter("mode", "lockstep")  # lockstep | realtime
        self.declare_parameter("stats_dir", "")     # where to write published-message counts on exit
        self.declare_parameter("input_poll_s", 0.02)    # ros.inputs: period of the lockstep wait checks
        self.declare_parameter("invalid_wait_s", 0.5)   # ros.inputs: wait for a usable message after an unusable one
        self.declare_parameter("invalid_hold_s", 0.5)   # ros.inputs, realtime: distrust a sensor this long after garbage
        self.declare_parameter("recorder_node", "")   # first message of each topic: wait for its writer-side match
        self.declare_parameter("recorder_match_s", 3.0)
        self._recorder = str(self.get_parameter("recorder_node").value)
        self._recorder_match_s = float(self.get_parameter("recorder_match_s").value)
        self._recorder_ready: set[str] = set()
        self._recorder_deadline: Optional[float] = None     # the one wait for the recorder's matches (s, monotonic)
        self.exit_code: Optional[int] = None
        self.throttled = ThrottledLog(self.get_logger())
        self.mode = str(self.get_parameter("mode").value)
        if self.mode not in ("lockstep", "realtime"):
            raise ScenarioError("mode", f"parameter 'mode' must be 'lockstep' or 'realtime', got {self.mode!r}")
        case_param = self.get_parameter("case").value
        if isinstance(case_param, bool) or not isinstance(case_param, int) or case_param not in (0, 1, 2):
            raise ScenarioError("case", f"parameter 'case' must be 0 (the scenario's), 1 or 2, got {case_param!r}")
        for p in ("input_poll_s", "invalid_wait_s", "invalid_hold_s"):
            v = self.get_parameter(p).value
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 < float(v) < math.inf:
                raise ScenarioError(p, f"parameter '{p}' must be a number > 0 [s], got {v!r}")
        path = self.get_parameter("scenario").value
        if not path:
            raise ScenarioError("scenario", "parameter 'scenario' (path of a scenario YAML) is required")
        self.sc: Scenario = load_scenario(path, case=case_param or None,
                                          deployment_field=False)   # the broadcaster builds it
        check_ros_names(self.sc.robot_names)

    def request_exit(self, code: int = 0) -> None:
        self.exit_code = code

    def create_publisher(self, msg_type, topic, qos_profile, *, recorded: bool = True, **kwargs):
        """A publisher whose messages are counted per topic (for the recording check); ``recorded=False``:
        a topic the recorder does not record (not counted, no wait for the recorder's match)."""
        if not self._counting:      # rclpy's own publishers (parameter events) are not counted
            return super().create_publisher(msg_type, topic, qos_profile, **kwargs)
        pub = super().create_publisher(msg_type, topic, qos_profile, publisher_class=CountingPublisher, **kwargs)
        name = pub.topic_name
        publish = pub.send
        bus = intra.active()

        def finite(msg) -> bool:
            bad = nonfinite_field(msg)
            if bad:
                self.refused[name] += 1
                self.throttled(f"refused:{name}", f"{name}: not publishing a message whose {bad} is not finite",
                               level="error")
            return bad is None
        if not recorded:
            self._recorder_ready.add(name)
        if bus is None:
            def counted(msg):
                if finite(msg):
                    if name not in self._recorder_ready:
                        self._await_recorder(pub, name)
                    publish(msg)
                    if recorded:
                        self.published[name] += 1
        else:                       # composed process: local subscribers by the bus, DDS for the others
            bus.add_publisher(name, msg_type)
            remote = pub.get_subscription_count

            def counted(msg):
                if finite(msg):
                    if name not in self._recorder_ready:
                        self._await_recorder(pub, name)
                    bus.publish(name, msg)
                    if remote() > 0:
                        publish(msg)
                    if recorded:
                        self.published[name] += 1

        pub.gate = counted
        return pub

    def _await_recorder(self, pub, topic: str) -> None:
        """Before the first message on ``topic``: its writer matched with ``recorder_node``'s reader (module doc)."""
        self._recorder_ready.add(topic)
        if not self._recorder:
            return
        # one budget of recorder_match_s per node, not per topic: the formation_visualizer's four topics
        # waited 3 s each under load, and its /diagnostics were silent 9 s (a false node failure at 6 s)
        if self._recorder_deadline is None:
            self._recorder_deadline = time.monotonic() + self._recorder_match_s
        deadline = self._recorder_deadline
        while True:
            infos = self.get_subscriptions_info_by_topic(topic)
            if any(_fqn(i.node_name, i.node_namespace) == self._recorder for i in infos):
                break
            if time.monotonic() > deadline:
                self.get_logger().warning(f"{topic}: {self._recorder} has no matched subscription after "
                                          f"{self._recorder_match_s:g} s; publishing (these messages may not be recorded)")
                return
            time.sleep(0.002)
        settle = time.monotonic() + 0.1      # the pairing follows the discovery of the reader at once
        while pub.get_subscription_count() < len(infos) and time.monotonic() < settle:
            time.sleep(0.002)

    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        """In a composed process, deferred to ``ros.intra`` (bus or DDS, decided once all nodes exist)."""
        bus = intra.active()      # rclpy's own (the TimeSource's /clock) included
        if bus is not None and bus.defer(self, msg_type, topic, callback, qos_profile, kwargs):
            return None
        return super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)

    def on_shutdown(self) -> None:
        # Reliable delivery of the last messages (the recorder may lag): wait for every
        # subscriber's acknowledgement before the publishers are destroyed, 2 s in all (a
        # killed node's readers stay matched and never acknowledge: 2 s per publisher made
        # the plant outlive the supervisor's SIGINT-to-SIGKILL limit of 5 s).
        deadline = time.monotonic() + 2.0
        for pub in self.publishers:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            pub.wait_for_all_acked(Duration(seconds=left))
        directory = self.get_parameter("stats_dir").value
        if directory:
            write_published(directory, self.get_fully_qualified_name(), self.published,
                            {**({"refused_nonfinite": dict(self.refused)} if self.refused else {}),
                             **self.extra_stats()})

    def extra_stats(self) -> dict:
        """More counts for the stats file (a node's rejected inputs, say)."""
        return {}


def check_ros_names(robots) -> None:
    """Every robot name as a namespace and in every topic of the graph, by rclpy's own validators."""
    from rclpy.validate_full_topic_name import validate_full_topic_name
    from rclpy.validate_namespace import validate_namespace
    from . import topics
    for i, n in enumerate(robots):
        try:
            validate_namespace(f"/{n}")
            for rel in (topics.ODOM, topics.CMD_VEL, topics.TRACKING, topics.WHEEL_TORQUES):
                validate_full_topic_name(topics.robot_topic(n, rel))
        except Exception as exc:         # rclpy's InvalidNamespaceException / InvalidTopicNameException
            raise ScenarioError(f"robots.names[{i}]", f"{n!r}: {str(exc).splitlines()[0]}") from None


_PARAMETERS = {"mode", "case", "input_poll_s", "invalid_wait_s", "invalid_hold_s", "leader_hold_s", "leader_wait_s", "robot",
               "command_max_age_s", "command_max_future_s"}


def _fqn(name: str, namespace: str) -> str:
    return namespace.rstrip("/") + "/" + name


def run(factory: Callable[[], GraphNode], argv: Optional[list[str]] = None) -> int:
    """One node in this process (the usual ``ros2 run`` case)."""
    return run_many([factory], argv)


class SpunNode(Protocol):
    """What :func:`run_many` spins: an rclpy Node with an exit code it sets when done (None: running) and
    ``on_shutdown()``, called once when it leaves the executor (it may set its final exit code there)."""

    exit_code: Optional[int]

    def on_shutdown(self) -> None: ...

    def destroy_node(self) -> None: ...


def _prog() -> str:
    return sys.argv[0].rsplit('/', 1)[-1]


def run_many(factories: list[Callable[[], SpunNode]], argv: Optional[list[str]] = None,
             bad_parameter: tuple[type[BaseException], ...] = (), end_together: bool = False) -> int:
    """Several nodes in one process with one executor (composition), messages between
    them intra-process (:mod:`ros.intra`); one node is ``run``, the Robotino bridge the same.

    Spins until every node has asked to exit, or SIGINT/SIGTERM; then every node still in the executor
    gets ``on_shutdown()`` (also when spinning failed: the bridge sends zero to its robot there). The exit
    code is the most severe of the nodes' codes (:func:`core.status.most_severe`: a composed process whose
    plant diverged (6) and whose other node failed (4) exits 4). A bad scenario or parameter in any node
    (``ScenarioError``, ``ValueError``, or one of ``bad_parameter`` raised while building it): one line,
    exit 2. ``end_together`` (a robot computer across hosts, ``composed host@R``; its nodes are
    :class:`GraphNode`): the first node to exit 0 (it saw the end of the run) ends the others with 0 too:
    over a starved link the latched phase DONE reached the torque loop's reader and not the plant's for
    over 6 s.
    """
    rclpy.init(args=argv if argv is not None else sys.argv, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {"sig": None}

    def on_signal(signum, _frame):
        stop["sig"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    nodes: list[SpunNode] = []
    executor: Optional[LeanExecutor] = None
    bus = intra.activate() if len(factories) > 1 else None
    bad_input: Optional[int] = None      # 2: a node could not be built (the teardown exits with it too)

    def refuse(line: str) -> int:
        nonlocal bad_input
        print(f"{_prog()}: {line}", file=sys.stderr)
        bad_input = int(ExitStatus.BAD_INPUT)
        return bad_input

    try:
        try:
            for factory in factories:
                nodes.append(factory())
        except ScenarioError as exc:
            kind = "bad parameter" if exc.key in _PARAMETERS else "bad scenario"
            return refuse(f"{kind}: {exc}")
        except bad_parameter as exc:        # a node's own parameter errors (the Robotino bridge: any)
            return refuse(f"bad parameter: {exc}")
        except ValueError as exc:           # e.g. ros.intra: one topic published with two types
            return refuse(str(exc))
        finally:
            intra.deactivate()
        if bus is not None:
            try:
                routes = bus.resolve()
            except ValueError as exc:       # one topic, two types (a remap gone wrong): name it, exit 2
                return refuse(str(exc))
            nodes[0].get_logger().info(f"{len(nodes)} nodes in one process: {routes['intra']} subscriptions "
                                       f"intra-process, {routes['dds']} over DDS")
        executor = LeanExecutor(intra=bus)
        for node in nodes:
            executor.add_node(node)
        # Everything built so far (modules, scenario, IPF, rclpy entities) lives as long
        # as the process: keep it out of the cyclic GC, whose full collections over
        # those ~10^5 objects otherwise stall a control step by tens of ms.
        gc.collect()
        gc.freeze()
        while rclpy.ok() and stop["sig"] is None and any(n.exit_code is None for n in nodes):
            executor.spin_once(timeout_sec=0.05)
            if end_together and any(n.exit_code == 0 for n in nodes):
                for node in nodes:
                    if node.exit_code is None:
                        node.get_logger().info("the run is over for this robot computer (another node saw the end)")
                        node.request_exit(0)
            for node in nodes:     # a node that is done leaves the executor (and says goodbye) at once
                if node.exit_code is not None and node in executor.get_nodes():
                    node.on_shutdown()
                    executor.remove_node(node)
                    if bus is not None:
                        bus.remove_node(node)
    except ExternalShutdownException:
        pass
    finally:
        if executor is not None:
            for node in executor.get_nodes():
                node.on_shutdown()
                executor.remove_node(node)
        if bad_input is not None:
            status = bad_input
        elif sys.exc_info()[0] is not None:      # a crash on its way out (traceback, exit 1)
            status = int(ExitStatus.FAILURE)
        else:
            status = int(most_severe(n.exit_code or 0 for n in nodes))    # core/status.py's order, not the largest
        with bounded_teardown(status, _prog()):      # Fast DDS's participant deletion can spin (ros.teardown)
            if executor is not None:
                executor.shutdown()
            for node in nodes:
                node.destroy_node()
            rclpy.try_shutdown()
    return status
