"""bench/perf.py parts floor and platform: bare rclpy round trips through rings of processes; the machine alone."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from perf_base import PROBE, pct, print_table, ros_env


# ----------------------------------------------------------------------------- part: floor
def part_floor(hops_list: list[int], tmp: Path, domain: int, count: int) -> dict:
    out: dict = {}
    for hops in hops_list:
        print(f"[perf] floor: ring of {hops} hops ({hops - 1} echo process{'es' if hops > 2 else ''}) ...", flush=True)
        env = ros_env(domain)
        topics = [f"/perf/hop{i}" for i in range(hops)]
        echoes = []
        try:
            for i in range(hops - 1):
                echoes.append(subprocess.Popen([sys.executable, str(PROBE), "echo", "--in", topics[i], "--out",
                                                topics[i + 1]], env=env, stdout=subprocess.PIPE, text=True))
            for e in echoes:
                e.stdout.readline()
            result = tmp / f"ring{hops}.json"
            subprocess.run([sys.executable, str(PROBE), "ping", "--out-topic", topics[0], "--in-topic",
                            topics[hops - 1], "--count", str(count), "--json", str(result)], env=env, check=True,
                           timeout=300)
        finally:
            for e in echoes:
                e.send_signal(signal.SIGTERM)
            for e in echoes:
                try:
                    e.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    e.kill()
        d = json.loads(result.read_text())
        rtt_ms = np.array(d["rtt_ns"]) / 1e6
        out[f"hops{hops}"] = {"hops": hops, "round_trips": len(rtt_ms), "lost": d["lost"],
                              "p50_ms": pct(rtt_ms, 50), "p99_ms": pct(rtt_ms, 99),
                              "max_ms": float(rtt_ms.max()) if len(rtt_ms) else float("nan"),
                              "per_hop_p50_ms": pct(rtt_ms, 50) / hops}
    print_table("Floor: bare rclpy Odometry round trips through a ring of processes (Fast DDS, control QoS, "
                "back to back)", ["hops", "round trips", "p50 ms", "p99 ms", "max ms", "p50 per hop ms", "lost"],
                [[v["hops"], v["round_trips"], f"{v['p50_ms']:.3f}", f"{v['p99_ms']:.3f}", f"{v['max_ms']:.2f}",
                  f"{v['per_hop_p50_ms']:.3f}", v["lost"]] for v in out.values()])
    return out


# ----------------------------------------------------------------------------- part: platform
def part_platform(seconds: float, dt: float = 0.02) -> dict:
    """What the machine itself does to a periodic task, with no ROS and nothing else of ours running.

    ``sleep``: a plain Python loop sleeping to the next multiple of dt: lateness of each
    wake-up. ``busy``: a loop reading the clock back to back: gaps > 1 ms are time the
    process did not run (preempted, or the virtual CPU descheduled).
    """
    print(f"[perf] platform: {seconds:.0f} s sleep loop at dt = {dt * 1e3:.0f} ms, then {seconds:.0f} s busy loop ...",
          flush=True)
    late = []
    t_next = time.monotonic() + dt
    for _ in range(int(seconds / dt)):
        time.sleep(max(0.0, t_next - time.monotonic()))
        late.append((time.monotonic() - t_next) * 1e3)
        t_next += dt
    late_ms = np.array(late)
    gaps = []
    t_end = time.monotonic() + seconds
    last = time.monotonic()
    while last < t_end:
        now = time.monotonic()
        if now - last > 1e-3:
            gaps.append((now - last) * 1e3)
        last = now
    gaps_ms = np.array(gaps or [0.0])
    out = {"sleep": {"wakeups": len(late_ms), "p50_ms": pct(late_ms, 50), "p99_ms": pct(late_ms, 99),
                     "max_ms": float(late_ms.max()), "over_5ms": int(np.sum(late_ms > 5)),
                     "over_10ms": int(np.sum(late_ms > 10))},
           "busy": {"seconds": seconds, "gaps_over_1ms": len(gaps), "gaps_over_10ms": int(np.sum(gaps_ms > 10)),
                    "max_gap_ms": float(gaps_ms.max()), "lost_s": float(gaps_ms.sum() / 1e3) if gaps else 0.0,
                    "lost_pct": float(gaps_ms.sum() / 1e3 / seconds * 100) if gaps else 0.0}}
    s, b = out["sleep"], out["busy"]
    print_table(f"Platform: a bare Python loop, no ROS (sleep to the next {dt * 1e3:.0f} ms tick; busy clock reads)",
                ["loop", "samples", "p50 ms", "p99 ms", "max ms", "> 5 ms", "> 10 ms", "lost"],
                [["sleep (lateness)", s["wakeups"], f"{s['p50_ms']:.2f}", f"{s['p99_ms']:.2f}", f"{s['max_ms']:.1f}",
                  s["over_5ms"], s["over_10ms"], ""],
                 ["busy (gaps > 1 ms)", b["gaps_over_1ms"], "", "", f"{b['max_gap_ms']:.1f}", "",
                  b["gaps_over_10ms"], f"{b['lost_pct']:.1f} % of {seconds:.0f} s"]])
    return out
