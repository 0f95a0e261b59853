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
  from /proc/<pid>/stat), peak RSS per process (VmHWM) and peak of the summed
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
import datetime as _dt
import json
import math
import os
import platform
import re
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "uav_ugv_formation"))
sys.path.insert(0, str(REPO / "bench"))
from progress import Progress  # noqa: E402
PROBE = REPO / "bench" / "probe.py"
BASE_CONFIG = REPO / "config" / "sim_case2.yaml"
TICK = os.sysconf("SC_CLK_TCK")
PAGE_KB = os.sysconf("SC_PAGE_SIZE") // 1024
DONE_RE = re.compile(r"done: (\d+) steps, ([0-9.]+) s simulated in ([0-9.]+) s wall")
PLANT_T_RE = re.compile(rb"t = +([0-9.]+) s")
BAR: Optional[Progress] = None      # set by main()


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
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem_kb = 0
    try:
        mem_kb = int(Path("/proc/meminfo").read_text().split()[1])
    except (OSError, IndexError, ValueError):
        pass
    return {"nproc": os.cpu_count(), "cpu": model, "mem_gib": round(mem_kb / 2**20, 1),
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


# ----------------------------------------------------------------------------- process monitor
def label_of(cmdline: list[str]) -> str:
    """What a descendant process of run_scenario.sh is, from its command line."""
    if not cmdline:
        return "?"
    exe = Path(cmdline[0]).name
    if exe.startswith("python"):
        if len(cmdline) > 2 and cmdline[1] == "-m":          # the supervisor: python -m ...cli.run_scenario
            return cmdline[2].rsplit(".", 1)[-1] + " (supervisor)"
        script = Path(cmdline[1]).name if len(cmdline) > 1 else "python"
        ns = next((a.split(":=/", 1)[1] for a in cmdline if a.startswith("__ns:=/")), "")
        return f"{ns}/{script}" if ns else script
    if exe in ("bash", "sh"):
        return "bash " + (Path(cmdline[1]).name if len(cmdline) > 1 else "")
    return exe


NODE_KINDS = ("ugv_plant", "quadrotor_leader", "efd_shape_broadcaster", "formation_controller",
              "torque_controller", "recorder", "composed", "formation_visualizer", "foxglove_bridge")


def node_kind(label: str) -> str:
    return label.rsplit("/", 1)[-1]


class Monitor:
    """Polls every descendant of a pid: VmRSS, VmHWM, threads, utime+stime (and PSS every ~1 s)."""

    def __init__(self, root: int, period: float = 0.2, pss_every: int = 5,
                 start_marker: Optional[Path] = None) -> None:
        self.root, self.period, self.pss_every = root, period, pss_every
        self.start_marker = start_marker
        self.procs: dict[int, dict] = {}
        self.max_rss_sum_kb = 0
        self.max_pss_sum_kb = 0
        self.cpu_at_start: Optional[dict[int, int]] = None   # ticks per pid when the plant began stepping
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> "Monitor":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()

    def descendants(self) -> list[int]:
        children: dict[int, list[int]] = {}
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            ppid = int(stat[stat.rindex(")") + 2:].split()[1])
            children.setdefault(ppid, []).append(int(entry))
        out, todo = [], [self.root]
        while todo:
            p = todo.pop()
            for c in children.get(p, []):
                out.append(c)
                todo.append(c)
        return out

    def _run(self) -> None:
        i = 0
        while not self._stop.is_set():
            self.sample(with_pss=i % self.pss_every == 1)
            i += 1
            self._stop.wait(self.period)

    def sample(self, with_pss: bool = False) -> None:
        rss_sum = pss_sum = 0
        for pid in self.descendants():
            try:
                status = Path(f"/proc/{pid}/status").read_text()
                stat = Path(f"/proc/{pid}/stat").read_text()
                info = self.procs.get(pid)
                if info is None:
                    info = self.procs[pid] = {"label": "", "rss_kb": 0, "hwm_kb": 0, "threads": 0, "cpu_ticks": 0}
                if node_kind(info["label"]) not in NODE_KINDS:   # run_<node>.sh execs the node: look again
                    cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                    info["label"] = label_of([c.decode(errors="replace") for c in cmd if c])
                fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
                rss = int(fields.get("VmRSS", "0 kB").split()[0])
                info["rss_kb"] = max(info["rss_kb"], rss)
                info["hwm_kb"] = max(info["hwm_kb"], int(fields.get("VmHWM", "0 kB").split()[0]))
                info["threads"] = max(info["threads"], int(fields.get("Threads", "0")))
                rest = stat[stat.rindex(")") + 2:].split()
                info["cpu_ticks"] = int(rest[11]) + int(rest[12])      # utime + stime
                rss_sum += rss
                if with_pss:
                    for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
                        if line.startswith("Pss:"):
                            pss_sum += int(line.split()[1])
                            break
            except (OSError, ValueError, IndexError):
                continue
        self.max_rss_sum_kb = max(self.max_rss_sum_kb, rss_sum)
        if with_pss:
            self.max_pss_sum_kb = max(self.max_pss_sum_kb, pss_sum)
        if self.cpu_at_start is None and self.start_marker is not None:
            try:
                if re.search(r"\bt = +0\.00 s", self.start_marker.read_text()):
                    self.cpu_at_start = {p: v["cpu_ticks"] for p, v in self.procs.items()}
            except OSError:
                pass


def run_graph(config: Path, out: Path, domain: int, record: bool, mode: str = "lockstep",
              compose: str = "none", extra: tuple[str, ...] = (), work: Optional[Work] = None,
              expect_sim_s: float = 13.16) -> dict:
    """One scripts/run_scenario.sh run under the monitor (``extra``: more run_scenario options)."""
    cmd = [str(REPO / "scripts" / "run_scenario.sh"), str(config), "--out", str(out), "--quiet", "--mode", mode]
    cmd += ["--compose", compose]          # explicit: run_scenario's default (auto) composes above 8 robots
    cmd += list(extra)
    if not record:
        cmd.append("--no-record")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out.mkdir(parents=True, exist_ok=True)
    console = out / "run_scenario.out"
    plant_log = out / "logs" / "ugv_plant.log"
    stalled = ""
    t0 = time.perf_counter()
    with open(console, "w") as con:
        proc = subprocess.Popen(cmd, env=ros_env(domain), stdout=con, stderr=subprocess.STDOUT, text=True)
    try:
        with Monitor(proc.pid, pss_every=5 if mode == "lockstep" else 10**9, start_marker=plant_log) as mon:
            while proc.poll() is None:
                time.sleep(1.0)
                try:
                    text = plant_log.read_text()
                    late = re.search(r"step \d+: no command from .*", text)
                except OSError:
                    text, late = "", None
                if work is not None:          # the plant's last progress line: simulated time so far
                    ts = PLANT_T_RE.findall(text.encode())
                    work.fraction(float(ts[-1]) / expect_sim_s if ts else 0.0)
                if late and not stalled:       # a robot's loop is broken: lockstep would crawl at step_timeout_s
                    stalled = late.group(0)
                    proc.send_signal(signal.SIGTERM)
    finally:
        if proc.poll() is None:       # interrupted: let the wrapper stop its graph (SIGTERM: SIGINT may be ignored)
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
    output = console.read_text()
    if stalled:
        output = f"stalled, stopped: {stalled}\n" + output
    total_wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    res: dict = {"returncode": proc.returncode, "total_wall_s": total_wall, "cpu_s": cpu}
    m = DONE_RE.search(plant_log.read_text()) if plant_log.exists() else None
    if stalled:
        res["stalled"] = stalled
    failed = proc.returncode != 0 or m is None or bool(stalled)
    if failed:
        res["error"] = output[-2000:]
        steps = 1
    else:
        steps, sim_s, wall_s = int(m.group(1)), float(m.group(2)), float(m.group(3))
        res.update(steps=steps, sim_s=sim_s, wall_s=wall_s, rtf=sim_s / wall_s, ms_per_step=1e3 * wall_s / steps)
    nodes = {p: v for p, v in mon.procs.items() if node_kind(v["label"]) in NODE_KINDS}
    kinds: dict[str, dict] = {}
    start = mon.cpu_at_start or {}
    for pid, v in nodes.items():
        k = kinds.setdefault(node_kind(v["label"]), {"count": 0, "cpu_s": 0.0, "cpu_stepping_s": 0.0,
                                                     "hwm_kb": [], "threads": 0})
        k["count"] += 1
        k["cpu_s"] += v["cpu_ticks"] / TICK
        k["cpu_stepping_s"] += (v["cpu_ticks"] - start.get(pid, 0)) / TICK
        k["hwm_kb"].append(v["hwm_kb"])
        k["threads"] = max(k["threads"], v["threads"])
    for k in kinds.values():
        hwm = k.pop("hwm_kb")
        k["peak_rss_mib_max"] = max(hwm) / 1024
        k["peak_rss_mib_sum"] = sum(hwm) / 1024
    res.update(processes_observed=len(mon.procs), node_processes=len(nodes), by_node=kinds,
               cpu_nodes_stepping_s=sum(k["cpu_stepping_s"] for k in kinds.values()) if start else None,
               peak_rss_sum_mib=mon.max_rss_sum_kb / 1024, peak_pss_sum_mib=mon.max_pss_sum_kb / 1024,
               sum_of_process_peaks_mib=sum(v["hwm_kb"] for v in nodes.values()) / 1024)
    if not failed:
        res["cpu_ms_per_step"] = 1e3 * (res["cpu_nodes_stepping_s"] or cpu) / steps
    return res


# ----------------------------------------------------------------------------- part: rtf
def rec_label(r: dict) -> str:
    return ("yes" if r["record"] else "no") + ("" if r.get("compose", "none") == "none" else f", {r['compose']}")


def part_rtf(sizes: list[int], records: list[bool], tmp: Path, domain: int, composes: list[str]) -> dict:
    out: dict = {}
    for n in sizes:
        config = make_scenario(tmp, n)
        for compose in composes:
            for rec in records:
                key = f"N{n}_{'record' if rec else 'norecord'}" + ("" if compose == "none" else f"_compose_{compose}")
                print(f"[perf] rtf: N = {n}, {'with' if rec else 'without'} recording, compose {compose} ...",
                      flush=True)
                with Work(rtf_weight(n), f"rtf N = {n}, {'rec' if rec else 'no rec'}, compose {compose}") as w:
                    r = run_graph(config, tmp / key, domain, rec, compose=compose, work=w)
                out[key] = {"n": n, "record": rec, "compose": compose, **r}
                if "error" in r:
                    print(f"[perf]   failed (status {r['returncode']}):\n{r['error']}")
                else:
                    print(f"[perf]   RTF {r['rtf']:.2f}, {r['ms_per_step']:.1f} ms/step, "
                          f"{r['total_wall_s']:.0f} s total")
    rows = []
    for r in out.values():
        if "error" in r:
            why = "stalled" if r.get("stalled") else f"failed ({r['returncode']})"
            rows.append([r["n"], rec_label(r), why, "", "", "", "", f"{r['total_wall_s']:.0f}",
                         f"{r.get('node_processes', '')} ({r.get('processes_observed', '')})", f"{r['cpu_s']:.1f}",
                         "", f"{r.get('peak_rss_sum_mib', 0):.0f}", f"{r.get('peak_pss_sum_mib', 0):.0f}"])
            continue
        rows.append([r["n"], rec_label(r), r["steps"], f"{r['sim_s']:.2f}", f"{r['wall_s']:.1f}",
                     f"{r['rtf']:.2f}", f"{r['ms_per_step']:.1f}", f"{r['total_wall_s']:.0f}",
                     f"{r['node_processes']} ({r['processes_observed']})",
                     f"{r['cpu_s']:.1f}", f"{r['cpu_ms_per_step']:.1f}", f"{r['peak_rss_sum_mib']:.0f}",
                     f"{r['peak_pss_sum_mib']:.0f}"])
    print_table("Lockstep graph (scripts/run_scenario.sh --quiet): real-time factor = simulated s / wall s of the "
                "plant's stepping",
                ["N", "rec", "steps", "sim s", "wall s", "RTF", "ms/step", "run s", "nodes (all procs)", "CPU s",
                 "CPU ms/step", "peak ΣRSS MiB", "peak ΣPSS MiB"], rows)
    print("  run s: whole run_scenario.sh incl. start-up and shutdown; CPU s: getrusage(RUSAGE_CHILDREN) of it "
          "(all processes, start-up included);\n  CPU ms/step: CPU of the node processes while the plant stepped "
          "(/proc/<pid>/stat) / steps; ΣRSS, ΣPSS: peak of the sum over live processes")
    for r in out.values():
        if r.get("stalled"):
            print(f"  N = {r['n']} ({rec_label(r)}) stalled, stopped: {r['stalled']}")
    rows = []
    for r in out.values():
        if "error" in r:
            continue
        for kind, k in sorted(r["by_node"].items()):
            rows.append([r["n"], rec_label(r), kind, k["count"], f"{k['cpu_s']:.1f}",
                         f"{1e3 * k['cpu_stepping_s'] / r['steps'] / k['count']:.2f}",
                         f"{k['peak_rss_mib_max']:.0f}", f"{k['peak_rss_mib_sum']:.0f}", k["threads"]])
    print_table("Per node kind: CPU (whole life) and CPU per step per process while stepping; peak RSS (VmHWM)",
                ["N", "rec", "node", "procs", "CPU s", "CPU ms/step/proc", "peak RSS MiB/proc", "Σ peak RSS MiB",
                 "threads"], rows)
    return out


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


# ----------------------------------------------------------------------------- part: viz
class FoxgloveClient:
    """A Foxglove WebSocket client in a thread: subscribes to every advertised channel, counts what arrives."""

    def __init__(self, port: int) -> None:
        self.port = port
        self.messages = 0
        self.bytes = 0
        self.channels: set[int] = set()
        self.error = ""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> "FoxgloveClient":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=10)

    def _run(self) -> None:
        import websocket
        ws = None
        while ws is None and not self._stop.is_set():
            try:
                ws = websocket.create_connection(f"ws://127.0.0.1:{self.port}", subprotocols=["foxglove.sdk.v1"],
                                                 timeout=0.5)
            except (OSError, websocket.WebSocketException):
                self._stop.wait(0.2)
        while ws is not None and not self._stop.is_set():
            try:
                opcode, frame = ws.recv_data()
            except websocket.WebSocketTimeoutException:
                continue
            except (OSError, websocket.WebSocketException) as exc:     # the bridge stopped at the end of the run
                self.error = str(exc)
                break
            if opcode == websocket.ABNF.OPCODE_TEXT:
                op = json.loads(frame)
                if op.get("op") == "advertise":
                    new = [c["id"] for c in op["channels"] if c["id"] not in self.channels]
                    self.channels.update(new)
                    if new:
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": c, "channelId": c}
                                                                                 for c in new]}))
            elif opcode == websocket.ABNF.OPCODE_BINARY and frame[:1] == b"\x01":
                self.messages += 1
                self.bytes += len(frame) - 13
        if ws is not None:
            ws.close()


