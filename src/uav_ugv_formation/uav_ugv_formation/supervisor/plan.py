"""What the supervisor of ``run_scenario.sh`` starts and watches: the :class:`Plan` of a run.

:func:`make_plan` has two variants. The simulated graph (``--robots sim``):
the recorder, ``ugv_plant``, ``quadrotor_leader``, ``efd_shape_broadcaster``,
``formation_visualizer`` (unless ``--viz none``; ``viz_output`` = ``--viz``),
each robot's controller (and torque loop in Case 2), one process per node, per
robot or for all (``--compose``); watched: ``/clock`` (the run's clock), the
leader's state, the shape, each ``cmd_vel`` and ``wheel_torques``, and with
``--viz all`` the visualizer's ``/diagnostics`` (not a step input: nothing
waits for it, but 6 s of silence while the steps go on is a fault). With
``--viz none`` the plant and the recorder get ``viz:=false``: their topic list
(:func:`ros.topics.graph_topics`) is the graph without the view's topics, so
the plant does not wait for publishers that never come. The graph
on Robotino bridges (``--robots rest-emulator|rest``, Sec. 7.2, Case 1,
realtime, wall clock, no plant): the recorder (:func:`ros.topics.bridge_run_topics`),
the emulated robots (``robotino_emulator``, one process, one port per robot)
for ``rest-emulator``, one ``robotino_bridge`` per robot (REST backend, its
host and port, ``initial_pose`` from the scenario, odometry at 1/dt), then the
leader, the broadcaster and the controllers (one process with ``--compose
auto``); the leader and the bridges publish nothing before the recorder records
every topic (:mod:`ros.recorder_gate`); watched: ``/leader/state`` (the run's
clock: wall-clock stamps, its first message is t = 0), each robot's ``odom``
(from its bridge), the shape, each ``cmd_vel``. ``writers`` names the one node
that may publish each topic of the run (the duplicate check), e.g. the bridge
for ``/<r>/odom``; ``/<r>/estop`` has none (the supervisor's, and anyone's who
stops a robot by hand).

``--foxglove`` adds ``foxglove_bridge`` (role ``view``, :data:`procs.ROLES`):
started last, never waited for (it only subscribes, best effort), stopped
first; its exit during the run is a node failure that does not stop the run
(:mod:`cli.run_scenario`). In a run through Robotino bridges it gets the
recorded topic list and the bridges' own ``/tf`` and ``/diagnostics``. The
visualizer runs with the simulated plant only (the Robotino bridges broadcast
their robots' ``odom -> base_link`` on ``/tf`` and their own ``/diagnostics``,
each robot on its own wall clock).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Sequence

from ..core.enums import RobotsKind
from .procs import Proc
from .watch import Watched

if TYPE_CHECKING:
    from .ground import GroundWatch
    from .options import Options


@dataclass
class Plan:
    """What to start and what to watch. To add a kind of process (a visualiser), append
    its :class:`Proc` in :func:`make_plan` and, if it publishes a topic the run depends on, its
    :class:`Watched` entry (the producer named in verdicts)."""

    procs: list[Proc]
    watched: list[Watched]
    writers: dict[str, str]        # topic of the graph -> the one node that may publish it
    summary: Optional[Path]        # the run summary the broadcaster writes (None: not on this host)
    bag: Optional[Path]
    robots: RobotsKind = RobotsKind.SIM    # sim | rest-emulator | rest (Robotino bridges, no plant)
    emulator_stats: Optional[Path] = None
    # across hosts (supervisor/hosts.py, run_host.sh): this host, the robots its estop stops, its own nodes
    # (the duplicate check covers only those), how long a duplicate must persist to be one
    host: Optional[str] = None
    estop_robots: Optional[tuple[str, ...]] = None
    own_nodes: Optional[frozenset[str]] = None
    dupe_persist_s: float = 0.0
    end_on_clean_exit: bool = False   # a robot host: every graph process exited 0 (they saw phase DONE) ends the run
    env: dict[str, Optional[str]] = field(default_factory=dict)    # changes to the processes' environment (None: unset)
    view: Optional[str] = None     # the live view's address (ws://H:P) with --foxglove
    # a robot host: whether the ground station left, and was that the run's end (supervisor/ground.py);
    # ground_file keeps its Task-2 start for a restart of the host
    ground: Optional["GroundWatch"] = None
    ground_file: Optional[Path] = None

    @property
    def bridges(self) -> bool:
        return self.robots != RobotsKind.SIM

    @property
    def wall_stamps(self) -> bool:
        """Stamps are wall-clock (Robotino bridges, hosts): the watch counts steps from the first one."""
        return self.bridges or self.host is not None


def scripts_dir() -> Path:
    root = os.environ.get("UAV_ROOT")
    if root:
        return Path(root) / "scripts"
    here = Path(__file__).resolve()      # the source tree, or the install copy inside the repository's install/
    return next((d / "scripts" for d in here.parents if (d / "scripts" / "_common.sh").is_file()),
                here.parents[4] / "scripts")


def _run_exe(scripts: Path, exe: str, *args: str) -> list[str]:
    """argv that starts executable ``exe`` of the package as scripts/_common.sh's run_exe does (exec)."""
    return ["bash", "-c", 'source "$0" && uav_activate && UAV_EXEC=1 run_exe uav_ugv_formation "$@"',
            str(scripts / "_common.sh"), exe, *args]


