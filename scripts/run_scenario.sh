#!/usr/bin/env bash
# Run the whole node graph for a scenario, supervised; print the recording check, the deployment and Table 2.
#
#   scripts/run_scenario.sh CONFIG [--case 1|2] [--out DIR] [--mode lockstep|realtime]
#                           [--compose auto|none|robot|all] [--no-record] [--quiet]
#                           [--stall-s S] [--silence-s S] [--startup-s S] [--exit-s S] [--kill-after-s S]
#                           [--viz all|tf|none] [--foxglove [--foxglove-host H] [--foxglove-port P]]
#
# A thin wrapper: the supervisor is uav_ugv_formation/cli/run_scenario.py (options, what it
# watches, the exit-status table: `scripts/run_scenario.sh --help`). It execs, so Ctrl-C and
# SIGTERM reach the supervisor itself, which stops every process group and the recorder.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$HERE/_common.sh"
exec_supervisor uav_ugv_formation.cli.run_scenario "$@"
