# shellcheck shell=bash
# Shared helpers for the scripts in this folder; source it, don't run it.
#
#   UAV_ROOT              repo root
#   uav_activate          activate .venv and source install/setup.bash (and, for Fast DDS
#                         without a profile of the user's, config/fastdds_default.xml or,
#                         under localhost-only discovery, config/fastdds_localhost.xml:
#                         UDP on 127.0.0.1, no shared memory, range SYSTEM_DEFAULT)
#   tf2_msgs_provider     the ROS prefix that has its own tf2_msgs (setup.sh skips ours then)
#   run_exe PKG EXE ARGS  `ros2 run PKG EXE ARGS` when ros2 is on PATH, else the
#                         executable colcon installed under install/ (UAV_EXEC=1: exec it)
#   run_node EXE OPTIONS  one node of uav_ugv_formation with --ns/--scenario/... turned into --ros-args
UAV_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

uav_activate() {
    if [[ ! -f "$UAV_ROOT/.venv/bin/activate" || ! -f "$UAV_ROOT/install/setup.bash" ]]; then
        echo "[uav] workspace not set up: run scripts/setup.sh first" >&2
        return 1
    fi
    local had_u=0
    [[ $- == *u* ]] && had_u=1
    set +u  # activate and the colcon/ROS setup scripts are not nounset-safe
    # shellcheck disable=SC1091
    source "$UAV_ROOT/.venv/bin/activate"
    # shellcheck disable=SC1091
    source "$UAV_ROOT/install/setup.bash"
    ((had_u)) && set -u
    # Unless the user has a Fast DDS profile of their own: writers announce every 0.1 s
    # (config/fastdds_default.xml: a reader that missed samples waited up to 3 s), and
    # localhost-only discovery runs over UDP on 127.0.0.1 without shared memory, with the
    # initial-peer range widened for large graphs (config/fastdds_localhost.xml; its header
    # says why). rmw_fastrtps replaces a profile's transports with its own (shared memory
    # among them) under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, so the range becomes
    # SYSTEM_DEFAULT there (the profile keeps discovery on this host) and UAV_DISCOVERY_RANGE
    # keeps LOCALHOST; with ROS_STATIC_PEERS set, LOCALHOST stays as it is. UAV_FASTDDS_PROFILE
    # names the profile chosen here: one of these two profiles equal to it is ours, chosen again
    # for the range now set (a test suite started without a range runs graphs with LOCALHOST);
    # scripts with a profile of their own (run_host.sh: config/fastdds_net.xml) may replace it.
    local profile="${FASTRTPS_DEFAULT_PROFILES_FILE:-}${FASTDDS_DEFAULT_PROFILES_FILE:-}" ours=0
    if [[ -z "$profile" ]]; then
        ours=1
    elif [[ "$profile" == "${UAV_FASTDDS_PROFILE:-}" && ( "$profile" == "$UAV_ROOT/config/fastdds_default.xml" ||
            "$profile" == "$UAV_ROOT/config/fastdds_localhost.xml" ) ]]; then
        ours=1
    fi
    if [[ "${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}" == rmw_fastrtps_cpp && $ours == 1 ]]; then
        unset FASTDDS_DEFAULT_PROFILES_FILE
        if [[ "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" == LOCALHOST && -z "${ROS_STATIC_PEERS:-}" ]] ||
           [[ "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" == SYSTEM_DEFAULT && "${UAV_DISCOVERY_RANGE:-}" == LOCALHOST ]]; then
            export FASTRTPS_DEFAULT_PROFILES_FILE="$UAV_ROOT/config/fastdds_localhost.xml"
            export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT UAV_DISCOVERY_RANGE=LOCALHOST
        else
            export FASTRTPS_DEFAULT_PROFILES_FILE="$UAV_ROOT/config/fastdds_default.xml"
            unset UAV_DISCOVERY_RANGE
        fi
        export UAV_FASTDDS_PROFILE="$FASTRTPS_DEFAULT_PROFILES_FILE"
    fi
    return 0
}

# tf2_msgs_provider: the prefix of AMENT_PREFIX_PATH (other than this workspace's install/)
# whose share/ has tf2_msgs, i.e. a ROS install that brings its own; empty if none.
# scripts/setup.sh then does not build src/tf2_msgs (system mode), so it never shadows it.
tf2_msgs_provider() {
    local p prefixes
    IFS=: read -r -a prefixes <<<"${AMENT_PREFIX_PATH:-}"
    for p in "${prefixes[@]}"; do
        if [[ -n "$p" && "$(realpath -m "$p")" != "$(realpath -m "$UAV_ROOT/install")" && -f "$p/share/tf2_msgs/package.xml" ]]; then
            echo "$p"
            return 0
        fi
    done
    return 0
}

