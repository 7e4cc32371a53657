"""Unit tests of the fit's modules on hand-made data: JSON, saved fits, information
criteria, model comparison, covariance, profiles' crossings, the staged start."""
from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

from noisecontact.collapse import (ModelSpec, compare, compare_to_dict, fit, prepare_problem, read_saved_fit,
                                   save_fit, saved_fits, standard_variants)
from noisecontact.collapse.problem import free_values, model_values
from noisecontact.collapse.result import finite_or_none, information_criteria, jsonable
from noisecontact.collapse.solve import global_fit, solve_collapse
from noisecontact.collapse.start import arrhenius_lines, staged_start
from noisecontact.collapse.uncertainty import bootstrap_intervals, covariance, level_crossings, wald_intervals
from noisecontact.errors import InputError

from collapse_helpers import LOADS, PC, TRUE, synthetic


# ---------------------------------------------------------------- result and JSON
def test_jsonable_and_finite_or_none():
    obj = {"a": np.float64(1.5), "b": np.int32(3), "c": np.bool_(True), "d": np.array([1.0, np.nan, np.inf]),
           "e": (np.float32(2.0), None, "x"), "f": -np.inf}
    out = jsonable(obj)
    assert out == {"a": 1.5, "b": 3, "c": True, "d": [1.0, None, None], "e": [2.0, None, "x"], "f": None}
    assert type(out["a"]) is float and type(out["b"]) is int and type(out["c"]) is bool
    json.dumps(out, allow_nan=False)
    assert finite_or_none(None) is None and finite_or_none(np.nan) is None and finite_or_none(np.int64(2)) == 2.0


@pytest.mark.parametrize("spec", [ModelSpec("shifted", "shared", False, {}),
                                  ModelSpec("barrier", "per-load", False, {"Pc": PC})])
def test_to_dict_json_round_trip(spec):
    """to_dict is JSON as it stands: dumping (no NaN allowed) and loading gives it back."""
    t = synthetic(spec.model, noise=0.05, rng=np.random.default_rng(1))
    d = fit(t, spec, bootstrap=20, seed=3, profile_points=7).to_dict()
    assert json.loads(json.dumps(d, allow_nan=False)) == d
    assert d["parameters"]["Pc"]["value"] < 0  # the loads' sign (tensile) restored
    assert (d["ln_nu0_per_load"] is None) == (spec.prefactor == "shared")


def test_information_criteria_by_hand():
    aic, bic = information_criteria(rss=99.0, chi2=10.0, N=20, k=3, weighted=True)
    assert aic == 16.0 and bic == pytest.approx(10.0 + 3 * math.log(20), rel=1e-15)
    aic, bic = information_criteria(rss=2.0, chi2=2.0, N=20, k=3, weighted=False)  # variance counted as a parameter
    assert aic == pytest.approx(20 * math.log(0.1) + 8, rel=1e-15)
    assert bic == pytest.approx(20 * math.log(0.1) + 4 * math.log(20), rel=1e-15)


# ---------------------------------------------------------------- saved fits
def test_save_fit_round_trip(fig2_results, tmp_path):
    src, _ = fig2_results
    path = tmp_path / "copy.h5"
    shutil.copy(src, path)
    assert saved_fits(path) == []
    from noisecontact.collapse import load_table

    table = load_table(path, method="kramers")
    fr = fit(table, ModelSpec("barrier", "shared", False, {"Pc": table.Pc_known}), bootstrap=0, profiles=False)
    assert save_fit(path, fr, "kramers") == "/collapse/barrier/kramers"
    assert save_fit(path, fr, "kramers") == "/collapse/barrier/kramers"  # replaces, does not duplicate
    assert read_saved_fit(path, "barrier", "kramers") == fr.to_dict()
    n, se = fr.values["n"], fr.stderr["n"]
    assert saved_fits(path) == [f"fit       /collapse/barrier/kramers: n = {n:.4g} +- {se:.2g}, prefactor shared, "
                                f"rms {fr.rms:.3g}, {len(table)} points"]
    fixed = fit(table, ModelSpec("barrier", "shared", False, {"Pc": table.Pc_known, "n": 1.5}), bootstrap=0,
                profiles=False)
    save_fit(path, fixed, "kramers")  # same variant label: replaces the n-free fit
    assert saved_fits(path)[0].startswith("fit       /collapse/barrier/kramers: n = 1.5, prefactor shared")
    with pytest.raises(InputError, match="no saved fit /collapse/shifted/kramers; saved: /collapse/barrier/kramers"):
        read_saved_fit(path, "shifted", "kramers")
    assert load_table(path, method="kramers").log_rate.tolist() == table.log_rate.tolist()  # data untouched


