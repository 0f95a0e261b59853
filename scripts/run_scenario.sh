#!/usr/bin/env bash
# Run the whole node graph for a scenario as separate processes, wait for the end, print Table 2.
#
#   scripts/run_scenario.sh CONFIG [--case 1|2] [--out DIR] [--mode lockstep|realtime]
#                           [--compose auto|none|robot|all] [--no-record] [--quiet]
#                           [--foxglove [--foxglove-host H] [--foxglove-port P]] [--viz all|tf|none]
#
# Starts the recorder (every topic of the graph into DIR/bag, rosbag2/MCAP), then
# ugv_plant, quadrotor_leader, efd_shape_broadcaster, formation_visualizer (/tf, markers) and, per robot, a
# formation_controller (and a torque_controller in Case 2) in the robot's namespace,
# each through its scripts/run_<node>.sh (--compose robot: one process per robot for its
# two nodes; --compose all: every node in one process, messages between them
# intra-process, see nodes/composed.py; auto, the default: none up to 8 robots, all above,
# since one process per node costs ~1 ms CPU per process per step: N = 20 runs 5x
# faster composed). The plant
# starts once every topic has its publisher and the recorder's subscription. Logs go
# to DIR/logs/, the run summary to DIR/summary.json, published-versus-recorded counts to DIR/counts.json (default DIR:
# bags/<scenario>_case<C>_<time>/). Progress (simulated time, phase) comes from the
# plant. Ctrl-C or SIGTERM stops every process (SIGINT, then SIGKILL after 5 s) and
# the bag is closed; nothing is left running. Exit 4 when the live view (--foxglove) died
# during an otherwise complete run. --foxglove also starts foxglove_bridge: the
# Foxglove app opens ws://H:P (default ws://127.0.0.1:8765) during the run, with the
# topics and layout of a recorded bag (config/foxglove/formation.json). --viz: what
# formation_visualizer sends (all: /tf, markers, diagnostics; tf: frames only; none: nothing). Exit status: 0 when the run completed
# and its summary was written, 2 on a bad scenario, 1 otherwise.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$HERE/_common.sh"

usage() { awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; }   # the header comment
[[ $# -ge 1 ]] || { usage >&2; exit 2; }
[[ "$1" == -h || "$1" == --help ]] && { usage; exit 0; }
CONFIG="$(realpath "$1")"; shift
CASE="" OUT="" MODE=lockstep QUIET=0 RECORD=1 COMPOSE=auto
FOXGLOVE=0 FOXGLOVE_HOST=127.0.0.1 FOXGLOVE_PORT=8765 VIZ=all
while (($#)); do
    case "$1" in
        --case) CASE="$2"; shift 2 ;;
        --out) OUT="$2"; shift 2 ;;
        --mode) MODE="$2"; shift 2 ;;
        --quiet) QUIET=1; shift ;;
        --no-record) RECORD=0; shift ;;
        --compose) COMPOSE="$2"; shift 2 ;;
        --foxglove) FOXGLOVE=1; shift ;;
        --foxglove-host) FOXGLOVE_HOST="$2"; shift 2 ;;
        --foxglove-port) FOXGLOVE_PORT="$2"; shift 2 ;;
        --viz) VIZ="$2"; shift 2 ;;
        *) echo "run_scenario.sh: unknown option '$1'" >&2; usage >&2; exit 2 ;;
    esac
done
[[ "$COMPOSE" =~ ^(auto|none|robot|all)$ ]] || { echo "run_scenario.sh: --compose takes auto, none, robot or all" >&2; exit 2; }
[[ "$VIZ" =~ ^(all|tf|none)$ ]] || { echo "run_scenario.sh: --viz takes all, tf or none" >&2; exit 2; }
[[ "$FOXGLOVE_PORT" =~ ^[0-9]+$ && "$FOXGLOVE_PORT" -le 65535 ]] || { echo "run_scenario.sh: --foxglove-port takes a port number 0-65535, not '$FOXGLOVE_PORT'" >&2; exit 2; }
uav_activate

# Scenario facts (and a clean exit 2 on a bad scenario) from the core.
info="$(python - "$CONFIG" "${CASE:-0}" <<'PY'
import sys
from uav_ugv_formation.core.errors import ScenarioError
from uav_ugv_formation.core.scenario import load_scenario
try:
    sc = load_scenario(sys.argv[1], case=int(sys.argv[2]) or None)
except ScenarioError as exc:
    print(f"run_scenario.sh: bad scenario {sys.argv[1]}: {exc}", file=sys.stderr)
    sys.exit(2)
print(sc.name, sc.case, " ".join(sc.robot_names))
PY
)" || exit $?
read -r NAME SC_CASE ROBOTS <<<"$info"
CASE="${CASE:-$SC_CASE}"
if [[ "$COMPOSE" == auto ]]; then
    n_robots=$(wc -w <<<"$ROBOTS")
    COMPOSE=none
    ((n_robots > 8)) && COMPOSE=all
