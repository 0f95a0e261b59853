# Sec. 7.2, Experiment 2: three Robotino robots deploy around the virtual leader, then
# track a time-varying formation while it follows Table 3 (joined, see docs/scenario.md).
name: robotino_exp2
description: "Sec. 7.2 Experiment 2: TVF tracking (31)-(33) by three Robotino robots, virtual leader"
dt: 0.1
case: 1
seed: 2

shape:
  n_h: 1
  efd: {A: [0.75], B: [0.0], C: [0.0], D: [0.75]}
  time_variation:             # A2 = A1 - 0.2 sin(0.1πt), D2 = D1 + 0.3 cos(0.1πt)
    A: ["-0.2*sin(0.1*pi*t)"]
    D: ["0.3*cos(0.1*pi*t)"]

leader:
  model: virtual
  reference:
    blend_s: 1.0
    start_blend_s: 2.0
    hold_blend_s: 2.0
    pieces:
      - {until: 10.0, x: "0.1*t - 1", y: "1.225", z: "0", psi: "0"}
      # Table 3 prints x = 0.85 + 1.92 cos(0.1πt), y = 3 + 1.92 sin(0.1πt), which starts
      # 2 m away from where the first piece ends; this circle leaves (0, 1.225) along +x.
      - {until: 20.0, x: "-1.92*sin(0.1*pi*t)", y: "3.145 + 1.92*cos(0.1*pi*t)", z: "0", psi: "0.1*(t - 10) - pi/6"}

robots:
  names: [robotino1, robotino2, robotino3]
  initial_poses:
    - [-2.0, 0.3, 0.0]
    - [0.2, 0.6, 1.57]
    - [-1.0, 2.6, -1.57]
  params: {m: 20.0, I: 0.45, R_w: 0.04, L_w: 0.132, d: 0.0, m_c: 18.0, I_w: 0.0005}
  friction: {v: 0.1, w: 0.12}
  disturbance: false

deployment:
  gains: {K_x: 1.5, K_y: 1.5, K_theta: 0.3, K_v: 0.9}
  lambda1: 0.2
  filter: {omega: 2.0, zeta: 1.0}
  force_max: 0.5
  tolerance_m: 0.03
  time_limit_s: 40.0

tvf:
  duration_s: 20.0
  # Divergence bound (exit 6). The default, sqrt(area/pi) of the curve, is 0.887 m here, but Exp. 2 asks
  # up to 1.17 m/s and 33 rad/s of a robot that drives 0.68 m/s and 1.18 rad/s: the Robotino model alone
  # (core/robotino_sim.py, no network) overshoots 0.88 m, and through the bridges 1.0-1.9 m (README,
  # Closing the loop; 1.93 m at load 17-20). 3 m: over three times the model's overshoot and above every
  # through-bridge figure measured, so only a run that really lost a robot fails as diverged.
  max_error_m: 3.0
  gains: {K_x: 8.0, K_y: 11.0, K_theta: 4.0, K_v: 0.8}

case1:
  servo_gain: [8.0, 8.0]
