"""The exact MFPT and Kramers' rate at the ends of the allowed load range (issue 15, item 5).

Near Pc the barrier vanishes like (1 - P/Pc)^(3/2) (sphere, cone) or ^2 (flat punch) while
the energies themselves stay O(1): a direct difference u(x) - u(x2) loses every digit there
(ln T was off by 750 at 1 - P/Pc = 1e-12).  These tests would have caught it:

* universality: at a fixed barrier/kT = B, ln(T nu_Kramers) tends to a number that depends
  on B only (the fold's cubic normal form is the same for the sphere and the cone), with
  corrections of order (1 - P/Pc)^(1/2); it tends to 0 like 1/B (Kramers' asymptotics);
* the barrier vanishing at fixed kT: T tends to a finite limit while Kramers' prefactor
  vanishes like (1 - P/Pc)^(1/2) (sphere, cone) or (1 - P/Pc) (punch);
* the punch's slide: its barrier top keeps the curvature u'' = -6, so the walker needs a
  reduced time (1/6) ln(a1 / (a_p - a1)) to slide to the absorbing point:
  dT/d ln(1/(1 - P/Pc)) -> 1/6 exactly;
* P/Pc = 1e-300 against an independent quadrature of the P = 0 landscape;
* no RuntimeWarning anywhere (the module is run with warnings as errors).

The decimal ODE reference (near_pc_reference.py) checks single points to 1e-9; it takes
minutes per point, so that test runs only with NOISECONTACT_REFERENCE=1.
"""
import math
import os
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate

from noisecontact.cli import main
from noisecontact.methods import get_method
from noisecontact.rates.kramers import kramers_log_rate
from noisecontact.rates.mfpt import contact_log_mfpt
from noisecontact.testing import build_config, config_yaml

from _near_pc_loads import GEOMS, Q, S

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")


def setup_of(geometry):
    return build_config(geometry, load=[0.5], noise={"K": [1.0]}, method=["kramers", "mfpt"]).setup


def log_T_and_nu(geometry, s, beta):
    """(ln T / tau0 of `mfpt`, ln nu tau0 of `kramers`) through the public rate functions."""
    setup = setup_of(geometry)
    ls = setup.landscape
    K = 2.0 * ls.energy_scale / (setup.m * setup.tau_L * beta)  # beta = U_b / kT_eff
    log_T = contact_log_mfpt(ls, s, beta, setup.absorb_at)
    log_nu = kramers_log_rate(setup, s, K) + math.log(setup.time_scale)
    return log_T, log_nu


@pytest.mark.parametrize("B", [0.5, 5.0, 40.0])
def test_fold_universal_limit_sphere_and_cone(B):
    """ln(T nu_K) at barrier/kT = B converges like (1 - P/Pc)^(1/2) to one number for the
    sphere and the cone (both folds).  Measured: successive values (3 decades apart)
    differ by 1e-8 or less below 1e-12 for both, the two geometries agree to 1.2e-8 at
    1 - P/Pc = 2^-53 (B = 0.5; 1e-10 at B = 5); the old direct differences were off by
    hundreds.  Bounds: 1e-7 between geometries (10x the measured, for the cone's slower
    O(sqrt(q) ln q) approach), differences shrinking at least 10x per 3 decades
    (sqrt(1000) = 32 asymptotically) until they reach the 1e-10 quadrature floor."""
    lam = {}
    for g in ("sphere", "cone"):
        beta = B / GEOMS[g].reduced_barrier(S)
        log_T, log_nu = log_T_and_nu(g, S, beta)
        lam[g] = log_T + log_nu
        steps = np.abs(np.diff(lam[g][:4]))
        for a, b in zip(steps[:-1], steps[1:]):
            assert b < max(0.1 * a, 1e-10), (g, steps)
    assert abs(lam["sphere"][-1] - lam["cone"][-1]) < 1e-7


def test_kramers_asymptotics_near_pc():
    """At 1 - P/Pc = 1e-15 the exact rate tends to Kramers' like 1/B: ln(T nu_K) halves as
    B doubles (to 5%; measured 0.493 and 0.497 for 40 -> 80 -> 160 kT) for all geometries."""
    s = np.full(3, 1.0 - 1e-15)
    B = np.array([40.0, 80.0, 160.0])
    for g, ls in GEOMS.items():
        log_T, log_nu = log_T_and_nu(g, s, B / ls.reduced_barrier(s))
        lam = log_T + log_nu
        assert np.all(lam > 0) and lam[0] < 0.02, (g, lam)
        np.testing.assert_allclose(lam[1:] / lam[:-1], 0.5, rtol=0.05)


