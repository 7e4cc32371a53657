# Sequential rupture of fibrils (eqs. 13-15, fig. 6): each fibril is the paper's JKR sphere
# of fig. 2; the load is per fibril while all are attached (reduced by one fibril's Pc).
name: fibrils_fig6_W0.04
system: fibrils
contact:
  geometry: sphere
  E_star: 1.0e6        # Pa
  W: 0.04              # J/m^2
  R: 100.0e-6          # m
particle:
  m: 4.2e-9            # kg
  tau_L: 0.01          # s
absorb_at: 0.5
fibrils:
  single_rate: kramers # kramers | mfpt | paper_eq14 (nu0 = W tau_L / m)
  count: 100
  target_rel_error: 0.01
sweep:
  load:
    reduced: [0.3, 0.5, 0.7, 0.9]
  noise:
    barrier_over_kT: {start: 5, stop: 30, num: 6}
method: [fibrils_meanfield, fibril_bundle]
seed: 6