def _str_list(items: Sequence[str]) -> str:
    """A ROS parameter value: a list of strings."""
    return "[" + ",".join(f"'{x}'" for x in items) + "]"


def _recorder(opts: Options, sc: Any, scripts: Path, bag: Path, logs: Path, *params: str) -> Proc:
    custom = [f"scenario={sc.name}", f"case={sc.case}", f"mode={opts.mode}", f"config={opts.config.name}",
              f"robots={opts.robots}"]
    return Proc("recorder", _run_exe(scripts, "recorder", "--ros-args", "-p", f"output:={bag}",
                                     "-p", f"robots:={_str_list(sc.robot_names)}", "-p",
                                     f"custom_data:={_str_list(custom)}", *params),
                logs / "recorder.log", ("/recorder",), role="recorder")


def _graph(opts: Options, sc: Any, scripts: Path, out: Path, singles: list[str], extra: dict[str, list[str]],
           common_params: list[str]) -> list[Proc]:
    """The scenario's nodes (``singles`` and each robot's controller, and torque loop in Case 2) as processes:
    one per node, one per robot (``--compose robot``) or one for all (``all``); ``extra``: parameters per node."""
    robots = list(sc.robot_names)
    logs = out / "logs"
    compose = opts.compose
    if compose == "auto":
        compose = "all" if len(robots) > 8 or opts.robots != RobotsKind.SIM else "none"
    base = ["--scenario", str(opts.config), "--case", str(sc.case), "--mode", opts.mode]
    common = [*base, "-p", f"stats_dir:={out / 'stats'}", *common_params]
    per_robot = ["formation_controller"] + (["torque_controller"] if sc.case == 2 else [])
    if compose == "all":
        nodes = tuple(f"/{n}" for n in singles) + tuple(f"/{r}/{k}" for r in robots for k in per_robot)
        every = [x for n in singles for x in extra.get(n, [])]
        specs = [*singles, "robots"]         # composed's 'all' with the singles of this run (--viz none: no visualizer)
        return [Proc("graph (all nodes, one process)", _run_exe(scripts, "composed", *common, *every, *specs),
                     logs / ("ugv_plant.log" if "ugv_plant" in singles else "graph.log"), nodes)]
    procs = [Proc(n, [str(scripts / f"run_{n}.sh"), *common, *extra.get(n, [])], logs / f"{n}.log", (f"/{n}",))
             for n in singles]
    for r in robots:
        if compose == "robot":
            procs.append(Proc(f"{r} (controller and torque loop, one process)",
                              _run_exe(scripts, "composed", *common, f"robot@{r}"),
                              logs / f"{r}.log", tuple(f"/{r}/{k}" for k in per_robot)))
            continue
        for k in per_robot:
            procs.append(Proc(f"{r}/{k}", [str(scripts / f"run_{k}.sh"), "--ns", r, *common],
                              logs / f"{r}_{k}.log", (f"/{r}/{k}",)))
    return procs


