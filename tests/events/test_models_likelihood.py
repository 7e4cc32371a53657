"""The event laws, the closed-form ramp hazard and the likelihoods (noisecontact/events)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate

from noisecontact.events.likelihood import nll, prepare, profiled_nll
from noisecontact.events.models import log_gamma_difference, log_hazard_integral, log_rate
from noisecontact.events.simulate import synthetic_clamp, synthetic_ramp


@pytest.mark.parametrize("c", [0.0, 1.0])
@pytest.mark.parametrize("n", [1.0, 1.5, 3.3])
@pytest.mark.parametrize("G", [0.5, 40.0, 400.0])
def test_hazard_integral_matches_quadrature(c, n, G):
    # the closed form (incomplete gamma / DHS exponential) against adaptive quadrature, 1e-7 relative
    p = dict(ln_k0=-3.0, delta_G_over_kT=G, n=n, Pc=2.0, s=0.3)
    for P0, P1, w, atom in [(0.0, 1.0, 1.0, False), (0.5, 1.9, 0.7, False), (0.0, 1.999999, 2.0, False),
                            (0.3, 1.0, 1.0, True)]:
        top = 2.0 if atom else P1
        ref, _ = integrate.quad(lambda P: np.exp(log_rate(np.array([P]), w, p, c)[0]), P0, top,
                                epsabs=0, epsrel=1e-12, limit=500)
        got = np.exp(log_hazard_integral(np.array([P0]), np.array([P1]), w, p, c, atom=np.array([atom]))[0])
        assert got == pytest.approx(ref, rel=1e-7)


def test_log_gamma_difference_finite_at_extremes():
    # no NaN/inf where the incomplete gammas underflow (y ~ 1e4) or vanish (y ~ 1e-300)
    for alpha in (1.0, 0.5, 0.75):
        y1 = np.array([0.0, 1e-300, 1e-3, 10.0, 900.0, 1e4])
        v = log_gamma_difference(alpha, y1, y1 * 1.5 + 1e-3)
        assert np.all(np.isfinite(v)), (alpha, v)
    # ln(e^-900 - e^-1350.001) = -900 + log1p(-e^-450)
    assert log_gamma_difference(1.0, np.array([900.0]), np.array([1350.001]))[0] == pytest.approx(-900.0)


def test_clamp_likelihood_is_exponential_with_censoring():
    p = dict(ln_k0=0.0, delta_G_over_kT=10.0, n=1.5, Pc=1e-5, s=0.0)
    d = synthetic_clamp([2e-6, 5e-6], 50, p, 1.0, seed=1, t_cut=0.05)
    assert 0 < d.n_censored < len(d)
    k = np.exp(log_rate(d.load, d.w, p, 1.0))
    direct = -(np.sum(np.log(k[~d.censored])) - np.sum(k * d.t))
    assert nll(prepare(d), p, 1.0) == pytest.approx(direct, rel=1e-12)
    # ln k0 profiled analytically: the minimum over ln k0 on a fine grid is not below it
    best, L = profiled_nll(prepare(d), p, 1.0)
    grid = [nll(prepare(d), dict(p, ln_k0=x), 1.0) for x in np.linspace(L - 0.5, L + 0.5, 201)]
    assert best <= min(grid) + 1e-9 and abs(nll(prepare(d), dict(p, ln_k0=L), 1.0) - best) < 1e-9


def test_ramp_likelihood_density_and_atom():
    # p(F) = k/r exp(-int k/r) integrates to 1 - P(at Pc) over [P0, Pc)
    p = dict(ln_k0=-2.0, delta_G_over_kT=8.0, n=1.5, Pc=1.0, s=0.0)
    r = 28.0  # about 30% of the walkers reach Pc
    dens = lambda F: np.exp(log_rate(np.array([F]), 1.0, p, 1.0)[0] - np.log(r) - np.exp(
        log_hazard_integral(np.array([0.1]), np.array([F]), 1.0, p, 1.0)[0] - np.log(r)))
    mass, _ = integrate.quad(dens, 0.1, 1.0, limit=400, epsrel=1e-10)
    atom = np.exp(-np.exp(log_hazard_integral(np.array([0.1]), np.array([1.0]), 1.0, p, 1.0,
                                              atom=np.array([True]))[0] - np.log(r)))
    assert 0.01 < atom < 0.99
    assert mass + atom == pytest.approx(1.0, abs=1e-8)
    # the sampler reproduces the atom's probability (binomial, 4000 draws: sd 0.008; 4 sd tolerance)
    d = synthetic_ramp([r], 4000, p, 1.0, start=0.1, seed=5, load_sign=1.0)
    assert abs(d.at_Pc.mean() - atom) < 4 * np.sqrt(atom * (1 - atom) / 4000)
    assert np.isfinite(nll(prepare(d), p, 1.0))
