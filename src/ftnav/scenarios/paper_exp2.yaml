name: paper_exp2
summary: "Paper exp. 2: through a 0.9 m opening between two obstacles (gap)"
description: >-
  Paper experiment 2 (text and Table 1 row 2): two obstacles (circles r 0.15 m) either side of
  the straight line to the goal with a 0.9 m opening between them; the robot passes between them
  on an almost straight path. Paper platform and timing (see paper_exp1). Numbering: the text's.
reproduces: >-
  Paper section 3: "In the second experiment shown in Fig. 9a, the robot successfully avoids
  the 2 obstacles, and drives its way to q_target as shown Fig. 9b."
world:
  bounds: [-0.8, 2.4, -2.4, 0.9]
  walls_around: true
  obstacles:
    - {type: circle, center: [1.17, -0.33], radius: 0.15}
    - {type: circle, center: [0.33, -1.17], radius: 0.15}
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
