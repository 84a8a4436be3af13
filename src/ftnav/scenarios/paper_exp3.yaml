name: paper_exp3
summary: "Paper exp. 3: through a 0.72 m opening, the narrowest 'wide' gap (gap)"
description: >-
  Paper experiment 3 (text and Table 1 row 3): the two obstacles of experiment 2 moved closer,
  a 0.72 m opening (2.06 robot diameters, the narrowest the gap navigator's default classes call
  "wide"); the robot judges the gap navigable and goes between them. Compared with Table 1's
  P_L = 2.7349 m (the text's 2.1349 m is taken as a typo: see docs/paper_reproduction.md).
reproduces: >-
  Paper section 3: "In the third experiment shown in Fig. 10a, the gap between the obstacles
  is reduced. The robot correctly identified the gap as navigable and went in between."
world:
  bounds: [-0.8, 2.4, -2.4, 0.9]
  walls_around: true
  obstacles:
    - {type: circle, center: [1.111, -0.389], radius: 0.15}
    - {type: circle, center: [0.389, -1.111], radius: 0.15}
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
