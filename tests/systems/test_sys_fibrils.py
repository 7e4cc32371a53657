"""Fibrils: eq. 15 mean field, the exact event-driven bundle, N = 1, config errors."""
import math

import numpy as np
import pytest
from scipy import integrate

from noisecontact.config import parse_config
from noisecontact.errors import ConfigError
from noisecontact.methods import get_method
from noisecontact.rates.fibrils import (bundle_levels, bundle_log_rates, exact_moments,
                                        meanfield_log_time, single_log_rate)
from noisecontact.testing import build_config


@pytest.mark.parametrize("single", ["kramers", "mfpt", "paper_eq14"])
@pytest.mark.parametrize("s0,bar", [(0.3, 5.0), (0.6, 15.0), (0.9, 30.0)])
def test_meanfield_vs_independent_quadrature(fibril_cfg, single, s0, bar):
    """Eq. 15 in its original variable phi, by scipy's adaptive quad (with the integrand
    scaled by its value at phi = 1 and the end-point singularity left to QUADPACK)."""
    c = fibril_cfg(single=single, load=f"[{s0}]", noise=f"barrier_over_kT: [{bar}]")
    st = c.setup
    K = float(c.grid().K[0])
    ours = meanfield_log_time(st, s0, K, single)[0]
    ref0 = -single_log_rate(st, s0, K, single)[0]

    def integrand(phi):
        return math.exp(-single_log_rate(st, s0 / phi, K, single)[0] - ref0) / phi

    val, err = integrate.quad(integrand, s0, 1.0, limit=400, epsabs=0, epsrel=1e-10)
    assert ours == pytest.approx(ref0 + math.log(val), abs=1e-7)


def test_kramers_endpoint_is_integrable_singularity(fibril_cfg):
    """Sphere, kramers: 1/nu ~ (1 - s)^{-1/2} at Pc (prefactor sqrt(k1 k2) = 10 sqrt(1 - s))."""
    st = fibril_cfg().setup
    d = np.array([1e-4, 1e-6])
    lr = single_log_rate(st, 1 - d, 0.05, "kramers")
    assert (lr[0] - lr[1]) / math.log(100) == pytest.approx(0.5, abs=1e-3)


def test_levels_and_avalanche():
    k, s, k_a = bundle_levels(0.55, 10)  # 10 fibrils at 0.55 Pc each: after 5 breaks, 5.5/5 > 1
    assert list(k) == [10, 9, 8, 7, 6] and k_a == 5
    assert np.all(s < 1) and s[-1] == pytest.approx(0.55 * 10 / 6)
    k, s, k_a = bundle_levels(0.5, 10)  # exactly critical at k = 5: avalanche there
    assert list(k) == [10, 9, 8, 7, 6] and k_a == 5


def test_bundle_single_fibril_equals_single_contact(fibril_cfg):
    """N = 1: the rupture time is exponential with the single-contact rate (CV 1)."""
    single = build_config(load=[0.5, 0.8], noise={"barrier_over_kT": [8.0]}, method=["kramers"])
    kr = get_method("kramers").run(single, single.grid()).columns["rate"]
    c = fibril_cfg(count=1, load="[0.5, 0.8]", noise="barrier_over_kT: [8.0]", method="[fibril_bundle]",
                   extra=", target_rel_error: 0.01")
    res = get_method("fibril_bundle").run(c, c.grid()).columns
    np.testing.assert_allclose(res["exact_mean_rupture_time"], 1.0 / kr, rtol=1e-12)
    # sampled mean: 4 standard errors (~0.04) covers the statistics; CV of an exponential = 1
    assert np.all(np.abs(res["mean_rupture_time"] * kr - 1) < 4 * res["rupture_time_stderr"] * kr)
    np.testing.assert_allclose(res["rupture_time_cv"], 1.0, atol=0.05)
    np.testing.assert_allclose(res["exact_rupture_time_cv"], 1.0, rtol=1e-12)


