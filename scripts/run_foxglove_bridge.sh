#!/usr/bin/env bash
# Start the foxglove_bridge node: `ros2 run uav_ugv_formation foxglove_bridge` when ros2 is on PATH, else the installed executable.
# Options: see `scripts/run_foxglove_bridge.sh --help` (--ns, --scenario, --params-file, --mode, --case, -p, -r, -- ros args).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
uav_activate
run_node foxglove_bridge "$@"
