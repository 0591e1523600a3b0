# Adaptive cruise control (Ames, Grizzle & Tabuada 2014), written as an expression system.
# The ego car (speed v) follows a lead car at constant speed v0 with gap z. The barrier keeps a
# headway of tau seconds, the CLF drives v to the desired speed vd, and the wheel force is
# bounded by +-0.3 M g. With these constants a large alpha runs into the braking limit after a
# few seconds: infeasibility that comes from the actuators.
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
  params: {alpha: 1.0, k: 5.0}     # 1/s
  input_bounds: {u: ["-0.3*M*g", "0.3*M*g"]}
adaptation:
  method: rfggd
  iterations: 20
  starts: 16              # 16 Sobol starts, the best 3 refined
  horizon: 150            # online (--set adaptation.mode=online): a 3 s look-ahead,
  replan_every: 50        # the reward update every 50 steps (an infeasible look-ahead at once,
  max_updates_per_step: 10   # with up to 10 updates a step)
sweep:
  axes:
    alpha: {start: 0.1, stop: 10.0, num: 40, scale: log}
    k: {start: 0.1, stop: 10.0, num: 40, scale: log}
