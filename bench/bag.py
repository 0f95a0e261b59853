"""Recording figures: messages lost to a SIGKILLed recorder, and the bag writer's cost.

    python bench/bag.py [--parts sigkill,writer,stall] [--kill-at 2,4,6,8] [--config config/sim_case2.yaml]
                        [--stall-s 1] [--stall-at 3] [--stall-depths 10,1000]
                        [--domain 193] [--keep DIR] [--out bench/results/bag.json]

``stall`` (not in the default parts): writer history against a stalled recorder. For
each writer depth D of ``--stall-depths`` (``ros.qos.RECORD_DEPTH_STEPS``, set through
``UAV_UGV_RECORD_DEPTH_STEPS``): one ``run_scenario.sh CONFIG --compose all`` without
a stall and one with the run's recorder SIGSTOPped ``--stall-s`` s (then SIGCONT),
``--stall-at`` s of wall time after the bag holds its first chunk; per run: messages
lost (published - recorded, ``counts.json``), exit status, wall time, steps per wall
second, CPU seconds and peak RSS (``run.json``: ``ru_maxrss``) of the composed graph
process and of the recorder.

``writer``: the 24 075 messages of ``bags/sim_case2`` written with ``bag/writer.py``'s
BagWriter (mcap.writer.Writer) three ways: chunks closed by size only (768 KiB),
every 100 ms of wall time (the recorder's default, here the loop is faster than that so
it is by size too), and one chunk per 15 messages (one lockstep step of 3 robots: the
smallest chunks a 0.1 s flush can give a graph running 50x faster than real time);
µs per message (best of 3) and file size.

``sigkill``, for each kill time T: a reference recorder (our recorder under another node name,
``use_sim_time:=false``, never killed) starts first, then ``scripts/run_scenario.sh
CONFIG --out RUN --quiet``; T s of wall time after the run's bag holds its first
flushed chunk, the run's recorder (found by its unique ``output:=RUN/bag`` argument)
gets SIGKILL at wall time t_kill. Every recorded message carries the publisher's
DDS source timestamp as MCAP ``publish_time`` (one system clock for all processes),
so from the complete reference bag:

* published before the kill = reference messages with publish_time < t_kill
  (the reference bag is checked against the nodes' own published counts,
  ``RUN/counts.json``... when the run writes them, and against the run's step count);
* in the cut bag = ``reader.count_messages(RUN/bag)`` (the mcap library's stream reader);
* lost = published before the kill - in the cut bag (messages), and the age of the
  newest message that survived, t_kill - max publish_time in the cut bag (wall ms).

Then the recovery route on the cut bag: ``mcap doctor`` (the official MCAP CLI, if on
PATH) before and after ``scripts/reindex.sh``, and ``scripts/report.sh`` (its case
and warning line). Prints a table; writes JSON. Asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "uav_ugv_formation"))

from uav_ugv_formation.bag.reader import count_messages, open_bag  # noqa: E402


def _pid_with_arg(arg: str) -> int | None:
    """Pid of the one live process whose command line contains ``arg`` (a path unique to this run)."""
    for p in psutil.process_iter(["cmdline"]):
        if arg in (p.info["cmdline"] or []):
            return p.pid
    return None


def _wait(pred, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


def _recorder_after(run: Path, rs: subprocess.Popen, wait_s: float, what: str) -> int:
    """Pid of the run's recorder, ``wait_s`` s of wall time after its bag holds its first flushed chunk."""
    mcap = run / "bag" / "bag_0.mcap"
    assert _wait(lambda: mcap.exists(), 120), "run's recorder did not start"
    size0 = mcap.stat().st_size
    assert _wait(lambda: mcap.stat().st_size > size0 + 4096 or rs.poll() is not None, 300)
    time.sleep(wait_s)
    pid = _pid_with_arg(f"output:={run / 'bag'}")
    assert pid is not None and rs.poll() is None, f"the run ended before the {what}"
    return pid


