scenario: system
dt: 0.02
steps: 500
seed: 0
system:
  name: double integrator
  states:
  - px
  - py
  - vx
  - vy
  inputs:
  - ax
  - ay
  constants:
    cx: 4.0
    cy: 0.3
    r: 1.0
    gx: 8.0
    gy: 0.0
  x0:
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  f:
  - vx
  - vy
  - '0'
  - '0'
  g:
  - - '0'
    - '0'
  - - '0'
    - '0'
  - - '1'
    - '0'
  - - '0'
    - '1'
  barriers:
  - name: obstacle
    h: (px - cx)**2 + (py - cy)**2 - r**2
    rate:
    - p1
    - p2
    class_k: linear
  clfs:
  - name: goal
    V: (vx + 0.5*(px - gx))**2 + (vy + 0.5*(py - gy))**2
    rate: k
    slack_weight: 10.0
  cost: ax**2 + ay**2
  reward: -sqrt((px - gx)**2 + (py - gy)**2)
  signals: []
  plane:
    x: px
    y: py
  units:
    px: m
    py: m
    vx: m/s
    vy: m/s
    ax: m/s²
    ay: m/s²
controller:
  params:
    p1: 1.0
    p2: 1.0
    k: 1.0
  input_bounds:
    ax:
    - -1.0
    - 1.0
    ay:
    - -1.0
    - 1.0
  backend: fast
  margin: 0.0
  tune_margin: false
  margin_max: 1.0
adaptation:
  method: rfggd
  mode: offline
  variant: verified
  iterations: 20
  horizon: 100
  starts: 0
  refine: 3
  max_updates_per_step: 10
  replan_every: 50
  trust_radius: 5.0
  trust_radius_min: 0.001
  trust_radius_max: 100.0
  grow: 2.0
  shrink: 0.5
  learning_rate: 0.01
  paper_box: 100.0
sweep:
  axes:
    p1:
      start: 0.1
      stop: 10.0
      num: 40
      scale: log
    p2:
      start: 0.1
      stop: 10.0
      num: 40
      scale: log
  chunk_size: 2500
  max_cells: 1000000
figures:
  format:
  - png
