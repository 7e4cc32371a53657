"""The censored estimator on synthetic data with known answers."""
import math

import numpy as np
import pytest
from scipy import stats

from noisecontact.langevin import estimators


def _censored_sample(rng, rate, n, t_max):
    t = rng.exponential(1 / rate, n)
    cens = t > t_max
    return np.minimum(t, t_max), cens


def test_censored_mle_is_unbiased_and_ci_covers():
    rng = np.random.default_rng(1)
    rate, n, t_max = 2.0, 400, 0.6  # P(censored) = e^-1.2 = 30%
    est, cover = [], 0
    reps = 400
    for _ in range(reps):
        t, c = _censored_sample(rng, rate, n, t_max)
        r = estimators.censored_rate(t, c, 0.95)
        est.append(r["rate"])
        cover += r["rate_ci_low"] <= rate <= r["rate_ci_high"]
    est = np.array(est)
    # mean of 400 estimates, each with relative sd ~ 1/sqrt(280): se of the mean ~0.3%;
    # the MLE's O(1/d) bias is ~0.4%: 1.5% bounds both with room (and catches dropping
    # the censored times, which biases by +40%)
    assert abs(est.mean() / rate - 1) < 0.015
    # coverage of a 95% interval over 400 repetitions: binomial sd 1.1%; allow 4 sd
    assert abs(cover / reps - 0.95) < 0.045


def test_dropping_censored_time_would_be_detected():
    rng = np.random.default_rng(2)
    t, c = _censored_sample(rng, 1.0, 20000, 0.5)
    r = estimators.censored_rate(t, c)
    naive = np.count_nonzero(~c) / t[~c].sum()
    assert abs(r["rate"] - 1) < 4 * r["rate_stderr"]
    assert naive > 1.5  # what an estimator that ignores censoring would report


def test_no_events_gives_nan_rate_and_finite_upper_bound():
    r = estimators.censored_rate(np.full(10, 3.0), np.ones(10, bool), 0.95)
    assert r["n_events"] == 0 and math.isnan(r["rate"])
    # exact Poisson upper bound for 0 events over exposure 30: -ln(0.025) / 30
    assert math.isclose(r["rate_ci_high"], -math.log(0.025) / 30, rel_tol=1e-9)
    assert r["rate_ci_low"] == 0.0


def test_exponentiality_score_test_size_and_power():
    rng = np.random.default_rng(3)
    zs = []
    for _ in range(300):
        t, c = _censored_sample(rng, 1.0, 300, 2.0)
        zs.append(estimators.exponential_score_test(t, c)[0])
    zs = np.array(zs)
    # under H0 z ~ N(0,1): mean within 4 se (1/sqrt(300)), sd within 15%
    assert abs(zs.mean()) < 4 / math.sqrt(300)
    assert abs(zs.std() - 1) < 0.15
    # a Weibull with shape 1.5 (a rising hazard, like a long transient) is detected
    t = rng.weibull(1.5, 500)
    z, p = estimators.exponential_score_test(t, np.zeros(500, bool))
    assert p < 1e-6 and z > 0


def test_moments():
    t = np.array([1.0, 2.0, 3.0, 10.0])
    c = np.array([False, False, False, True])
    mean, cv = estimators.waiting_time_moments(t, c)
    assert mean == 2.0 and math.isclose(cv, 0.5)


@pytest.mark.parametrize("d, total, level", [(1, 0.7, 0.95), (7, 3.0, 0.95), (50, 12.5, 0.9), (400, 200.0, 0.99)])
def test_ci_is_the_exact_poisson_interval(d, total, level):
    """The interval's ends are where a Poisson count over exposure `total` makes the
    observed d just significant at (1 - level)/2 on each side: P(N >= d | lo) and
    P(N <= d | hi) both equal alpha/2 (Garwood).  Checked by the Poisson tails directly,
    not by the chi-square quantiles the estimator uses: a wrong degree of freedom (2d for
    the upper end), a one-sided alpha or a missing factor 2 in the exposure all fail."""
    t = np.full(d + 3, total / (d + 3))
    cens = np.zeros(d + 3, bool)
    cens[d:] = True
    r = estimators.censored_rate(t, cens, level)
    assert r["n_events"] == d and math.isclose(r["total_time"], total, rel_tol=1e-12)
    alpha = 1 - level
    assert math.isclose(stats.poisson.sf(d - 1, r["rate_ci_low"] * total), alpha / 2, rel_tol=1e-8)
    assert math.isclose(stats.poisson.cdf(d, r["rate_ci_high"] * total), alpha / 2, rel_tol=1e-8)
    assert r["rate_ci_low"] < r["rate"] < r["rate_ci_high"] and math.isclose(r["rate"], d / total, rel_tol=1e-12)
