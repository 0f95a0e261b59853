#!/usr/bin/env bash
# Set up the workspace (idempotent, fast when nothing changed) and run the tests.
# Extra arguments go to pytest, e.g. scripts/test.sh -k msgs -x, or scripts/test.sh test/test_sim.py
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
./scripts/setup.sh
# shellcheck source=scripts/_common.sh
source scripts/_common.sh
uav_activate
# the message tests fail (instead of skipping) when ROS or uav_ugv_msgs can't be imported
export UAV_UGV_REQUIRE_ROS=1
# arguments naming tests (test/test_x.py, test/test_x.py::name) run only those; otherwise every test in test/
for a in "$@"; do
  if [[ "$a" != -* && -e "${a%%::*}" ]]; then exec python -m pytest -q "$@"; fi
done
# the 15 slowest tests are listed at the end: where the CI time goes
exec python -m pytest test/ -q --durations=15 "$@"
