"""Speed-and-scale benchmark of the node graph (issue 6): prints tables, writes bench/results/perf.json.

    source .venv/bin/activate && source install/setup.bash
    python bench/perf.py [--parts platform,rtf,latency,batch,core,floor,viz] [--sizes 3,6,12,20]
                         [--record both|on|off] [--compose none,robot,all] [--latency-tvf-s 45] [--ring-hops 2,4,5]
                         [--domain 190] [--out bench/results/perf.json]

Scenarios: config/sim_case2.yaml (Sec. 7.1 shape, Case 2) with N robots named
ugv1..ugvN on a ring of radius 14 m around the hover point (10, 20), headings
drawn from a fixed seed, deployment.tolerance_m 0.5, tvf.duration_s 5 (the
latency part: N = 3 and tvf.duration_s 45), compare_with none. Parts:

* platform: the machine alone, no ROS: lateness of a plain Python loop
  sleeping to 20 ms ticks, and the time a busy loop does not run (gaps in
  back-to-back clock reads): the floor under any realtime latency figure.
* rtf: lockstep real-time factor of the full graph (scripts/run_scenario.sh
  --quiet --compose C, with and without recording), from the plant's "done:" log line;
  processes, CPU (getrusage(RUSAGE_CHILDREN) of the wrapper, plus per process
  from psutil's cpu_times), peak RSS per process (VmHWM) and peak of the summed
  VmRSS (and PSS) of all descendants, polled every 0.2 s.
* latency: realtime mode, N = 3, dt = 0.02 s, per --latency-compose value:
  odom -> wheel_torques latency of ugv1 from the DDS source timestamps that
  bench/probe.py records (keyed by header stamp), missed deadlines.
* batch: core.sim.simulate steps per second for the same scenarios.
* core: cost of each node's core call per control step (µs, median over a
  batch-simulator run instrumented call by call), the ros/convert.py
  conversions and rclpy (de)serialisation.
* floor: bare rclpy Odometry round trips over the same transport (Fast DDS,
  same QoS) through rings of bench/probe.py processes; ratio graph step / floor.
* viz (not in the default --parts): what the 3-D view costs, N = 3, recorded,
  per --viz-compose value: run_scenario.sh --viz none (no visualizer: the
  supervisor starts none since the merge into main; bench/results/viz.json
  was measured before, with an idle one), tf,
  all, and all with --foxglove and one WebSocket client subscribed to every
  channel: lockstep RTF, CPU of the visualizer and of the bridge per step,
  bag bytes per simulated second, messages and bytes the client got.

Progress and remaining time go to stderr (bench/progress.py): one updating
line on a terminal, plain lines otherwise.

Timings are noisy on small machines: medians are reported, and the machine is
recorded. Prints figures; asserts nothing; not a test.
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import perf_base
from perf_base import REPO, Work, latency_weight, machine, print_table, rtf_weight
from perf_core import part_batch, part_core
from perf_floor import part_floor, part_platform
from perf_latency import part_latency
from perf_rtf import part_rtf, rec_label
from perf_viz import VIZ_MODES, part_viz
from progress import Progress


def ratios(res: dict) -> dict:
    floor = res.get("floor", {})
    rtf = res.get("rtf", {})
    if not floor or not rtf:
        return {}
    out: dict = {}
    rows = []
    for key, r in rtf.items():
        if "error" in r:
            continue
        row = [r["n"], rec_label(r), f"{r['ms_per_step']:.1f}"]
        for fk, f in floor.items():
            ratio = r["ms_per_step"] / f["p50_ms"]
            out.setdefault(key, {})[fk] = ratio
            row.append(f"{ratio:.0f}")
        rows.append(row)
    print_table("Graph lockstep step time / floor round trip (p50); the graph's critical path per step is 4 hops: "
                "odom -> shape -> cmd_vel -> wheel_torques -> plant",
                ["N", "rec", "ms/step"] + [f"/ {f['hops']}-hop ring" for f in floor.values()], rows)
    return out


# ----------------------------------------------------------------------------- main
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="platform,rtf,latency,batch,core,floor",
                    help="comma list of platform, rtf, latency, batch, core, floor, viz")
    ap.add_argument("--platform-s", type=float, default=30.0, help="platform part: seconds of each loop")
    ap.add_argument("--sizes", default="3,6,12,20")
    ap.add_argument("--record", choices=("both", "on", "off"), default="both",
                    help="rtf part: runs with the recorder, without, or both (default)")
    ap.add_argument("--compose", default="none",
                    help="rtf part: comma list of run_scenario.sh --compose values (none, robot, all)")
    ap.add_argument("--latency-tvf-s", type=float, default=45.0, help="TVF duration of the realtime run [s]")
    ap.add_argument("--latency-record", action="store_true", help="record the realtime run too")
    ap.add_argument("--latency-compose", default="none,all", help="latency part: comma list of --compose values")
    ap.add_argument("--ring-hops", default="2,4,5")
    ap.add_argument("--round-trips", type=int, default=2000)
    ap.add_argument("--domain", type=int, default=190, help="ROS_DOMAIN_ID base (parts use base .. base+2)")
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "perf.json"))
    ap.add_argument("--keep", help="keep scenarios, logs and bags in this directory")
    ap.add_argument("--viz-compose", default="none,all", help="viz part: comma list of --compose values")
    ap.add_argument("--viz-repeat", type=int, default=3, help="viz part: runs of each configuration (interleaved)")
    args = ap.parse_args()
    parts = [p.strip() for p in args.parts.split(",") if p.strip()]
    unknown = set(parts) - {"platform", "rtf", "latency", "batch", "core", "floor", "viz"}
    if unknown:
        ap.error(f"unknown parts: {', '.join(sorted(unknown))}")
    sizes = [int(s) for s in args.sizes.split(",")]
    records = {"both": [True, False], "on": [True], "off": [False]}[args.record]
    res: dict = {"machine": machine(), "parts": parts, "sizes": sizes,
                 "scenario": {"base": "config/sim_case2.yaml", "robots": "ugv1..ugvN on a ring r = 14 m about (10, 20)",
                              "deployment.tolerance_m": 0.5, "tvf.duration_s": 5.0,
                              "latency tvf.duration_s": args.latency_tvf_s, "compare_with": "none"}}
    m = res["machine"]
    print(f"machine: {m['nproc']} CPUs, {m['cpu']}, {m['mem_gib']} GiB, Python {m['python']}, {m['rmw']}, {m['date']}")
    t_start = time.perf_counter()
    composes, lat_composes = args.compose.split(","), args.latency_compose.split(",")
    hops = [int(h) for h in args.ring_hops.split(",")]
    weights = {"platform": 2 * args.platform_s + 2, "batch": 2.0 * sum(sizes), "core": 6.0 * sum(sizes),
               "floor": 8.0 * len(hops), "rtf": sum(rtf_weight(n) for n in sizes) * len(composes) * len(records),
               "latency": latency_weight(args.latency_tvf_s) * len(lat_composes),
               "viz": rtf_weight(3) * len(VIZ_MODES) * len(args.viz_compose.split(",")) * args.viz_repeat}
    perf_base.BAR = Progress("perf", sum(weights[p] for p in parts)).guard()
    with tempfile.TemporaryDirectory(prefix="uav_perf_") as tmpdir:
        tmp = Path(args.keep).resolve() if args.keep else Path(tmpdir)
        tmp.mkdir(parents=True, exist_ok=True)
        if "platform" in parts:
            with Work(weights["platform"], "platform"):
                res["platform"] = part_platform(args.platform_s)
        if "batch" in parts:
            with Work(weights["batch"], "batch simulator"):
                res["batch"] = part_batch(sizes, tmp)
        if "core" in parts:
            with Work(weights["core"], "core calls"):
                res["core"] = part_core(sizes, tmp)
        if "floor" in parts:
            with Work(weights["floor"], "rclpy floor"):
                res["floor"] = part_floor(hops, tmp, args.domain + 2, args.round_trips)
        if "rtf" in parts:
            res["rtf"] = part_rtf(sizes, records, tmp, args.domain, composes)
        if "latency" in parts:
            res["latency"] = part_latency(tmp, args.domain + 1, args.latency_tvf_s, args.latency_record, lat_composes)
        if "viz" in parts:
            res["viz"] = part_viz(tmp, args.domain, args.viz_compose.split(","), args.viz_repeat)
        res["ratio_graph_step_to_floor"] = ratios(res)
    perf_base.BAR.close("done")
    res["bench_wall_s"] = time.perf_counter() - t_start
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2, default=float))
    print(f"\n[perf] {res['bench_wall_s']:.0f} s; written {args.out}")


if __name__ == "__main__":
    main()
