# Fig. A1 of the paper: the appendix contact model, eq. A4, in its overdamped limit (the
# paper: "we treat the term 4 pi T sigma0^2 / E* of equation A4 as an empirical parameter
# in an overdamped limit"), friction zeta(a) = m a / c_f with c_f = m E* / (4 pi sigma0^2 T)
# = 12 ns m, Stratonovich noise (docs/physics.md, "Stratonovich, not Ito").  Rates by
# adaptive multilevel splitting with error bars, beside the exact quadrature of the same
# model (mfpt_contact).
#
# Noise: barrier_over_kT is Delta U / kT_eff with kT_eff = m K tau_L / 2 (the a-coordinate
# temperature); this model's own temperature is kT_c = m K c_f / (2 a0(0)) = kT_eff * c_f /
# (a0 tau_L), so its barriers are 16.3 x these values: 4.9 ... 39 kT_c, and ln(rate) spans
# ~30 units over the grid.  ~1 min on 2 cores (noisecontact sweep configs/figA1_contact.yaml).
name: figA1-contact
contact:
  geometry: sphere
  E_star: 1.0e6        # Pa
  W: 0.04              # J/m^2
  R: 100.0e-6          # m
particle:
  m: 4.2e-9            # kg (4.2 ug)
  tau_L: 0.01          # s (sets kT_eff = m K tau_L / 2 only; the A4 model has no tau_L)
sweep:
  load:
    reduced: [0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
  noise:
    barrier_over_kT: {start: 0.3, stop: 2.4, num: 8}
method: [ams, mfpt_contact]
absorb_at: 0.5
seed: 20240601
langevin:
  model: contact_overdamped
  friction_length: 1.2e-8     # s m, the paper's 12 ns m
  target_rel_error: 0.08      # AMS relative standard error per point
