# The leader-follower of the paper's Example 1 written as an expression system: the same closed
# loop as configs/leader_follower.yaml (tests compare both cell by cell). The leader's position
# is carried as two uncontrolled states whose known velocity enters f.
scenario: system
dt: 0.01                  # s
steps: 1000               # 10 s
system:
  name: leader-follower (expressions)
  states: [x, y, psi, leader_x, leader_y]   # m, m, rad, m, m
  inputs: [v, omega]                        # m/s, rad/s
  units: {x: m, y: m, psi: rad, leader_x: m, leader_y: m, v: m/s, omega: rad/s}   # axis labels: one unit per axis
  constants:
    leader_speed_x: 1.0       # m/s
    leader_amplitude_y: 12.0  # m/s
    leader_frequency: 2.0     # Hz
    fov_deg: 60.0             # field of view
    s_min: 0.3                # m
    s_max: 3.0                # m
  x0: [0.0, 0.2, 0.0, 1.0, 0.0]
  plane: {x: x, y: y, heading: psi}   # the scene figure's plane (scene.png)
  f: ["0", "0", "0", "leader_speed_x", "leader_amplitude_y*sin(2*pi*leader_frequency*t)"]
  g:
    - ["cos(psi)", "0"]
    - ["sin(psi)", "0"]
    - ["0", "1"]
    - ["0", "0"]
    - ["0", "0"]
  barriers:
    - name: h1                # keep within range s <= s_max
      h: "(s_max**2 - (leader_x - x)**2 - (leader_y - y)**2)/(s_max**2 - s_min**2)"
      rate: alpha1
    - name: h2                # keep a minimum distance s >= s_min
      h: "((leader_x - x)**2 + (leader_y - y)**2 - s_min**2)/(s_max**2 - s_min**2)"
      rate: alpha2
    - name: h3                # keep the leader in the field of view
      h: >-
        (((leader_x - x)*cos(psi) + (leader_y - y)*sin(psi))
        / sqrt((leader_x - x)**2 + (leader_y - y)**2) - cos(pi*fov_deg/360))
        / (1 - cos(pi*fov_deg/360))
      rate: alpha3
  clfs:
    - name: V                 # distance to the middle of the range
      V: "(sqrt((leader_x - x)**2 + (leader_y - y)**2) - (s_min + s_max)/2)**2"
      rate: k
      slack_weight: 100.0
  cost: "v**2 + omega**2"
  reward: "-log(exp(-10*h1) + exp(-10*h2) + exp(-10*h3))/10"   # smooth minimum of h1, h2, h3
controller:
  params: {alpha1: 0.15, alpha2: 0.15, alpha3: 0.15, k: 0.1}   # rates, 1/s
adaptation:
  method: rfggd
  mode: online            # adapt before every control step (expression systems default to offline)
  horizon: 20             # look-ahead H in steps (0 = constant parameters)
  max_updates_per_step: 10
  starts: 64
  trust_radius: 0.05
  trust_radius_max: 1.0
  trust_radius_min: 0.001
sweep:
  axes:
    alpha3: {values: [0.1, 0.15, 0.3]}
    alpha1: {values: [0.05, 0.15, 1.0]}