def _await_recorder(bag: Optional[Path]) -> list[str]:
    """Graph nodes of a recorded run send each topic's first message only once their writer has matched the
    recorder's reader (``ros.node_base``: the recorder sees only its readers' side of a match)."""
    return ["-p", "recorder_node:=/recorder"] if bag is not None else []


def _foxglove(opts: Options, sc: Any, scripts: Path, logs: Path, recorded: Optional[dict[str, str]],
              sim_time: bool) -> Proc:
    """The live view (``--foxglove``): ``foxglove_bridge`` on ``--foxglove-host``:``--foxglove-port``."""
    args = ["--scenario", str(opts.config), "--case", str(sc.case), "-p", f"host:={opts.foxglove_host}",
            "-p", f"port:={opts.foxglove_port}", "-p", f"use_sim_time:={'true' if sim_time else 'false'}"]
    if recorded is not None:
        args += ["-p", f"topics:={_str_list(list(recorded))}"]
    return Proc(f"foxglove_bridge (ws://{opts.foxglove_host}:{opts.foxglove_port})",
                [str(scripts / "run_foxglove_bridge.sh"), *args], logs / "foxglove_bridge.log",
                ("/foxglove_bridge",), role="view")


def make_plan(opts: Options, sc: Any, out: Path) -> Plan:
    """The processes of the run: the simulated graph, or (``--robots``) the graph on Robotino bridges."""
    if opts.robots != RobotsKind.SIM:
        plan = _bridge_plan(opts, sc, out)
        apply_rt_priority(plan.procs, opts.control_rt_priority)
        return plan
    from ..ros import topics

    scripts = scripts_dir()
    robots = list(sc.robot_names)
    summary = out / "summary.json"
    bag = out / "bag" if opts.record else None
    viz = opts.viz != "none"
    no_viz = [] if viz else ["-p", "viz:=false"]        # the plant's and the recorder's topic list
    plant = ["-p", f"step_timeout_s:={2 * opts.stall_s + 5:.3f}", *no_viz]    # the supervisor's verdict comes first
    if bag is not None:
        plant += ["-p", "wait_for_recorder:=true"]
    procs = ([_recorder(opts, sc, scripts, bag, out / "logs", "-p", "use_sim_time:=true", *no_viz)]
             if bag is not None else [])
    singles = ["ugv_plant", "quadrotor_leader", "efd_shape_broadcaster"] + (["formation_visualizer"] if viz else [])
    procs += _graph(opts, sc, scripts, out, singles,
                    {"ugv_plant": plant, "efd_shape_broadcaster": ["-p", f"summary_path:={summary}"],
                     "formation_visualizer": ["-p", f"viz_output:={opts.viz}"]}, _await_recorder(bag))
    view = None
    if opts.foxglove:
        procs.append(_foxglove(opts, sc, scripts, out / "logs", None, True))
        view = f"ws://{opts.foxglove_host}:{opts.foxglove_port}"
    # The plant's /clock stands for its odometry too (published just before it, every step).
    watched = ([Watched(topics.CLOCK, "/ugv_plant")]
               + [Watched(topics.LEADER_STATE, "/quadrotor_leader"),
                  Watched(topics.FORMATION_SHAPE, "/efd_shape_broadcaster")]
               + [Watched(topics.robot_topic(r, topics.CMD_VEL), f"/{r}/formation_controller") for r in robots]
               + ([Watched(topics.robot_topic(r, topics.WHEEL_TORQUES), f"/{r}/torque_controller") for r in robots]
                  if sc.case == 2 else [])
               + ([Watched(topics.DIAGNOSTICS, "/formation_visualizer", step_input=False)] if opts.viz == "all"
                  else []))
    writers = {topics.CLOCK: "/ugv_plant", topics.LEADER_STATE: "/quadrotor_leader",
               topics.FORMATION_SHAPE: "/efd_shape_broadcaster", topics.FORMATION_PHASE: "/efd_shape_broadcaster"}
    if viz:     # the visualizer is the one writer of the view's topics (no Robotino bridge here)
        writers.update({t: "/formation_visualizer" for t in topics.VIZ_TOPICS})
    for r in robots:
        writers.update({topics.robot_topic(r, topics.ODOM): "/ugv_plant",
                        topics.robot_topic(r, topics.CMD_VEL): f"/{r}/formation_controller",
                        topics.robot_topic(r, topics.TRACKING): f"/{r}/formation_controller",
                        topics.robot_topic(r, topics.WHEEL_TORQUES): f"/{r}/torque_controller"})
    assert set(writers) == set(topics.graph_topics(robots, viz=viz)) | {topics.FORMATION_PHASE}
    apply_rt_priority(procs, opts.control_rt_priority)
    return Plan(procs, watched, writers, summary, bag, view=view)


