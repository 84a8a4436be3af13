faults:
- kind: invalid_depth_row
  onset_s: 1
goal:
  x_m: 2.0
  y_m: 0.0
start:
  x_m: 0.0
  y_m: 0.0
time_limit_s: 3.0
world:
  bounds:
  - -1
  - 3
  - -1.5
  - 1.5
  obstacles: []
  walls_around: true
