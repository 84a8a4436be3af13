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
  obstacles:
  - points:
    - - 0.5
      - 0.5
    - - 1.0
      - 0.5
    - - 1.5
      - 0.5
    type: polygon
  walls_around: true
