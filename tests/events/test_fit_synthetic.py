"""Event fits on synthetic events: recovery, interval coverage, events against binned rates,
a deterministic bootstrap (noisecontact/events, docs/events.md)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize

from noisecontact.events.binned import binned_rates
from noisecontact.events.estimate import compare_nu, fit_events
from noisecontact.events.fitting import event_covariance, maximise
from noisecontact.events.intervals import profile_interval
from noisecontact.events.likelihood import prepare
from noisecontact.events.models import EventModel, log_rate
from noisecontact.events.simulate import synthetic_clamp, synthetic_ramp

TRUE = dict(ln_k0=-1.0, delta_G_over_kT=15.0, n=1.5, Pc=2e-5, s=0.0)


def _inside(fr, name, value):
    p = fr.to_dict()["parameters"][name]
    return p["ci_low"] <= value <= p["ci_high"], p


def test_clamp_recovery_with_censoring():
    d = synthetic_clamp(np.linspace(4e-6, 1.4e-5, 5), 150, TRUE, 1.0, seed=4, t_cut=2e-3)
    assert 150 < d.n_censored < 400  # about a third censored: the censored terms matter
    fr = fit_events(d, "dhs", None, {"Pc": 2e-5})
    for name in ("n", "delta_G_over_kT", "ln_k0"):
        ok, p = _inside(fr, name, TRUE[name])
        assert ok, (name, p)
    assert fr.to_dict()["parameters"]["n"]["stderr"] < 0.15
    # dropping the censored lifetimes as if they were ruptures biases the rate up: the fit must see it
    wrong = fit_events(d.subset(np.ones(len(d), bool)).__class__(**{**d.__dict__, "censored": np.zeros(len(d), bool)}),
                       "dhs", None, {"Pc": 2e-5}, profile=False)
    assert wrong.values["ln_k0"] > fr.values["ln_k0"] + 0.3


def test_ramp_recovery_with_atom_at_Pc():
    # fast pulls: a share of the walkers reach Pc (the atom); Pc held like our HDF5 fits do
    d = synthetic_ramp([1e-3, 1e-1, 3.0], 200, TRUE, 1.0, seed=11)
    assert 20 < d.at_Pc.sum() < 300
    fr = fit_events(d, "dhs", 2.0 / 3.0, {})
    assert fr.spec.fixed["Pc"] == pytest.approx(2e-5)  # held at the atoms' recorded load
    share = [d.at_Pc[d.rate == r].mean() for r in (1e-3, 1e-1, 3.0)]
    fast = any("most pulls reaching Pc" in w for w in fr.warnings)
    assert fast == (max(share) > 0.5), (share, fr.warnings)
    for name in ("delta_G_over_kT", "ln_k0"):
        ok, p = _inside(fr, name, TRUE[name])
        assert ok, (name, p)
    free = fit_events(d, "dhs", None, {}, profile=True)
    ok, p = _inside(free, "n", 1.5)
    assert ok and p["ci_high"] - p["ci_low"] < 0.4, p


def test_collapse_law_several_noises_recovers_shift():
    # the collapse law with a shift, three noise strengths (w = K_ref / K)
    true = dict(ln_k0=-8.0, delta_G_over_kT=20.0, n=1.4, Pc=2e-5, s=0.3)
    loads = np.repeat([5e-6, 9e-6, 1.3e-5], 3)
    w = np.tile([1.0, 0.6, 0.35], 3)
    d = synthetic_clamp(loads, 300, true, 0.0, w=w, seed=21)
    d = d.__class__(**{**d.__dict__, "noise": 0.05 / d.w, "noise_kind": "K", "noise_ref": 0.05})
    fr = fit_events(d, "collapse", None, {"Pc": 2e-5})
    assert fr.spec.shift
    for name in ("n", "s", "delta_G_over_kT"):
        ok, p = _inside(fr, name, true[name])
        assert ok, (name, p)
    par = fr.to_dict()["parameters"]
    assert par["B"]["value"] == pytest.approx(par["delta_G_over_kT"]["value"] * 0.05)
    assert par["sigma1"]["value"] == pytest.approx(par["s"]["value"] / 0.05)


def test_aic_prefers_the_true_nu():
    d = synthetic_clamp(np.linspace(2e-6, 1.6e-5, 6), 300, dict(TRUE, n=2.0), 1.0, seed=8)
    rows = compare_nu(d, "dhs", {"Pc": 2e-5})
    best_fixed = min((r for r in rows if not r["nu_free"]), key=lambda r: r["aic"])
    assert best_fixed["nu"] == 0.5
    assert abs(sum(r["akaike_weight"] for r in rows) - 1) < 1e-12


def test_profile_interval_coverage():
    """200 synthetic clamp data sets (3 loads x 100 lifetimes, ~10% censored), the 95% profile
    interval of n (Pc held).  If the interval's coverage is 95%, the number of the 200 that
    cover is Binomial(200, 0.95): mean 190, sd 3.1, and P(outside 182..196) = 1.5%
    (P(<182) = 0.58%, P(>196) = 0.90%), so 91-98% is the tolerance; a 90% or 99% interval
    fails it with probability 0.8 or 0.9.  The main fit starts at the truth (the maximum is
    the same, to 1e-12 in ln L; it saves the grid of starts).  Measured over five blocks of
    200 seeds (1000.., 5000.., 20000.., 40000.., 60000..): 196, 191, 189, 184, 190 cover,
    950/1000 in all; the test runs the 20000 block (the profile and Wald counts agree)."""
    m = EventModel("dhs", {"Pc": 2e-5})
    free = list(m.free)
    cover = 0
    for i in range(200):
        d = synthetic_clamp([6e-6, 1e-5, 1.4e-5], 100, TRUE, 1.0, seed=20000 + i, t_cut=1e-2)
        prep = prepare(d)
        o = maximise(prep, m, start=TRUE)
        cov = event_covariance(prep, m, o.values, free)
        se = float(np.sqrt(cov[free.index("n"), free.index("n")]))
        lo, hi = profile_interval(prep, m, o, "n", se)
        cover += (lo is not None and hi is not None and lo <= TRUE["n"] <= hi)
    assert 182 <= cover <= 196, cover


def test_events_beat_binned_rates_in_variance():
    """The same 200 ramp data sets (2 loading rates x 40 pulls) fitted twice: the likelihood of
    the events, and weighted least squares on binned rates (equal-count bins of 4 ruptures,
    the exact exposure of every walker in the bin, weights 1/sqrt(count): the best case of
    binning).  Measured: spread of n 0.358 (events) against 0.394 (binned), ratio 0.91 with
    a bootstrap 99.5% upper bound of 0.999 over the data sets; the events also have the
    smaller rms error (they are less biased).  The gain is modest against this binned
    estimator and larger against equal-width histograms (docs/events.md)."""
    m = EventModel("dhs", {"Pc": 2e-5})
    ne, nb = [], []
    for i in range(200):
        d = synthetic_ramp([1e-4, 1e-2], 40, TRUE, 1.0, seed=9000 + i)
        ne.append(maximise(prepare(d), m, start=TRUE).values["n"])
        br = binned_rates(d, per_bin=4)

        def res(x, br=br):
            p = dict(TRUE, ln_k0=x[0], delta_G_over_kT=x[1], n=x[2])
            return (log_rate(br["load"], br["w"], p, 1.0) - br["log_rate"]) / br["log_stderr"]

        nb.append(optimize.least_squares(res, [-1.0, 15.0, 1.5], bounds=([-50, 0.01, 0.05], [50, 1e3, 20])).x[2])
    ne, nb = np.array(ne), np.array(nb)
    assert np.std(ne) < np.std(nb), (np.std(ne), np.std(nb))
    assert np.sqrt(np.mean((ne - 1.5) ** 2)) < np.sqrt(np.mean((nb - 1.5) ** 2))


def test_bootstrap_is_seeded():
    d = synthetic_clamp([6e-6, 1.2e-5], 80, TRUE, 1.0, seed=3)
    a = fit_events(d, "dhs", 2.0 / 3.0, {"Pc": 2e-5}, bootstrap=30, seed=5, profile=False).to_dict()
    b = fit_events(d, "dhs", 2.0 / 3.0, {"Pc": 2e-5}, bootstrap=30, seed=5, profile=False).to_dict()
    c = fit_events(d, "dhs", 2.0 / 3.0, {"Pc": 2e-5}, bootstrap=30, seed=6, profile=False).to_dict()
    key = lambda x: x["parameters"]["delta_G_over_kT"]["bootstrap"]
    assert key(a) == key(b) and key(a) != key(c)
    lo, hi = key(a)
    assert lo < a["parameters"]["delta_G_over_kT"]["value"] < hi


def test_bell_with_one_noise_reports_only_the_slope():
    # nu = 1, one noise, Pc free: ln k = ln k0 + (dG/kT) P/Pc fixes only dG/(kT Pc) = 15 / 2e-5 N^-1
    d = synthetic_clamp(np.linspace(2e-6, 1.6e-5, 5), 200, dict(TRUE, n=1.0), 1.0, seed=12)
    fr = fit_events(d, "dhs", 1.0, {})
    par = fr.to_dict()["parameters"]
    assert "Pc" not in par and "delta_G_over_kT" not in par and fr.k == 2
    assert par["slope_per_N"]["ci_low"] <= 15 / 2e-5 <= par["slope_per_N"]["ci_high"], par["slope_per_N"]
    assert any("only dG/(kT Pc) is identifiable" in n for n in fr.notes)


def test_ramp_recovery_with_censored_pulls():
    """Pulls stopped intact at a load (langevin's t_max or max_wall_s: `censored`) enter by their
    survival only; the fit recovers the law, and a bootstrap resample censors alike."""
    from dataclasses import replace

    from noisecontact.events.simulate import resample

    d = synthetic_ramp([1e-3, 1e-1], 200, TRUE, 1.0, seed=12)
    cut = np.where(d.rate == 1e-3, 1.1e-5, 1.45e-5)  # stop each ramp at a load below most ruptures' tail
    cens = d.load > cut
    assert 60 < cens.sum() < 250
    dc = replace(d, load=np.where(cens, cut, d.load), at_Pc=d.at_Pc & ~cens, censored=cens)
    fr = fit_events(dc, "dhs", None, {"Pc": 2e-5})
    for name in ("n", "delta_G_over_kT", "ln_k0"):
        ok, p = _inside(fr, name, TRUE[name])
        assert ok, (name, p)
    # read as ruptures at the stop load, the censored pulls pile up there: the fit must move
    wrong = fit_events(replace(dc, censored=None), "dhs", None, {"Pc": 2e-5}, profile=False)
    assert abs(wrong.values["n"] - fr.values["n"]) > 2 * fr.stderr["n"]
    rs = resample(dc, dict(TRUE), 1.0, np.random.default_rng(0))
    assert rs.censored.any() and np.all(rs.load <= np.where(d.rate == 1e-3, 1.1e-5, 1.45e-5) + 1e-18)