def one_run(config: Path, kill_at: float, work: Path, env: dict[str, str]) -> dict:
    run, ref = work / "run", work / "ref"
    exe = REPO / "install" / "lib" / "uav_ugv_formation" / "recorder"
    if not exe.exists():
        exe = REPO / "install" / "uav_ugv_formation" / "lib" / "uav_ugv_formation" / "recorder"
    ref_p = subprocess.Popen([str(exe), "--ros-args", "-r", "__node:=ref_recorder", "-r",
                              "/recorder/matched:=/ref_recorder/matched", "-p", f"output:={ref}",
                              "-p", "use_sim_time:=false"], env=env, stdout=subprocess.DEVNULL,
                             stderr=open(work / "ref.log", "w"))
    try:
        assert _wait(lambda: (ref / "recording_summary.json").exists(), 60), "reference recorder did not start"
        rs = subprocess.Popen([str(REPO / "scripts" / "run_scenario.sh"), str(config), "--out", str(run), "--quiet"],
                              env=env, stdout=open(work / "run.out", "w"), stderr=subprocess.STDOUT)
        pid = _recorder_after(run, rs, kill_at, "kill time")
        t_kill = time.time_ns()
        os.kill(pid, signal.SIGKILL)
        rs_rc = rs.wait(timeout=600)
    finally:
        if ref_p.poll() is None:
            ref_p.send_signal(signal.SIGINT)
            ref_p.wait(timeout=60)
    ref_bag = open_bag(ref)
    cut = open_bag(run / "bag")
    before = sum(1 for m in ref_bag.messages() if m.publish_time < t_kill)
    in_cut = sum(count_messages(run / "bag").values())
    newest = max((m.publish_time for m in cut.messages()), default=0)
    sim_at_cut = cut.end_ns * 1e-9
    clock_before = [m.log_time for m in ref_bag.messages(["/clock"]) if m.publish_time < t_kill]
    published = None
    if (run / "counts.json").exists():
        published = sum(c["published"] for c in json.loads((run / "counts.json").read_text()).values())
    out = {"kill_at_s": kill_at, "published_before_kill": before, "in_cut_bag": in_cut, "lost": before - in_cut,
           "newest_surviving_age_ms": (t_kill - newest) * 1e-6 if newest else None,
           "steps_before_kill": len(clock_before), "sim_time_in_cut_bag_s": sim_at_cut,
           "reference_total": ref_bag.message_count, "published_total": published, "run_exit": rs_rc,
           "cut_clean": cut.clean, "cut_warning": cut.warning}
    mcap_cli = shutil.which("mcap")
    if mcap_cli:
        out["doctor_before_rc"] = subprocess.run([mcap_cli, "doctor", str(run / "bag" / "bag_0.mcap")],
                                                 capture_output=True).returncode
    p = subprocess.run([str(REPO / "scripts" / "reindex.sh"), str(run / "bag")], capture_output=True, text=True, env=env)
    out["reindex"] = p.stdout.strip() or p.stderr.strip()
    if mcap_cli:
        out["doctor_after_rc"] = subprocess.run([mcap_cli, "doctor", str(run / "bag" / "bag_0.mcap")],
                                                capture_output=True).returncode
    p = subprocess.run([str(REPO / "scripts" / "report.sh"), str(run / "bag"), "--out", str(work / "report"),
                        "--no-plots"], capture_output=True, text=True, env=env)
    rep = json.loads((work / "report" / "report.json").read_text()) if p.returncode == 0 else {}
    out["report_rc"], out["report_case"], out["report_stderr"] = p.returncode, rep.get("case"), p.stderr.strip()
    return out


def stall_run(config: Path, depth: int, stall_s: float, stall_at: float, work: Path, env: dict[str, str]) -> dict:
    """One --compose all run at writer depth ``depth``, the recorder SIGSTOPped for ``stall_s`` (0: no stall)."""
    run = work / "run"
    env = dict(env, UAV_UGV_RECORD_DEPTH_STEPS=str(depth))
    t0 = time.monotonic()
    rs = subprocess.Popen([str(REPO / "scripts" / "run_scenario.sh"), str(config), "--out", str(run), "--quiet",
                           "--compose", "all"], env=env, stdout=open(work / "run.out", "w"), stderr=subprocess.STDOUT)
    stopped = None
    if stall_s > 0:
        pid = _recorder_after(run, rs, stall_at, "stall")
        os.kill(pid, signal.SIGSTOP)
        t = time.monotonic()
        time.sleep(stall_s)
        os.kill(pid, signal.SIGCONT)
        stopped = time.monotonic() - t
    rc = rs.wait(timeout=900)
    wall = time.monotonic() - t0
    counts = json.loads((run / "counts.json").read_text())
    verdict = json.loads((run / "run.json").read_text())
    procs = verdict["processes"]
    graph = next(v for k, v in procs.items() if v["role"] == "graph")
    rec = next(v for k, v in procs.items() if v["role"] == "recorder")
    lost = {t: c["published"] - c["recorded"] for t, c in counts.items() if c["published"] != c["recorded"]}
    steps = counts.get("/clock", {}).get("published", 0)
    return {"depth_steps": depth, "stall_s": stopped or 0.0, "exit": rc, "lost_total": sum(lost.values()),
            "lost": lost, "published_total": sum(c["published"] for c in counts.values()), "steps": steps,
            "wall_s": wall, "steps_per_wall_s": steps / graph["wall_s"] if graph["wall_s"] else None,
            "graph_cpu_s": graph["cpu_s"], "graph_max_rss_kib": graph["max_rss_kib"],
            "recorder_cpu_s": rec["cpu_s"], "recorder_max_rss_kib": rec["max_rss_kib"]}


