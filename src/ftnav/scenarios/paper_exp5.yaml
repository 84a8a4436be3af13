name: paper_exp5
summary: "Paper exp. 5: a U-shaped dead end on the direct path (gap, follow)"
description: >-
  Paper experiment 5 as the TEXT numbers it (Fig. 12; Table 1 row 4, P_L 5.4778 m, 169 s): a
  U-shaped dead end (0.7 m wide, 0.8 m deep) open toward the robot on the direct path, the goal
  behind its bottom; the robot drives in, finds it blocked, turns back out and goes around the
  obstacles to the goal. Uses the gap navigator's trap_strategy "follow".
reproduces: >-
  Paper section 3: "In the fifth experiment shown in Fig. 12a, the robot discovers the dead
  end and turns around the obstacles to reach q_target."
world:
  bounds: [-0.8, 2.6, -2.6, 1.2]
  walls_around: true
  obstacles:
    - {type: rect, center: [0.955, -0.389], size: [0.8, 0.1], yaw_deg: -45}
    - {type: rect, center: [0.389, -0.955], size: [0.8, 0.1], yaw_deg: -45}
    - {type: rect, center: [0.990, -0.990], size: [0.1, 0.9], yaw_deg: -45}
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
