# Wheel torques of one differential-drive UGV, and the generalized forces they
# produce (B * tau, B the input matrix of the dynamic model).

std_msgs/Header header   # stamp = command time; frame_id = robot base frame
float64 tau_right        # tau_R: right wheel torque, N*m
float64 tau_left         # tau_L: left wheel torque, N*m
float64 tau_v            # generalized force along the heading (first row of B*tau), N
float64 tau_w            # generalized torque about the vertical axis (second row of B*tau), N*m
bool saturated           # the torques were scaled down to robots.limits.tau_max (#13)
