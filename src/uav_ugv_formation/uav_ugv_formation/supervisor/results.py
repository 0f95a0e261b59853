"""What a supervised run leaves: published and recorded counts, diverged nodes, the summary lines (cli/run_scenario.py)."""
from __future__ import annotations

import json
import re
from pathlib import Path
from typing import TYPE_CHECKING

from ..core.status import ExitStatus
from ..bag.reader import BagError, count_messages, integrity, open_bag
from .plan import Plan

if TYPE_CHECKING:
    from .run import Outcome


# ----------------------------------------------------------------------------- results
def _last_line(log: Path) -> str:
    """The last non-empty line of a log (what a process said last), or ''."""
    try:
        lines = [ln.strip() for ln in log.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return lines[-1] if lines else ""


_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def log_tail(log: Path, n: int = 8, width: int = 300) -> list[str]:
    """The last ``n`` non-empty lines of a log, terminal colours (Fast DDS's) removed, each cut to ``width``."""
    try:
        text = log.read_text(errors="replace")
    except OSError:
        return []
    lines = [_ANSI.sub("", ln).strip() for ln in text.splitlines()]
    return [ln if len(ln) <= width else ln[: width - 3] + "..." for ln in lines if ln][-n:]


def published_counts(stats_dir: Path) -> dict[str, int]:
    out: dict[str, int] = {}
    for f in sorted(stats_dir.glob("*.json")):
        try:
            for topic, n in json.loads(f.read_text())["published"].items():
                out[topic] = out.get(topic, 0) + int(n)
        except (OSError, ValueError, KeyError):
            continue
    return out


def latency_line(stats_dir: Path) -> str:
    """Realtime: the plant's pose-to-torque latency per robot (``actuation_latency_s``), one line; '' if none."""
    try:
        lat = json.loads((stats_dir / "ugv_plant.json").read_text()).get("actuation_latency_s") or {}
    except (OSError, ValueError, AttributeError):
        return ""
    if not lat:
        return ""
    return ("[run] pose-to-torque latency at the plant (realtime; the Case-2 loop of Sec. 7.1 diverges beyond "
            "about 0.1 s without the controllers' prediction, bench/latency.py): " + ", ".join(
                f"{n} p50 {v['p50_s'] * 1e3:.0f} ms, p95 {v['p95_s'] * 1e3:.0f} ms, max {v['max_s'] * 1e3:.0f} ms"
                for n, v in lat.items()))


def diverged_nodes(stats_dir: Path) -> list[str]:
    """The one-line reasons a node wrote to its stats file when it diverged (the plant: ``diverged``,
    one per robot, naming it and its state), in file order."""
    lines: list[str] = []
    for f in sorted(stats_dir.glob("*.json")):
        try:
            lines += [str(x) for x in json.loads(f.read_text()).get("diverged") or []]
        except (OSError, ValueError, AttributeError):
            continue
    return lines


def report_counts(out: Path, bag: Path, outcome: Outcome, faulted: bool, extra_allowed: bool = False) -> None:
    """Published (nodes' stats) versus recorded (the MCAP file itself); counts.json.

    ``extra_allowed`` (``--allow-publisher`` given): a node the operator named also publishes on graph
    topics and writes no stats, so a topic may hold more messages than the graph's nodes published;
    those extras are printed, not a fault. Fewer recorded than published is always a loss.
    """
    published = published_counts(out / "stats")
    try:
        rec, problems = count_messages(bag), integrity(open_bag(bag))
    except BagError as exc:
        rec, problems = {}, [str(exc)]
    counts = {t: {"published": n, "recorded": rec.get(t, 0)} for t, n in sorted(published.items())}
    (out / "counts.json").write_text(json.dumps(counts, indent=2))
    lost = {t: c for t, c in counts.items() if c["recorded"] < c["published"]}
    more = {t: c for t, c in counts.items() if c["recorded"] > c["published"]}
    bad = {**lost, **({} if extra_allowed else more)}
    total = sum(c["published"] for c in counts.values())
    print(f"recorded {sum(c['recorded'] for c in counts.values())}/{total} published messages on {len(counts)} topics"
          + ("" if not bad else "; MISMATCH: " + ", ".join(f"{t} {c['recorded']}/{c['published']}"
                                                            for t, c in bad.items()))
          + ("" if not (more and extra_allowed) else
             "; from --allow-publisher nodes: " + ", ".join(f"{t} +{c['recorded'] - c['published']}"
                                                            for t, c in more.items())), flush=True)
    if problems:
        outcome.add(ExitStatus.RECORDING_INCOMPLETE,
                    f"recording incomplete: the bag was not closed cleanly ({'; '.join(problems)}); "
                    f"{sum(rec.values())} messages readable")
    elif lost and not faulted:
        outcome.add(ExitStatus.RECORDING_INCOMPLETE, f"recording incomplete: {len(lost)} topic(s) with fewer "
                                                     f"messages in the bag than published")
    elif bad and not faulted:
        outcome.add(ExitStatus.RECORDING_INCOMPLETE, f"recording incomplete: {len(bad)} topic(s) with more "
                                                     f"messages in the bag than the graph published (an "
                                                     f"unknown publisher)")


def print_summary(s: dict) -> None:
    from ..core.metrics import format_table2

    d = s["deployment"]
    print(f"deployment: switch at {d['switch_time_s']:.2f} s ({d['switched_by']}), final distance "
          + ", ".join(f"{n} {v * 100:.2f} cm" for n, v in d["final_distance_m"].items()), flush=True)
    if s.get("diverged"):              # errors beyond tvf.max_error_m: the reasons follow, one line each
        print("diverged: no Table 2", flush=True)
    elif s["tvf"]["duration_s"] > 0:
        rows = [s["tvf"][n] for n in s["robots"]]
        print(format_table2({s["case"]: rows}, s["robots"], with_paper=s["paper_table2"] is not None), flush=True)


def _processes(plan: Plan) -> dict[str, dict]:
    """Per started process: role, exit status, CPU seconds (with the children it waited for), wall seconds,
    peak resident memory [KiB]."""
    return {p.label: {"role": p.role, "status": p.returncode, "cpu_s": p.cpu_s, "wall_s": p.wall_s,
                      "max_rss_kib": p.max_rss_kib} for p in plan.procs}
