# The Kramers turnover of the paper's sphere (m = 4.2 ug): the exact underdamped rate
# (mfpt_underdamped) beside eq. 2 (kramers), Mel'nikov-Meshkov's turnover formula and
# BAOAB ensembles, over omega_b tau_L from 0.01 (strong friction, where eq. 2 holds) to 100
# (weak friction, the paper's own tau_L = 0.01 s gives 30-130), at 3 and 5 kT_eff so the
# ensembles are cheap.  `noisecontact plot` draws rate / rate_TST against omega_b tau_L.
# ~5 CPU-minutes (a few minutes on 2 idle cores; docs/config.md, "The damping axis").
name: turnover-sphere
contact:
  geometry: sphere
  E_star: 1.0e6        # Pa
  W: 0.04              # J/m^2
  R: 100.0e-6          # m
particle:
  m: 4.2e-9            # kg; tau_L is set per row by sweep.damping
sweep:
  load:
    reduced: [0.5]
  damping:
    omega_b_tau: {start: 0.01, stop: 100, num: 5, spacing: log}
  noise:
    barrier_over_kT: [3, 5]
method: [mfpt_underdamped, kramers_turnover, kramers, langevin]
absorb_at: 0.5
seed: 12345
langevin:
  model: underdamped
  dt: auto
  target_rel_error: 0.1
  lanes: 64            # t_max is at most max_steps / lanes steps: 64 lanes give t_max = 2.8 s at
  max_steps: 2.0e9     # omega_b tau_L = 0.01 (dt = 0.1 tau_L), 630 in-well relaxation times; with
                       # 256 lanes and 3e8 steps it was 0.10 s, 95-99% censored and the rate ~27%
                       # low (docs/langevin.md, "Heavy censoring"). The 5 kT row there still stops
                       # at max_steps (~35 events; bias ~1%: the start's lag is 1.3% of t_max)
