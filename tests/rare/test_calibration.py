"""Calibration of the reported AMS errors: coverage over independent repeated runs.

40 runs (seeds 0..39) of the overdamped sphere at 8 kT_eff, target 15%, ~10 replicas of
N = 80 particles each, against the exact MFPT (measured: 37/40 covered, rms z = 1.14).
If the reported standard error is right, z = (estimate - exact) / se is ~N(0, 1):
P(|z| < 2) = 0.954, so with 40 runs at least 33 covered fails with probability < 1%
(binomial), and the rms of z lies in [0.7, 1.4] (its sampling spread is ~0.11 for 40
normal values; the band also absorbs the 0.5% time-step bias, ~0.03 se here).  These
seeds are fixed: the test is deterministic; the bounds say it is not tuned to them.
"""
import numpy as np

from noisecontact.langevin import ams

from rare_helpers import exact_log_rate, make_config


def test_reported_errors_cover_the_exact_rate():
    cfg = make_config(8.0, target=0.15, aextra="particles: 50, flux_cycles: 100")
    rows = cfg.grid()
    exact = exact_log_rate(cfg)[0]
    lopts, aopts = cfg.section("langevin"), cfg.section("ams")
    z = []
    for seed in range(40):
        r = ams.run_row(cfg.setup, lopts, aopts, seed, 0, rows.reduced_load[0], rows.K[0])
        z.append((r["log_rate"] - exact) / r["log_rate_stderr"])
    z = np.array(z)
    covered = int(np.sum(np.abs(z) < 2))
    rms = float(np.sqrt(np.mean(z**2)))
    assert covered >= 33, (covered, z)
    assert 0.7 <= rms <= 1.4, (rms, z)
    assert abs(float(np.mean(z))) < 0.5, z  # no bias beyond ~3 sigma of the mean of 40
