# Flat punch (eq. 9 read as in docs/physics.md, "The flat punch"): a contact of radius
# a <= a_p under a rigid punch of radius a_p; barrier ~ (1 - P/Pc)^2 near Pc.
name: flat-punch
contact:
  geometry: flat
  E_star: 1.0e6          # Pa
  W: 0.04                # J/m^2
  punch_radius: 20.0e-6  # m (a_p)
particle:
  m: 4.2e-9              # kg
  tau_L: 0.01            # s
sweep:
  load:
    reduced: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
  noise:
    inv_K: {start: 1, stop: 30, num: 30}
method: [kramers, mfpt]
absorb_at: 0.5
seed: 12345