# ---------------------------------------------------------------- model comparison
def test_compare_ranks_weights_and_failures():
    """Hand-made: noisy barrier data (Pc known), the standard variants plus one that cannot be
    fitted (Pc below the largest load)."""
    t = synthetic("barrier", noise=0.05, rng=np.random.default_rng(6))
    bad = ModelSpec("barrier", "shared", False, {"Pc": 0.5 * PC})
    specs = standard_variants("shared", {"Pc": PC}) + [bad]
    assert len(specs) == 13 and all(s.fixed["Pc"] == PC for s in specs[:12])
    assert [s.fixed.get("n") for s in specs[:3]] == [None, 1.5, 2.0]
    rows = compare(t, specs)
    ok = [r for r in rows if r["fit"] is not None]
    assert len(ok) == 12 and rows[-1]["spec"] is bad and "must exceed" in rows[-1]["error"]
    aic = np.array([r["fit"].aic for r in ok])
    assert np.all(np.diff(aic) >= 0) and [r["rank"] for r in ok] == list(range(1, 13))
    np.testing.assert_allclose([r["delta_aic"] for r in ok], aic - aic.min(), rtol=0, atol=1e-12)
    w = np.exp(-0.5 * (aic - aic.min()))
    np.testing.assert_allclose([r["akaike_weight"] for r in ok], w / w.sum(), rtol=1e-12)
    bic = np.array([r["fit"].bic for r in ok])
    np.testing.assert_allclose([r["delta_bic"] for r in ok], bic - bic.min(), rtol=0, atol=1e-12)
    # the truth (barrier, n = 1.5, undivided) is one of the two best; n = 2 is far worse
    assert {(r["spec"].label, r["spec"].fixed.get("n")) for r in ok[:2]} == {("barrier", None), ("barrier", 1.5)}
    d = compare_to_dict(rows)
    assert json.loads(json.dumps(d, allow_nan=False)) == d
    assert [e["rank"] for e in d["compare"]] == list(range(1, 13)) + [None]
    assert d["compare"][-1]["fit"] is None and d["compare"][0]["fixed"]["Pc"] == PC


# ---------------------------------------------------------------- problem, start, solve, uncertainty
def test_covariance_of_a_linear_problem_is_the_least_squares_one():
    """n and Pc fixed: the law is linear in (B, ln nu0), so the covariance must be (A^T W A)^-1
    of the straight-line design (weighted: s^2 = 1); computed here with plain numpy."""
    rng = np.random.default_rng(9)
    t = synthetic("barrier", noise=0.05, rng=rng)
    prob = prepare_problem(t, ModelSpec("barrier", "shared", False, {"n": 1.5, "Pc": PC}))
    assert prob.names == ["B", "ln_nu0"]
    X = t.inv_K * (1 - t.load / PC) ** 1.5
    A = np.stack([-X, np.ones_like(X)], 1) / t.log_stderr[:, None]
    cv = covariance(prob, dict(TRUE, sigma1=0.0), 1.0)
    np.testing.assert_allclose(cv.cov, np.linalg.inv(A.T @ A), rtol=1e-10)
    np.testing.assert_allclose(cv.stderr, np.sqrt(np.diag(cv.cov)), rtol=1e-15)
    assert cv.corr[0, 1] == pytest.approx(cv.cov[0, 1] / (cv.stderr[0] * cv.stderr[1]), rel=1e-12)
    w = wald_intervals(prob, np.array([5.0, 3.0]), cv.stderr)
    assert w["B"] == pytest.approx((5.0 - 1.959963984540054 * cv.stderr[0], 5.0 + 1.959963984540054 * cv.stderr[0]))


def test_wald_interval_of_Pc_stays_above_the_largest_load():
    prob = prepare_problem(synthetic("barrier", noise=0.05, rng=np.random.default_rng(2)), ModelSpec())
    i = prob.names.index("Pc")
    vals, se = np.ones(prob.k), np.zeros(prob.k)
    vals[i], se[i] = 1.01 * prob.Pmax, 0.5 * prob.Pmax  # a wide interval reaching below max|P|
    lo, hi = wald_intervals(prob, vals, se)["Pc"]
    assert lo == prob.Pmax and hi > vals[i]


