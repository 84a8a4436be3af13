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
  map:
    file: /dev/zero
  obstacles: []
  walls_around: true
