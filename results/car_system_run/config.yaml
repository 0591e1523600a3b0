scenario: system
dt: 0.01
steps: 150
seed: 0
system:
  name: car (expressions)
  states:
  - x
  inputs:
  - u
  constants:
    c: 0.3
  x0:
  - 0.5
  f:
  - '0'
  g:
  - - '1'
  barriers:
  - name: h1
    h: x - t
    rate: a
    class_k: linear
  - name: h2
    h: 1 + c*t - x
    rate: b
    class_k: linear
  clfs: []
  cost: -u
  signals: []
  units: {}
controller:
  params:
    a: 3.0
    b: 1.0
  input_bounds: {}
  backend: fast
  margin: 0.0
  tune_margin: false
  margin_max: 1.0
adaptation:
  method: rfggd
  mode: offline
  variant: verified
  iterations: 20
  horizon: 50
  starts: 0
  refine: 3
  max_updates_per_step: 10
  replan_every: 10
  trust_radius: 5.0
  trust_radius_min: 0.001
  trust_radius_max: 100.0
  grow: 2.0
  shrink: 0.5
  learning_rate: 0.01
  paper_box: 100.0
sweep:
  axes:
    a:
      start: 0.1
      stop: 5.0
      num: 50
      scale: linear
    b:
      start: 0.1
      stop: 5.0
      num: 50
      scale: linear
  chunk_size: 2500
  max_cells: 1000000
figures:
  format:
  - png
