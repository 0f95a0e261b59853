"""bench/perf.py's shared parts: paths, progress (Work), the machine, the scenarios, tables, run weights."""
from __future__ import annotations

import datetime as _dt
import math
import os
import platform
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np
import psutil
import yaml


REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "uav_ugv_formation"))
sys.path.insert(0, str(REPO / "bench"))
PROBE = REPO / "bench" / "probe.py"
BASE_CONFIG = REPO / "config" / "sim_case2.yaml"
DONE_RE = re.compile(r"done: (\d+) steps, ([0-9.]+) s simulated in ([0-9.]+) s wall")
PLANT_T_RE = re.compile(rb"t = +([0-9.]+) s")
BAR = None      # the Progress bar, set by perf.main()


class Work:
    """One unit of the benchmark's progress: ``weight`` (estimated seconds), fractions inside it."""

    def __init__(self, weight: float, what: str) -> None:
        self.weight, self.what = weight, what

    def __enter__(self) -> "Work":
        self.base = BAR.done if BAR is not None else 0.0
        self.fraction(0.0)
        return self

    def fraction(self, f: float) -> None:
        if BAR is not None:
            BAR.update(self.base + self.weight * min(max(f, 0.0), 1.0), self.what)

    def __exit__(self, *exc) -> None:
        self.fraction(1.0)


# ----------------------------------------------------------------------------- machine, scenarios
def machine() -> dict:
    """The machine: CPUs, CPU model (/proc/cpuinfo: psutil does not name it), memory (psutil), Python, RMW, date."""
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"nproc": os.cpu_count(), "cpu": model, "mem_gib": round(psutil.virtual_memory().total / 2**30, 1),
            "python": platform.python_version(), "platform": platform.platform(),
            "rmw": os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp (default)"),
            "date": _dt.datetime.now().astimezone().isoformat(timespec="seconds")}


def make_scenario(directory: Path, n: int, tvf_s: float = 5.0, tolerance_m: float = 0.5) -> Path:
    """Sec. 7.1 Case 2 with n robots on a ring of radius 14 m around (10, 20)."""
    d = yaml.safe_load(BASE_CONFIG.read_text())
    rng = np.random.default_rng(1000 + n)
    poses = []
    for i in range(n):
        a = 2.0 * math.pi * i / n + 0.3
        poses.append([round(10.0 + 14.0 * math.cos(a), 3), round(20.0 + 14.0 * math.sin(a), 3),
                      round(float(rng.uniform(-math.pi, math.pi)), 3)])
    d["name"] = f"perf_n{n}"
    d["description"] = f"bench/perf.py: Sec. 7.1 Case 2 shape, {n} robots on a 14 m ring"
    d["compare_with"] = "none"
    d["robots"] = {**d["robots"], "names": [f"ugv{i + 1}" for i in range(n)], "initial_poses": poses}
    d["deployment"] = {**d["deployment"], "tolerance_m": tolerance_m}
    d["tvf"] = {**d["tvf"], "duration_s": tvf_s}
    path = directory / f"perf_n{n}_tvf{tvf_s:g}.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


def pct(values, q: float) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q)) if len(values) else float("nan")


def ros_env(domain: int) -> dict:
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def print_table(title: str, header: list[str], rows: list[list[Any]]) -> None:
    cells = [[str(c) for c in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) if cells else len(h) for i, h in enumerate(header)]
    print(f"\n{title}")
    print("  " + " | ".join(h.rjust(w) for h, w in zip(header, widths)))
    print("  " + "-+-".join("-" * w for w in widths))
    for r in cells:
        print("  " + " | ".join(c.rjust(w) for c, w in zip(r, widths)))


def rtf_weight(n: int) -> float:
    """Estimated seconds of one lockstep perf run of n robots (start-up, stepping, shutdown)."""
    return 20.0 + 4.0 * n


def latency_weight(tvf_s: float) -> float:
    return 25.0 + tvf_s + 8.14