# exec_supervisor MODULE ARGS...: the thin wrappers' body (run_scenario.sh, run_host.sh): the venv and
# install, UAV_ROOT for the supervisor, then exec (Ctrl-C and SIGTERM reach the supervisor itself)
exec_supervisor() {
    local module="$1"
    shift
    uav_activate
    export UAV_ROOT
    exec python -m "$module" "$@"
}

run_exe() {
    local pkg="$1" exe="$2"
    shift 2
    if command -v ros2 >/dev/null 2>&1; then
        if [[ "${UAV_EXEC:-0}" == 1 ]]; then exec ros2 run "$pkg" "$exe" "$@"; fi
        ros2 run "$pkg" "$exe" "$@"
        return
    fi
    local d
    for d in "$UAV_ROOT/install/$pkg/lib/$pkg" "$UAV_ROOT/install/lib/$pkg"; do
        if [[ -x "$d/$exe" ]]; then
            if [[ "${UAV_EXEC:-0}" == 1 ]]; then exec "$d/$exe" "$@"; fi
            "$d/$exe" "$@"
            return
        fi
    done
    echo "[uav] executable '$exe' of package '$pkg' not found under install/ (and no ros2 on PATH)" >&2
    return 127
}

# default_sim_time EXE: the use_sim_time a node of the graph runs with unless told otherwise
# (same rule as nodes/composed.py).
default_sim_time() {
    case "$1" in
        quadrotor_leader|efd_shape_broadcaster) echo true ;;
        *) echo false ;;
    esac
}

# run_node EXE [--ns NS] [--scenario FILE] [--params-file FILE] [--mode M] [--case C]
#              [-p name:=value]... [-r from:=to]... [-- more ros args]
# Starts one node of uav_ugv_formation (ros2 run or the installed executable),
# turning the options into --ros-args. use_sim_time is on for the leader and the shape
# broadcaster (their realtime timers tick on the node clock), off for the plant (it owns
# simulated time) and for formation_controller and torque_controller, which take every
# time from message stamps (off saves them a /clock callback per step); -p use_sim_time:=...
# overrides.
run_node() {
    local exe="$1"
    shift
    local ros=(--ros-args) sim_time=""
    while (($#)); do
        case "$1" in
            --ns) ros+=(-r "__ns:=/${2#/}"); shift 2 ;;
            --scenario) ros+=(-p "scenario:=$(realpath "$2")"); shift 2 ;;
            --params-file) ros+=(--params-file "$(realpath "$2")"); shift 2 ;;
            --mode) ros+=(-p "mode:=$2"); shift 2 ;;
            --case) ros+=(-p "case:=$2"); shift 2 ;;
            -p) [[ "$2" == use_sim_time:=* ]] && sim_time="${2#use_sim_time:=}"; ros+=(-p "$2"); shift 2 ;;
            -r) ros+=(-r "$2"); shift 2 ;;
            --) shift; ros+=("$@"); break ;;
            -h|--help)
                echo "usage: $(basename "$0") [--ns NS] [--scenario FILE] [--params-file FILE] [--mode lockstep|realtime] [--case 1|2] [-p name:=value]... [-r from:=to]... [-- ros args]"
                return 0 ;;
            *) echo "[uav] unknown option '$1' (see --help)" >&2; return 2 ;;
        esac
    done
    [[ -z "$sim_time" ]] && sim_time="$(default_sim_time "$exe")"
    ros+=(-p "use_sim_time:=$sim_time")
    UAV_EXEC=1 run_exe uav_ugv_formation "$exe" "${ros[@]}"   # exec: signals reach the node itself
}

# fast_discovery_server_exec ARGS: exec Fast DDS's discovery server (run_host.sh ground --serve-discovery).
# The pip wheels put its libraries beside the venv's lib/ and in the wheel's own .libs folder.
fast_discovery_server_exec() {
    if [[ -n "${VIRTUAL_ENV:-}" ]]; then
        local libs
        libs="$(python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/ros_fastrtps.libs"
        export LD_LIBRARY_PATH="$VIRTUAL_ENV/lib:$libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
    fi
    exec fast-discovery-server "$@"
}
