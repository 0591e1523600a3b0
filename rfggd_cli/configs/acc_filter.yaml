# A safety filter around a driver's throttle: the ACC of acc.yaml, without its CLF.
# The driver's wheel force u_nom is a proportional cruise controller toward v_set = 30 m/s,
# well above the lead car's 13.89 m/s, so on its own it drives into the lead car after 9.3 s.
# The QP changes it as little as it can, min (u - u_nom)², subject to the headway barrier and
# the wheel-force bounds: where u_nom is safe it passes untouched, where not it is projected
# onto the safe half-space. u_nom is a run-time signal: here an expression evaluated at every
# step; from Python the caller passes the driver's input itself.
scenario: system
dt: 0.02                  # s
steps: 1000               # 20 s
system:
  name: ACC safety filter
  states: [v, z]          # ego speed (m/s), gap to the lead car (m)
  inputs: [u]             # wheel force (N)
  signals: [u_nom]        # the driver's wheel force (N): an input to the controller
  units: {v: m/s, z: m, u: N, u_nom: N}   # axis labels: one unit per axis
  constants:
    M: 1650.0             # kg
    f0: 0.1               # N
    f1: 5.0               # N s/m
    f2: 0.25              # N s^2/m^2
    g: 9.81               # m/s^2
    v0: 13.89             # m/s, lead car
    tau: 1.8              # s, headway
    v_set: 30.0           # m/s, the driver's cruise speed
    k_p: 300.0            # N s/m, the driver's gain
  x0: [20.0, 100.0]
  f: ["-(f0 + f1*v + f2*v**2)/M", "v0 - v"]
  g: [["1/M"], ["0"]]
  barriers:
    - {name: headway, h: "z - tau*v", rate: alpha}
  cost: "((u - u_nom)/M)**2"          # the filter: as close to the driver as is safe
  reward: "-((u - u_nom)/M)**2"       # adaptation keeps the filter's interventions small
controller:
  params: {alpha: 0.3}                # 1/s
  input_bounds: {u: ["-0.3*M*g", "0.3*M*g"]}
signals:
  u_nom: "-k_p*(v - v_set)"           # the driver: drive at v_set whatever is ahead
adaptation:
  method: rfggd
  iterations: 10
  horizon: 100            # online (--set adaptation.mode=online): a 2 s look-ahead,
  replan_every: 50        # the reward update every 50 steps (an infeasible look-ahead at once,
  max_updates_per_step: 10   # with up to 10 updates a step)
