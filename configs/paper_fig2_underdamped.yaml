# The paper's Fig. 2 at its own parameters, with the right damping: the exact rate of the
# underdamped a-coordinate model (mfpt_underdamped, phase-space solver) beside eq. 2
# (kramers, strong friction) and Mel'nikov-Meshkov's turnover rate (kramers_turnover).
# R = 100 um, E* = 1 MPa, W = 0.04 J/m^2, m = 4.2 ug, tau_L = 0.01 s: omega_b tau_L = 90-130
# (strongly underdamped; docs/physics.md, "Fig. 2 with the right damping").
# A coarser noise grid than fig2_kramers_sphere.yaml: the exact solver takes ~10 CPU-s
# per row at this damping (32 rows: ~6 CPU-min); scripts/reproduce_paper.py runs it.
name: paper-fig2-underdamped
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
    inv_K: {start: 2, stop: 30, num: 4}                  # 1/K in s^3/m^2
method: [mfpt_underdamped, kramers, kramers_turnover]
absorb_at: 0.5
seed: 12345