def test_flat_punch_limit_and_slide_law():
    """The punch: at 40 kT ln(T nu_K) converges (changes < 1e-10 below 1e-9; measured
    6e-15); at 0.5 and 5 kT the slide past the barrier adds (1/6) ln(1/(1 - P/Pc)) to T:
    dT/d ln(1/q) = 1/6 to 1e-3 (measured 1.667e-1 +- 2e-5; the bound allows for the
    1e-10 quadrature error amplified by the finite difference of T ~ 5 over ln(10^3))."""
    ls = GEOMS["flat"]
    for B in (0.5, 5.0, 40.0):
        log_T, log_nu = log_T_and_nu("flat", S, B / ls.reduced_barrier(S))
        if B == 40.0:
            assert np.all(np.abs(np.diff((log_T + log_nu)[1:])) < 1e-10)
        else:
            slope = np.diff(np.exp(log_T)) / np.diff(-np.log(Q))
            np.testing.assert_allclose(slope[1:], 1.0 / 6.0, rtol=1e-3)


@pytest.mark.parametrize("geometry,n", [("sphere", 0.5), ("flat", 1.0), ("cone", 0.5)])
def test_barrier_vanishing_at_fixed_temperature(geometry, n):
    """At fixed kT the barrier vanishes: T tends to the finite MFPT of the critical
    landscape (ln T changes < 1e-4 below 1e-9; measured 2e-6 sphere, 4e-9 flat), while
    Kramers' prefactor vanishes like (1 - P/Pc)^n, n = 1/2 (omega1 omega2 ~ q^(1/2)) or 1
    (punch: |U'(a_p)| ~ q): the slope of ln(nu_K / nu_mfpt) against ln q is n to 1e-3
    (measured within 2e-4 from 1e-9 to 2^-53)."""
    beta = np.full(S.size, 10.0)
    log_T, log_nu = log_T_and_nu(geometry, S, beta)
    assert np.all(np.abs(np.diff(log_T[1:])) < 1e-4)
    slope = np.diff(log_nu + log_T) / np.diff(np.log(Q))
    np.testing.assert_allclose(slope[1:], n, atol=1e-3)


def _p0_reference(geometry, beta, tol=1e-12):
    """ln T of the P = 0 landscape, absorbed at x = 0 (where a1 and absorb_at a1 go as
    P -> 0), by nested scipy quad in x: at P = 0 the barrier is U_b and nothing cancels."""
    if geometry == "sphere":
        def u(x):
            return (2.0 / 3.0) * x**5 - x**2 / 0.6
    elif geometry == "flat":
        def u(x):
            return -x * x
    else:
        def u(x):
            return 2 * x**3 - 3 * x**2
    R = 1.0 if geometry == "flat" else 6.0  # beta (u(R) - u2) > 160 at 0.5 kT

    def inner(y):
        return integrate.quad(lambda z: math.exp(beta * (u(y) - u(z))), y, R, points=[1.0] if y < 1.0 < R else None,
                              epsabs=0, epsrel=tol, limit=200)[0]

    return math.log(beta * integrate.quad(inner, 0.0, 1.0, epsabs=0, epsrel=tol, limit=200)[0])


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("geometry", list(GEOMS))
def test_tiny_load_against_p0_quadrature(geometry):
    """P/Pc = 1e-300 (and 1e-30, 1e-160) equals the P = 0 limit: the corrections are of
    order (P/Pc)^(2/3) (measured: ln T moves 1e-14 from 1e-24 to 0).  Bound 1e-9: the
    reference's quad tolerance 1e-12 and our documented 1e-10, with margin."""
    ls = GEOMS[geometry]
    s = np.array([1e-300, 1e-160, 1e-30])
    for B in (0.5, 5.0, 40.0):
        beta = np.full(s.size, B)
        log_T = contact_log_mfpt(ls, s, beta, 0.5)
        ref = _p0_reference(geometry, B)
        np.testing.assert_allclose(log_T, ref, atol=1e-9, rtol=0)
    an = ls.analyze(s)
    assert np.all(np.isfinite(an.barrier)) and np.all(np.abs(an.barrier - 1.0) < 1e-12)


