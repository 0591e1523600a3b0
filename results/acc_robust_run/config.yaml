scenario: system
dt: 0.02
steps: 1000
seed: 0
system:
  name: ACC, robust barrier
  states:
  - v
  - z
  inputs:
  - u
  constants:
    M: 1650.0
    M0: 1650.0
    f0: 0.1
    f1: 5.0
    f2: 0.25
    g: 9.81
    v0: 13.89
    vd: 24.0
    tau: 1.8
  x0:
  - 20.0
  - 100.0
  f:
  - -(f0 + f1*v + f2*v**2)/M
  - v0 - v
  g:
  - - 0.3*g*M0/M
  - - '0'
  barriers:
  - name: headway
    h: z - tau*v
    rate: alpha
    class_k: linear
    robust:
      sigma: tau*sqrt(((f0 + 6*v + 0.3*v**2)/1500 - (f0 + 4*v + 0.2*v**2)/1800)**2
        + (0.1*0.3*g)**2)
  clfs:
  - name: speed
    V: (v - vd)**2
    rate: k
    slack_weight: 1.0
  cost: u**2
  reward: -(v - vd)**2/vd**2
  signals: []
  units:
    v: m/s
    z: m
    u: 0.3 M₀g
controller:
  params:
    alpha: 5.0
    k: 5.0
  input_bounds:
    u:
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
  horizon: 150
  starts: 16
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
    alpha:
      start: 0.0
      stop: 5.0
      num: 21
      scale: linear
    k:
      start: 0.0
      stop: 5.0
      num: 11
      scale: linear
  chunk_size: 2500
  max_cells: 1000000
uncertainty:
  mismatch:
    M:
    - 1500
    - 1800
    f1:
    - 4
    - 6
    f2:
    - 0.2
    - 0.3
  disturbance:
    v: 0.05
  x0: {}
  samples: 1000
  seed: 0
  chunk_size: 250
  auto_workers: true
figures:
  format:
  - png
