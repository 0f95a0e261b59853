#!/usr/bin/env bash
# Run one host's part of the graph split across machines (ground station or one robot computer), supervised.
#
#   scripts/run_host.sh ground|ROBOT CONFIG [--case 1|2] [--out DIR] [--discovery multicast|HOST:PORT]
#                       [--serve-discovery IP:PORT] [--domain-id N] [--resume STATE_JSON] [--join-s S] ...
#
# A thin wrapper: the supervisor is uav_ugv_formation/cli/run_host.py (`scripts/run_host.sh --help`);
# the host split, discovery, domain ids and time sync: docs/multihost.md. It execs, so Ctrl-C and
# SIGTERM reach the supervisor itself.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$HERE/_common.sh"
exec_supervisor uav_ugv_formation.cli.run_host "$@"
