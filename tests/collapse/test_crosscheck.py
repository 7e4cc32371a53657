"""Independent cross-check of the global fit on exactly-Arrhenius data (issue 4).

`kramers` rates are ln nu = ln nu_K(P) - [2 dU(P) / (m tau_L)] / K: exactly linear in 1/K at
each load with a load-dependent prefactor.  With a per-load prefactor and Pc fixed, the
global least-squares problem separates: minimising over each ln nu0(P_i) leaves

    RSS(n, B) = sum_i S_i (b_i - B (1 - P_i/Pc)^n)^2 + (terms independent of n, B),

b_i = 2 dU(P_i)/(m tau_L) the exact slope, S_i = sum_j w_ij (x_ij - xbar_i)^2 the weighted
spread of x = 1/K at load i (w = 1 here: kramers has no stderr).  So the global fit must
give the n of a weighted fit of B (1-P/Pc)^n to the geometry's exact barrier slopes.
The reference below uses the landscape's barrier (not the rates), profiles B out in closed
form and minimises over n with Brent's method: a different algorithm on different input.
The only tolerance is the optimisers' convergence (1e-13 in x), far below 1e-6.

With a shared prefactor the problem does not separate (the Kramers prefactor depends on
the load), and the n differs: asserted too, so the test would notice if the variants
were mixed up.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import optimize

from noisecontact.collapse import ModelSpec, fit
from noisecontact.collapse.data import from_results


def _reference_n(table, landscape, m, tau_L, Pc):
    loads, group = table.groups()
    b = 2.0 * landscape.barrier_height(-loads) / (m * tau_L)  # loads are magnitudes, P < 0
    w = np.ones(len(table)) if table.log_stderr is None else table.log_stderr ** -2.0
    S = []
    for g in range(loads.size):
        x, wg = table.inv_K[group == g], w[group == g]
        xbar = np.sum(wg * x) / np.sum(wg)
        S.append(np.sum(wg * (x - xbar) ** 2))
    S = np.array(S)
    phi = 1.0 - loads / Pc

    def rss(n):
        f = phi**n
        B = np.sum(S * b * f) / np.sum(S * f * f)
        return np.sum(S * (b - B * f) ** 2)

    res = optimize.minimize_scalar(rss, bounds=(0.5, 3.0), method="bounded",
                                   options={"xatol": 1e-12, "maxiter": 500})
    return res.x


@pytest.mark.parametrize("weights", ["none", "uneven"])
def test_per_load_fit_reproduces_exact_barrier_exponent(fig2_results, weights):
    """weights 'none': the file as it is (kramers has no stderr, w = 1); 'uneven': the same
    exact rates with arbitrary per-point standard errors, so the implied weights S_i differ."""
    path, cfg = fig2_results
    table = from_results(path, method="kramers")
    assert table.log_stderr is None  # deterministic
    if weights == "uneven":
        se = 0.01 * (1.0 + np.arange(len(table)) % 7) * (1.0 + table.inv_K / table.inv_K.max())
        table = replace(table, log_stderr=se)
    setup = cfg.setup
    Pc = abs(setup.landscape.critical_load)
    fr = fit(table, ModelSpec("barrier", "per-load", False, {"Pc": Pc}), bootstrap=0, profiles=False)
    n_ref = _reference_n(table, setup.landscape, setup.m, setup.tau_L, Pc)
    assert fr.converged
    assert abs(fr.values["n"] - n_ref) < 1e-6, (fr.values["n"], n_ref)
    # the premise: at each load the rates are exactly linear in 1/K with slope 2 dU/(m tau_L)
    loads, _ = table.groups()
    b = 2.0 * setup.landscape.barrier_height(-loads) / (setup.m * setup.tau_L)
    slopes = np.array([ln["slope"] for ln in fr.lines])
    np.testing.assert_allclose(slopes, b, rtol=1e-9)  # rounding of log_rate (~1e-15 of |ln nu| <= 25)
    shared = fit(table, ModelSpec("barrier", "shared", False, {"Pc": Pc}), bootstrap=0, profiles=False)
    assert abs(shared.values["n"] - n_ref) > 1e-3
