# The paper's Fig. 2: Kramers' strong-friction rate (eq. 6) of a JKR sphere, with the
# exact first-passage rate of the same overdamped diffusion beside it.
# R = 100 um, E* = 1 MPa, W = 0.04 J/m^2, m = 4.2 ug, tau_L = 0.01 s (Pc = -18.85 uN).
name: fig2-kramers-sphere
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
    reduced: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]   # P/Pc
  noise:
    inv_K: {start: 1, stop: 30, num: 30}                 # 1/K in s^3/m^2
method: [kramers, mfpt]
absorb_at: 0.5
seed: 12345
