"""dt: auto of the Heun + bridge engines at high barriers, and the bias law it is set from.

The stochastic Heun chain's time-step bias has a term that grows with the barrier:
ln(rate_h / rate) ~ -c (k dt)^2, c = `models.heun_barrier_bias` = (B/12) <(u''/k)^2> over
the energies from the well to the barrier top (docs/langevin.md "Time step of the
overdamped models").  Checked here against closed forms and against the chain's exact
MFPT (`testing.heun_chain_log_mfpt`, Nystrom: deterministic, no statistical tolerance).
"""
import math

import numpy as np
import pytest

from noisecontact.langevin import models
from noisecontact.langevin.steppers import overdamped as od
from noisecontact.rates.mfpt import contact_log_mfpt
from noisecontact.testing import Verbatim, build_config, heun_chain_log_mfpt


def _problem(barrier, geo="sphere", load=0.5, model="overdamped", max_bias=None):
    extra = f"model: {model}" + (f", max_bias: {max_bias}" if max_bias else "")
    cfg = build_config(geo, particle={"tau_L": 0.01}, load=[load], noise={"barrier_over_kT": [barrier]},
                       method=["mfpt"], absorb_at=0.5, langevin=Verbatim("{" + extra + "}"))
    rows = cfg.grid()
    opts = cfg.section("langevin")
    return cfg, opts, models.build_problem(cfg.setup, opts, load, float(rows.K[0]))


def test_kernel_heun_step_has_the_closed_form_stationary_variance_on_a_harmonic_well():
    """The kernel's Heun step on u = k x^2 / 2 is linear, q' = a q + s z: its stationary
    variance s^2 / (1 - a^2) is (kT/k)(2 - z)/(2 - z + z^2/2) = (kT/k)(1 - z^2/4 - z^3/8 ...),
    z = k dt, the harmonic limit of the invariant-density correction the law comes from
    (g = -(1/8) W'^2 W'' + ... : ln rho_h = -beta u (1 + z^2/4) there)."""
    k, beta = 3.0, 7.0
    c = np.array([0.0, 0.0, 0.5 * k, 0.0, 0.0])  # u = c2 x^2, the power sum's x^2 term alone
    for z in (0.05, 0.2, 0.6):
        dt = z / k
        sig = math.sqrt(2.0 * dt / beta)

        def step(q, xi):
            return od.guarded_step(0, 1, q, xi, *c, 0.0, 1e-3, dt, sig, 10.0)
        a = step(2.0, 0.0) - step(1.0, 0.0)
        s = step(1.0, 1.0) - step(1.0, 0.0)
        var = s * s / (1.0 - a * a)
        exact = (1.0 / (beta * k)) * (2.0 - z) / (2.0 - z + 0.5 * z * z)
        assert abs(var / exact - 1) < 1e-12, (z, var, exact)
        assert abs(var * beta * k - (1 - z * z / 4)) < 0.2 * z**3


def _chain_bias(barrier, kdt, geo="sphere", per_sigma=6.0):
    """ln(rate_h / rate) of the kernel's Heun chain (Nystrom) against the exact mfpt."""
    cfg, opts, p = _problem(barrier, geo=geo)
    ln_exact = float(contact_log_mfpt(cfg.setup.landscape, np.array([0.5]), np.array([p.beta]), 0.5)[0])
    return ln_exact - heun_chain_log_mfpt(p, kdt / p.k_scale, per_sigma=per_sigma)[0], p, opts


def test_the_part_of_the_bias_that_grows_with_the_barrier_is_the_law():
    """From 10 to 40 kT at k dt 0.2 the chain's exact bias moves by the law's -c (k dt)^2
    difference (-0.00609 against -0.00618).  Tolerance 10%: the Nystrom grid error at 10 kT is
    ~2% of the difference; the harmonic estimate's coefficient 1/4 instead of 1/12 (or the
    variance law extrapolated, -(B/4)(k dt)^2) would be off by 3x and more."""
    b40, p40, _ = _chain_bias(40.0, 0.2)
    b10, p10, _ = _chain_bias(10.0, 0.2)
    law = -(models.heun_barrier_bias(p40) - models.heun_barrier_bias(p10)) * 0.2**2
    assert abs((b40 - b10) / law - 1) < 0.10, (b40 - b10, law)
    assert abs(-(40 - 10) / 4 * 0.2**2) > 10 * abs(law)  # what the harmonic estimate said


@pytest.mark.parametrize("geo", ["sphere", "cone"])
def test_auto_dt_meets_max_bias_at_40kT(geo):
    """At 40 kT dt: auto's k dt 0.05 gives the chain a bias of -0.065% (sphere) / -0.14% (cone),
    within max_bias / 3, and the chain converges to mfpt at second order (the bias x 1/4 per
    halving: 0.255 and 0.258; tolerance 0.22-0.29)."""
    b_auto, p, opts = _chain_bias(40.0, 0.05, geo=geo)
    assert abs(models.choose_dt(p, opts) * p.k_scale - 0.05) < 1e-12
    assert -opts.max_bias / 3 < b_auto < 0, b_auto
    b_2, _, _ = _chain_bias(40.0, 0.1, geo=geo)
    assert 0.22 < b_auto / b_2 < 0.29, (b_auto, b_2)


def test_auto_dt_caps_k_dt_where_the_barrier_term_would_exceed_half_of_max_bias():
    """k dt stays KDT['heun'] at 4 and 40 kT (no dataset moves) and is sqrt(max_bias / (2 c))
    where c > 1: the sphere at 400 kT (c = 3.0, k dt 0.0288), contact_overdamped at a 40 kT_eff
    barrier (beta_c 1660, c = 1.12, k dt 0.0472); a lower max_bias scales both alike."""
    for barrier in (4.0, 40.0):
        _, o, p = _problem(barrier)
        assert models.choose_dt(p, o) * p.k_scale == models.KDT["heun"]
    for model, barrier in (("overdamped", 400.0), ("contact_overdamped", 40.0)):
        for mb in (None, 0.00125):
            _, o, p = _problem(barrier, model=model, max_bias=mb)
            kdt = models.choose_dt(p, o) * p.k_scale
            c = models.heun_barrier_bias(p)
            assert c > 1.0 and kdt < models.KDT["heun"] * math.sqrt(o.max_bias / 0.005)
            assert abs(c * kdt**2 / (models.BARRIER_SHARE * o.max_bias) - 1) < 1e-12