def stall_part(config: Path, depths: list[int], stall_s: float, stall_at: float, base: Path,
               env: dict[str, str]) -> list[dict]:
    rows = []
    for depth in depths:
        for s in (0.0, stall_s):
            work = base / f"stall_d{depth}_{s:g}s"
            work.mkdir(parents=True, exist_ok=False)
            r = stall_run(config, depth, s, stall_at, work, env)
            rows.append(r)
            print(f"writer depth {depth:5d} steps, recorder stopped {r['stall_s']:.2f} s: exit {r['exit']}, "
                  f"lost {r['lost_total']:6d} of {r['published_total']}; {r['steps_per_wall_s']:.0f} steps/s; "
                  f"graph CPU {r['graph_cpu_s']:.1f} s, RSS {r['graph_max_rss_kib'] / 1024:.1f} MiB; recorder CPU "
                  f"{r['recorder_cpu_s']:.1f} s, RSS {r['recorder_max_rss_kib'] / 1024:.1f} MiB", flush=True)
    return rows


def writer_part() -> dict:
    from uav_ugv_formation.bag.writer import BagWriter

    src = open_bag(REPO / "bags" / "sim_case2")
    msgs = list(src.messages())
    types = {t: i.msgtype for t, i in src.topics.items()}
    out = {}
    for name, kw in (("by size (768 KiB)", {"flush_period_s": 1e9, "flush_messages": 10**9}),
                     ("every 0.1 s (default)", {}), ("every 15 messages", {"flush_messages": 15})):
        best = None
        for _ in range(3):
            d = Path(tempfile.mkdtemp(prefix="bag_writer_")) / "b"
            t = time.perf_counter()
            w = BagWriter(d, {"case": "2"}, **kw)
            for topic, typ in types.items():
                w.add_topic(topic, typ)
            for m in msgs:
                w.write(m.topic, m.log_time, m.data, m.publish_time)
            w.close()
            dt = time.perf_counter() - t
            size = w.mcap_path.stat().st_size
            shutil.rmtree(d.parent)
            best = dt if best is None else min(best, dt)
        out[name] = {"us_per_msg": best * 1e6 / len(msgs), "msgs_per_s": len(msgs) / best, "bytes": size,
                     "flushes": w.flushes}
        print(f"writer, chunks {name:22s}: {best * 1e6 / len(msgs):6.1f} us/msg ({len(msgs) / best:8,.0f} msg/s), "
              f"{size / 1e6:.2f} MB, {w.flushes} flushes", flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="sigkill,writer")
    ap.add_argument("--kill-at", default="2,4,6,8", help="seconds of wall time into the recording, comma-separated")
    ap.add_argument("--config", default=str(REPO / "config" / "sim_case2.yaml"))
    ap.add_argument("--stall-s", type=float, default=1.0, help="stall: seconds the recorder is SIGSTOPped")
    ap.add_argument("--stall-at", type=float, default=3.0, help="stall: wall seconds into the recording")
    ap.add_argument("--stall-depths", default="10,1000", help="stall: writer depths (steps), comma-separated")
    ap.add_argument("--domain", type=int, default=193)
    ap.add_argument("--keep", help="keep bags and logs under this directory")
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "bag.json"))
    a = ap.parse_args()
    parts = set(a.parts.split(","))
    result: dict = {"config": a.config}
    if "writer" in parts:
        result["writer"] = writer_part()
    env = dict(os.environ, ROS_DOMAIN_ID=str(a.domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)
    base = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="bag_sigkill_"))
    if "stall" in parts:
        result["stall"] = stall_part(Path(a.config), [int(d) for d in a.stall_depths.split(",")], a.stall_s,
                                     a.stall_at, base, env)
    if "sigkill" not in parts:
        if not a.keep:
            shutil.rmtree(base, ignore_errors=True)
        Path(a.out).write_text(json.dumps(result, indent=2) + "\n")
        return 0
    rows = []
    for i, t in enumerate(float(x) for x in a.kill_at.split(",")):
        work = base / f"kill{i}_{t:g}s"
        work.mkdir(parents=True, exist_ok=False)
        rows.append(one_run(Path(a.config), t, work, env))
        r = rows[-1]
        print(f"kill at {t:4.1f} s: published before {r['published_before_kill']:6d}, in cut bag {r['in_cut_bag']:6d}, "
              f"lost {r['lost']:4d} ({r['newest_surviving_age_ms']:.0f} ms since the newest survivor); "
              f"{r['steps_before_kill']} steps before the kill; doctor {r.get('doctor_before_rc')} -> "
              f"{r.get('doctor_after_rc')} after reindex; report case {r['report_case']}", flush=True)
    if not a.keep:
        shutil.rmtree(base, ignore_errors=True)
    result["sigkill"] = rows
    Path(a.out).write_text(json.dumps(result, indent=2) + "\n")
    lost = [r["lost"] for r in rows]
    ages = [r["newest_surviving_age_ms"] for r in rows]
    print(f"lost messages: max {max(lost)}, mean {sum(lost) / len(lost):.0f}; newest survivor age ms: "
          f"max {max(ages):.0f}, mean {sum(ages) / len(ages):.0f}; wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