def apply_rt_priority(procs: list[Proc], priority: int) -> None:
    """``--control-rt-priority``: the graph's processes (plant or bridge, controllers, torque loops, leader,
    broadcaster) start under SCHED_FIFO at ``priority``; not the recorder, the supervisor, a live view, or a
    process of the visualizer alone (its zero-set and marker work would hold a core from the control loop).
    Why: at load 9-13 on 2 cores a realtime plant at normal priority missed 13-19 % of its 20 ms ticks (gaps up
    to 0.66 s) and a 50 Hz probe 3.8 % by more than 10 ms; under SCHED_FIFO none (docs/multihost.md)."""
    if not priority:
        return
    for p in procs:
        if p.role in ("graph", "bridge") and tuple(p.nodes) != ("/formation_visualizer",):
            p.rt_priority = priority


def _bridge_plan(opts: Options, sc: Any, out: Path) -> Plan:
    """Sec. 7.2 through Robotino bridges (module docstring): recorder, emulated robots, bridges, graph."""
    from ..ros import topics

    scripts = scripts_dir()
    robots = list(sc.robot_names)
    logs, summary, stats = out / "logs", out / "summary.json", out / "stats"
    bag = out / "bag" if opts.record else None
    recorded = topics.bridge_run_topics(robots)
    gate = ["-p", f"wait_for_recorder_topics:={_str_list(recorded)}"] if bag is not None else []
    procs: list[Proc] = []
    if bag is not None:
        procs.append(_recorder(opts, sc, scripts, bag, logs, "-p", "use_sim_time:=false", "-p",
                               f"topics:={_str_list([f'{t}:{ty}' for t, ty in recorded.items()])}"))
    emulator_stats = None
    if opts.robots == RobotsKind.REST_EMULATOR:
        emulator_stats = out / "emulator_stats.json"
        ports = [a for _, port in opts.endpoints for a in ("--port", str(port))]
        procs.append(Proc("robotino_emulator", _run_exe(scripts, "robotino_emulator", "--stats", str(emulator_stats),
                                                        *ports), logs / "robotino_emulator.log", (), role="robots"))
    for r, (host, port), pose in zip(robots, opts.endpoints, sc.initial_poses):
        params = ["-p", f"initial_pose:=[{float(pose[0])!r}, {float(pose[1])!r}, {float(pose[2])!r}]",
                  # one odometry message per control period (a realtime controller advances its deployment
                  # filter by dt per message); commands then come every dt: the watchdog allows three periods
                  "-p", f"odom_rate_hz:={1.0 / sc.dt!r}", "-p", f"watchdog_timeout:={round(max(0.2, 3 * sc.dt), 9)!r}",
                  "-p", "use_sim_time:=false", "-p", f"stats_dir:={stats}", *gate]
        if opts.sid_file:
            params += ["-p", f"sid_file:={opts.sid_file}"]
        procs.append(Proc(f"{r}/robotino_bridge", [str(scripts / "run_robotino_bridge.sh"), "--ns", r, "--backend",
                                                   "rest", "--host", host, "--port", str(port), "--", *params],
                          logs / f"{r}_robotino_bridge.log", (f"/{r}/robotino_bridge",), role="bridge"))
    procs += _graph(opts, sc, scripts, out, ["quadrotor_leader", "efd_shape_broadcaster"],
                    {"quadrotor_leader": gate, "efd_shape_broadcaster": ["-p", f"summary_path:={summary}"]},
                    ["-p", "use_sim_time:=false", *_await_recorder(bag)])
    view = None
    if opts.foxglove:       # what the bag holds, and the bridges' own /tf and /diagnostics
        procs.append(_foxglove(opts, sc, scripts, logs, {**recorded, topics.TF: topics.TYPES[topics.TF],
                                                          topics.DIAGNOSTICS: topics.TYPES[topics.DIAGNOSTICS]}, False))
        view = f"ws://{opts.foxglove_host}:{opts.foxglove_port}"
    # No /clock: the leader's state is the run's clock (its first message is t = 0).
    watched = ([Watched(topics.LEADER_STATE, "/quadrotor_leader")]
               + [Watched(topics.robot_topic(r, topics.ODOM), f"/{r}/robotino_bridge") for r in robots]
               + [Watched(topics.FORMATION_SHAPE, "/efd_shape_broadcaster")]
               + [Watched(topics.robot_topic(r, topics.CMD_VEL), f"/{r}/formation_controller") for r in robots])
    writers = {topics.LEADER_STATE: "/quadrotor_leader", topics.FORMATION_SHAPE: "/efd_shape_broadcaster",
               topics.FORMATION_PHASE: "/efd_shape_broadcaster"}
    for r in robots:
        writers.update({topics.robot_topic(r, rel): f"/{r}/robotino_bridge" for rel in topics.BRIDGE_OUTPUTS})
        writers.update({topics.robot_topic(r, topics.CMD_VEL): f"/{r}/formation_controller",
                        topics.robot_topic(r, topics.TRACKING): f"/{r}/formation_controller"})
    # /<r>/estop: the supervisor's, and anyone's who stops a robot by hand (not a one-writer topic)
    assert set(writers) == {t for t in recorded if not t.endswith("/" + topics.ESTOP)}
    return Plan(procs, watched, writers, summary, bag, opts.robots, emulator_stats, view)


