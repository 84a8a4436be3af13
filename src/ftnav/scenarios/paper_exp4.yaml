name: paper_exp4
summary: "Paper exp. 4: a slotted wall, a blocked path, a reversal (gap, follow)"
description: >-
  Paper experiment 4 as the TEXT numbers it (Fig. 11; Table 1 row 5, P_L 7.4458 m, 227 s): a
  wall across the direct path with a 0.2 m slot (narrower than the robot) whose lower part runs
  into a closed corner; the robot contours the wall toward the goal side, makes no progress,
  reverses along the wall, rounds its upper end and reaches the goal. Uses the gap navigator's
  trap_strategy "follow" (docs/gap_navigator.md).
reproduces: >-
  Paper section 3: "In the fourth experiment shown in Fig. 11a, the robot avoids the narrow
  gap by contouring the obstacles, discovers a blocked path, reverses direction and progresses to
  the target configuration."
world:
  bounds: [-0.8, 2.6, -2.6, 1.4]
  walls_around: true
  obstacles:
    - {type: rect, center: [0.95, -0.3], size: [0.1, 1.1]}
    - {type: rect, center: [0.95, -1.575], size: [0.1, 1.05]}
    - {type: rect, center: [0.6, -2.05], size: [0.8, 0.1]}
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
