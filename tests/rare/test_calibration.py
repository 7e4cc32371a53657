"""Calibration of the reported AMS errors over independent repeated runs, and the
idealised-variance floor they rest on.

`scripts/calibrate_ams.py` runs 400 seeds per case; these tests are its cheap version.
Seeds are fixed, so the tests are deterministic; the bounds are binomial / sampling
bands, not values tuned to these seeds.
"""
import math

import numpy as np
import pytest

from noisecontact.langevin import ams

from rare_helpers import exact_log_rate, make_config

#: statistical validation against brute force / exact references: ~15 s of CPU in all
pytestmark = pytest.mark.slow


def test_reported_errors_cover_the_exact_rate():
    """40 runs of the overdamped sphere at 8 kT_eff (target 15%, ~10 replicas of N = 80)
    against the exact MFPT.  Measured with 400 seeds (scripts/calibrate_ams.py): 95%
    interval coverage 0.970, rms t 0.965.  Bounds: coverage of the 95% Student-t interval
    >= 34/40 (P < 1% for a calibrated interval, binomial), rms t in [0.7, 1.3] (its
    sampling spread is ~0.11 for 40 values), |mean t| < 0.5 (~3 se of a mean of 40)."""
    cfg = make_config(8.0, target=0.15, aextra="particles: 50, flux_cycles: 100")
    rows = cfg.grid()
    exact = exact_log_rate(cfg)[0]
    lopts, aopts = cfg.section("langevin"), cfg.section("ams")
    t, covered = [], 0
    for seed in range(40):
        r = ams.run_ams_row(cfg.setup, lopts, aopts, seed, 0, rows.reduced_load[0], rows.K[0])
        t.append((r["log_rate"] - exact) / r["log_rate_stderr"])
        covered += r["log_rate_ci_low"] <= exact <= r["log_rate_ci_high"]
        assert r["log_rate_stderr"] >= r["log_rate_stderr_jackknife"]
    t = np.array(t)
    rms = float(np.sqrt(np.mean(t**2)))
    assert covered >= 34, (covered, t)
    assert 0.7 <= rms <= 1.3, (rms, t)
    assert abs(float(np.mean(t))) < 0.5, t


def test_ideal_variance_is_a_lower_bound_and_tight_in_one_dimension():
    """The floor `ideal_se` is the committor-score variance of AMS.  For the overdamped
    sphere the position score orders states exactly like the committor, so the measured
    spread of ln p_hat over independent replicas must be at least the ideal one and close
    to it.  200 replicas at 8 kT_eff, N = 80: the sample sd has relative sampling error
    ~5%, so the band [0.9, 1.25] x ideal is ~2 sigma below and ~5 sigma above."""
    cfg = make_config(8.0, target=0.15, aextra="particles: 50, flux_cycles: 100")
    rows = cfg.grid()
    lopts, aopts = cfg.section("langevin"), cfg.section("ams")
    rs = ams.prepare_ams_row(cfg.setup, lopts, aopts, float(rows.reduced_load[0]), float(rows.K[0]))
    N, nc = ams.replica_size(rs, aopts)
    lp = []
    for r in range(200):
        ss = np.random.SeedSequence([ams.AMS_ID, 0, r, 99])
        rep = ams.run_replica(rs, aopts, 1e12, ss, N=N, nc=nc)
        lp.append(rep["log_p"])
    lp = np.array(lp)
    m = lp.max()
    log_pbar = m + math.log(np.mean(np.exp(lp - m)))
    ideal = ams.ideal_se(log_pbar, N, 1)
    measured = float(np.std(np.exp(lp - log_pbar), ddof=1))  # sd of p_hat / p
    assert 0.9 * ideal <= measured <= 1.25 * ideal, (measured, ideal)
