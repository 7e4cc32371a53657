"""`mfpt_contact` (the exact MFPT of the overdamped A4 model) over the whole load range.

Its original quadrature (direct differences of V, 32 graded panels from the absorbing point
to the barrier top) was wrong wherever the slide past the barrier is long in kT_c: at a
model barrier of 5 kT_c ln T was off by 38 at P/Pc = 0.99 (sphere) and by 12 at 0.9 (punch),
by thousands closer to Pc, and NaN below P/Pc = 1e-24.  Those rows now go through
`contact_log_mfpt_local` (e = x - x1, cancellation-free V, panels at energy levels, the
Laplace series of the slide).  These tests would have caught it:

* an independent nested scipy quad in x (accurate where its V differences are, 1 - P/Pc >=
  1e-3) at loads where the old path failed, Stratonovich and Ito;
* the fold's universal limit: near Pc the model is a cubic normal form with constant
  diffusion in y = a^2/2, so ln(T nu_K) (nu_K Kramers' rate of the y-dynamics) tends to the
  same number as for `mfpt` at the same barrier/kT, for the sphere and the cone;
* the punch's slide law: dT/d ln(1/(1 - P/Pc)) -> x1 / 6 = 1/6 (u''(a1) -> -6, x1 -> 1);
* the two paths agree where both hold, and P/Pc = 1e-300 is finite, with no RuntimeWarning.
"""
import math

import numpy as np
import pytest
from scipy import integrate

from noisecontact.rates.contact_mfpt import (DIRECT_SLIDE_LIMIT, LocalV, contact_log_mfpt_local,
                                             contact_overdamped_log_mfpt, reduced_V)
from noisecontact.rates.mfpt import contact_log_mfpt

from _near_pc_loads import GEOMS, Q, S

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")


def beta_for(ls, s, B):
    """beta_c with the model's own barrier beta_c (V(a1) - V(a2)) = B."""
    an = ls.analyze(np.atleast_1d(s))
    return B / -LocalV(ls, an).dV(an.gap)


def scipy_log_T(ls, s, beta, ito, absorb_at=0.5):
    """Nested adaptive quad in x: T = int_b^x2 beta y^(2-w) int_y^R z^w e^{-beta (V(z) - V(y))}."""
    w = 2 if ito else 1
    c = ls.coefficients(np.array([s]))[0]
    eq = ls.equilibria(np.array([s]))
    x1, x2 = eq.x1[0], eq.x2[0]
    V = lambda x: float(reduced_V(c, x))  # noqa: E731
    R = ls.x_wall if math.isfinite(ls.x_wall) else x2 + 0.5
    opts = dict(epsabs=0, epsrel=1e-12, limit=500)

    def outer(y):
        Vy = V(y)
        pts = [q for q in (x1, x2) if y < q < R] or None
        inner = integrate.quad(lambda z: z**w * math.exp(-beta * (V(z) - Vy)), y, R, points=pts, **opts)[0]
        return beta * y ** (2 - w) * inner

    b = absorb_at * x1
    return math.log(integrate.quad(outer, b, x1, **opts)[0] + integrate.quad(outer, x1, x2, **opts)[0])


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("geometry,s,B,ito", [("sphere", 0.99, 5.0, False), ("flat", 0.9, 40.0, True)])
def test_against_scipy_where_the_old_path_failed(geometry, s, B, ito):
    """Measured: 2.5e-12 (sphere, old path off by 38) and 4e-14 (punch, Ito); also 3e-11 to
    6e-11 for the punch at 5 kT_c and P/Pc = 0.9-0.99 (old: 12 ... 9000) and 1e-11 for the
    sphere at 0.999, 40 kT_c.  Bound 1e-9: the quadrature's documented 1e-10 plus the
    reference's V differences (1e-16 x beta ~ 1e-13)."""
    ls = GEOMS[geometry]
    beta = beta_for(ls, s, B)
    got = contact_overdamped_log_mfpt(ls, np.array([s]), beta, 0.5, ito)[0]
    assert abs(got - scipy_log_T(ls, s, beta[0], ito)) < 1e-9


