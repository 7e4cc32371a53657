"""Rate estimation from right-censored waiting times (pure numpy/scipy, vectorised).

For waiting times t_i with censoring flags (censored = the trajectory hit t_max and was
stopped), the exponential model's maximum-likelihood rate is

    nu_hat = d / T_obs,    d = number of observed ruptures,  T_obs = sum_i t_i

(censored times included in T_obs: dropping them would bias the rate upward).  Its
relative standard error is 1/sqrt(d).  The confidence interval is the exact one for a
Poisson count d over exposure T_obs (Garwood 1936), which is exact for exponential
waiting times under censoring at a fixed time:

    [chi2.ppf(a/2, 2d) / (2 T_obs),  chi2.ppf(1 - a/2, 2d + 2) / (2 T_obs)].

Exponentiality: the score test of the Weibull shape kappa = 1 (Cox & Oakes 1984, sec.
3.3), which accepts censoring.  z ~ N(0, 1) under exponential waiting times; a large
|z| flags a non-exponential distribution (e.g. a transient longer than the mean, or a
barrier too low for a rate to exist).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import stats


def censored_rate(t: np.ndarray, censored: np.ndarray, level: float = 0.95) -> dict:
    """Censored-MLE rate and its exact CI; rate is NaN when there are no events."""
    t = np.asarray(t, dtype=float)
    cens = np.asarray(censored, dtype=bool)
    d = int(np.count_nonzero(~cens))
    total = float(np.sum(t))
    alpha = 1.0 - level
    if total <= 0:
        return dict(n_events=d, n_censored=int(cens.sum()), total_time=total, rate=math.nan,
                    rate_stderr=math.nan, rate_ci_low=math.nan, rate_ci_high=math.nan)
    lo = 0.0 if d == 0 else stats.chi2.ppf(alpha / 2, 2 * d) / (2 * total)
    hi = stats.chi2.ppf(1 - alpha / 2, 2 * d + 2) / (2 * total)
    rate = d / total if d > 0 else math.nan
    return dict(n_events=d, n_censored=int(cens.sum()), total_time=total, rate=rate,
                rate_stderr=rate / math.sqrt(d) if d > 0 else math.nan,
                rate_ci_low=float(lo), rate_ci_high=float(hi))


def waiting_time_moments(t: np.ndarray, censored: np.ndarray) -> tuple[float, float]:
    """Mean and coefficient of variation of the observed (uncensored) waiting times."""
    t = np.asarray(t, dtype=float)[~np.asarray(censored, dtype=bool)]
    if t.size == 0:
        return math.nan, math.nan
    mean = float(t.mean())
    cv = float(t.std(ddof=1) / mean) if t.size > 1 and mean > 0 else math.nan
    return mean, cv


def exponential_score_test(t: np.ndarray, censored: np.ndarray) -> tuple[float, float]:
    """(z, two-sided p) of the Weibull-shape score test of exponentiality, with censoring."""
    t = np.asarray(t, dtype=float)
    obs = ~np.asarray(censored, dtype=bool)
    d = int(obs.sum())
    if d < 3 or np.any(t <= 0):
        return math.nan, math.nan
    lam = d / t.sum()
    w = lam * t
    lw = np.log(w)
    U = d + float(np.sum(lw[obs])) - float(np.sum(w * lw))
    info = d + float(np.sum(w * lw * lw)) - float(np.sum(w * lw)) ** 2 / d
    if not info > 0:
        return math.nan, math.nan
    z = U / math.sqrt(info)
    return z, float(2 * stats.norm.sf(abs(z)))
