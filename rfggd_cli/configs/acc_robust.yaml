# The adaptive cruise control with a robust barrier: the true car's mass and drag differ from
# the model (M in [1500, 1800] kg, f1 in [4, 6], f2 in [0.2, 0.3]), and the headway row asks
# its margin to cover the worst such error, dh/dt + alpha h >= sigma(v) ||(1, u)||_2: a
# second-order cone (Mestres & Cortes 2023), so the controller is an SOCP. The input u is the
# wheel force as a fraction of the braking limit 0.3 M0 g (|u| <= 1). sigma = tau ||(df, dg)||:
# df(v) bounds the drag error |f_true - f| and dg the input gain's, |g_true - g| = 0.3 g |M0/M
# - 1| <= 0.1 (0.3 g); by Cauchy-Schwarz |tau (df + dg u)| <= sigma ||(1, u)||. From alpha =
# k = 5 the SOCP is infeasible at step 298; `rfggd run` adapts alpha and k, then evaluates both
# on 1000 sampled true cars (robustness.csv): README "Robust barriers" compares it with the
# plain barrier and a constant margin.
scenario: system
dt: 0.02                  # s
steps: 1000               # 20 s
system:
  name: ACC, robust barrier
  states: [v, z]          # ego speed (m/s), gap to the lead car (m)
  inputs: [u]             # wheel force / (0.3 M0 g)
  units: {v: m/s, z: m, u: 0.3 M₀g}   # axis labels: one unit per axis
  constants:
    M: 1650.0             # kg, the model's mass (the true car's is drawn)
    M0: 1650.0            # kg, the mass the force unit is set by (not uncertain)
    f0: 0.1               # N
    f1: 5.0               # N s/m
    f2: 0.25              # N s^2/m^2
    g: 9.81               # m/s^2
    v0: 13.89             # m/s, lead car
    vd: 24.0              # m/s, desired speed
    tau: 1.8              # s, headway
  x0: [20.0, 100.0]
  f: ["-(f0 + f1*v + f2*v**2)/M", "v0 - v"]
  g: [["0.3*g*M0/M"], ["0"]]
  barriers:
    - name: headway
      h: "z - tau*v"
      rate: alpha
      # df(v) = (f0 + 6 v + 0.3 v^2)/1500 - (f0 + 4 v + 0.2 v^2)/1800 >= |f_true - f| (m/s^2)
      robust:
        sigma: "tau*sqrt(((f0 + 6*v + 0.3*v**2)/1500 - (f0 + 4*v + 0.2*v**2)/1800)**2
                + (0.1*0.3*g)**2)"
  clfs:
    - {name: speed, V: "(v - vd)**2", rate: k, slack_weight: 1.0}
  cost: "u**2"
  reward: "-(v - vd)**2/vd**2"     # track the desired speed (Case 1 once feasible)
controller:
  params: {alpha: 5.0, k: 5.0}     # 1/s: infeasible at step 298
  input_bounds: {u: [-1.0, 1.0]}
adaptation:
  method: rfggd
  iterations: 20
  starts: 16              # Sobol starts, the best refined
  horizon: 150            # online (--set adaptation.mode=online): a 3 s look-ahead,
  replan_every: 50        # the reward update every 50 steps (an infeasible look-ahead at once,
  max_updates_per_step: 10   # with up to 10 updates a step)
uncertainty:
  mismatch: {M: [1500, 1800], f1: [4, 6], f2: [0.2, 0.3]}   # kg, N s/m, N s^2/m^2
  disturbance: {v: 0.05}  # m/s^2, on dv/dt at every step
  samples: 1000
  seed: 0
sweep:
  axes:
    alpha: {start: 0.0, stop: 5.0, num: 21}
    k: {start: 0.0, stop: 5.0, num: 11}
