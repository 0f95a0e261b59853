"""``composed``: several nodes of the graph in one process, with one executor.

    composed --scenario FILE [--case C] [--mode M] [-p name:=value]... NODE...

NODE is ``ugv_plant``, ``quadrotor_leader``, ``efd_shape_broadcaster``, ``formation_visualizer``,
``formation_controller@ROBOT``, ``torque_controller@ROBOT``, ``robot@ROBOT``
(that robot's controller and, in Case 2, its torque loop), ``robots`` (every
robot's), ``all`` (the whole graph), ``ugv_plant@ROBOT`` (a plant of that robot
alone, in its namespace: ``robots:=[ROBOT]``) or ``host@ROBOT`` (a robot computer
across hosts: its plant, controller and torque loop). ``-r from:=to`` remaps go
to every node. Each node keeps its own name, namespace
and parameters (as separate processes would have: ``-p`` values go to every
node, ``use_sim_time`` as in ``scripts/_common.sh``: on for the leader and the
broadcaster), so topics, QoS and results
are those of the one-process-per-node graph; only the process boundary goes.
This is the ROS 2 composition pattern, for large N on few cores.
"""
from __future__ import annotations

import argparse
import sys
from functools import partial
from typing import Callable, Optional

from ..core.enums import Mode
from ..core.errors import ScenarioError
from ..core.scenario import load_scenario
from ..ros.node_base import GraphNode, run_many

SINGLE = ("ugv_plant", "quadrotor_leader", "efd_shape_broadcaster", "formation_visualizer")
PER_ROBOT = ("formation_controller", "torque_controller")
# Nodes whose clock matters (realtime timers on the node clock) run with use_sim_time;
# the plant owns simulated time, and the per-robot nodes take every time from stamps.
SIM_TIME = ("quadrotor_leader", "efd_shape_broadcaster")


def _classes() -> dict[str, type]:
    from .efd_shape_broadcaster import ShapeBroadcaster
    from .formation_controller import FormationController
    from .formation_visualizer import FormationVisualizer
    from .quadrotor_leader import QuadrotorLeaderNode
    from .torque_controller import TorqueControllerNode
    from .ugv_plant import UgvPlant
    return {"ugv_plant": UgvPlant, "quadrotor_leader": QuadrotorLeaderNode, "efd_shape_broadcaster": ShapeBroadcaster,
            "formation_visualizer": FormationVisualizer,
            "formation_controller": FormationController, "torque_controller": TorqueControllerNode}


def expand(specs: list[str], robots: list[str], case: int) -> list[tuple[str, Optional[str]]]:
    """(node kind, robot or None) for each requested node, in start order."""
    out: list[tuple[str, Optional[str]]] = []
    per_robot = PER_ROBOT if case == 2 else PER_ROBOT[:1]
    for spec in specs:
        kind, _, robot = spec.partition("@")
        if kind == "all":
            out += [(k, None) for k in SINGLE] + [(k, r) for r in robots for k in per_robot]
        elif kind == "robots":
            out += [(k, r) for r in robots for k in per_robot]
        elif kind == "robot" and robot:
            out += [(k, robot) for k in per_robot]
        elif kind in SINGLE and not robot:
            out.append((kind, None))
        elif kind in ("ugv_plant", "host") and robot:
            out += [("ugv_plant", robot)] + ([(k, robot) for k in per_robot] if kind == "host" else [])
        elif kind in PER_ROBOT and robot:
            out.append((kind, robot))
        else:
            raise SystemExit(f"composed: unknown node '{spec}' (see --help)")
    return out


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="composed", description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", required=True)
    ap.add_argument("--case", type=int, default=0)
    ap.add_argument("--mode", default=Mode.LOCKSTEP.value, choices=[m.value for m in Mode])
    ap.add_argument("-p", dest="params", action="append", default=[], metavar="NAME:=VALUE")
    ap.add_argument("-r", dest="remaps", action="append", default=[], metavar="FROM:=TO")
    ap.add_argument("nodes", nargs="+")
    args = ap.parse_args(argv if argv is not None else sys.argv[1:])
    try:
        sc = load_scenario(args.scenario, case=args.case or None, deployment_field=False)
    except ScenarioError as exc:
        print(f"composed: bad scenario {args.scenario}: {exc}", file=sys.stderr)
        return 2
    classes = _classes()
    factories: list[Callable[[], GraphNode]] = []
    for kind, robot in expand(args.nodes, list(sc.robot_names), sc.case):
        ros = ["--ros-args", "-p", f"scenario:={args.scenario}", "-p", f"case:={sc.case}", "-p", f"mode:={args.mode}",
               "-p", f"use_sim_time:={'true' if kind in SIM_TIME else 'false'}"]
        for p in args.params:
            ros += ["-p", p]
        for r in args.remaps:
            ros += ["-r", r]
        if robot:
            ros += ["-r", f"__ns:=/{robot}"]
            if kind == "ugv_plant":
                ros += ["-p", f"robots:=['{robot}']"]
        factories.append(partial(classes[kind], cli_args=ros, use_global_arguments=False))
    hosts = [n for n in args.nodes if n.startswith("host@")]
    return run_many(factories, argv=[sys.argv[0]], end_together=bool(hosts))


if __name__ == "__main__":
    raise SystemExit(main())
