# The leader-follower of configs/leader_follower.yaml on a wrong model: the controller predicts
# a leader swinging with amplitude 12 m/s, the true leader's amplitude is drawn in [10, 14] m/s
# per sample, and the follower's inputs are bounded (|v|, |omega| <= 4). `rfggd run
# configs/leader_follower_uncertain.yaml` adapts theta offline on the model (64 Sobol starts,
# then RFGGD), then on 16 sampled leaders at once (robust RFGGD: 512 Sobol starts ranked on
# the samples, then local steps), and evaluates theta0 and both
# adapted thetas on 1000 fresh samples: robustness.csv, robustness.png.
scenario: leader_follower
dt: 0.01                  # s
steps: 1000               # 10 s
leader_follower:
  follower_start: [0.0, 0.2, 0.0]   # x (m), y (m), heading (rad)
  leader_start: [1.0, 0.0]          # m
  fov_deg: 60.0                     # field of view
  s_min: 0.3                        # m
  s_max: 3.0                        # m
  slack_weight: 100.0               # Q, weight of the CLF slack
  reward_rho: 10.0                  # smooth-min sharpness
controller:
  params: {k: 0.1, alpha1: 0.15, alpha2: 0.15, alpha3: 0.15}   # rates, 1/s
  input_bounds: {v: [-4, 4], omega: [-4, 4]}
adaptation:
  method: rfggd
  mode: offline           # one theta for the whole run (what a Monte Carlo evaluation tests)
  starts: 64              # Sobol starts refined by RFGGD
  robust: {samples: 16, objective: worst, iterations: 10, verify: 128, starts: 512}
  horizon: 150            # online (--set adaptation.mode=online): a 1.5 s look-ahead,
  replan_every: 50        # the reward update every 50 steps (an infeasible look-ahead at once,
  max_updates_per_step: 10   # with up to 10 updates a step)
  trust_radius: 0.05      # initial step box, 1/s
  trust_radius_max: 1.0
  trust_radius_min: 0.001
uncertainty:
  mismatch: {leader_amplitude_y: [10, 14]}   # m/s, the true leader's sideways amplitude
  samples: 1000
  seed: 0
