# Tracking state of one UGV (unicycle, nonholonomic) following its reference
# on the formation curve.  World frame, SI units.

uint8 PHASE_DEPLOYMENT=1   # same values as FormationShape.PHASE_*
uint8 PHASE_TVF=2
uint8 PHASE_DONE=3

std_msgs/Header header               # stamp = control time; frame_id = world frame
string robot_name                    # UGV j name
uint8 phase                          # one of PHASE_* above
geometry_msgs/Pose2D reference_pose  # (x_r, y_r, theta_r): reference pose, m, m, rad
float64 reference_v                  # v_r: reference linear velocity, m/s
float64 reference_w                  # omega_r: reference angular velocity, rad/s
geometry_msgs/Pose2D pose            # (x, y, theta): measured robot pose, m, m, rad
float64 e_x                          # e_x: along-track error in the robot frame, m
float64 e_y                          # e_y: cross-track error in the robot frame, m
float64 e_theta                      # e_theta = theta_r - theta (wrapped), rad
float64 v_c                          # v_c: kinematic pseudo-velocity command (linear), m/s
float64 w_c                          # omega_c: kinematic pseudo-velocity command (angular), rad/s
float64 e_v                          # e_v = v_c - v: linear velocity error, m/s
float64 e_w                          # e_omega = omega_c - omega: angular velocity error, rad/s
float64 h_value                      # H(x, y): IPF value at the robot position (dimensionless)
float64 curve_distance               # true distance to the Task-1 EFD curve (nearest point, Newton on delta), m
float64 delta                        # delta_j: curve parameter assigned to this robot, rad
float64 lyapunov                     # V: Lyapunov function value (eq. 34)
bool leader_stale                    # true if no fresh LeaderState/FormationShape was received in time
float64 ipf_distance                 # |H| / |grad H|: the IPF's first-order distance estimate, m
# --- limits and faults (#13, nodes): keep these lines together, at the end ---
bool saturated                       # (v_c, omega_c) was clipped to robots.limits (v_max, w_max)
float64 v_c_unsat                    # v_c of the law before saturation and the re-entry ramp, m/s
float64 w_c_unsat                    # omega_c of the law before saturation and the re-entry ramp, rad/s
float64 reentry_scale                # factor on the command while re-engaging after a leader loss (0 -> 1 over T_re), 1 otherwise
bool odom_invalid                    # this step's odometry was non-finite or out of range: command zero; pose and errors are the last valid ones