VIZ_MODES = (("none", False), ("tf", False), ("all", False), ("all", True))


def part_viz(tmp: Path, domain: int, composes: list[str], repeat: int = 1) -> dict:
    """Each (compose, mode) run ``repeat`` times, the modes interleaved (load drifts); medians in the table."""
    config = make_scenario(tmp, 3)
    out: dict = {}
    for rep, compose, (viz, bridge) in ((r, c, m) for r in range(repeat) for c in composes for m in VIZ_MODES):
        key = f"viz_{viz}{'_bridge' if bridge else ''}_compose_{compose}_run{rep + 1}"
        what = f"viz {viz}{' + foxglove bridge and a client' if bridge else ''}, compose {compose}"
        print(f"[perf] viz: N = 3, recorded, --viz {viz}{' --foxglove' if bridge else ''}, compose {compose} ...",
              flush=True)
        extra: tuple[str, ...] = ("--viz", viz)
        client = None
        if bridge:
            import socket
            with socket.socket() as sock:
                sock.bind(("127.0.0.1", 0))
                port = sock.getsockname()[1]
            extra += ("--foxglove", "--foxglove-port", str(port))
            client = FoxgloveClient(port)
            client.__enter__()
        try:
            with Work(rtf_weight(3), what) as w:
                r = run_graph(config, tmp / key, domain, True, compose=compose, extra=extra, work=w)
        finally:
            if client is not None:
                client.__exit__(None, None, None)
        res = {"viz": viz, "bridge": bridge, "compose": compose, "run": rep + 1, **r}
        mcap = tmp / key / "bag" / "bag_0.mcap"
        if "error" not in r and mcap.exists():
            res["bag_bytes"] = mcap.stat().st_size
            res["bag_kib_per_sim_s"] = mcap.stat().st_size / 1024 / r["sim_s"]
            for kind in ("formation_visualizer", "foxglove_bridge", "composed"):
                k = r["by_node"].get(kind)
                if k:
                    res[f"{kind}_cpu_ms_per_step"] = 1e3 * k["cpu_stepping_s"] / r["steps"] / k["count"]
                    res[f"{kind}_cpu_s"] = k["cpu_s"]
        if client is not None:
            res["client"] = {"messages": client.messages, "bytes": client.bytes, "channels": len(client.channels)}
        out[key] = res
        if "error" in r:
            print(f"[perf]   failed (status {r['returncode']}):\n{r['error']}")
        else:
            print(f"[perf]   RTF {r['rtf']:.2f}, bag {res.get('bag_kib_per_sim_s', float('nan')):.0f} KiB per "
                  f"simulated s" + (f", client got {client.messages} messages" if client else ""), flush=True)
    rows = []
    summary: dict = {}
    for compose, (viz, bridge) in ((c, m) for c in composes for m in VIZ_MODES):
        runs = [r for r in out.values() if (r["compose"], r["viz"], r["bridge"]) == (compose, viz, bridge)]
        ok = [r for r in runs if "error" not in r]
        med = {k: float(np.median([r.get(k, float("nan")) for r in ok])) if ok else float("nan")
               for k in ("rtf", "cpu_ms_per_step", "formation_visualizer_cpu_ms_per_step",
                         "foxglove_bridge_cpu_ms_per_step", "bag_kib_per_sim_s")}
        clients = [r["client"] for r in ok if "client" in r]
        summary[f"{compose}_{viz}{'_bridge' if bridge else ''}"] = {"runs": len(runs), "ok": len(ok), **med,
                                                                    "rtf_all": [r["rtf"] for r in ok]}
        rows.append([compose, viz, "yes" if bridge else "no", f"{len(ok)}/{len(runs)}", f"{med['rtf']:.2f}",
                     " ".join(f"{r['rtf']:.2f}" for r in ok), f"{med['cpu_ms_per_step']:.2f}",
                     f"{med['formation_visualizer_cpu_ms_per_step']:.2f}",
                     f"{med['foxglove_bridge_cpu_ms_per_step']:.2f}", f"{med['bag_kib_per_sim_s']:.0f}",
                     (f"{int(np.median([c['messages'] for c in clients]))} / "
                      f"{np.median([c['bytes'] for c in clients]) / 2**20:.1f} MiB") if clients else ""])
    out["summary"] = summary
    print_table("3-D view and live bridge, N = 3, lockstep, recorded (run_scenario.sh --viz V [--foxglove]); "
                "medians over runs",
                ["compose", "--viz", "bridge", "ok", "RTF", "RTF each run", "CPU ms/step (all)",
                 "visualizer CPU ms/step", "bridge CPU ms/step", "bag KiB/sim s", "client got"], rows)
    print("  --viz none: no visualizer (the graph without the 3-D view);\n  bridge: run_scenario.sh --foxglove with one WebSocket client subscribed to every channel; "
          "visualizer/bridge CPU: their process (compose none)")
    return out


