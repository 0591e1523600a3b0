# The adaptive cruise control of configs/acc.yaml on a wrong model: the true car's mass and
# rolling resistance differ from the controller's model (M, f1, f2 drawn per sample) and the
# speed is disturbed by Gaussian noise. `rfggd run configs/acc_uncertain.yaml` adapts alpha and
# k on the model (nominal RFGGD), then on 16 sampled true systems at once (robust RFGGD), and
# evaluates theta0, both adapted thetas on 1000 fresh samples: robustness.csv, robustness.png.
scenario: system
dt: 0.02                  # s
steps: 1000               # 20 s
system:
  name: ACC
  states: [v, z]          # ego speed (m/s), gap to the lead car (m)
  inputs: [u]             # wheel force (N)
  units: {v: m/s, z: m, u: N}   # axis labels: one unit per axis
  constants:
    M: 1650.0             # kg
    f0: 0.1               # N
    f1: 5.0               # N s/m
    f2: 0.25              # N s^2/m^2
    g: 9.81               # m/s^2
    v0: 13.89             # m/s, lead car
    vd: 24.0              # m/s, desired speed
    tau: 1.8              # s, headway
  x0: [20.0, 100.0]
  f: ["-(f0 + f1*v + f2*v**2)/M", "v0 - v"]
  g: [["1/M"], ["0"]]
  barriers:
    - {name: headway, h: "z - tau*v", rate: alpha}
  clfs:
    - {name: speed, V: "(v - vd)**2", rate: k, slack_weight: 1.0}
  cost: "(u/M)**2"
  reward: "-(v - vd)**2/vd**2"     # track the desired speed (Case 1 once feasible)
controller:
  params: {alpha: 5.0, k: 5.0}     # 1/s: alpha = 5 hits the braking limit on the model
  input_bounds: {u: ["-0.3*M*g", "0.3*M*g"]}
adaptation:
  method: rfggd
  iterations: 20
  starts: 16              # Sobol starts, the best refined (nominal and robust)
  horizon: 150            # online (--set adaptation.mode=online): a 3 s look-ahead,
  replan_every: 50        # the reward update every 50 steps (an infeasible look-ahead at once,
  max_updates_per_step: 10   # with up to 10 updates a step)
  robust: {samples: 16, objective: worst, iterations: 10}
uncertainty:
  mismatch: {M: [1500, 1800], f1: [4, 6], f2: [0.2, 0.3]}   # kg, N s/m, N s^2/m^2
  disturbance: {v: 0.05}  # m/s^2, on dv/dt at every step
  samples: 1000
  seed: 0
