"""``uav-ugv-sim CONFIG [--case 1|2] [--json OUT] [--deploy-figure PNG]``: the batch simulator.

Runs Task 1 then Task 2 of a scenario in one process (no ROS), prints the
deployment field it chose (exact or fitted IPF and its certificate, or the
signed-distance fallback), how Task 1 ended (true distance of every robot to
the curve), the Table 2 comparison, and writes the summary JSON;
``--deploy-figure`` writes the deployment figure (H over the workspace, its
zero set, the curve, every robot's Task-1 path).

Exit status (core/status.py, ``summary_verdict`` of the summary): 0 success;
2 bad scenario, including a deployment field that does not certify (one line
naming the key); 6 the run diverged (a non-finite state, or a Task-2 error
beyond ``tvf.max_error_m``: one line per reason and no Table 2); 3 Task 1
ended by its time limit with a robot off the curve (one line per robot: its
name and true distance; 0 with the same lines as warnings when
``deployment.allow_partial`` is true); 1 any other failure.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

from ..core.errors import ScenarioError


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="uav-ugv-sim", description=__doc__.splitlines()[0])
    parser.add_argument("config", help="scenario YAML file")
    parser.add_argument("--case", type=int, choices=(1, 2), help="override the scenario's case")
    parser.add_argument("--json", dest="json_out", help="write the summary JSON here")
    parser.add_argument("--npz", help="also write the time series (numpy .npz) here")
    parser.add_argument("--deploy-figure", help="write the deployment figure (PNG) here")
    parser.add_argument("--quiet", action="store_true", help="print only the table")
    args = parser.parse_args(argv)

    from ..core.metrics import format_table2
    from ..core.scenario import load_scenario
    from ..core.sim import simulate
    from ..core.status import ExitStatus, summary_verdict

    try:
        scenario = load_scenario(args.config, case=args.case)
        t0 = time.perf_counter()
        result = simulate(scenario)
    except ScenarioError as exc:
        print(f"uav-ugv-sim: bad scenario {args.config}: {exc}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    summary = result.summary()
    summary["wall_time_s"] = wall
    status, lines = summary_verdict(summary)
    if not args.quiet:
        d = summary["deployment"]
        print(f"{scenario.name}: case {scenario.case}, {scenario.n_robots} robots, dt {scenario.dt} s")
        assert result.field_choice is not None
        for line in [*result.field_choice.log, result.field_choice.describe()]:
            print(line)
        paper_t = f"; paper {d['paper_switch_time_s']} s" if d["paper_switch_time_s"] else ""
        print(f"deployment: switch at {d['switch_time_s']:.2f} s ({d['switched_by']}{paper_t}), "
              "true distance to the curve " + ", ".join(f"{n} {v * 100:.2f} cm" for n, v in d["final_distance_m"].items()))
        print(f"simulated {result.t[-1]:.2f} s in {wall:.2f} s wall")
    if summary.get("diverged"):
        print("diverged: no Table 2")          # the reasons follow on stderr
    elif scenario.tvf_duration_s > 0:
        print(format_table2({scenario.case: result.table2()}, scenario.robot_names,
                            with_paper=scenario.compare_with == "table2"))
    else:
        print("no TVF task (tvf.duration_s = 0): deployment only")
    if args.json_out:
        out = Path(args.json_out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(summary, indent=2))
    if args.deploy_figure:
        from ..plot.deployment import figure_from_result
        figure_from_result(result, args.deploy_figure)
        if not args.quiet:
            print(f"deployment figure written to {args.deploy_figure}")
    for line in lines:
        print(f"uav-ugv-sim: {line}" + (" (deployment.allow_partial)" if status == ExitStatus.SUCCESS else ""),
              file=sys.stderr)
    if args.npz:
        import numpy as np
        from ..core.sim import RobotLog
        np.savez_compressed(args.npz, columns=np.array(RobotLog.COLUMNS), leader=result.leader,
                            **{f"robot_{n}": a for n, a in result.robots.items()})
    return int(status)


if __name__ == "__main__":
    sys.exit(main())
