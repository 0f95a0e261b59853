#!/usr/bin/env bash
# Render a bag as config/foxglove/formation.json lays it out, into one PNG (bag/scene.py):
#   scripts/render_scene.sh BAG --out scene.png [--time T] [--layout FILE]
# Everything drawn comes from the bag (markers, /tf, the layout's message paths). Exit 2 on bad input.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
uav_activate
args=("$@")
[[ " $* " == *" --layout "* ]] || args+=(--layout "$UAV_ROOT/config/foxglove/formation.json")
UAV_EXEC=1 run_exe uav_ugv_formation render_scene "${args[@]}"
