name: dwa_goal_near_wall
description: Issue 14 regression, a plain 6 m x 4 m room with the goal 0.5 m from a wall (DWA used to circle it).
robot: {preset: paper}
sensors:
  laser: {fov_deg: 200, n_beams: 200, range_max_m: 4.0, noise_std_m: 0.005, n_sectors: 20}
world:
  bounds: [0.0, 6.0, 0.0, 4.0]
  walls_around: true
  obstacles: []
start: {x_m: 1.0, y_m: 2.0, theta_deg: 0}
goal: {x_m: 5.5, y_m: 2.0}
goal_tolerance_m: 0.1
time_limit_s: 120
physics_dt_s: 0.01
control_dt_s: 0.1
v_max_mps: 0.2
navigator: {name: dwa}
seed: 0
