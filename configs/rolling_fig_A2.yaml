# Rolling on a tilted sinusoidal potential (appendix, eqs. A5-A6; fig. A2).
# lambda, tau_L and U_b are the paper's fig. A2 values; the paper gives no mass
# (docs/physics.md, "Rolling on a tilted periodic potential"), so
# m = 4.2 ug (the mass of fig. 2) is our choice: damping ratio omega*(7/5)*tau_L = 0.40.
# Runtime: ~1 min on one core (rolling_langevin dominates).
name: rolling_fig_A2
system: rolling
rolling:
  wavelength: 50.0e-6   # m
  U_b: 0.06e-12         # J (peak to peak of V_p)
  m: 4.2e-9             # kg
  tau_L: 0.001          # s
  inertia_factor: 1.4   # 7/5, rolling
sweep:
  bias:
    reduced: [0.4, 0.5, 0.6, 0.7, 0.8]
  noise:
    barrier_over_kT: [2.0, 2.75, 3.5, 4.25]
method: [drift_exact, rolling_langevin]
rolling_langevin:
  walkers: 256
  target_rel_error: 0.03
seed: 2026
