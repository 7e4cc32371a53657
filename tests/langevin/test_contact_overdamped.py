"""contact_overdamped (eq. A4 without inertia, Stratonovich) against its exact quadrature.

The quadrature (`mfpt_contact`) is checked against scipy's adaptive quad to 1e-9; the
Langevin rate must agree with it within 3 standard errors + max_bias.  tau_L is chosen so
that kT_c = m K c_f / (2 a0) is comparable to kT_eff (barrier_over_kT then sets a few kT).
"""
import math

import numpy as np
import pytest
from scipy import integrate

from noisecontact.methods import get_method
from noisecontact.rates.contact_mfpt import contact_overdamped_log_mfpt, reduced_V

TAU_L = 6.0e-4  # s: c_f / (a0 tau_L) ~ 1 for the sphere of the paper


@pytest.mark.parametrize("ito", [False, True])
@pytest.mark.parametrize("geo", ["sphere", "flat", "cone"])
def test_quadrature_matches_scipy(config_factory, geo, ito):
    cfg = config_factory(geo, methods=("mfpt_contact",))
    ls = cfg.setup.landscape
    s, beta = 0.4, 15.0
    c = ls.coefficients(np.array([s]))[0]
    eq = ls.equilibria(np.array([s]))
    x1, x2 = float(eq.x1[0]), float(eq.x2[0])
    w = 2 if ito else 1

    def ps(x):
        return math.exp(-beta * (reduced_V(c, x) - reduced_V(c, x2))) * x**w

    R = ls.x_wall if math.isfinite(ls.x_wall) else 3.0
    pts = [x2] if x2 < R else None

    def inner(y):
        return integrate.quad(ps, y, R, points=pts, limit=200, epsabs=0, epsrel=1e-12)[0]

    T = integrate.quad(lambda y: inner(y) * beta * y**2 / ps(y), 0.5 * x1, x2, points=[x1], limit=200,
                       epsabs=0, epsrel=1e-11)[0]
    q = math.exp(contact_overdamped_log_mfpt(ls, np.array([s]), np.array([beta]), 0.5, ito=ito)[0])
    assert abs(q / T - 1) < 1e-9


@pytest.mark.parametrize("geo", ["sphere", "cone"])
def test_langevin_matches_quadrature_and_default_is_stratonovich(config_factory, geo):
    lg = "model: contact_overdamped, target_rel_error: 0.03"
    strat = config_factory(geo, loads=(0.5,), barriers=(3,), methods=("mfpt_contact", "langevin"),
                           tau_L=TAU_L, langevin=lg)
    ito = config_factory(geo, loads=(0.5,), barriers=(3,), methods=("mfpt_contact", "langevin"),
                         tau_L=TAU_L, langevin=lg + ", interpretation: ito")
    assert strat.section("langevin").interpretation == "stratonovich"
    res = {}
    for name, cfg in (("strat", strat), ("ito", ito)):
        rows = cfg.grid()
        L = get_method("langevin").run(cfg, rows).columns
        Q = get_method("mfpt_contact").run(cfg, rows).columns
        se = 1 / math.sqrt(L["n_events"][0])
        assert abs(L["rate"][0] / Q["rate"][0] - 1) < 3 * se + L["bias_bound"][0]
        res[name] = (L["rate"][0], se, Q["rate"][0])
    # the two readings differ (here by a factor ~2), far beyond the statistical error
    (rs, ss, qs), (ri, si, qi) = res["strat"], res["ito"]
    assert abs(math.log(rs / ri)) > 5 * math.hypot(ss, si)
    assert qs / qi > 1.3
