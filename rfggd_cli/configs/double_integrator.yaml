# A 2-D double integrator reaching a goal past a disc obstacle. The obstacle barrier has
# relative degree 2 (the input is an acceleration), so it is a high-order CBF with two rates
# p1, p2 (Xiao & Belta): psi1 = dh/dt + p1 h, row dpsi1/dt + p2 psi1 >= 0. The (p1, p2) heatmap
# is the classic picture of HOCBF feasibility under input bounds.
scenario: system
dt: 0.02                  # s
steps: 500                # 10 s
system:
  name: double integrator
  states: [px, py, vx, vy]          # m, m, m/s, m/s
  inputs: [ax, ay]                  # m/s^2
  units: {px: m, py: m, vx: m/s, vy: m/s, ax: m/s², ay: m/s²}   # axis labels: one unit per axis
  constants: {cx: 4.0, cy: 0.3, r: 1.0, gx: 8.0, gy: 0.0}   # obstacle centre, radius, goal (m)
  x0: [0.0, 0.0, 0.0, 0.0]
  plane: {x: px, y: py}            # the scene figure's plane (scene.png)
  f: [vx, vy, "0", "0"]
  g: [["0", "0"], ["0", "0"], ["1", "0"], ["0", "1"]]
  barriers:
    - {name: obstacle, h: "(px - cx)**2 + (py - cy)**2 - r**2", rate: [p1, p2]}
  clfs:
    - {name: goal, V: "(vx + 0.5*(px - gx))**2 + (vy + 0.5*(py - gy))**2", rate: k,
       slack_weight: 10.0}
  cost: "ax**2 + ay**2"
  reward: "-sqrt((px - gx)**2 + (py - gy)**2)"
controller:
  params: {p1: 1.0, p2: 1.0, k: 1.0}   # 1/s
  input_bounds: {ax: [-1.0, 1.0], ay: [-1.0, 1.0]}
adaptation:
  method: rfggd
  iterations: 20
  horizon: 100            # online (--set adaptation.mode=online): a 2 s look-ahead,
  replan_every: 50        # the reward update every 50 steps (an infeasible look-ahead at once,
  max_updates_per_step: 10   # with up to 10 updates a step)
sweep:
  axes:
    p1: {start: 0.1, stop: 10.0, num: 40, scale: log}
    p2: {start: 0.1, stop: 10.0, num: 40, scale: log}
