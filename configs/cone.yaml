# Cone (eq. 11) with beta = 10 deg (semi-angle 80 deg); barrier ~ W^3/E*^2 (1 - P/Pc)^1.5.
name: cone
contact:
  geometry: cone
  E_star: 1.0e6          # Pa
  W: 0.04                # J/m^2
  beta_deg: 10.0         # deg
particle:
  m: 4.2e-9              # kg
  tau_L: 0.01            # s
sweep:
  load:
    reduced: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
  noise:
    inv_K: {start: 20, stop: 600, num: 30}
method: [kramers, mfpt]
absorb_at: 0.5
seed: 12345
