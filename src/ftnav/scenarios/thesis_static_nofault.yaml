name: thesis_static_nofault
summary: "Thesis ch. 5, static obstacles, no fault (planned)"
description: >-
  Thesis chapter 5, static obstacles: no fault. The QBot 2 maps the room with one turn, plans
  with A* and follows the path to the target (2.6, 0).
reproduces: >-
  Bellur Ravindra (2018), 5.1.1: "Without the presence of either the obstacle or fault, the
  robot is expected to follow a straight line and reach the target without any deviations"; "the
  residue doesn't exceed the fault detection threshold" (Fig. 5.1, 5.2). World, robot and
  navigator as in thesis_static, but slower: v_max_mps 0.03 instead of 0.035, so that the
  accommodated run is still going when the estimate settles (the robot is 1.17 m from the origin
  at 60 s; thesis: about 1.5 m). Diagnosis: the thesis' single bias on both wheels (eq.
  3.10-3.12, estimation mode symmetric); the threshold's eta_bar is derived from this file's
  actuator, encoder and heading noise (docs/thesis_reproduction.md).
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
diagnosis:
  enabled: true
  accommodate: false
  params: {mode: symmetric}
seed: 0