def robot_endpoints(opts: Options, sc: Any) -> list[tuple[str, int]]:
    """(host, port) of each robot of ``sc`` for ``--robots``; ValueError (one line) naming ``--hosts`` or ``--case``."""
    if sc.case != 1:
        raise ValueError(f"--case {sc.case}: --robots drives the robots' velocity interface (Case 1, their own "
                         f"wheel controllers); Case 2's torque loop needs the simulated plant")
    n = sc.n_robots
    if opts.robots == RobotsKind.REST_EMULATOR:
        if opts.base_port:
            return [("127.0.0.1", opts.base_port + i) for i in range(n)]
        from ..drivers.robotino_emulator import free_port

        ports: list[int] = []
        while len(ports) < n:
            port = free_port()
            ports += [port] if port not in ports else []
        return [("127.0.0.1", port) for port in ports]
    hosts = [h for h in opts.hosts.split(",") if h]
    if len(hosts) != n:
        raise ValueError(f"--hosts: {n} robots ({', '.join(sc.robot_names)}) need {n} hosts, got {len(hosts)}")
    out = []
    for h in hosts:
        host, _, port = h.partition(":")
        if not host or (port and not (port.isdigit() and 0 < int(port) < 65536)):
            raise ValueError(f"--hosts: {h!r} is not HOST or HOST:PORT")
        out.append((host, int(port) if port else 80))
    return out


__all__ = ["Plan", "make_plan", "robot_endpoints", "scripts_dir"]
