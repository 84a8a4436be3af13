name: thesis_static_accommodated
summary: "Thesis ch. 5, static: 0.2 m/s bias at 60 s, accommodated (planned)"
description: >-
  Thesis chapter 5, static obstacles: bias 0.2 m/s on both wheels at 60 s, detected, estimated
  and accommodated. The QBot 2 maps the room with one turn, plans with A* and follows the path
  to the target (2.6, 0).
reproduces: >-
  Bellur Ravindra (2018), 5.1.2: "The estimated fault parameter was used for the fault
  accommodation. This helps the robot to continue in the generated trajectory and reach the
  target"; "the estimated fault magnitude is at 0.2"; "The fault estimate reaches 0.2 in about
  10 seconds" (Fig. 5.5, 5.6, 5.14). World, robot and navigator as in thesis_static, but slower:
  v_max_mps 0.03 instead of 0.035, so that the accommodated run is still going when the estimate
  settles (the robot is 1.17 m from the origin at 60 s; thesis: about 1.5 m). Diagnosis: the
  thesis' single bias on both wheels (eq. 3.10-3.12, estimation mode symmetric); the threshold's
  eta_bar is derived from this file's actuator, encoder and heading noise
  (docs/thesis_reproduction.md).
robot: {preset: qbot2}
sensors:
  laser: null
  depth: {n_cols: 640, fov_deg: 57, range_min_m: 0.5, range_max_m: 6.0, noise_std_m: 0.01}
world:
  bounds: [-1.5, 4.0, -2.0, 2.0]
  walls_around: true
  obstacles:
    - {type: rect, center: [1.2, 1.2], size: [0.4, 0.4]}
    - {type: circle, center: [2.1, -1.2], radius: 0.2}
    - {type: rect, center: [0.4, -1.3], size: [0.5, 0.3], yaw_deg: 15}
start: {x_m: 0.0, y_m: 0.0, theta_deg: 0}
goal: {x_m: 2.6, y_m: 0.0}
goal_tolerance_m: 0.1
time_limit_s: 400
physics_dt_s: 0.01
control_dt_s: 0.1
v_max_mps: 0.03
navigator:
  name: planned
  params: {mapping_sensor: depth, localization: odometry, spin_w_radps: 0.3}
faults:
  - {onset_s: 60.0, bias_left_mps: 0.2, bias_right_mps: 0.2}
diagnosis:
  enabled: true
  accommodate: true
  params: {mode: symmetric}
seed: 0
