scenario: leader_follower
dt: 0.01
steps: 1000
seed: 0
leader_follower:
  follower_start:
  - 0.0
  - 0.2
  - 0.0
  leader_start:
  - 1.0
  - 0.0
  leader_speed_x: 1.0
  leader_amplitude_y: 12.0
  leader_frequency: 2.0
  fov_deg: 60.0
  s_min: 0.3
  s_max: 3.0
  slack_weight: 100.0
  reward_rho: 10.0
controller:
  params:
    k: 0.1
    alpha1: 0.15
    alpha2: 0.15
    alpha3: 0.15
  input_bounds:
    v:
    - -4.0
    - 4.0
    omega:
    - -4.0
    - 4.0
  backend: fast
  margin: 0.0
  tune_margin: false
  margin_max: 1.0
adaptation:
  method: rfggd
  mode: offline
  variant: verified
  iterations: 20
  horizon: 20
  starts: 64
  refine: 3
  max_updates_per_step: 10
  replan_every: 1
  trust_radius: 0.05
  trust_radius_min: 0.001
  trust_radius_max: 1.0
  grow: 2.0
  shrink: 0.5
  learning_rate: 0.01
  paper_box: 100.0
sweep:
  axes:
    adaptation.horizon:
      scale: linear
      values:
      - 0.0
      - 5.0
      - 20.0
    alpha3:
      scale: linear
      values:
      - 0.1
      - 0.15
      - 0.3
  chunk_size: 1
  max_cells: 1000000
figures:
  format:
  - png
