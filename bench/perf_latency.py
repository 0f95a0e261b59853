"""bench/perf.py part latency: realtime odom -> wheel_torques latency (bench/probe.py) and missed deadlines."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from perf_base import PROBE, Work, latency_weight, make_scenario, pct, print_table, ros_env
from perf_monitor import run_graph


# ----------------------------------------------------------------------------- part: latency
def part_latency(tmp: Path, domain: int, tvf_s: float, record: bool, composes: list[str]) -> dict:
    return {c: _latency(tmp, domain, tvf_s, record, c) for c in composes}


def _latency(tmp: Path, domain: int, tvf_s: float, record: bool, compose: str) -> dict:
    config = make_scenario(tmp, 3, tvf_s=tvf_s)
    out_json = tmp / f"latency_probe_{compose}.json"
    print(f"[perf] latency: realtime, N = 3, tvf {tvf_s:g} s, {'with' if record else 'without'} recording, "
          f"compose {compose} ...", flush=True)
    probe = subprocess.Popen([sys.executable, str(PROBE), "latency", "--robot", "ugv1", "--out", str(out_json)],
                             env=ros_env(domain), stdout=subprocess.PIPE, text=True)
    try:
        probe.stdout.readline()                    # "ready"
        with Work(latency_weight(tvf_s), f"latency, realtime, compose {compose}") as w:
            run = run_graph(config, tmp / f"latency_run_{compose}", domain, record, mode="realtime", compose=compose,
                            work=w, expect_sim_s=tvf_s + 8.14)
    finally:
        probe.send_signal(signal.SIGTERM)
        try:
            probe.wait(timeout=15)
        except subprocess.TimeoutExpired:
            probe.kill()
    if "error" in run or not out_json.exists():
        print(f"[perf]   failed: {run.get('error', 'no probe output')}")
        return {"run": run}
    data = json.loads(out_json.read_text())
    dt_ns = int(round(0.02 * 1e9))
    odom = {s: t for s, t in data["odom"]}
    torques: dict[int, int] = {}
    for s, t in data["torques"]:
        torques.setdefault(s, t)                   # first torques of that stamp
    # Latency from the DDS source timestamps (publishers' write times, one system clock):
    # what the graph does, whenever the probe itself wakes up.
    odom_src = {s: t for s, t in data["odom_src"]}
    torques_src: dict[int, int] = {}
    for s, t in data["torques_src"]:
        torques_src.setdefault(s, t)
    lat_ms = np.array([(torques_src[s] - odom_src[s]) / 1e6 for s in sorted(odom_src) if s in torques_src])
    warm = np.array([(torques_src[s] - odom_src[s]) / 1e6 for s in sorted(odom_src)
                     if s in torques_src and s >= 5_000_000_000])
    lat_recv_ms = np.array([(torques[s] - odom[s]) / 1e6 for s in sorted(odom) if s in torques])
    stamps = np.array(sorted(odom))
    recv = np.array([odom[s] for s in stamps])
    stamp_gaps = int(np.sum(np.diff(stamps) > 1.5 * dt_ns)) if len(stamps) > 1 else 0
    recv_gap_ms = np.diff(recv) / 1e6
    res = {"n": 3, "dt_s": 0.02, "record": record, "compose": compose, "steps_with_both": int(len(lat_ms)), "odom": len(odom),
           "odom_without_torques": int(sum(1 for s in odom if s not in torques)),
           "p50_ms": pct(lat_ms, 50), "p90_ms": pct(lat_ms, 90), "p99_ms": pct(lat_ms, 99),
           "max_ms": float(lat_ms.max()) if len(lat_ms) else float("nan"),
           "over_dt": int(np.sum(lat_ms > 20.0)), "over_5ms": int(np.sum(lat_ms > 5.0)),
           "odom_stamp_gaps_over_1.5dt": stamp_gaps,
           "odom_receive_gaps_over_1.5dt": int(np.sum(recv_gap_ms > 30.0)),
           "odom_receive_gap_p99_ms": pct(recv_gap_ms, 99),
           "odom_receive_gap_max_ms": float(recv_gap_ms.max()) if len(recv_gap_ms) else float("nan"),
           "by_probe_receive_times": {"p50_ms": pct(lat_recv_ms, 50), "p99_ms": pct(lat_recv_ms, 99),
                                      "max_ms": float(lat_recv_ms.max()) if len(lat_recv_ms) else float("nan")},
           "after_5s": {"steps": int(len(warm)), "p50_ms": pct(warm, 50), "p99_ms": pct(warm, 99),
                        "max_ms": float(warm.max()) if len(warm) else float("nan"), "over_dt": int(np.sum(warm > 20.0)),
                        "over_5ms": int(np.sum(warm > 5.0))},
           "plant_rtf": run.get("rtf"), "cpu_s": run.get("cpu_s"), "run": run}
    w = res["after_5s"]
    print_table(f"Realtime mode, N = 3, dt = 20 ms, compose {compose}: ugv1 odom -> wheel_torques (DDS source "
                "timestamps of the two publishers, matched by header stamp)",
                ["steps", "p50 ms", "p90 ms", "p99 ms", "max ms", "> dt", "> 5 ms", "no torques",
                 "stamp gaps", "recv gaps > 30 ms", "recv gap max ms", "plant RTF"],
                [[f"all {res['steps_with_both']}", f"{res['p50_ms']:.2f}", f"{res['p90_ms']:.2f}",
                  f"{res['p99_ms']:.2f}", f"{res['max_ms']:.1f}", res["over_dt"], res["over_5ms"],
                  res["odom_without_torques"], stamp_gaps, res["odom_receive_gaps_over_1.5dt"],
                  f"{res['odom_receive_gap_max_ms']:.1f}", f"{run['rtf']:.3f}"],
                 [f"t >= 5 s {w['steps']}", f"{w['p50_ms']:.2f}", "", f"{w['p99_ms']:.2f}", f"{w['max_ms']:.1f}",
                  w["over_dt"], w["over_5ms"], "", "", "", "", ""]])
    r = res["by_probe_receive_times"]
    print("  > dt: steps whose latency exceeds dt (missed deadline); stamp gaps: odom stamps more than 1.5 dt apart "
          "(lost steps);\n  recv gaps: odom arrivals at the probe more than 1.5 dt apart (late plant ticks); plant "
          "RTF < 1: the plant's wall-clock timer fell behind;\n  the same latency from the probe's receive times: "
          f"p50 {r['p50_ms']:.2f} ms, p99 {r['p99_ms']:.2f} ms, max {r['max_ms']:.1f} ms")
    return res
