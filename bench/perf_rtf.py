"""bench/perf.py part rtf: lockstep real-time factor of the whole graph (run_scenario.sh), CPU and memory per node."""
from __future__ import annotations

from pathlib import Path


from perf_base import Work, make_scenario, print_table, rtf_weight
from perf_monitor import run_graph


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
          "(psutil cpu_times) / steps; ΣRSS, ΣPSS: peak of the sum over live processes")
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
