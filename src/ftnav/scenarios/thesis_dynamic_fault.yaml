name: thesis_dynamic_fault
summary: "Thesis ch. 5, dynamic: 0.2 m/s bias at 60 s, not accommodated (planned)"
description: >-
  Thesis chapter 5, a dynamic obstacle: bias 0.2 m/s on both wheels at 60 s, detected but not
  accommodated. The QBot 2 maps the room with one turn, plans with A* and follows the path to
  the target (2.6, 0).
reproduces: >-
  Bellur Ravindra (2018), 5.2.2: "A fault of a constant bias with magnitude 0.2 was introduced
  to both the wheels at 60 seconds. The dynamic obstacle was also introduced in the robot's way.
  The introduction of fault without accommodation, caused the robot to move in circles colliding
  with the obstacle"; "the residue exceeds the threshold immediately" (Fig. 5.9, 5.10, 5.13).
  World, robot and navigator as in thesis_dynamic, but slower: v_max_mps 0.03 instead of 0.035,
  so that the accommodated run is still going when the estimate settles (the robot is 1.15 m
  from the origin at 60 s; thesis: around 1.3 m). Diagnosis: the thesis' single bias on both
  wheels (eq. 3.10-3.12, estimation mode symmetric); the threshold's eta_bar is derived from
  this file's actuator, encoder and heading noise (docs/thesis_reproduction.md).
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
dynamic_obstacles:
  - shape: {type: rect, center: [1.6, 0.0], size: [0.3, 0.3]}
    appear_s: 25.0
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
  accommodate: false
  params: {mode: symmetric}
seed: 0
