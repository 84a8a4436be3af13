name: paper_exp1
summary: "Paper exp. 1: an obstacle on the straight line to the goal (gap)"
description: >-
  Paper experiment 1 (text and Table 1 row 1): an obstacle (circle r 0.15 m) on the straight
  line from the start (0,0) to the goal (1.5,-1.5), with four other obstacles around the robot.
  Platform as in the paper: 0.35 m disc robot, laser 200 deg in 20 sectors, T = 1 s, ~0.03 m/s.
  The robot starts facing +x (the paper does not give the heading). Numbering: the text's.
reproduces: >-
  Paper section 3: "In the first experiment, an obstacle is placed along the robot direct
  path, which is the straight line that connects the robot's initial configuration to the target
  configuration. There were also other obstacles surrounding the robot as shown in Figure 8."
world:
  bounds: [-0.8, 2.4, -2.4, 0.9]
  walls_around: true
  obstacles:
    - {type: circle, center: [0.8, -0.8], radius: 0.15}
    - {type: circle, center: [0.65, 0.35], radius: 0.15}
    - {type: rect, center: [1.6, -0.5], size: [0.3, 0.3], yaw_deg: 30}
    - {type: circle, center: [0.2, -1.3], radius: 0.15}
    - {type: rect, center: [-0.45, -0.4], size: [0.2, 0.4]}
robot: {preset: paper}
actuator: {tau_s: 0.0, noise_std_mps: 0.001}
sensors:
  laser: {fov_deg: 200, n_beams: 200, range_min_m: 0.02, range_max_m: 4.0, noise_std_m: 0.003, mount_x_m: 0.175, n_sectors: 20}
start: {x_m: 0.0, y_m: 0.0, theta_deg: 0}
goal: {x_m: 1.5, y_m: -1.5}
goal_tolerance_m: 0.1
time_limit_s: 400
physics_dt_s: 0.05
control_dt_s: 1.0
v_max_mps: 0.05
navigator:
  name: gap
  # brake_to_stop off: the paper's method has no braking-distance cap (docs/gap_navigator.md)
  params: {v_mps: 0.03, trap_strategy: follow, no_progress_window_s: 15.0, brake_to_stop: false}
seed: 0
