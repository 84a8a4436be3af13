name: thesis_static
summary: "Thesis (a): map with one turn, A* to the target 2.6 m ahead (planned)"
description: >-
  Thesis experiment (a), static obstacles: the Qbot2 spins once in place to map the room with
  its Kinect depth row, plans with A* and drives to the target 2.6 m straight ahead.
reproduces: >-
  Bellur Ravindra (2018), ch. 5 and 5.1.1: "The robot's origin is defined as (0,0) and the
  target chosen to test is straight ahead at a distance of 2.6m from the robot (2.6,0)";
  "Static obstacles which are present during the generation of the map"; "the robot does not
  encounter any obstacle along its way ... the robot is expected to follow a straight line".
  The layout is only described in words: three obstacles of the room lie beside the straight
  line (none within the inflated buffer of it), so the planned path is the straight line.
  Speeds: the fault at 60 s happens ~1.5 m from the origin (5.1.2), i.e. ~0.035 m/s after a
  ~21 s initial turn at 0.3 rad/s. The control period is not stated in the thesis (0.1 s here).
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
v_max_mps: 0.035
navigator:
  name: planned
  params: {mapping_sensor: depth, localization: odometry, spin_w_radps: 0.3}
seed: 0
