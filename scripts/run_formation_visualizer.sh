#!/usr/bin/env bash
# Start the formation_visualizer node: `ros2 run uav_ugv_formation formation_visualizer` when ros2 is on PATH, else the installed executable.
# Options: see `scripts/run_formation_visualizer.sh --help` (--ns, --scenario, --params-file, --mode, --case, -p, -r, -- ros args).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
uav_activate
run_node formation_visualizer "$@"
