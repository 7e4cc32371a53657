# Langevin ensembles beside the exact answer: the overdamped a-coordinate model of the
# paper's sphere (the dynamics Kramers' formula assumes), at 2-6 kT, to 2% error bars.
# Takes ~10-30 s on 2 cores.
name: langevin-sphere
contact:
  geometry: sphere
  E_star: 1.0e6        # Pa
  W: 0.04              # J/m^2
  R: 100.0e-6          # m
particle:
  m: 4.2e-9            # kg
  tau_L: 0.01          # s
sweep:
  load:
    reduced: [0.3, 0.5, 0.7]
  noise:
    barrier_over_kT: [2, 4, 6]
method: [mfpt, langevin, kramers]
absorb_at: 0.5
seed: 12345
langevin:
  model: overdamped
  dt: auto
  max_bias: 0.005
  target_rel_error: 0.02