def rtf_weight(n: int) -> float:
    """Estimated seconds of one lockstep perf run of n robots (start-up, stepping, shutdown)."""
    return 20.0 + 4.0 * n


def latency_weight(tvf_s: float) -> float:
    return 25.0 + tvf_s + 8.14


# ----------------------------------------------------------------------------- part: batch
def part_batch(sizes: list[int], tmp: Path) -> dict:
    from uav_ugv_formation.core.scenario import load_scenario
    from uav_ugv_formation.core.sim import simulate
    out: dict = {}
    for n in sizes:
        sc = load_scenario(make_scenario(tmp, n))
        t0 = time.perf_counter()
        r = simulate(sc)
        wall = time.perf_counter() - t0
        steps = len(r.t)
        out[f"N{n}"] = {"n": n, "steps": steps, "wall_s": wall, "steps_per_s": steps / wall,
                        "ms_per_step": 1e3 * wall / steps, "rtf": steps * sc.dt / wall}
    print_table("Batch simulator (core.sim.simulate, one process, same scenarios)",
                ["N", "steps", "wall s", "steps/s", "ms/step", "RTF"],
                [[v["n"], v["steps"], f"{v['wall_s']:.2f}", f"{v['steps_per_s']:.0f}", f"{v['ms_per_step']:.2f}",
                  f"{v['rtf']:.1f}"] for v in out.values()])
    return out


