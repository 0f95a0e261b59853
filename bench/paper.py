"""Fidelity benchmark: Table 2 of the paper reproduced, cell by cell, over several seeds.

    python bench/paper.py [--seeds 5] [--graph] [--out bench/results/paper.json]

Runs Sec. 7.1 Case 1 and Case 2 with the batch simulator for each disturbance seed
(the seed draws the δ_j of the friction/disturbance model), prints our Table 2 beside
the paper's with the ratio ours/paper and the spread over seeds, the deployment switch
time and the final distance to the curve per robot; then Sec. 7.2 Experiments 1 and 2
(Robotino geometry, virtual leader). With --graph it also runs both cases of Sec. 7.1
through the full node graph (scripts/run_scenario.sh) for the scenario's own seed and
prints the largest difference to the batch simulator. Prints figures; asserts nothing.
Progress and remaining time go to stderr (bench/progress.py): one updating line on a
terminal, plain lines otherwise.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "uav_ugv_formation"))
sys.path.insert(0, str(REPO / "bench"))

from uav_ugv_formation.core.metrics import PAPER_TABLE2, TABLE2_ROWS  # noqa: E402
from uav_ugv_formation.core.scenario import load_scenario  # noqa: E402
from uav_ugv_formation.core.sim import simulate  # noqa: E402

from dataclasses import replace  # noqa: E402

from progress import Progress  # noqa: E402

# Progress weights: estimated seconds of one batch run of Sec. 7.1 / 7.2 and of one graph run.
W_BATCH, W_ROBOTINO, W_GRAPH = 1.5, 1.0, 30.0
BAR: Progress | None = None


def _advance(units: float, what: str) -> None:
    if BAR is not None:
        BAR.advance(units, what)


def run_seeds(config: Path, case: int, seeds: list[int]) -> list[dict]:
    base = load_scenario(config, case=case)
    out = []
    for s in seeds:
        out.append(simulate(replace(base, seed=s)).summary())
        _advance(W_BATCH, f"case {case}, seed {s}")
    return out


def table(case: int, runs: list[dict]) -> dict:
    names = runs[0]["robots"]
    out: dict = {}
    print(f"\nCase {case}: {len(runs)} seeds — mean ± std over seeds (ours), paper, ratio ours/paper")
    print(f"  {'':14s}" + "".join(f"| {n:^31s}" for n in names))
    for row in TABLE2_ROWS:
        cells = []
        for j, n in enumerate(names):
            vals = np.array([r["tvf"][n][row] for r in runs])
            paper = PAPER_TABLE2[case][row][j]
            ratio = vals.mean() / paper
            out.setdefault(row, {})[n] = {"mean": vals.mean(), "std": vals.std(), "min": vals.min(),
                                          "max": vals.max(), "paper": paper, "ratio": ratio}
            cells.append(f"| {vals.mean():6.3f}±{vals.std():5.3f} {paper:6.2f} {ratio:6.2f} ")
        print(f"  {row:14s}" + "".join(cells))
    sw = np.array([r["deployment"]["switch_time_s"] for r in runs])
    dist = {n: np.array([r["deployment"]["final_distance_m"][n] for r in runs]) for n in names}
    print(f"  switch time {sw.mean():.2f} ± {sw.std():.2f} s (paper 4.9 s); final distance "
          + ", ".join(f"{n} {d.mean() * 100:.2f} cm" for n, d in dist.items()))
    out["switch_time_s"] = {"mean": sw.mean(), "std": sw.std()}
    out["final_distance_m"] = {n: d.mean() for n, d in dist.items()}
    return out


def robotino(name: str) -> dict:
    s = simulate(load_scenario(REPO / "config" / f"{name}.yaml")).summary()
    _advance(W_ROBOTINO, name)
    d = s["deployment"]
    line = (f"{name}: switch {d['switch_time_s']:.2f} s, final distance "
            + ", ".join(f"{n} {v * 100:.2f} cm" for n, v in d["final_distance_m"].items()))
    if s["tvf"]["duration_s"] > 0:
        line += "; mean |e_x| " + ", ".join(f"{s['tvf'][n]['mean_abs_ex']:.3f}" for n in s["robots"])
        line += "; mean |e_y| " + ", ".join(f"{s['tvf'][n]['mean_abs_ey']:.3f}" for n in s["robots"])
    print(line)
    return s


def graph(case: int) -> dict:
    config = REPO / "config" / f"sim_case{case}.yaml"
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, ROS_DOMAIN_ID=str(150 + case), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        t0 = time.perf_counter()
        p = subprocess.run([str(REPO / "scripts" / "run_scenario.sh"), str(config), "--out", tmp, "--quiet"],
                           capture_output=True, text=True, env=env)
        wall = time.perf_counter() - t0
        _advance(W_GRAPH, f"graph, case {case}")
        if p.returncode != 0:
            print(p.stdout, p.stderr)
            return {"error": p.returncode}
        g = json.loads((Path(tmp) / "summary.json").read_text())
    b = simulate(load_scenario(config)).summary()
    diff = max(abs(g["tvf"][n][r] - b["tvf"][n][r]) for n in b["robots"] for r in TABLE2_ROWS)
    print(f"graph, case {case}: {wall:.1f} s wall; largest |graph - batch| over Table 2 cells {diff:.2e} m")
    return {"wall_s": wall, "max_abs_diff_m": diff}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--graph", action="store_true")
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "paper.json"))
    args = ap.parse_args()
    seeds = list(range(7, 7 + args.seeds))
    global BAR
    BAR = Progress("paper", 2 * len(seeds) * W_BATCH + 2 * W_ROBOTINO + (2 * W_GRAPH if args.graph else 0)).guard()
    BAR.update(0.0, f"case 1, seed {seeds[0]}")
    res: dict = {"machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                             "platform": platform.platform()}, "seeds": seeds}
    for case in (1, 2):
        res[f"case{case}"] = table(case, run_seeds(REPO / "config" / f"sim_case{case}.yaml", case, seeds))
    print()
    res["robotino"] = {n: robotino(n) for n in ("robotino_exp1", "robotino_exp2")}
    if args.graph:
        res["graph"] = {c: graph(c) for c in (1, 2)}
    BAR.close("done")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2, default=float))
    print(f"\nwritten {args.out}")


if __name__ == "__main__":
    main()
