"""bench/perf.py's process monitor (psutil) and one monitored scripts/run_scenario.sh run (run_graph)."""
from __future__ import annotations

import re
import resource
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Optional


import psutil
from perf_base import DONE_RE, PLANT_T_RE, REPO, Work, ros_env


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
    """Polls every descendant of a pid (psutil): RSS, peak RSS, threads, user+system CPU (and PSS every ~1 s).

    Peak RSS is the kernel's high-water mark VmHWM where psutil's platform gives it (Linux: read from
    /proc/<pid>/status, which psutil does not expose), else the largest RSS sampled.
    """

    def __init__(self, root: int, period: float = 0.2, pss_every: int = 5,
                 start_marker: Optional[Path] = None) -> None:
        self.root, self.period, self.pss_every = root, period, pss_every
        self.start_marker = start_marker
        self.procs: dict[int, dict] = {}
        self.max_rss_sum_kb = 0
        self.max_pss_sum_kb = 0
        self.cpu_at_start: Optional[dict[int, float]] = None   # CPU s per pid when the plant began stepping
        self._handles: dict[int, psutil.Process] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> "Monitor":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()

    def descendants(self) -> list[psutil.Process]:
        try:
            found = psutil.Process(self.root).children(recursive=True)
        except psutil.Error:
            return []
        out = []
        for p in found:          # keep one handle per pid (psutil caches what it read once, e.g. create time)
            out.append(self._handles.setdefault(p.pid, p))
        return out

    def _run(self) -> None:
        i = 0
        while not self._stop.is_set():
            self.sample(with_pss=i % self.pss_every == 1)
            i += 1
            self._stop.wait(self.period)

    @staticmethod
    def _hwm_kb(p: psutil.Process, rss_kb: int) -> int:
        try:
            for line in Path(f"/proc/{p.pid}/status").read_text().splitlines():
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
        except (OSError, ValueError, IndexError):
            pass
        return rss_kb

    def sample(self, with_pss: bool = False) -> None:
        rss_sum = pss_sum = 0
        for p in self.descendants():
            try:
                with p.oneshot():
                    info = self.procs.get(p.pid)
                    if info is None:
                        info = self.procs[p.pid] = {"label": "", "rss_kb": 0, "hwm_kb": 0, "threads": 0,
                                                    "cpu_s": 0.0}
                    if node_kind(info["label"]) not in NODE_KINDS:   # run_<node>.sh execs the node: look again
                        info["label"] = label_of(p.cmdline())
                    rss = p.memory_info().rss // 1024
                    cpu = p.cpu_times()
                    info["rss_kb"] = max(info["rss_kb"], rss)
                    info["hwm_kb"] = max(info["hwm_kb"], self._hwm_kb(p, rss))
                    info["threads"] = max(info["threads"], p.num_threads())
                    info["cpu_s"] = cpu.user + cpu.system
                rss_sum += rss
                if with_pss:
                    pss_sum += p.memory_full_info().pss // 1024
            except (psutil.Error, OSError, ValueError):
                continue
        self.max_rss_sum_kb = max(self.max_rss_sum_kb, rss_sum)
        if with_pss:
            self.max_pss_sum_kb = max(self.max_pss_sum_kb, pss_sum)
        if self.cpu_at_start is None and self.start_marker is not None:
            try:
                if re.search(r"\bt = +0\.00 s", self.start_marker.read_text()):
                    self.cpu_at_start = {p: v["cpu_s"] for p, v in self.procs.items()}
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
        k["cpu_s"] += v["cpu_s"]
        k["cpu_stepping_s"] += v["cpu_s"] - start.get(pid, 0.0)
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