fi
OUT="${OUT:-$UAV_ROOT/bags/${NAME}_case${CASE}_$(date +%Y%m%d_%H%M%S)}"
mkdir -p "$OUT/logs"
OUT="$(realpath "$OUT")"
SUMMARY="$OUT/summary.json"
rm -f "$SUMMARY" "$OUT/counts.json"
rm -rf "$OUT/stats"
BAG="$OUT/bag"
if [[ $RECORD == 1 && -e "$BAG" ]]; then
    echo "run_scenario.sh: $BAG exists already (choose another --out)" >&2
    exit 1
fi

PIDS=()
start() {  # start NAME LOGFILE script args...
    local label="$1" log="$2"
    shift 2
    "$@" >"$log" 2>&1 &
    PIDS+=($!)
    [[ $QUIET == 1 ]] || echo "[run] $label (pid $!)"
}
cleanup() {
    local alive=()
    for p in "${PIDS[@]}"; do kill -0 "$p" 2>/dev/null && alive+=("$p"); done
    ((${#alive[@]})) || return 0
    kill -INT "${alive[@]}" 2>/dev/null || true
    for _ in $(seq 50); do
        local any=0
        for p in "${alive[@]}"; do kill -0 "$p" 2>/dev/null && any=1; done
        ((any)) || break
        sleep 0.1
    done
    for p in "${alive[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
    wait "${alive[@]}" 2>/dev/null || true   # not a bare wait: the recorder is stopped separately
}
stop_recorder() {  # close the bag: SIGTERM (background jobs ignore SIGINT), then wait for metadata.yaml
    [[ -n "${RECORDER:-}" ]] || return 0
    kill -TERM "$RECORDER" 2>/dev/null || true
    for _ in $(seq 300); do kill -0 "$RECORDER" 2>/dev/null || break; sleep 0.1; done
    if kill -KILL "$RECORDER" 2>/dev/null; then echo "[run] recorder did not stop; killed" >&2; fi
    RECORDER=""
}
on_signal() { echo "[run] interrupted: stopping the graph" >&2; cleanup; stop_recorder; exit 130; }
trap on_signal INT TERM
trap 'cleanup; stop_recorder' EXIT

COMMON=(--scenario "$CONFIG" --case "$CASE" --mode "$MODE" -p "stats_dir:=$OUT/stats")
VIZ_ARGS=(-p "viz_output:=$VIZ")
RECORDER=""
PLANT_ARGS=()
if [[ $RECORD == 1 ]]; then
    robots_param="[$(printf "'%s'," $ROBOTS | sed 's/,$//')]"
    UAV_EXEC=1 run_exe uav_ugv_formation recorder --ros-args -p "output:=$BAG" -p "robots:=$robots_param" \
        -p "custom_data:=['scenario=$NAME','case=$CASE','mode=$MODE','config=$(basename "$CONFIG")']" -p use_sim_time:=true >"$OUT/logs/recorder.log" 2>&1 &
    RECORDER=$!
    [[ $QUIET == 1 ]] || echo "[run] recorder -> $BAG (pid $RECORDER)"
    PLANT_ARGS=(-p wait_for_recorder:=true)
fi
composed() {  # composed NODE... : several nodes in one process
    UAV_EXEC=1 run_exe uav_ugv_formation composed --scenario "$CONFIG" --case "$CASE" --mode "$MODE" \
        -p "stats_dir:=$OUT/stats" -p "summary_path:=$SUMMARY" "${PLANT_ARGS[@]}" "${VIZ_ARGS[@]}" "$@"
}
if [[ "$COMPOSE" == all ]]; then
    start "graph (all nodes, one process)" "$OUT/logs/ugv_plant.log" composed all
    PLANT=$!
else
    start ugv_plant "$OUT/logs/ugv_plant.log" "$HERE/run_ugv_plant.sh" "${COMMON[@]}" "${PLANT_ARGS[@]}"
    PLANT=$!
    start quadrotor_leader "$OUT/logs/quadrotor_leader.log" "$HERE/run_quadrotor_leader.sh" "${COMMON[@]}"
    start efd_shape_broadcaster "$OUT/logs/efd_shape_broadcaster.log" "$HERE/run_efd_shape_broadcaster.sh" \
        "${COMMON[@]}" -p "summary_path:=$SUMMARY"
    start formation_visualizer "$OUT/logs/formation_visualizer.log" "$HERE/run_formation_visualizer.sh" "${COMMON[@]}" \
        "${VIZ_ARGS[@]}"
    for r in $ROBOTS; do
        if [[ "$COMPOSE" == robot ]]; then
            start "$r (controller and torque loop, one process)" "$OUT/logs/${r}.log" composed "robot@$r"
            continue
        fi
        start "$r/formation_controller" "$OUT/logs/${r}_formation_controller.log" \
            "$HERE/run_formation_controller.sh" --ns "$r" "${COMMON[@]}"
        if [[ "$CASE" == 2 ]]; then
            start "$r/torque_controller" "$OUT/logs/${r}_torque_controller.log" \
                "$HERE/run_torque_controller.sh" --ns "$r" "${COMMON[@]}"
        fi
    done
fi
BRIDGE="" BRIDGE_RC=0
if [[ $FOXGLOVE == 1 ]]; then   # live view: listens only, never waited for
    start "foxglove_bridge (ws://$FOXGLOVE_HOST:$FOXGLOVE_PORT)" "$OUT/logs/foxglove_bridge.log" \
        "$HERE/run_foxglove_bridge.sh" --scenario "$CONFIG" --case "$CASE" -p "host:=$FOXGLOVE_HOST" \
        -p "port:=$FOXGLOVE_PORT" -p use_sim_time:=true
    BRIDGE=$!
fi
[[ $QUIET == 1 ]] || echo "[run] ${#PIDS[@]} processes; logs in $OUT/logs"

# Progress: the plant's log lines until it exits.
if [[ $QUIET == 0 ]]; then
    tail -n +1 -f --pid="$PLANT" "$OUT/logs/ugv_plant.log" 2>/dev/null | sed -u 's/^\[[A-Z]*\] \[[0-9.]*\] \[ugv_plant\]: /[plant] /' &
    TAILPID=$!
fi
set +e
wait "$PLANT"
PLANT_RC=$?
set -e
[[ $QUIET == 1 ]] || wait "$TAILPID" 2>/dev/null || true
if [[ -n "$BRIDGE" ]] && ! kill -0 "$BRIDGE" 2>/dev/null; then   # the live view died during the run
    wait "$BRIDGE" || BRIDGE_RC=$?
fi
# The other nodes exit by themselves on PHASE_DONE; give them (and the summary) a moment.
for _ in $(seq 100); do
    [[ -f "$SUMMARY" ]] && break
    sleep 0.1
done
cleanup
stop_recorder
if [[ $PLANT_RC -ne 0 ]]; then
    grep -h "bad scenario" "$OUT"/logs/*.log | head -1 >&2 || true
    echo "[run] ugv_plant exited with status $PLANT_RC (logs in $OUT/logs)" >&2
    [[ $PLANT_RC -eq 2 ]] && exit 2
    exit 1
fi
[[ -f "$SUMMARY" ]] || { echo "[run] no summary written (logs in $OUT/logs)" >&2; exit 1; }
python - "$SUMMARY" "$OUT" "$RECORD" <<'PY'
import json, sys
from pathlib import Path
from uav_ugv_formation.core.metrics import format_table2
s = json.load(open(sys.argv[1]))
out, record = Path(sys.argv[2]), sys.argv[3] == "1"
if record:
    published: dict[str, int] = {}
    for f in sorted((out / "stats").glob("*.json")):
        for topic, n in json.loads(f.read_text())["published"].items():
            published[topic] = published.get(topic, 0) + n
    rec_file = out / "bag" / "recording_summary.json"
    rec = json.loads(rec_file.read_text())["topics"] if rec_file.exists() else {}
    counts = {t: {"published": n, "recorded": rec.get(t, {}).get("written", 0)} for t, n in sorted(published.items())}
    (out / "counts.json").write_text(json.dumps(counts, indent=2))
    lost = {t: c for t, c in counts.items() if c["published"] != c["recorded"]}
    total = sum(c["published"] for c in counts.values())
    print(f"recorded {sum(c['recorded'] for c in counts.values())}/{total} published messages on {len(counts)} topics"
          + ("" if not lost else "; MISMATCH: " + ", ".join(f"{t} {c['recorded']}/{c['published']}" for t, c in lost.items())))
d = s["deployment"]
print(f"deployment: switch at {d['switch_time_s']:.2f} s ({d['switched_by']}), final distance "
      + ", ".join(f"{n} {v * 100:.2f} cm" for n, v in d["final_distance_m"].items()))
if s["tvf"]["duration_s"] > 0:
    rows = [s["tvf"][n] for n in s["robots"]]
    print(format_table2({s["case"]: rows}, s["robots"], with_paper=s["paper_table2"] is not None))
PY
echo "[run] summary: $SUMMARY"
if [[ $BRIDGE_RC -ne 0 ]]; then   # the run is complete, the live view was not: node failure (core/status.py)
    echo "[run] foxglove_bridge exited with status $BRIDGE_RC during the run: $(tail -n 1 "$OUT/logs/foxglove_bridge.log")" >&2
    exit 4
fi