@pytest.mark.parametrize("level, expect", [(1.0, (1.0, 3.0)), (4.0, (0.0, 4.0)), (2.0, None),
                                           (9.0, (None, None))])
def test_level_crossings_on_a_parabola(level, expect):
    """delta = (x - 2)^2 on a grid of step 0.5: crossings at grid points are exact; between
    them the chord's (level 2: between 0.5 (2.25) and 1 (1), at 0.6; its upper mirror at 3.4)."""
    grid = np.linspace(0.0, 4.0, 9)
    lo, hi = level_crossings(grid, (grid - 2.0) ** 2, level, 2.0)
    if level == 2.0:
        assert lo == pytest.approx(0.6, abs=1e-15) and hi == pytest.approx(3.4, abs=1e-15)
    else:
        assert (lo, hi) == expect


def test_level_crossings_one_sided():
    grid = np.linspace(0.0, 4.0, 9)
    delta = np.maximum(grid - 2.0, 0.0) ** 2  # flat below the optimum: no lower bound
    lo, hi = level_crossings(grid, delta, 1.0, 2.0)
    assert lo is None and hi == pytest.approx(3.0)


def test_staged_start_on_noiseless_data_is_the_truth():
    """Straight lines through exact data: slopes B phi^n, crossing at 1/K = -sigma1, so the
    staged start alone recovers the law (up to the Pc grid's resolution, refined here)."""
    t = synthetic("shifted", noise=0.0)
    prob = prepare_problem(t, ModelSpec("shifted", "shared", False, {"Pc": PC}))
    lines = arrhenius_lines(prob)
    phi = 1 - LOADS / PC
    np.testing.assert_allclose([ln["slope"] for ln in lines], TRUE["B"] * phi**1.5, rtol=1e-12)
    np.testing.assert_allclose([ln["intercept"] for ln in lines],
                               TRUE["ln_nu0"] - TRUE["sigma1"] * TRUE["B"] * phi**1.5, rtol=1e-12)
    st = staged_start(prob)
    s0 = st["info"]["start"]
    assert s0["sigma1"] == pytest.approx(2.0, rel=1e-10) and s0["n"] == pytest.approx(1.5, rel=1e-10)
    assert s0["B"] == pytest.approx(5.0, rel=1e-10) and s0["Pc"] == PC
    phys, L, res = global_fit(prob, st["starts"])
    assert res.status > 0 and phys["n"] == pytest.approx(1.5, rel=1e-9)
    assert np.max(np.abs(model_values(prob, phys, L) - prob.y)) < 1e-9


def test_solve_from_the_truth_stays_and_free_values_order():
    t = synthetic("barrier", noise=0.0)
    prob = prepare_problem(t, ModelSpec("barrier", "shared", False, {}))
    phys0 = dict(n=1.5, Pc=PC, B=5.0, sigma1=0.0)
    phys, L, res = solve_collapse(prob, phys0, np.array([3.0]))
    assert phys["n"] == pytest.approx(1.5, rel=1e-10) and L[0] == pytest.approx(3.0, rel=1e-10)
    assert prob.names == ["n", "Pc", "B", "ln_nu0"]
    np.testing.assert_allclose(free_values(prob, phys, L), [phys["n"], phys["Pc"], phys["B"], L[0]])


def test_bootstrap_is_reproducible_given_the_seed():
    t = synthetic("barrier", noise=0.05, rng=np.random.default_rng(4))
    prob = prepare_problem(t, ModelSpec("barrier", "shared", False, {"Pc": PC}))
    fr = fit(t, ModelSpec("barrier", "shared", False, {"Pc": PC}), bootstrap=0, profiles=False)
    phys, L = dict(fr.values), np.atleast_1d(fr.values["ln_nu0"])
    pred = model_values(prob, phys, L)
    wres = (prob.y - pred) / prob.sigma
    a = bootstrap_intervals(prob, phys, L, pred, wres, 30, seed=5)
    b = bootstrap_intervals(prob, phys, L, pred, wres, 30, seed=5)
    c = bootstrap_intervals(prob, phys, L, pred, wres, 30, seed=6)
    assert a == b and a != c and a[1] == 0 and set(a[0]) == {"n", "B", "ln_nu0"}
    for k, (lo, hi) in a[0].items():
        assert lo < fr.values[k] < hi