@pytest.mark.parametrize("geometry", list(GEOMS))
def test_methods_at_the_ends_of_the_load_range(geometry):
    """Through the methods (the issue's reproduction): finite columns, no warnings, and
    mfpt within Kramers' 1/B asymptotics at 20 kT (ln(T nu_K) measured 0.014-0.026) at
    1 - P/Pc = 1e-12, 1e-15 and 2^-53; at P/Pc = 1e-300 both finite and equal to 1e-24."""
    loads = [1.0 - 1e-12, 1.0 - 1e-15, 1.0 - 2.0**-53, 1e-300, 1e-24]
    cfg = build_config(geometry, load=loads, noise={"barrier_over_kT": [20.0]}, method=["kramers", "mfpt"],
                       particle={"tau_L": 1e-6})
    rows = cfg.grid()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        kr = get_method("kramers").run(cfg, rows).columns
        ex = get_method("mfpt").run(cfg, rows).columns
    for cols in (kr, ex):
        for key in ("log_rate", "barrier", "kT_eff", "damping_ratio"):
            assert np.all(np.isfinite(cols[key])), key
    gap = kr["log_rate"] - ex["log_rate"]
    assert np.all((gap[:3] > 0) & (gap[:3] < 0.03)), gap
    assert ex["log_rate"][3] == pytest.approx(ex["log_rate"][4], abs=1e-12)
    assert kr["log_rate"][3] == pytest.approx(kr["log_rate"][4], abs=1e-12)


def test_newton_load_rounding_to_zero_is_refused(tmp_path, capsys):
    """A newton load within rounding of 0 gives P/Pc = 0 (no load; |P| = 5e-324 N against
    |Pc| = 433 N): one line, exit 2, no output.  (A load next to Pc cannot round to
    P/Pc = 1: the relative spacing of floats is > 2^-53, twice what rounding to 1 needs.)"""
    contact = {"punch_radius": 1e-2, "E_star": 1e10, "W": 1.0}
    cfg = build_config("flat", contact=contact, load=[0.5], noise={"barrier_over_kT": [5.0]}, method=["kramers"])
    Pc = cfg.setup.landscape.critical_load
    P = -5e-324
    assert P / Pc == 0.0 and Pc < P < 0  # the case: a valid load whose ratio rounds to 0
    assert math.nextafter(Pc, 0.0) / Pc < 1.0
    text = config_yaml("flat", contact=contact, load={"newton": [P]}, noise={"barrier_over_kT": [5.0]}, method=["kramers"])
    path = tmp_path / "c.yaml"
    path.write_text(text)
    capsys.readouterr()
    code = main(["sweep", str(path), "-o", str(tmp_path / "out.h5")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "sweep.load.newton" in err and "P/Pc" in err, err
    assert not (tmp_path / "out.h5").exists()


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get("NOISECONTACT_REFERENCE"),
                    reason="minutes per point: set NOISECONTACT_REFERENCE=1 (kept out of CI's 15 min)")
@pytest.mark.parametrize("geometry,s,B", [("sphere", 1 - 1e-15, 5.0), ("flat", 1 - 1e-15, 5.0),
                                          ("cone", 1 - 1e-15, 5.0), ("cone", 1 - 1e-9, 40.0)])
def test_against_decimal_ode_reference(geometry, s, B):
    """Against the 50-digit decimal ODE reference: |ln T - ref| < 1e-9 (its rtol 1e-11 and
    our documented 1e-10; measured 2.6e-11 for the sphere at 1e-15, 5 kT)."""
    sys.path.insert(0, str(Path(__file__).parent))
    from near_pc_reference import DecimalLandscape, ode_log_mfpt

    ls = GEOMS[geometry]
    an = ls.analyze(np.array([s]))
    dl = DecimalLandscape(geometry, s, float(an.x1[0]), float(an.x2[0]))
    assert float(an.barrier[0]) == pytest.approx(float(dl.barrier), rel=1e-13)
    beta = B / float(dl.barrier)
    ours = contact_log_mfpt(ls, np.array([s]), np.array([beta]), 0.5)[0]
    assert abs(ours - ode_log_mfpt(dl, beta, 0.5)) < 1e-9
