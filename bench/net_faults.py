#!/usr/bin/env python3
"""Faults across 1 + 3 hosts on Sec. 7.1 Case 2 (issue #12): run them on the namespace test bed and print the table.

    sudo-less root: python bench/net_faults.py [--kinds links,restart,partial_cut] [--out DIR]
                    [--tvf-s S] [--from DIR]   # --from: print the table of runs made before (DIR/<kind>/figures.json)
    python bench/net_faults.py --table2 [--out DIR]     # Table 2, every robot hears the leader vs only ugv1

Each kind is one combined run (``testbed.campaign``); the table has one row per fault:
robots' commands during the outage, formation error during / after (max over the robots,
``testbed.analysis.formation_error``: distance to the reference built from the leader as it
was), recovery (the first fresh leader sample after the link returned; the time until the
error is back under 0.25 m for the 4 s after), the messages lost on the way to the ground
station's recorder (stamped during the outage: in the robot's own bag, not in the ground's), what the ground
recorder and the robots' own recorders hold. Figures go to DIR/<kind>/figures.json and
bench/results/net_faults.json.
"""
from __future__ import annotations

import argparse
import json
import random
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "uav_ugv_formation"))


def _fmt(x, unit: str = "", nd: int = 2) -> str:
    return "-" if x is None else f"{x:.{nd}f}{unit}"


def rows(figures: dict) -> list[str]:
    out = []
    counts = figures.get("counts", {})
    for f in figures["faults"]:
        robots = f.get("robots") or {}
        if not robots:
            continue
        hit = [f["host"]] if f["host"] in robots else list(robots)
        cmds = []
        for r in hit:
            c = robots[r]["commands"]
            if c["n"] == 0:
                cmds.append(f"{r}: none (its computer was down; the robot stood, a real drive stops on its motor "
                            f"timeout)")
                continue
            held = (f"zero from {_fmt(c['zero_from_s'], ' s')} ({c['held']} of {c['n']} held)"
                    if c["held"] else f"no hold ({c['n']} commands)")
            cmds.append(f"{r}: max \\|v\\| {c['max_abs_v']:.2f} m/s, \\|w\\| {c['max_abs_w']:.2f} rad/s, non-zero on a sample "
                        f"<= {_fmt(c.get('max_age_nonzero_s'), ' s')} old, {held}, {c['stale_nonzero']} stale non-zero")
        def worst(rs, window, robots=robots):
            vals = [robots[r]["error"][window]["max_m"] for r in rs]
            vals = [v for v in vals if v is not None and v == v]
            return max(vals) if vals else None
        others = [r for r in robots if r not in hit]
        err = f"{_fmt(worst(hit, 'during'))} / {_fmt(worst(hit, 'after'))} m" + (
            f" (others {_fmt(worst(others, 'during'))} / {_fmt(worst(others, 'after'))} m)" if others else "")
        rec = [robots[r]["recovery"] for r in hit]
        back = ", ".join(f"{r} {_fmt(x['leader_back_s'], ' s')} / "
                         f"{'not within ' + format(robots[r]['error']['after_s'], 'g') + ' s' if x['error_settled_s'] is None else _fmt(x['error_settled_s'], ' s')}"
                         for r, x in zip(hit, rec))
        held_g = sum(c["recorded_ground"] for t, c in counts.items() if t.split("/")[1] in hit)
        pub = sum(c["published"] for t, c in counts.items() if t.split("/")[1] in hit)
        local = sum(c["recorded_local"] for t, c in counts.items() if t.split("/")[1] in hit)
        if all("lost_in_window" in robots[r] for r in hit):      # stamped during the outage (one run, many faults)
            lost = {f"{r}/{t.rsplit(chr(47), 1)[1]}": n for r in hit for t, n in robots[r]["lost_in_window"].items()}
            lost_txt = f"{sum(lost.values())} in the window ({', '.join(f'{t} {n}' for t, n in lost.items())})"
        else:                                                     # a run of this fault alone: the whole run
            lost = {t: c["lost_at_ground"] for t, c in counts.items() if t.split("/")[1] in hit}
            lost_txt = (f"{sum(lost.values())} of {pub} "
                        f"({', '.join(f'{t.rsplit(chr(47), 1)[1]} {n}' for t, n in lost.items())})")
        out.append(f"| {f['name']} | {'; '.join(cmds)} | {err} | {back} | {lost_txt} | "
                   f"ground {held_g}, robots' own {local} | {restarted(figures, f)} |")
    return out


def restarted(figures: dict, fault: dict) -> str:
    """Processes restarted: the host runs beyond one per host (a killed host's second run), else none."""
    again = [h for h in figures["hosts"] if "_" in h and h.rsplit("_", 1)[1].isdigit()]
    if not again:
        return "none"
    return ", ".join(f"{h.rsplit('_', 1)[0]}'s host ({len(fault.get('killed_pids') or [])} processes killed on "
                     f"purpose, restarted with --resume)" for h in again)


def hosts_line(figures: dict) -> str:
    rt = figures.get("realtime_factor") or {}
    return (", ".join(f"{h} {v['status']}" for h, v in figures["hosts"].items())
            + "; plants' real-time factor " + ", ".join(f"{r} {_fmt(x)}" for r, x in rt.items())
            + f"; load before {figures.get('load_before')}, after {figures.get('load')}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kinds", default="links,restart,partial_cut")
    ap.add_argument("--out", default="/tmp/uav_net_faults")
    ap.add_argument("--tvf-s", type=float, default=None)
    ap.add_argument("--from", dest="previous", default="")
    ap.add_argument("--table2", action="store_true")
    a = ap.parse_args()
    from uav_ugv_formation.testbed.campaign import run_campaign

    out = Path(a.previous or a.out)
    kinds = ["clean", "partial"] if a.table2 else a.kinds.split(",")
    results = {}
    for kind in kinds:
        f = out / kind / "figures.json"
        if a.previous and f.is_file():
            results[kind] = json.loads(f.read_text())
            continue
        results[kind] = run_campaign(kind, out / kind, REPO / "config" / "sim_case2.yaml", random.randint(150, 230),
                                     a.tvf_s or (20.0 if a.table2 else None), say=print)
    if a.table2:
        cells = ("overshoot_ex", "overshoot_ey", "mean_abs_ex", "mean_abs_ey")
        print("| | " + " | ".join(f"{r} all / only ugv1" for r in ("ugv1", "ugv2", "ugv3")) + " |")
        print("|---|---|---|---|")
        for c in cells:
            vals = [f"{results['clean']['summary']['tvf'][r][c]:.3f} / {results['partial']['summary']['tvf'][r][c]:.3f}"
                    for r in ("ugv1", "ugv2", "ugv3")]
            print(f"| {c} (m) | " + " | ".join(vals) + " |")
    else:
        print("| fault | robots' commands during the outage | formation error during / after | "
              "recovery: leader back / error < 0.25 m | messages lost (to the ground recorder) | recorded | "
              "processes restarted |")
        print("|---|---|---|---|---|---|---|")
        for kind in kinds:
            for line in rows(results[kind]):
                print(line)
        for kind in kinds:
            print(f"{kind}: exit statuses {hosts_line(results[kind])}")
    dest = REPO / "bench" / "results" / ("net_table2.json" if a.table2 else "net_faults.json")
    dest.write_text(json.dumps({k: {x: v[x] for x in ("faults", "hosts", "counts", "errors", "realtime_factor",
                                                       "load_before", "load") if x in v}
                                | {"tvf": v.get("summary", {}).get("tvf")} for k, v in results.items()},
                               indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
