"""Validation: overdamped Langevin against the exact MFPT quadrature, all geometries.

Two tolerances, both from the run's own trajectory counts.  Per row: 3 standard errors of
the censored-MLE rate plus the declared time-step bias bound `max_bias` (0.005, met by
dt: auto; measured in scripts/bench_accuracy.py).  With target 2.5% each row has ~1600
events, so this is ~8%: all one row can resolve.  Pooled over the four rows (independent
streams), a bias common to them is resolved four times better: the mean deviation has
standard error sqrt(sum se_i^2) / 4 ~ 1.25%, so it must lie within 4 of those plus the
bias bound, ~5.5% (a 4-sigma band: false alarm 6e-5 per geometry).  The bias bound is
added whole, not divided, because a time-step bias has one sign on every row.  The
MLE's own bias, 1/n_events ~ 0.06%, is negligible beside either.  The absorbing point
and the start (x2) are the same as mfpt's.
"""
import math

import numpy as np
import pytest

from noisecontact.methods import get_method


@pytest.mark.slow
@pytest.mark.parametrize("geo", ["sphere", "flat", "cone"])
def test_overdamped_matches_mfpt(config_factory, geo):
    cfg = config_factory(geo, loads=(0.3, 0.8), barriers=(2, 6), langevin="target_rel_error: 0.025")
    rows = cfg.grid()
    lg = get_method("langevin").run(cfg, rows).columns
    ex = get_method("mfpt").run(cfg, rows).columns
    rel_se = 1 / np.sqrt(lg["n_events"])
    dev = lg["rate"] / ex["rate"] - 1
    assert np.all(lg["stop_reason"] == b"target")
    assert np.all(np.abs(dev) < 3 * rel_se + lg["bias_bound"]), (dev, rel_se)
    pooled_se = math.sqrt(np.sum(rel_se**2)) / dev.size
    assert abs(dev.mean()) < 4 * pooled_se + lg["bias_bound"].max(), (dev.mean(), pooled_se)
    assert pooled_se < 0.015  # the ~1600 events per row the bound above was derived for
    # the exact CI is consistent with the point estimate and brackets it
    assert np.all((lg["rate_ci_low"] < lg["rate"]) & (lg["rate"] < lg["rate_ci_high"]))
    # mean waiting time = 1/rate when nothing is censored
    assert np.all(lg["n_censored"] == 0)
    np.testing.assert_allclose(lg["mean_waiting_time"] * lg["rate"], 1.0, rtol=1e-12)