def test_bundle_tends_to_meanfield_at_large_N(fibril_cfg):
    """The exact bundle mean is a Riemann sum of eq. 15: its excess falls like 1/N."""
    c = fibril_cfg(load="[0.5]", noise="barrier_over_kT: [10.0]")
    st = c.setup
    K = float(c.grid().K[0])
    mf = math.exp(meanfield_log_time(st, 0.5, K, "kramers")[0])
    excess = []
    for N in (100, 1000, 10000):
        _k, ll, _ka = bundle_log_rates(st, 0.5, K, N, "kramers")
        excess.append(math.exp(exact_moments(ll)[0]) / mf - 1)
    assert excess[0] > excess[1] > excess[2] > 0
    assert excess[2] < 0.005
    assert excess[1] / excess[2] == pytest.approx(10, rel=0.2)


def test_bundle_departs_from_meanfield_at_weak_noise(fibril_cfg):
    """Where 1/(N nu(s0)) exceeds the peak width of 1/(s nu) in eq. 15 (N = 100, s0 = 0.9,
    40 kT) the bundle waits for its first rupture and the mean field underestimates T."""
    c = fibril_cfg(load="[0.9]", noise="barrier_over_kT: [40.0]")
    st = c.setup
    K = float(c.grid().K[0])
    mf = math.exp(meanfield_log_time(st, 0.9, K, "kramers")[0])
    _k, ll, _ka = bundle_log_rates(st, 0.9, K, 100, "kramers")
    exact = math.exp(exact_moments(ll)[0])
    first = math.exp(-ll[0])  # 1 / (N nu(s0))
    assert exact / mf > 3
    assert exact == pytest.approx(first, rel=0.5)


def test_bundle_samples_match_exact_moments_and_are_deterministic(fibril_cfg):
    c = fibril_cfg(count=200, load="[0.4, 0.7]", noise="barrier_over_kT: [6.0, 12.0]",
                   method="[fibril_bundle]", extra=", target_rel_error: 0.005")
    rows = c.grid()
    m = get_method("fibril_bundle")
    r = m.run(c, rows)
    col = r.columns
    z = (col["mean_rupture_time"] - col["exact_mean_rupture_time"]) / col["rupture_time_stderr"]
    assert np.all(np.abs(z) < 4.5)  # 4.5 sigma over 4 rows: false alarm ~3e-5
    np.testing.assert_allclose(col["rupture_time_cv"], col["exact_rupture_time_cv"], rtol=0.1)
    np.testing.assert_allclose(col["rate"], 1 / col["mean_rupture_time"], rtol=1e-12)
    # a row alone gives the same bits (per-row streams)
    r2 = m.run(c, rows.take(np.array([2])))
    assert r2.columns["mean_rupture_time"][0] == col["mean_rupture_time"][2]
    times = r.ragged["waiting_times"][2]
    assert times.size == col["n_samples"][2] and not times["censored"].any()
    assert np.mean(times["time"]) == pytest.approx(col["mean_rupture_time"][2], rel=1e-12)


def test_config_errors(fibril_yaml):
    with pytest.raises(ConfigError, match="fibrils.single_rate"):
        parse_config(fibril_yaml(single="eyring"))
    with pytest.raises(ConfigError, match="fibrils.count"):
        parse_config(fibril_yaml(count=0))
    # Kramers on the flat punch vanishes like (1 - s) at Pc: eq. 15 diverges
    with pytest.raises(ConfigError, match="diverges"):
        parse_config(fibril_yaml(geometry="flat: punch_radius"))
    parse_config(fibril_yaml(geometry="flat: punch_radius", single="mfpt"))
    parse_config(fibril_yaml(geometry="flat: punch_radius", method="[fibril_bundle]"))
    with pytest.raises(ConfigError, match="fibrils"):
        parse_config(fibril_yaml().replace("fibrils: {", "fibrilz: {"))