# ----------------------------------------------------------------------------- part: core
class Timings:
    def __init__(self) -> None:
        self.ns: dict[str, list[int]] = {}

    def call(self, key: str, fn: Callable, *args):
        t0 = time.perf_counter_ns()
        r = fn(*args)
        self.ns.setdefault(key, []).append(time.perf_counter_ns() - t0)
        return r

    def median_us(self, key: str) -> float:
        v = self.ns.get(key)
        return statistics.median(v) / 1e3 if v else float("nan")


def instrumented_run(sc, conversions: bool) -> Timings:
    """The batch simulator's loop (core/sim.py simulate) with every core call timed; optionally
    the message conversions a node does per step, on the same data."""
    from uav_ugv_formation.core.formation import PHASE_DEPLOYMENT, PHASE_DONE
    from uav_ugv_formation.core.sim import leader_planar, next_task_time, sim_parts, step_time
    tm = Timings()
    if conversions:
        from nav_msgs.msg import Odometry
        from rclpy.serialization import deserialize_message, serialize_message
        from uav_ugv_msgs.msg import FormationShape, LeaderState as LeaderStateMsg, TrackingState
        from uav_ugv_formation.ros import convert as cv
        clock = cv.StepClock(sc.dt)
    dt = sc.dt
    parts = sim_parts(sc)                  # built as simulate() builds them
    leader, broadcaster, plant, loops, controllers = (parts.leader, parts.broadcaster, parts.plant, parts.loops,
                                                      parts.controllers)
    if conversions:                        # prebuilt once, as the shape broadcaster node does
        ipf_terms = cv.ipf_term_msgs(broadcaster.ipf.terms())
    for k in range(parts.max_steps):
        t = step_time(k, dt)
        ls = leader.state
        lp = leader_planar(ls)
        states = plant.state
        shape = tm.call("broadcaster.step", broadcaster.step, t, [s[:2] for s in states], lp.p, lp.psi)
        if shape.phase == PHASE_DONE:
            break
        ph = "deploy" if shape.phase == PHASE_DEPLOYMENT else "tvf"
        tm.ns.setdefault(f"broadcaster.step [{ph}]", []).append(tm.ns["broadcaster.step"][-1])
        if conversions:
            stamp = clock.stamp(k)
            smsg = tm.call("convert.shape_msg", cv.shape_msg, stamp, "map", shape, ipf_terms, broadcaster.ipf.degree,
                           broadcaster.ipf.max_curve_distance, sc.robot_names)
            data = tm.call("serialize FormationShape", serialize_message, smsg)
            tm.call("deserialize FormationShape", deserialize_message, data, FormationShape)
            tm.call("convert.shape_sample", cv.shape_sample, smsg)
            lmsg = tm.call("convert.leader_msg", cv.leader_msg, stamp, "map", ls)
            ldata = tm.call("serialize LeaderState", serialize_message, lmsg)
            tm.call("deserialize LeaderState", deserialize_message, ldata, LeaderStateMsg)
            tm.call("convert.leader_planar", cv.leader_planar, lmsg)
            tm.ns.setdefault("bytes FormationShape", []).append(len(data) * 1000)
            tm.ns.setdefault("bytes LeaderState", []).append(len(ldata) * 1000)
        taus = np.zeros((sc.n_robots, 2))
        for j, ctrl in enumerate(controllers):
            s = states[j]
            t0 = time.perf_counter_ns()
            out = ctrl.step(s[:3], lp, shape)
            ctrl.advance(dt)
            tm.ns.setdefault(f"FormationControllerCore.step+advance [{ph}]", []).append(time.perf_counter_ns() - t0)
            taus[j] = tm.call("RobustTorqueController.torques", loops[j].torques, np.array([out.v_c, out.w_c]),
                              s[3:5], dt)
            if conversions and j == 0:
                omsg = tm.call("convert.odometry", cv.odometry, stamp, sc.robot_names[j], s, sc.ugv.d)
                odata = tm.call("serialize Odometry", serialize_message, omsg)
                tm.call("deserialize Odometry", deserialize_message, odata, Odometry)
                q, vel = tm.call("convert.odometry_state", cv.odometry_state, omsg)
                tmsg = tm.call("convert.tracking_msg", cv.tracking_msg, stamp, "map", sc.robot_names[j], shape.phase,
                               q, vel, out)
                tdata = tm.call("serialize TrackingState", serialize_message, tmsg)
                tm.call("deserialize TrackingState", deserialize_message, tdata, TrackingState)
                tm.call("convert.cmd_vel", cv.cmd_vel, stamp, "ugv1/base_link", out.v_c, out.w_c)
                tm.call("convert.wheel_torques_msg", cv.wheel_torques_msg, stamp, "ugv1/base_link", taus[j],
                        np.zeros(2))
                tm.ns.setdefault("bytes Odometry", []).append(len(odata) * 1000)
                tm.ns.setdefault("bytes TrackingState", []).append(len(tdata) * 1000)
        tm.call(f"UGVPlant.step (N = {sc.n_robots})", plant.step, taus, dt)
        tm.call("leader.step", leader.step, next_task_time(shape, dt))
    return tm


