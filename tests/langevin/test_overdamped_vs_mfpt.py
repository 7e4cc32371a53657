"""Validation: overdamped Langevin against the exact MFPT quadrature, all geometries.

Tolerance per row: 3 standard errors of the censored-MLE rate (relative se 1/sqrt(n_events))
plus the declared time-step bias bound `max_bias` (0.005, met by dt: auto; measured in
scripts/bench_accuracy.py).  The absorbing point and the start (x2) are the same as mfpt's.
"""
import numpy as np
import pytest

from noisecontact.methods import get_method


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
    # the exact CI is consistent with the point estimate and brackets it
    assert np.all((lg["rate_ci_low"] < lg["rate"]) & (lg["rate"] < lg["rate_ci_high"]))
    # mean waiting time = 1/rate when nothing is censored
    assert np.all(lg["n_censored"] == 0)
    np.testing.assert_allclose(lg["mean_waiting_time"] * lg["rate"], 1.0, rtol=1e-12)
