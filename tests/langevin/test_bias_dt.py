"""Bias-vs-dt at coarse steps: the Brownian-bridge crossing correction removes the
O(sqrt(dt)) discrete-monitoring bias.

Absorbing at the barrier top (absorb_at = 1), where missed crossings matter most, with a
step 4x the auto one (dt * k = 0.2).  Measured (scripts/bench_accuracy.py, 1e5
trajectories): corrected Heun within 0.7% of exact, uncorrected +23%.  Declared bound at
this dt: 1%; statistical tolerance 3 standard errors (1/sqrt(n_events) relative).
"""
import dataclasses

import numpy as np

from noisecontact.langevin import ensemble, models
from noisecontact.rates.mfpt import contact_log_mfpt

BOUND_AT_KDT_02 = 0.01


def _run(cfg, kdt, correct, scheme="heun"):
    opts = cfg.section("langevin")
    rows = cfg.grid()
    s, K = float(rows.reduced_load[0]), float(rows.K[0])
    prob = models.build_problem(cfg.setup, opts, s, K)
    opts = dataclasses.replace(opts, dt=kdt / prob.k_scale * prob.time_unit, crossing_correction=correct,
                               scheme=scheme, target_rel_error=0.02)
    r = ensemble.run_langevin_row(cfg.setup, opts, cfg.seed, 0, s, K)
    ls = cfg.setup.landscape
    beta = ls.energy_scale / cfg.setup.kT_eff(K)
    exact = 1.0 / (np.exp(contact_log_mfpt(ls, np.array([s]), np.array([beta]), 1.0)[0]) * cfg.setup.time_scale)
    return r["rate"] / exact - 1, 1 / np.sqrt(r["n_events"]), r


def test_crossing_correction_meets_bound_where_plain_monitoring_does_not(config_factory):
    cfg = config_factory("sphere", loads=(0.5,), barriers=(4,), absorb_at=1.0)
    dev_c, se_c, r = _run(cfg, 0.2, True)
    dev_u, se_u, _ = _run(cfg, 0.2, False)
    assert abs(r["k_dt"] - 0.2) < 1e-9
    assert abs(dev_c) < 3 * se_c + BOUND_AT_KDT_02, dev_c
    # uncorrected: missed crossings make the passage slower (rate too low)
    assert dev_u < -(3 * se_u + BOUND_AT_KDT_02), dev_u


def test_euler_with_correction_at_auto_dt(config_factory):
    cfg = config_factory("sphere", loads=(0.5,), barriers=(4,), absorb_at=1.0)
    dev, se, _ = _run(cfg, models.KDT["euler"], True, scheme="euler")
    assert abs(dev) < 3 * se + 0.005, dev
