"""The Case-2 loop's margin for pose-to-torque latency: Sec. 7.1 in the batch simulator with latency.

A realtime graph acts at the plant's tick k on odometry of step src_k = max(src_{k-1}, k − L_k)
(``core.sim.seen_step``: the latest it has, never older than before). On a loaded 2-core host L_k
varies from 0 to several steps. This bench runs Sec. 7.1 (config/sim_case2.yaml unless given) with

* a constant latency L steps, and
* a latency drawn uniformly from 0..J steps at every step (seeds 0, 1, 2; the odometry acted on never
  goes back, so the latency is at most the draw),

each without and with latency compensation: the controllers predict the pose forward
(``core.kinematic.predict_pose``) by the latency measured at the tick before (what a plant or robot
driver that reports its measured latency would have told them). It prints, per run, the largest
Task-2 error of any robot, the Table 2 mean |e_x| of each robot and whether the run diverged
(``tvf.max_error_m``, exit 6 in the graph). Deterministic: the figures do not depend on the machine.
The realtime graph compensates the same way (the plant publishes the latency it measured on
``/<robot>/actuation_latency``; nodes/formation_controller.py).

    python bench/latency.py [--config config/sim_case2.yaml] [--constant 0 1 2 ...] [--jitter 4 6 ...]
        [--seeds 0 1 2] [--json bench/results/latency.json]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "uav_ugv_formation"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from progress import Progress  # noqa: E402
from uav_ugv_formation.core.scenario import load_scenario  # noqa: E402
from uav_ugv_formation.core.sim import simulate  # noqa: E402


def run(sc, latency, horizon=None) -> dict:
    res = simulate(sc, latency=latency, horizon=horizon)
    s = res.summary()
    rows = res.table2()
    peak = max(float(np.nanmax(np.abs(res.column(n, c)[res.tvf_mask()]))) for n in sc.robot_names
               for c in ("e_x", "e_y"))
    return {"max_error_m": peak, "mean_abs_ex": {n: float(r["mean_abs_ex"]) for n, r in zip(sc.robot_names, rows)},
            "diverged": s.get("diverged")}


def previous_tick():
    """h_k = the latency at step k − 1 (0 at the first step)."""
    box = {"last": 0}

    def h(k: int, latency_now: int) -> float:
        prev, box["last"] = box["last"], latency_now
        return float(prev)
    return h


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", default=str(ROOT / "config" / "sim_case2.yaml"))
    ap.add_argument("--constant", type=int, nargs="*", default=[0, 1, 2, 3, 4, 5, 6])
    ap.add_argument("--jitter", type=int, nargs="*", default=[2, 4, 6, 8])
    ap.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2])
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    sc = load_scenario(a.config)
    cases = [(f"constant {L}", L, None) for L in a.constant] + \
            [(f"0..{J} seed {s}", J, s) for J in a.jitter for s in a.seeds]
    bar = Progress("latency", total=2 * len(cases))
    results = []
    for label, L, seed in cases:
        for comp in (False, True):
            bar.update(len(results), label + (" compensated" if comp else ""))
            if seed is None:
                latency = (lambda k, L=L: L)
            else:
                rng = np.random.default_rng(seed)
                latency = (lambda k, rng=rng, J=L: int(rng.integers(0, J + 1)))
            r = run(sc, latency, previous_tick() if comp else None)
            r.update(label=label, dt=sc.dt, kind="constant" if seed is None else "uniform", steps=L, seed=seed,
                     compensated=comp)
            results.append(r)
    bar.close("done")
    print(f"Sec. 7.1 Case 2 ({Path(a.config).name}, dt = {sc.dt:g} s), pose-to-torque latency in steps; "
          f"without / with compensation:")
    print("| latency | ms | max Task-2 error m | mean |e_x| " + " ".join(sc.robot_names) + " m | diverged |")
    print("|---|---|---|---|---|")
    for plain, comp in zip(results[0::2], results[1::2]):
        ms = plain["steps"] * sc.dt * 1e3
        cell = (lambda f, a=plain, b=comp: f"{f(a)} / {f(b)}")
        print(f"| {plain['label']} | {'' if plain['kind'] == 'constant' else '0..'}{ms:.0f} | "
              + cell(lambda r: f"{r['max_error_m']:.3f}") + " | "
              + cell(lambda r: " ".join(f"{v:.3f}" for v in r["mean_abs_ex"].values())) + " | "
              + cell(lambda r: "yes" if r["diverged"] else "no") + " |")
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
