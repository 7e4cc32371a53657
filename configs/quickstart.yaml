# A fast sweep (under a second): Kramers and the exact MFPT for the paper's JKR sphere.
name: quickstart
contact:
  geometry: sphere
  E_star: 1.0e6        # Pa
  W: 0.04              # J/m^2
  R: 100.0e-6          # m
particle:
  m: 4.2e-9            # kg (4.2 ug, the paper's Fig. 2)
  tau_L: 0.01          # s
sweep:
  load:
    reduced: [0.3, 0.5, 0.7, 0.9]
  noise:
    barrier_over_kT: {start: 2, stop: 20, num: 10}
method: [kramers, mfpt]
absorb_at: 0.5
seed: 12345
