"""bench/perf.py part viz: what the 3-D view (visualizer, Foxglove bridge, one WebSocket client) costs."""
from __future__ import annotations

import json
import threading
from pathlib import Path

import numpy as np

from perf_base import Work, make_scenario, print_table, rtf_weight
from perf_monitor import run_graph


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
