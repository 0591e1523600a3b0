# The car of the paper's Example 2 written as an expression system: the same closed loop as
# configs/car.yaml (tests check that both give the same time to infeasibility in every cell).
# `rfggd validate configs/car_system.yaml` prints the QP rows derived from these expressions.
scenario: system
dt: 0.01                 # s
steps: 150
system:
  name: car (expressions)
  states: [x]            # m, our car
  inputs: [u]            # m/s
  constants: {c: 0.3}    # m/s, speed of the front vehicle (the rear one moves at 1 m/s)
  x0: [0.5]
  f: ["0"]
  g: [["1"]]
  barriers:
    - {name: h1, h: "x - t", rate: a}            # behind the front of the rear vehicle
    - {name: h2, h: "1 + c*t - x", rate: b}      # behind the front vehicle
  cost: "-u"             # an LP: drive as fast as the barriers allow
controller:
  params: {a: 3.0, b: 1.0}   # class-K rates, 1/s
adaptation:
  method: rfggd
  iterations: 20
  horizon: 50             # online (--set adaptation.mode=online): a 0.5 s look-ahead,
  replan_every: 10        # re-planned every 10 steps (an infeasible look-ahead at once,
  max_updates_per_step: 10   # with up to 10 updates a step)
sweep:
  axes:
    a: {start: 0.1, stop: 5.0, num: 50}
    b: {start: 0.1, stop: 5.0, num: 50}
