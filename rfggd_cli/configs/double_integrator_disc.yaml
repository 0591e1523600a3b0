# A 2-D double integrator past two disc obstacles with its acceleration bounded in norm,
# ||(ax, ay)||_2 <= a_max (a thrust limit; a box |ax|, |ay| <= a_max would allow 41 % more): a
# second-order cone in the controller, which is an SOCP. Both obstacles are high-order CBFs
# with rates p1, p2 (relative degree 2). From (p1, p2) = (10, 3) the SOCP is infeasible at
# step 120, where the obstacle asks for more than the disc can give; `rfggd run` makes it
# feasible (Sobol starts, then Case 2 with the cone relaxed in the minimum-slack problem).
scenario: system
dt: 0.02                  # s
steps: 500                # 10 s
system:
  name: double integrator, disc-bounded
  states: [px, py, vx, vy]          # m, m, m/s, m/s
  inputs: [ax, ay]                  # m/s^2
  units: {px: m, py: m, vx: m/s, vy: m/s, ax: m/s², ay: m/s²}   # axis labels: one unit per axis
  constants: {cx: 4.0, cy: 0.3, r: 1.0, dx: 6.5, dy: -0.6, rd: 0.6, gx: 8.0, gy: 0.0,
              a_max: 1.0}           # obstacle centres and radii, goal (m); a_max (m/s^2)
  x0: [0.0, 0.0, 0.0, 0.0]
  plane: {x: px, y: py}            # the scene figure's plane (scene.png)
  f: [vx, vy, "0", "0"]
  g: [["0", "0"], ["0", "0"], ["1", "0"], ["0", "1"]]
  barriers:
    - {name: obstacle, h: "(px - cx)**2 + (py - cy)**2 - r**2", rate: [p1, p2]}
    - {name: second, h: "(px - dx)**2 + (py - dy)**2 - rd**2", rate: [p1, p2]}
  clfs:
    - {name: goal, V: "(vx + 0.5*(px - gx))**2 + (vy + 0.5*(py - gy))**2", rate: k,
       slack_weight: 10.0}
  cost: "ax**2 + ay**2"
  reward: "-sqrt((px - gx)**2 + (py - gy)**2)"
controller:
  params: {p1: 10.0, p2: 3.0, k: 1.0}   # 1/s: infeasible at step 120
  input_norm_bounds:
    - {inputs: [ax, ay], max: a_max}
adaptation:
  method: rfggd
  iterations: 20
  starts: 16              # Sobol starts, the best refined
  horizon: 100            # online (--set adaptation.mode=online): a 2 s look-ahead,
  replan_every: 50        # the reward update every 50 steps (an infeasible look-ahead at once,
  max_updates_per_step: 10   # with up to 10 updates a step)
sweep:
  axes:
    p1: {start: 0.1, stop: 10.0, num: 20, scale: log}
    p2: {start: 0.1, stop: 10.0, num: 20, scale: log}
