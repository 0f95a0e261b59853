"""Topic names and types of the graph: the contract between nodes, recorder, replay and report.

Per-robot topics live in the robot's namespace (``/<name>/...``, name from the
scenario's ``robots.names``); frames follow REP 103/105 with a per-robot prefix
(``<name>/odom``, ``<name>/base_link``) under a shared ``map`` frame.
"""
from __future__ import annotations

CLOCK = "/clock"                          # rosgraph_msgs/msg/Clock (ugv_plant)
LEADER_STATE = "/leader/state"            # uav_ugv_msgs/msg/LeaderState (quadrotor_leader)
FORMATION_SHAPE = "/formation/shape"      # uav_ugv_msgs/msg/FormationShape (efd_shape_broadcaster)
FORMATION_PHASE = "/formation/phase"      # std_msgs/msg/UInt8, FormationShape.PHASE_* on change, latched (efd_shape_broadcaster)

# relative names, resolved in the robot namespace
ODOM = "odom"                             # nav_msgs/msg/Odometry (ugv_plant or robotino_bridge rest backend)
CMD_VEL = "cmd_vel"                       # geometry_msgs/msg/TwistStamped (or Twist) (formation_controller)
TRACKING = "tracking"                     # uav_ugv_msgs/msg/TrackingState (formation_controller)
WHEEL_TORQUES = "wheel_torques"           # uav_ugv_msgs/msg/WheelTorques (torque_controller)
WHEEL_SPEEDS = "wheel_speeds"             # sensor_msgs/msg/JointState (robotino_bridge)
ESTOP = "estop"                           # std_msgs/msg/Bool (robotino_bridge input)
ACTUATION_LATENCY = "actuation_latency"   # std_msgs/msg/Float64, s: how old the command applied at the last tick was (ugv_plant, realtime; not recorded)
# robotino_bridge outputs (in the robot namespace)
MOTOR_SPEEDS_RPM = "motor_speeds_rpm"     # sensor_msgs/msg/JointState, velocity in rpm at the motor
CMD_VEL_SENT = "cmd_vel_sent"             # geometry_msgs/msg/TwistStamped, the twist actually sent to the robot
BUMPER = "bumper"                         # std_msgs/msg/Bool (rest backend)
IR_SCAN = "ir_scan"                       # sensor_msgs/msg/LaserScan, the nine IR distance sensors (rest backend)
BATTERY = "battery"                       # sensor_msgs/msg/BatteryState (rest backend)

# the 3-D view (formation_visualizer; core/viz.py, ros/markers.py)
TF = "/tf"                                # tf2_msgs/msg/TFMessage: <r>/odom -> <r>/base_link, map -> leader/base_link
TF_STATIC = "/tf_static"                  # tf2_msgs/msg/TFMessage, latched: map -> <r>/odom
MARKERS = "/formation/markers"            # visualization_msgs/msg/MarkerArray, every marker_period_s
DIAGNOSTICS = "/diagnostics"              # diagnostic_msgs/msg/DiagnosticArray (visualizer per robot; robotino_bridge)
VIZ_TOPICS = (TF, TF_STATIC, MARKERS, DIAGNOSTICS)

TYPES = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    LEADER_STATE: "uav_ugv_msgs/msg/LeaderState",
    FORMATION_SHAPE: "uav_ugv_msgs/msg/FormationShape",
    FORMATION_PHASE: "std_msgs/msg/UInt8",
    ODOM: "nav_msgs/msg/Odometry",
    CMD_VEL: "geometry_msgs/msg/TwistStamped",
    TRACKING: "uav_ugv_msgs/msg/TrackingState",
    WHEEL_TORQUES: "uav_ugv_msgs/msg/WheelTorques",
    WHEEL_SPEEDS: "sensor_msgs/msg/JointState",
    ESTOP: "std_msgs/msg/Bool",
    ACTUATION_LATENCY: "std_msgs/msg/Float64",
    TF: "tf2_msgs/msg/TFMessage",
    TF_STATIC: "tf2_msgs/msg/TFMessage",
    MARKERS: "visualization_msgs/msg/MarkerArray",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
}


def robot_topic(robot: str, name: str) -> str:
    """Absolute topic of a per-robot relative name, e.g. ('ugv1', 'odom') -> '/ugv1/odom'."""
    return f"/{robot}/{name}"


def graph_topics(robots: list[str], viz: bool = True) -> dict[str, str]:
    """Every topic of a simulated run and its type (what the recorder records).

    ``viz``: with the 3-D view's topics (``VIZ_TOPICS``, formation_visualizer).
    """
    out = {CLOCK: TYPES[CLOCK], LEADER_STATE: TYPES[LEADER_STATE], FORMATION_SHAPE: TYPES[FORMATION_SHAPE],
           FORMATION_PHASE: TYPES[FORMATION_PHASE]}
    for r in robots:
        for rel in (ODOM, CMD_VEL, TRACKING, WHEEL_TORQUES):
            out[robot_topic(r, rel)] = TYPES[rel]
    if viz:
        out.update({t: TYPES[t] for t in VIZ_TOPICS})
    return out


# ----------------------------------------------------------------------------- runs on Robotino bridges
RECORDER_MATCHED = "/recorder/matched"    # std_msgs/msg/String, latched: JSON list of topics the recorder has matched
TYPES.update({MOTOR_SPEEDS_RPM: "sensor_msgs/msg/JointState", CMD_VEL_SENT: "geometry_msgs/msg/TwistStamped",
              BUMPER: "std_msgs/msg/Bool", IR_SCAN: "sensor_msgs/msg/LaserScan", BATTERY: "sensor_msgs/msg/BatteryState"})
# what one robotino_bridge (rest backend) publishes in its robot's namespace
BRIDGE_OUTPUTS = (ODOM, WHEEL_SPEEDS, MOTOR_SPEEDS_RPM, CMD_VEL_SENT, BUMPER, IR_SCAN, BATTERY)


def bridge_run_topics(robots: list[str]) -> dict[str, str]:
    """Every topic of a run through Robotino bridges (no plant, no ``/clock``, Case 1) and its type.

    The leader's, the broadcaster's and the controllers' topics, each bridge's outputs
    (:data:`BRIDGE_OUTPUTS`, ``odom`` among them) and each robot's ``estop``: what the
    recorder records in ``run_scenario.sh --robots rest-emulator|rest``.
    """
    out = {LEADER_STATE: TYPES[LEADER_STATE], FORMATION_SHAPE: TYPES[FORMATION_SHAPE],
           FORMATION_PHASE: TYPES[FORMATION_PHASE]}
    for r in robots:
        for rel in (CMD_VEL, TRACKING, *BRIDGE_OUTPUTS, ESTOP):
            out[robot_topic(r, rel)] = TYPES[rel]
    return out


# Topics that move a robot (bag/replay.py keeps them off the robots' topics unless --allow-commands).
COMMAND_NAMES = (CMD_VEL, WHEEL_TORQUES, ESTOP)


def is_command_topic(topic: str) -> bool:
    """True for a robot command topic, ``/<robot>/cmd_vel``, ``/<robot>/wheel_torques``, ``/<robot>/estop``."""
    parts = topic.strip("/").split("/")
    return len(parts) >= 2 and parts[-1] in COMMAND_NAMES
