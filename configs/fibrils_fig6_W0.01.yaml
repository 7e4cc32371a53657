# Fig. 6 at W = 0.01 J/m^2: sequential rupture of fibrils (eqs. 13-15): each fibril is the paper's JKR sphere
# of fig. 2; the load is per fibril while all are attached (reduced by one fibril's Pc).
name: fibrils_fig6_W0.01
system: fibrils
contact:
  geometry: sphere
  E_star: 1.0e6        # Pa
  W: 0.01              # J/m^2
  R: 100.0e-6          # m
particle:
  m: 4.2e-9            # kg
  tau_L: 0.01          # s
absorb_at: 0.5
fibrils:
  single_rate: paper_eq14 # the paper's eq. 14, nu0 = W tau_L / m (docs/physics.md, "Fibrils")
  count: 100
  target_rel_error: 0.01
sweep:
  load:
    reduced: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
  noise:
    inv_K: {start: 10, stop: 300, num: 30}   # s^3/m^2 (fig. 2's range; x10 for W = 0.01, whose U_b is 10x smaller)
method: [fibrils_meanfield, fibril_bundle]
seed: 6
