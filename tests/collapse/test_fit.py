"""Parameter recovery: exact on noiseless data, nominal coverage on noisy data."""
from __future__ import annotations

import math

import numpy as np
import pytest

from noisecontact.collapse import ModelSpec, fit
from noisecontact.collapse.models import jacobian, predict
from noisecontact.errors import InputError

from collapse_helpers import PC, TRUE, design, synthetic


def test_jacobian_matches_finite_differences():
    P, X = design()
    g = np.zeros(P.size, dtype=int)
    p = dict(n=1.3, sigma1=0.7, Pc=1.3 * PC, B=4.0)
    cols, _ = jacobian(P, X, g, 1, p["n"], p["sigma1"], p["Pc"], p["B"], False)
    for name in ("n", "sigma1", "Pc", "B"):
        h = 1e-6 * abs(p[name])
        up, dn = dict(p), dict(p)
        up[name] += h
        dn[name] -= h
        fd = (predict(P, X, g, **up, ln_nu0=0.0) - predict(P, X, g, **dn, ln_nu0=0.0)) / (2 * h)
        # central differences: truncation O(h^2) ~ 1e-12 relative, rounding ~ 1e-16/h ~ 1e-10
        np.testing.assert_allclose(cols[name], fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())


@pytest.mark.parametrize("model", ["barrier", "shifted"])
@pytest.mark.parametrize("fixed", [{}, {"Pc": PC}, {"n": 1.5}, {"n": 1.5, "Pc": PC}, {"B": 5.0}])
def test_noiseless_recovery_exact(model, fixed):
    """Noiseless data from the law: every free parameter is recovered to rounding."""
    t = synthetic(model, noise=0.0)
    fr = fit(t, ModelSpec(model, "shared", False, fixed), bootstrap=0, profiles=False)
    for name in ("n", "B", "ln_nu0", "Pc") + (("sigma1",) if model == "shifted" else ()):
        # least_squares stops at xtol/ftol 1e-13; conditioning amplifies that to ~1e-9
        assert fr.values[name] == pytest.approx(TRUE[name], rel=1e-7, abs=1e-9), name
    assert fr.rms < 1e-8


@pytest.mark.parametrize("fixed", [{"sigma1": 2.0}, {"ln_nu0": 3.0}, {"sigma1": 2.0, "Pc": PC, "B": 5.0}])
def test_noiseless_shifted_other_fixings(fixed):
    t = synthetic("shifted", noise=0.0)
    fr = fit(t, ModelSpec("shifted", "shared", False, fixed), bootstrap=0, profiles=False)
    for name in ("n", "B", "ln_nu0", "Pc", "sigma1"):
        assert fr.values[name] == pytest.approx(TRUE[name], rel=1e-7), name
        assert fr.to_dict()["parameters"][name]["fixed"] == (name in fixed)


def test_noiseless_shifted_per_load_with_known_sigma1():
    t = synthetic("shifted", noise=0.0)
    fr = fit(t, ModelSpec("shifted", "per-load", False, {"sigma1": 2.0}), bootstrap=0, profiles=False)
    assert fr.values["n"] == pytest.approx(1.5, rel=1e-7) and fr.values["Pc"] == pytest.approx(PC, rel=1e-7)


def test_noiseless_per_load_prefactor():
    t = synthetic("barrier", noise=0.0)
    fr = fit(t, ModelSpec("barrier", "per-load", False, {"Pc": PC}), bootstrap=0, profiles=False)
    assert fr.values["n"] == pytest.approx(1.5, rel=1e-8)
    np.testing.assert_allclose(fr.values["ln_nu0"], TRUE["ln_nu0"], rtol=1e-8)
    assert len(fr.to_dict()["ln_nu0_per_load"]) == 5


def test_divide_by_load_recovers_shifted_prefactor():
    """Data nu = nu0 (P/P_ref) exp(...) with --divide-by-load: recover the law exactly."""
    t = synthetic("barrier", noise=0.0)
    from dataclasses import replace

    t2 = replace(t, log_rate=t.log_rate + np.log(t.load / PC))
    fr = fit(t2, ModelSpec("barrier", "shared", True, {"Pc": PC}), bootstrap=0, profiles=False)
    assert fr.values["n"] == pytest.approx(1.5, rel=1e-8)
    assert fr.values["ln_nu0"] == pytest.approx(3.0, rel=1e-8)
    plain = fit(t2, ModelSpec("barrier", "shared", False, {"Pc": PC}), bootstrap=0, profiles=False)
    assert plain.aic > fr.aic + 10  # the undivided law misfits these data


def _coverage(model, draws, bootstrap, fixed, seed):
    rng = np.random.default_rng(seed)
    names = None
    hits = None
    for _ in range(draws):
        t = synthetic(model, noise=0.05, rng=rng)
        fr = fit(t, ModelSpec(model, "shared", False, fixed), bootstrap=bootstrap,
                 seed=int(rng.integers(1 << 30)), profiles=False)
        d = fr.to_dict()["parameters"]
        if names is None:
            names = [k for k, v in d.items() if v is not None and not v["fixed"]]
            hits = dict.fromkeys(names, 0)
        for k in names:
            truth = TRUE[k] * (-1 if k == "Pc" else 1)  # Pc reported with the loads' sign
            hits[k] += d[k]["ci_low"] <= truth <= d[k]["ci_high"]
    return {k: v / draws for k, v in hits.items()}


