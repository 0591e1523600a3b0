# Car with a shrinking safe set (Parwana & Panagou, ICRA 2022, Example 2).
# `rfggd run configs/car.yaml` adapts (a, b) with RFGGD; `rfggd sweep configs/car.yaml` draws
# the time-to-infeasibility heatmap over the sweep grid.
scenario: car            # registry name; `rfggd scenarios` lists them
dt: 0.01                 # s
steps: 150               # rollout length
car: {x0: 0.5, c: 0.3}   # start position (m), front-vehicle speed (rear vehicle speed is 1)
controller:
  params: {a: 3.0, b: 1.0}          # class-K rates, 1/s
adaptation:
  method: rfggd
  mode: offline           # iterate on the whole horizon
  iterations: 20
  horizon: 50             # online (--set adaptation.mode=online): a 0.5 s look-ahead,
  replan_every: 10        # re-planned every 10 steps (an infeasible look-ahead at once,
  max_updates_per_step: 10   # with up to 10 updates a step)
sweep:
  axes:
    a: {start: 0.1, stop: 5.0, num: 50}
    b: {start: 0.1, stop: 5.0, num: 50}
