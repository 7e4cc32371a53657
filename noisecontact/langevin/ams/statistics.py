"""AMS statistics over replicas: the pooled estimate of ln T, its jackknife standard
error and the idealised-AMS floor under it (see `langevin/ams/__init__.py`).

A replica is a dict of raw counts in steps (`driver.run_replica`): n_fail, fail_steps,
n_t0, t0_steps, log_p, react_steps, ...
"""
from __future__ import annotations

import math

import numpy as np


def pooled_log_T(reps: list[dict], dt: float) -> float:
    """log T (model time units) from pooled replica statistics (see module doc)."""
    n_fail = sum(r["n_fail"] for r in reps)
    fail = sum(r["fail_steps"] for r in reps)
    n_t0 = sum(r["n_t0"] for r in reps)
    t0 = sum(r["t0_steps"] for r in reps) / max(n_t0, 1)
    lp = np.array([r["log_p"] for r in reps])
    # mean of p in log space (p may be far below 1e-300)
    if np.all(np.isneginf(lp)):
        return math.inf
    m = lp.max()
    log_pbar = m + math.log(np.mean(np.exp(lp - m)))
    w = np.exp(lp - m)
    tau_s = float(np.sum(w * np.array([r["react_steps"] for r in reps])) / np.sum(w))
    tau_f = fail / n_fail if n_fail > 0 else 0.0
    # T = t0 + tau_f (1 - p) / p + tau_s, in log space
    one_minus = -math.expm1(log_pbar)
    big = math.log(tau_f * one_minus) - log_pbar if tau_f * one_minus > 0 else -math.inf
    return math.log(dt) + np.logaddexp(big, math.log(t0 + tau_s) if t0 + tau_s > 0 else -math.inf)


def ideal_se(log_p: float, N: int, R: int) -> float:
    """Standard error of ln(mean p_hat) over R replicas of N particles in the idealised
    setting (score = committor, continuous levels, k = 1), where p_hat = (1 - 1/N)^J with
    J ~ Poisson(N ln 1/p): Var(p_hat) / p^2 = p^(-1/N) - 1.  For large N this is the
    smallest variance any score achieves: the asymptotic variance of AMS is
    p^2 ln(1/p) / N plus a non-negative term that vanishes only for the committor
    (Cerou, Delyon, Guyader & Rousset 2019, SIAM/ASA J. Uncertainty Quantification 7:1;
    continuous levels.  For this discrete-time chain the bound is checked by measurement
    in tests/rare/test_calibration.py).  It bounds the reported
    error from below, so that a pilot of replicas that happen to agree closely (10 of
    them can, for a right-skewed p_hat) cannot report an error several times too small."""
    if not (math.isfinite(log_p) and N > 0 and R > 0):
        return math.nan
    return math.sqrt(math.expm1(max(0.0, -log_p) / N) / R)


def pooled_log_p(reps) -> float:
    lp = np.array([r["log_p"] for r in reps])
    if not np.any(np.isfinite(lp)):
        return -math.inf
    m = lp.max()
    return float(m + math.log(np.mean(np.exp(lp - m))))


def reported_se(reps, dt, N) -> float:
    """max(jackknife over replicas, ideal-AMS floor `ideal_se`) for ln T."""
    se = jackknife_se(reps, dt)
    floor = ideal_se(pooled_log_p(reps), N, len(reps))
    return max(se, floor) if math.isfinite(floor) else se


def jackknife_se(reps, dt) -> float:
    """Jackknife standard error over replicas of ln T (inf below two replicas)."""
    R = len(reps)
    if R < 2:
        return math.inf
    loo = np.array([pooled_log_T(reps[:i] + reps[i + 1:], dt) for i in range(R)])
    if not np.all(np.isfinite(loo)):
        return math.inf
    return float(math.sqrt((R - 1) / R * np.sum((loo - loo.mean()) ** 2)))