def part_core(sizes: list[int], tmp: Path) -> dict:
    from uav_ugv_formation.core.scenario import load_scenario
    try:
        import rclpy  # noqa: F401
        have_ros = True
    except ImportError:
        have_ros = False
        print("[perf] core: rclpy not importable (source install/setup.bash): conversions skipped")
    per_n: dict[int, Timings] = {}
    for i, n in enumerate(sizes):
        per_n[n] = instrumented_run(load_scenario(make_scenario(tmp, n)), conversions=have_ros and i == 0)
    keys = ["leader.step", "broadcaster.step [deploy]", "broadcaster.step [tvf]",
            "FormationControllerCore.step+advance [deploy]", "FormationControllerCore.step+advance [tvf]",
            "RobustTorqueController.torques", "UGVPlant.step"]
    out: dict = {"median_us": {}, "calls": {}}
    rows = []
    for key in keys:
        row = [key.replace("UGVPlant.step", "UGVPlant.step (all N robots)")]
        for n, tm in per_n.items():
            k = key if key != "UGVPlant.step" else f"UGVPlant.step (N = {n})"
            v = tm.median_us(k)
            out["median_us"].setdefault(key, {})[n] = v
            out["calls"].setdefault(key, {})[n] = len(tm.ns.get(k, []))
            row.append(f"{v:.1f}")
        rows.append(row)
    print_table("Core call per control step, µs (median over every call of an instrumented batch run; per robot "
                "unless noted)", ["call"] + [f"N = {n}" for n in per_n], rows)
    first = per_n[sizes[0]]
    conv = [k for k in first.ns if k.startswith(("convert.", "serialize", "deserialize"))]
    out["conversions_us"] = {k: first.median_us(k) for k in conv}
    out["message_bytes"] = {k.split()[1]: int(first.median_us(k)) for k in first.ns if k.startswith("bytes")}
    if conv:
        print_table(f"Message conversion (ros/convert.py) and rclpy serialisation, µs (median, N = {sizes[0]})",
                    ["call", "µs"], [[k, f"{first.median_us(k):.1f}"] for k in conv])
        print("  message sizes (CDR bytes): " + ", ".join(f"{k} {v}" for k, v in out["message_bytes"].items()))
    return out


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
    global BAR
    BAR = Progress("perf", sum(weights[p] for p in parts)).guard()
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
    BAR.close("done")
    res["bench_wall_s"] = time.perf_counter() - t_start
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2, default=float))
    print(f"\n[perf] {res['bench_wall_s']:.0f} s; written {args.out}")


if __name__ == "__main__":
    main()
