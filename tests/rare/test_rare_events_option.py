"""`langevin.rare_events: ams` hands the langevin method's rows to AMS (same steppers)."""
import numpy as np
import pytest

from noisecontact.config import parse_config
from noisecontact.errors import ConfigError
from noisecontact.methods import get_method

from rare_helpers import exact_log_rate, make_config


def test_rare_events_ams_through_method_langevin():
    """At 12 kT: the langevin group carries the AMS estimate, within 3 reported standard
    errors plus the engine's bias bound (0.005) of the exact MFPT, and equals method: ams
    for the same row (the same driver and seed)."""
    cfg = make_config(12.0, loads=(0.5,), target=0.1, seed=2026, methods="[langevin]",
                      lextra=", rare_events: ams")
    rows = cfg.grid()
    res = get_method("langevin").run(cfg, rows).columns
    assert "n_levels" in res and "log_p_reach" in res
    exact = exact_log_rate(cfg)[0]
    se = res["rate_stderr"][0] / res["rate"][0]
    assert abs(res["log_rate"][0] - exact) <= 3 * se + 0.005
    ams = get_method("ams").run(make_config(12.0, loads=(0.5,), target=0.1, seed=2026), rows).columns
    np.testing.assert_array_equal(ams["log_rate"], res["log_rate"])


def test_rare_events_bad_value_names_the_key():
    with pytest.raises(ConfigError, match="langevin.rare_events"):
        make_config(12.0, methods="[langevin]", lextra=", rare_events: splitting")
