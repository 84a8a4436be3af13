name: default
summary: "Demo: the paper's robot crosses a 4 x 3.2 m room past 3 obstacles (gap)"
description: >-
  The demo: the paper's robot and laser cross a walled 4 m x 3.2 m room past three obstacles to
  a goal 2.8 m ahead, with the gap navigator at a 0.1 s control period.
robot: {preset: paper}
sensors:
  laser: {fov_deg: 200, n_beams: 200, range_max_m: 4.0, noise_std_m: 0.005, n_sectors: 20}
world:
  bounds: [-0.6, 3.4, -1.6, 1.6]
  walls_around: true
  obstacles:
    - {type: circle, center: [1.0, 0.1], radius: 0.2}
    - {type: rect, center: [1.9, -0.5], size: [0.3, 0.6], yaw_deg: 20}
    - {type: circle, center: [1.8, 0.8], radius: 0.15}
start: {x_m: 0.0, y_m: 0.0, theta_deg: 0}
goal: {x_m: 2.8, y_m: 0.0}
goal_tolerance_m: 0.1
time_limit_s: 120
physics_dt_s: 0.01
control_dt_s: 0.1
v_max_mps: 0.2
navigator: {name: gap}
seed: 0