@pytest.mark.parametrize("B", [0.5, 5.0, 40.0])
def test_fold_universal_limit_matches_mfpt(B):
    """Near Pc the contact model's ln(T nu_K), nu_K = sqrt(u''(a1) u''(a2) / (a1 a2)) / 2 pi
    e^-B (Kramers in y = a^2/2), tends to `mfpt`'s number at the same barrier/kT.  Measured at
    1 - P/Pc = 2^-53: differences 2.6e-8 (B = 0.5), 3e-10 (5), < 1e-15 (40), both geometries;
    the corrections are O((1 - P/Pc)^(1/2)) = 1e-8.  Bound 1e-7."""
    for g in ("sphere", "cone"):
        ls = GEOMS[g]
        an = ls.analyze(S)
        log_T = contact_overdamped_log_mfpt(ls, S, beta_for(ls, S, B), 0.5)
        lam = log_T + np.log(np.sqrt(an.k1 / an.x1 * np.abs(an.k2) / an.x2) / (2 * math.pi)) - B
        ref = contact_log_mfpt(ls, S, B / an.barrier, 0.5) + np.log(np.sqrt(an.k1 * np.abs(an.k2)) / (2 * math.pi)) - B
        assert np.all(np.isfinite(lam))
        assert abs(lam[-1] - ref[-1]) < 1e-7, (g, lam, ref)
        steps = np.abs(np.diff(lam[:4]))
        for a, b in zip(steps[:-1], steps[1:]):
            assert b < max(0.1 * a, 1e-10), (g, steps)


def test_flat_punch_slide_law():
    """The punch at 5 kT_c: T grows by (x1/6) ln(1/(1 - P/Pc)), x1 -> 1: the slope is 1/6 to
    1e-3 (the bound of the same test for `mfpt`)."""
    ls = GEOMS["flat"]
    for ito in (False, True):
        T = np.exp(contact_overdamped_log_mfpt(ls, S, beta_for(ls, S, 5.0), 0.5, ito))
        slope = np.diff(T) / np.diff(-np.log(Q))
        np.testing.assert_allclose(slope[1:], 1.0 / 6.0, rtol=1e-3)


@pytest.mark.parametrize("geometry", list(GEOMS))
def test_paths_agree_where_both_hold(geometry):
    """Where the slide is below DIRECT_SLIDE_LIMIT and the barrier is not small, the direct
    path is kept (bit-identical results); the local path agrees with it there (measured
    < 3e-14 in ln T, P/Pc = 0.05-0.9, 0.5-40 kT_c; bound 1e-11)."""
    ls = GEOMS[geometry]
    s = np.repeat([0.05, 0.3, 0.6, 0.8], 4)
    B = np.tile([0.5, 2.0, 10.0, 40.0], 4)
    beta = beta_for(ls, s, B)
    an = ls.analyze(s)
    slide = beta * (reduced_V(an.coeffs, an.x1) - reduced_V(an.coeffs, 0.5 * an.x1))
    keep = slide <= DIRECT_SLIDE_LIMIT
    assert keep.sum() >= 10
    for ito in (False, True):
        a = contact_overdamped_log_mfpt(ls, s[keep], beta[keep], 0.5, ito)
        b = contact_log_mfpt_local(ls, s[keep], beta[keep], 0.5, ito)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-11)


def test_tiny_loads_are_finite():
    """P/Pc = 1e-300 gave NaN (and RuntimeWarnings); now the landscape is taken at 1e-24 as in
    `mfpt` (corrections of order (P/Pc)^(2/3)): ln T at 1e-300, 1e-30, 1e-24 and 1e-18 within
    1e-11 (measured 2.7e-11 from 1e-12 to 0, 3e-5 from 1e-6)."""
    for ls in GEOMS.values():
        s = np.array([1e-300, 1e-30, 1e-24, 1e-18])
        out = contact_overdamped_log_mfpt(ls, s, np.full(4, 50.0), 0.5)
        assert np.all(np.isfinite(out))
        assert np.ptp(out) < 1e-11
