"""Calibration of the reported AMS errors over independent repeated runs, and the
idealised-variance floor they rest on.

`scripts/calibrate_ams.py` runs 40-400 seeds per case; these tests are its cheap version.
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
    """40 runs of the overdamped sphere at 8 kT_eff (target 15%, 20 replicas of N = 80 and
    80 flux cycles; every run stops at the 20-replica pilot) against the exact MFPT.
    Measured over 200 seeds: 95% interval coverage 0.960, rms t 0.98, mean t +0.04
    (seeds 0-39: rms t 1.07).  The flux stage is 50 cycles per 50 particles (was 100:
    the flux run was 63% of the steps, the test half as costly now, 0.21 CPU-s per run
    instead of 0.38; the AMS stage and the asserted statistics are unchanged).  Bounds:
    coverage of the 95% interval >= 34/40 (P < 1% for a calibrated interval, binomial),
    rms t in [0.7, 1.3] (its sampling spread is ~0.11 for 40 values), |mean t| < 0.5 (~3 se
    of a mean of 40)."""
    cfg = make_config(8.0, target=0.15, aextra="particles: 50, flux_cycles: 50")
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


def _law(lam, N, excess, nc, tau=100.0, t0=300.0, ts=50.0):
    """Replicas (driver.run_replica's dict) from a law with a known answer: p_hat =
    (1 - e/N)^J, J ~ Poisson(N lam / e), so E[p_hat] = p = exp(-lam) exactly and
    Var(p_hat) / p^2 = exp(lam e / N) - 1 (e = 1: the idealised AMS law `ams.ideal_se`
    assumes; e > 1: a poorer score, e times the ideal variance for small lam e / N).
    Flux run: nc - 1 failed cycles of mean tau (Gamma total), one first entry after an
    exponential time of mean t0, success time ts; T = t0 + tau (1 - p) / p + ts steps."""
    def rep(rng):
        J = rng.poisson(N * lam / excess)
        return dict(n_fail=float(nc - 1), fail_steps=float(rng.gamma(nc - 1, tau)), n_succ=1.0, succ_steps=ts,
                    t0_steps=float(rng.exponential(t0)), n_t0=1.0, flux_steps=1e3, n_entries=nc,
                    log_p=J * math.log1p(-excess / N), levels=float(J), ams_steps=1e3, react_steps=ts,
                    code=0, truncated=False)
    p = math.exp(-lam)
    return rep, math.log(t0 + tau * (1 - p) / p + ts)


@pytest.mark.parametrize("lam, excess, rms_band", [
    # poor score: 4.6x the ideal variance, per-replica sd of p_hat / p 0.31, as measured
    # for the underdamped model at omega_b tau_L = 1.13, 3.2 kT (energy score, 1500
    # replicas); the floor never binds and the jackknife alone sets the error
    (4.0, 4.6, (0.95, 1.15)),
    # ideal law at ln(1/p) = 30 (the overdamped sphere at 35 kT: measured sd 1.08x ideal
    # over 300 replicas); the floor binds in about half of the runs
    (30.0, 1.0, (0.9, 1.1)),
])
def test_driver_error_bars_are_calibrated_on_a_known_law(monkeypatch, lam, excess, rms_band):
    """The real driver (pilot, stopping rule, pooled estimate, jackknife, floor, CI) on
    replicas drawn from `_law` instead of the kernels, 800 runs at target 0.1, where the
    pilot's error is near the target (the stopping rule is active).  The cause of the
    issue-12 miscalibration was the 10-replica pilot: its jackknife has 9 dof, and p_hat
    is right-skewed, so the runs whose error came out small are those whose p_hat were
    low; with min_replicas 10 this law gives rms z 1.23 and P(|z| > 3) 1.8% (1000 runs),
    with 20 (the default now) 1.09 and 1.1%.  Band: rms z of 800 runs has a sampling sd
    of ~0.03 (Var z^2 ~ 3), and a calibrated 20-replica jackknife has rms sqrt(19/17) =
    1.06, so the upper bound 1.15 is ~2 sd above the fixed driver and ~2.5 sd below the
    old one; the ideal law (floor-dominated, normal quantiles) must stay within 0.1 of 1."""
    from noisecontact.langevin.ams import driver

    cfg = make_config(8.0, target=0.1)
    rows = cfg.grid()
    lopts, aopts = cfg.section("langevin"), cfg.section("ams")
    s, K = float(rows.reduced_load[0]), float(rows.K[0])
    rs = ams.prepare_ams_row(cfg.setup, lopts, aopts, s, K)
    N, nc = ams.replica_size(rs, aopts)
    rep, log_T_steps = _law(lam, N, excess, nc)
    exact = -(math.log(rs.dt) + log_T_steps + math.log(rs.problem.time_unit))
    rng = np.random.default_rng(7)
    monkeypatch.setattr(driver, "run_replica", lambda *a, **k: rep(rng))
    # the row's set-up is a deterministic function of the row (its MFPT quadrature and level
    # grid were half of this test's CPU time, 800 times the same): computed once
    monkeypatch.setattr(driver, "prepare_ams_row", lambda *a, **k: rs)
    z = []
    for seed in range(800):
        r = driver.run_ams_row(cfg.setup, lopts, aopts, seed, 0, s, K)
        z.append((r["log_rate"] - exact) / r["log_rate_stderr"])
    z = np.array(z)
    rms = float(np.sqrt(np.mean(z**2)))
    assert rms_band[0] <= rms <= rms_band[1], (rms, float(np.mean(np.abs(z) > 3)))
    assert np.mean(np.abs(z) > 3) < 0.02, z  # a t_19 pivot: 0.7%; the 10-replica pilot: 1.8%
