# Dynamic loading of the paper's JKR sphere: pulled from zero load toward Pc at five loading
# rates spanning three decades (0.3 mN/s .. 0.3 N/s, i.e. d(P/Pc)/dt tau0 = 9e-5 .. 0.09 with
# |Pc|/tau0 = 3.38 N/s), at two noise strengths.  ramp_exact gives the adiabatic rupture-load
# distribution on the exact MFPT rates; langevin pulls 400 overdamped walkers per row with
# the load moving every step.  All five rates are slow enough for the adiabatic limit (it
# fails from v tau0 ~ 0.3 on: docs/ramps.md), so `noisecontact fit-events` on the langevin
# pulls recovers the exponent the exact rates imply (docs/events.md).  `noisecontact plot`
# draws the rupture load against ln(rate).  ~65 CPU-s (plus the first run's numba compile).
name: ramp-sphere
protocol: ramp
contact:
  geometry: sphere
  E_star: 1.0e6        # Pa
  W: 0.04              # J/m^2
  R: 100.0e-6          # m
particle:
  m: 4.2e-9            # kg
  tau_L: 0.01          # s
ramp:
  start: {reduced: 0.0}      # P0 = 0
  rate_method: mfpt          # ramp_exact's constant-load rate
sweep:
  loading_rate:
    newton_per_s: [3.0e-4, 1.7e-3, 9.5e-3, 5.3e-2, 0.3]
  noise:
    barrier_over_kT: [10, 20]   # U_b / kT_eff at the start load
method: [ramp_exact, langevin]
absorb_at: 0.5
seed: 2026
langevin:
  model: overdamped
  target_rel_error: 0.05   # under a ramp: ceil(1/0.05^2) = 400 pulls per row
