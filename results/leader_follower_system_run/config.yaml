scenario: system
dt: 0.01
steps: 1000
seed: 0
system:
  name: leader-follower (expressions)
  states:
  - x
  - y
  - psi
  - leader_x
  - leader_y
  inputs:
  - v
  - omega
  constants:
    leader_speed_x: 1.0
    leader_amplitude_y: 12.0
    leader_frequency: 2.0
    fov_deg: 60.0
    s_min: 0.3
    s_max: 3.0
  x0:
  - 0.0
  - 0.2
  - 0.0
  - 1.0
  - 0.0
  f:
  - '0'
  - '0'
  - '0'
  - leader_speed_x
  - leader_amplitude_y*sin(2*pi*leader_frequency*t)
  g:
  - - cos(psi)
    - '0'
  - - sin(psi)
    - '0'
  - - '0'
    - '1'
  - - '0'
    - '0'
  - - '0'
    - '0'
  barriers:
  - name: h1
    h: (s_max**2 - (leader_x - x)**2 - (leader_y - y)**2)/(s_max**2 - s_min**2)
    rate: alpha1
    class_k: linear
  - name: h2
    h: ((leader_x - x)**2 + (leader_y - y)**2 - s_min**2)/(s_max**2 - s_min**2)
    rate: alpha2
    class_k: linear
  - name: h3
    h: (((leader_x - x)*cos(psi) + (leader_y - y)*sin(psi)) / sqrt((leader_x - x)**2
      + (leader_y - y)**2) - cos(pi*fov_deg/360)) / (1 - cos(pi*fov_deg/360))
    rate: alpha3
    class_k: linear
  clfs:
  - name: V
    V: (sqrt((leader_x - x)**2 + (leader_y - y)**2) - (s_min + s_max)/2)**2
    rate: k
    slack_weight: 100.0
  cost: v**2 + omega**2
  reward: -log(exp(-10*h1) + exp(-10*h2) + exp(-10*h3))/10
  signals: []
  plane:
    x: x
    y: y
    heading: psi
  units:
    x: m
    y: m
    psi: rad
    leader_x: m
    leader_y: m
    v: m/s
    omega: rad/s
controller:
  params:
    alpha1: 0.15
    alpha2: 0.15
    alpha3: 0.15
    k: 0.1
  input_bounds: {}
  backend: fast
  margin: 0.0
  tune_margin: false
  margin_max: 1.0
adaptation:
  method: none
  mode: online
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
    alpha3:
      scale: linear
      values:
      - 0.1
      - 0.15
      - 0.3
    alpha1:
      scale: linear
      values:
      - 0.05
      - 0.15
      - 1.0
  chunk_size: 2500
  max_cells: 1000000
figures:
  format:
  - png