@pytest.mark.slow
@pytest.mark.parametrize("model", ["barrier", "shifted"])
def test_wald_coverage_nominal(model):
    """Covariance-based 95% intervals cover the truth at the nominal rate.

    200 data sets: the binomial sd of a 95% coverage is 1.5%, so [90%, 99%] is a +-3 sd
    band (99.5% would be 3 sd above; 100% of 200 has probability 4e-5)."""
    cov = _coverage(model, 200, 0, {}, seed=7 if model == "barrier" else 8)
    for k, c in cov.items():
        assert 0.90 <= c <= 0.99, (k, c, cov)


@pytest.mark.slow
def test_bootstrap_coverage_nominal():
    """Bootstrap percentile intervals (80 resamples each) over 100 data sets: binomial sd
    2.2%; with 80 resamples the endpoints are noisy, which costs ~1-2% coverage, so the
    band is [85%, 99%] (100/100 has probability 0.6% at the nominal rate)."""
    cov = _coverage("barrier", 100, 80, {"Pc": PC}, seed=11)
    for k, c in cov.items():
        assert 0.85 <= c <= 0.99, (k, c, cov)


@pytest.mark.slow
def test_bootstrap_matches_wald_on_near_linear_problem():
    rng = np.random.default_rng(3)
    t = synthetic("barrier", noise=0.02, rng=rng)
    fr = fit(t, ModelSpec("barrier", "shared", False, {"Pc": PC}), bootstrap=400, seed=1, profiles=False)
    for k in ("n", "B", "ln_nu0"):
        wb = fr.boot[k][1] - fr.boot[k][0]
        ww = fr.wald[k][1] - fr.wald[k][0]
        # 2.5%/97.5% quantiles of 400 resamples carry ~10% relative error each
        assert wb == pytest.approx(ww, rel=0.25), k
    assert fr.to_dict()["interval"].startswith("bootstrap percentile, 400 resamples")


def test_unweighted_errors_scale_with_scatter():
    rng = np.random.default_rng(5)
    t = synthetic("barrier", noise=0.05, rng=rng, weighted=False)
    fr = fit(t, ModelSpec("barrier", "shared", False, {"Pc": PC}), bootstrap=0, profiles=False)
    assert fr.s2 == pytest.approx(0.05**2, rel=0.35)  # chi2 with 37 dof: sd of s2/sigma2 = 0.23
    assert not fr.weighted and fr.chi2 == pytest.approx(fr.rss)


def test_profiles_and_correlation():
    rng = np.random.default_rng(2)
    t = synthetic("barrier", noise=0.05, rng=rng)
    fr = fit(t, ModelSpec("barrier", "shared", False, {}), bootstrap=0)
    d = fr.to_dict()
    names = d["correlation"]["names"]
    M = np.array(d["correlation"]["matrix"])
    np.testing.assert_allclose(np.diag(M), 1.0)
    np.testing.assert_allclose(M, M.T)
    i, j = names.index("n"), names.index("Pc")
    assert abs(M[i, j]) > 0.5  # n and Pc are strongly correlated (docs/physics.md, "Collapse fits")
    for name in ("n", "Pc"):
        p = d["profiles"][name]
        assert min(p["delta_chi2"]) == pytest.approx(0.0, abs=1e-6)
        assert max(p["delta_chi2"]) > 3.84
        lo, hi = p["ci_low"], p["ci_high"]
        v = d["parameters"][name]["value"]
        assert lo < v < hi
        # for a near-linear problem the profile interval equals the Wald interval closely
        wl, wh = d["wald_interval"][name]
        if name == "Pc":
            wl, wh = -wh, -wl
        assert hi - lo == pytest.approx(wh - wl, rel=0.15)


def test_aic_prefers_true_model():
    rng = np.random.default_rng(4)
    from noisecontact.collapse import compare, standard_variants

    t = synthetic("shifted", noise=0.05, rng=rng)
    rows = compare(t, standard_variants("shared", {}))
    best = rows[0]
    # the truth (shifted, n = 1.5, undivided) is either the n-free or the n = 1.5 variant
    assert best["spec"].model == "shifted" and not best["spec"].divide_by_load
    assert best["spec"].fixed.get("n", 1.5) == 1.5
    assert [r["rank"] for r in rows if r["fit"] is not None] == list(range(1, 1 + sum(r["fit"] is not None for r in rows)))


@pytest.mark.parametrize("spec_kwargs, msg", [
    (dict(model="shifted", prefactor="per-load"), "not identifiable"),
    (dict(model="barrier", prefactor="per-load", divide_by_load=True), "no effect"),
    (dict(model="barrier", fixed={"Pc": 0.5 * PC}), "must exceed the largest load"),
    (dict(model="barrier", fixed={"B": -1.0}), "B must be > 0"),
    (dict(model="bogus"), "not one of"),
    (dict(model="barrier", fixed={"sigma1": 1.0}), "no shift"),
])
def test_bad_specs(spec_kwargs, msg):
    t = synthetic("barrier")
    with pytest.raises(InputError, match=msg):
        fit(t, ModelSpec(**spec_kwargs), bootstrap=0)


def test_too_few_points():
    from dataclasses import replace

    t = synthetic("barrier")
    sel = np.array([0, 1, 8])
    t3 = replace(t, load=t.load[sel], inv_K=t.inv_K[sel], log_rate=t.log_rate[sel], log_stderr=None)
    with pytest.raises(InputError, match="too few"):
        fit(t3, ModelSpec("shifted"), bootstrap=0)
