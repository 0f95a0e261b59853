"""The graph split across hosts: what ``run_host.sh HOST`` starts and watches on each (a :class:`Plan`).

Hosts (docs/multihost.md):

* ``ground`` (the ground station): the recorder of the whole run (every topic of
  every robot but ``/clock``, each ``/<r>/estop``, the relays under partial
  access: :func:`ground_topics`), ``quadrotor_leader`` and
  ``efd_shape_broadcaster`` (one process, ``--compose auto``; two with
  ``none``), and, with ``--serve-discovery``, a Fast DDS discovery server.
  The leader publishes nothing until the recorder records every topic of the
  run (:mod:`ros.recorder_gate`), i.e. until every robot host has joined, at
  most ``--join-s`` (60 s): the mission starts when everyone is there.
  Watched: ``/leader/state`` (the host's clock: wall-clock stamps, its first
  message is t = 0) and ``/formation/shape``; the robots' topics are not its
  to watch (each robot host watches its own), so a robot cut off or restarted
  is no verdict here. The run summary (Table 2) is the broadcaster's, written
  here. No 3-D view (``formation_visualizer``, ``--viz``, ``--foxglove``) runs
  across hosts: nothing records or waits for its topics (``viz=False``).
* each robot ``R`` (a robot computer): ``ugv_plant`` of R alone
  (``robots:=[R]``, in R's namespace: ``/R/ugv_plant``, no ``/clock``,
  wall-clock stamps, its state in ``DIR/state.json``; ``--resume`` starts from
  it: a host restarted mid-run rejoins with its robot where it stood), R's
  ``formation_controller`` and ``torque_controller`` (Case 2), one process with
  ``--compose auto``; and a local recorder (``/R/recorder``, its
  ``/recorder/matched`` remapped to ``/R/recorder/matched``) of R's own topics,
  the leader's state as heard there and the phase (:func:`robot_topics`): the
  robot computer's own record, which holds what the robot did while its link
  was down. Watched: ``/R/cmd_vel`` (the host's clock), ``/R/odom``,
  ``/R/wheel_torques``.

``--control-rt-priority N``: every host's graph processes (not its recorder, discovery server or
supervisor) run under SCHED_FIFO at priority N: the control loop first on a loaded computer.

A robot host whose phase DONE never came ends when the ground station has left
after Task 2 (exit 0), or stops with 4 when it left mid-run and stayed away for
``--ground-lost-s`` (:mod:`supervisor.ground`).

A robot host's run ends when its nodes have all exited 0 (they exit only on
``/formation/phase`` DONE, latched, so it reached them) even if the
supervisor's own copy of the phase has not arrived yet: at 256 kbit/s on the
ground station's link it came after the nodes had gone, and the silence of
their topics was judged a node failure (``Plan.end_on_clean_exit``).

Every host runs realtime on the wall clock (``use_sim_time`` false). Each
host's duplicate check covers its own nodes and topics only, and a duplicate
must persist for ``dupe_persist_s`` (the discovery lease of
``config/fastdds_net.xml`` and a margin): a killed host's participants stay in
the others' discovery until their lease ends, so a restarted host sees its old
self for a few seconds.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import ground
from .plan import Plan, _run_exe, _str_list, apply_rt_priority, scripts_dir
from .procs import Proc
from .watch import Watched

if TYPE_CHECKING:
    from ..cli.run_host import HostOptions

GROUND = "ground"
DUPE_PERSIST_S = 10.0       # > the 4 s lease of config/fastdds_net.xml, with room for a loaded machine


def hosts_of(sc: Any) -> tuple[str, ...]:
    """The hosts of a scenario: the ground station, then one per robot."""
    return (GROUND, *sc.robot_names)


def _relays(sc: Any) -> list[str]:
    from ..ros import topics
    from ..ros.leader_relay import LEADER_RELAY

    partial = sc.network is not None and sc.network.partial
    return [topics.robot_topic(r, LEADER_RELAY) for r in sc.robot_names] if partial else []


def ground_topics(sc: Any) -> dict[str, str]:
    """What the ground station records: every topic of the run but ``/clock``, each estop, the relays."""
    from ..ros import topics

    out = {t: ty for t, ty in topics.graph_topics(list(sc.robot_names), viz=False).items() if t != topics.CLOCK}
    if sc.case == 1:
        out = {t: ty for t, ty in out.items() if not t.endswith("/" + topics.WHEEL_TORQUES)}
    for r in sc.robot_names:
        out[topics.robot_topic(r, topics.ESTOP)] = topics.TYPES[topics.ESTOP]
    out.update({t: topics.TYPES[topics.LEADER_STATE] for t in _relays(sc)})
    return out


def robot_topics(sc: Any, robot: str) -> dict[str, str]:
    """What robot ``robot``'s computer records: its own topics, its estop and relay, the leader's state, the phase."""
    from ..ros import topics

    own = {t: ty for t, ty in ground_topics(sc).items() if t.startswith(f"/{robot}/")}
    return {topics.LEADER_STATE: topics.TYPES[topics.LEADER_STATE],
            topics.FORMATION_PHASE: topics.TYPES[topics.FORMATION_PHASE], **own}


def _recorder(opts: "HostOptions", sc: Any, scripts: Path, out: Path, recorded: dict[str, str], *ros: str) -> Proc:
    custom = [f"scenario={sc.name}", f"case={sc.case}", "mode=realtime", f"config={opts.config.name}",
              f"host={opts.host}"]
    node = "/recorder" if opts.host == GROUND else f"/{opts.host}/recorder"
    return Proc("recorder", _run_exe(scripts, "recorder", "--ros-args", "-p", f"output:={out / 'bag'}",
                                     "-p", f"robots:={_str_list(sc.robot_names)}",
                                     "-p", f"custom_data:={_str_list(custom)}", "-p", "use_sim_time:=false",
                                     "-p", f"topics:={_str_list([f'{t}:{ty}' for t, ty in recorded.items()])}", *ros),
                out / "logs" / "recorder.log", (node,), role="recorder")


def make_host_plan(opts: "HostOptions", sc: Any, out: Path) -> Plan:
    """The processes and the watch of host ``opts.host`` (module docstring)."""
    from ..ros import topics
    from ..ros.leader_relay import LEADER_RELAY

    scripts = scripts_dir()
    logs, stats = out / "logs", out / "stats"
    base = ["--scenario", str(opts.config), "--case", str(sc.case), "--mode", "realtime",
            "-p", f"stats_dir:={stats}", "-p", "use_sim_time:=false"]
    procs: list[Proc] = []
    if opts.host == GROUND:
        if opts.serve_discovery:
            host, _, port = opts.serve_discovery.rpartition(":")
            procs.append(Proc("fast-discovery-server", _discovery_server(scripts, host, port),
                              logs / "discovery_server.log", (), role="discovery"))
        recorded = ground_topics(sc)
        if opts.record:
            procs.append(_recorder(opts, sc, scripts, out, recorded))
        gate = (["-p", f"wait_for_recorder_topics:={_str_list(list(recorded))}",
                 "-p", f"wait_for_recorder_s:={opts.join_s!r}"] if opts.record else [])
        summary = out / "summary.json"
        extra = {"quadrotor_leader": gate, "efd_shape_broadcaster": ["-p", f"summary_path:={summary}"]}
        singles = ("quadrotor_leader", "efd_shape_broadcaster")
        if opts.compose == "none":
            procs += [Proc(n, [str(scripts / f"run_{n}.sh"), *base, *extra[n]], logs / f"{n}.log", (f"/{n}",))
                      for n in singles]
        else:
            procs.append(Proc("ground (leader and shape broadcaster, one process)",
                              _run_exe(scripts, "composed", *base, *gate, "-p", f"summary_path:={summary}", *singles),
                              logs / "ground.log", tuple(f"/{n}" for n in singles)))
        watched = [Watched(topics.LEADER_STATE, "/quadrotor_leader"),
                   Watched(topics.FORMATION_SHAPE, "/efd_shape_broadcaster")]
        writers = {topics.LEADER_STATE: "/quadrotor_leader", topics.FORMATION_SHAPE: "/efd_shape_broadcaster",
                   topics.FORMATION_PHASE: "/efd_shape_broadcaster"}
        own = {"/recorder", "/quadrotor_leader", "/efd_shape_broadcaster"}
        apply_rt_priority(procs, opts.control_rt_priority)
        return Plan(procs, watched, writers, summary, out / "bag" if opts.record else None, host=GROUND,
                    estop_robots=tuple(sc.robot_names), own_nodes=frozenset(own), dupe_persist_s=DUPE_PERSIST_S)

    r = opts.host
    matched = f"/{r}/recorder/matched"
    plant = ["-p", "publish_clock:=false", "-p", "stamps:=wall", "-p", f"state_file:={out / 'state.json'}",
             "-p", f"resume:={'true' if opts.resume else 'false'}", "-p", f"wait_for_graph_s:={opts.join_s!r}",
             "-p", f"wait_for_recorder:={'true' if opts.record else 'false'}", "-p", "exit_on_phase:=true",
             "-p", "viz:=false"]     # no 3-D view across hosts: the plant waits for no view topic
    if opts.record:
        procs.append(_recorder(opts, sc, scripts, out, robot_topics(sc, r), "-r", f"__ns:=/{r}",
                               "-r", f"{topics.RECORDER_MATCHED}:={matched}"))
    per_robot = ["formation_controller"] + (["torque_controller"] if sc.case == 2 else [])
    nodes = (f"/{r}/ugv_plant", *(f"/{r}/{k}" for k in per_robot))
    if opts.compose == "none":
        procs.append(Proc(f"{r}/ugv_plant", [str(scripts / "run_ugv_plant.sh"), "--ns", r, *base, *plant,
                                             "-p", f"robots:=['{r}']", "-r", f"{topics.RECORDER_MATCHED}:={matched}"],
                          logs / f"{r}_ugv_plant.log", (nodes[0],)))
        procs += [Proc(f"{r}/{k}", [str(scripts / f"run_{k}.sh"), "--ns", r, *base,
                                    *(["-p", "exit_on_phase:=true"] if k == "formation_controller" else [])],
                       logs / f"{r}_{k}.log",
                       (f"/{r}/{k}",)) for k in per_robot]
    else:
        procs.append(Proc(f"{r} (plant, controller{', torque loop' if sc.case == 2 else ''}, one process)",
                          _run_exe(scripts, "composed", *base, *plant, "-r", f"{topics.RECORDER_MATCHED}:={matched}",
                                   f"host@{r}"), logs / f"{r}.log", nodes))
    watched = [Watched(topics.robot_topic(r, topics.CMD_VEL), f"/{r}/formation_controller"),
               Watched(topics.robot_topic(r, topics.ODOM), f"/{r}/ugv_plant")]
    if sc.case == 2:
        watched.append(Watched(topics.robot_topic(r, topics.WHEEL_TORQUES), f"/{r}/torque_controller"))
    writers = {topics.robot_topic(r, topics.ODOM): f"/{r}/ugv_plant",
               topics.robot_topic(r, topics.CMD_VEL): f"/{r}/formation_controller",
               topics.robot_topic(r, topics.TRACKING): f"/{r}/formation_controller"}
    if sc.case == 2:
        writers[topics.robot_topic(r, topics.WHEEL_TORQUES)] = f"/{r}/torque_controller"
    if _relays(sc):
        writers[topics.robot_topic(r, LEADER_RELAY)] = f"/{r}/formation_controller"
    # the end of the run when phase DONE never comes (supervisor/ground.py); a resumed host's Task 2 counts
    # from the switch its dead run heard (its DIR/ground.json, beside the state it resumes from)
    tvf = ground.load(opts.resume.parent / "ground.json") if opts.resume is not None else None
    apply_rt_priority(procs, opts.control_rt_priority)
    watch = ground.GroundWatch(task2_s=float(sc.tvf_duration_s), lost_s=opts.ground_lost_s, tvf_unix_s=tvf)
    return Plan(procs, watched, writers, None, out / "bag" if opts.record else None, host=r, estop_robots=(r,),
                own_nodes=frozenset({*nodes, f"/{r}/recorder"}), dupe_persist_s=DUPE_PERSIST_S, end_on_clean_exit=True,
                ground=watch, ground_file=out / "ground.json")


def _discovery_server(scripts: Path, host: str, port: str) -> list[str]:
    """argv of Fast DDS's discovery server (server id 0) listening on host:port, from the venv's wheels."""
    return ["bash", "-c", 'source "$0" && uav_activate && exec fast_discovery_server_exec "$@"',
            str(scripts / "_common.sh"), "-i", "0", "-l", host, "-p", port]


__all__ = ["GROUND", "ground_topics", "hosts_of", "make_host_plan", "robot_topics"]
