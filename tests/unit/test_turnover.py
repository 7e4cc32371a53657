"""Mel'nikov-Meshkov turnover rate (rates/turnover.py): the depopulation factor, its limits,
and the exact underdamped solver at 20-40 kT."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from noisecontact.contact.cone import Cone
from noisecontact.contact.flat import FlatPunch
from noisecontact.contact.sphere import Sphere
from noisecontact.rates import turnover as T
from noisecontact.rates import underdamped_mfpt as U

SPHERE = Sphere(100e-6, 1e6, 0.04)
FLAT = FlatPunch(20e-6, 1e6, 0.04)
CONE = Cone(10.0, 1e6, 0.04)
ZETA_HALF = -1.4603545088095868  # zeta(1/2)


@pytest.mark.parametrize("delta", [1e-4, 1e-2, 0.3, 3.0, 30.0])
def test_depopulation_factor_matches_adaptive_quadrature(delta):
    ref = quad(lambda y: math.log(-math.expm1(-delta * (1 + y * y) / 4)) / (1 + y * y), -np.inf, np.inf,
               limit=500, epsabs=1e-13)[0] / math.pi
    assert abs(T.log_depopulation_factor(np.array([delta]))[0] - ref) < 1e-10


def test_depopulation_factor_limits():
    # A -> 1 for Delta >> 1; A = Delta (1 + zeta(1/2)/sqrt(pi) sqrt(Delta) + O(Delta)) for Delta << 1
    assert abs(T.log_depopulation_factor(np.array([400.0]))[0]) < 1e-12
    for d in (1e-4, 1e-3):
        A = math.exp(T.log_depopulation_factor(np.array([d]))[0])
        assert abs(A / (d * (1 + ZETA_HALF / math.sqrt(math.pi) * math.sqrt(d))) - 1) < 2 * d


def test_barrier_orbit_action_matches_adaptive_quadrature():
    # the closed integral of sqrt(2 (u1 - u)) dx, from the barrier top to the turning point
    # (the wall for the punch) and back
    for ls, s in ((SPHERE, 0.5), (FLAT, 0.5), (CONE, 0.3)):
        a = ls.analyze(np.array([s]))
        c, x1 = a.coeffs[0], float(a.x1[0])
        from noisecontact.contact.base import reduced_energy
        u1 = float(reduced_energy(c, x1))
        if math.isfinite(ls.x_wall):
            xt = ls.x_wall
        else:
            from scipy.optimize import brentq
            xt = brentq(lambda x: float(reduced_energy(c, x)) - u1, float(a.x2[0]), 3.0)
        ref = 2 * quad(lambda x: math.sqrt(max(2 * (u1 - float(reduced_energy(c, x))), 0.0)), x1, xt,
                       limit=200, epsabs=1e-13)[0]
        assert abs(T.barrier_orbit_action(ls, np.array([s]))[0] / ref - 1) < 1e-8


def _beta_eps(ls, s, barrier, r):
    a = ls.analyze(np.array([s]))
    return barrier / float(a.barrier[0]), r * r / float(a.k1[0])


def test_reduces_to_moderate_friction_and_energy_diffusion():
    beta, eps = _beta_eps(SPHERE, 0.5, 20.0, 0.05)
    t = T.turnover_log_rate(SPHERE, np.array([0.5]), beta, eps)
    moderate = math.log(t["kappa"][0]) + T.reduced_log_tst_rate(SPHERE, np.array([0.5]), beta, eps)[0]
    assert abs(t["log_rate"][0] - moderate) < 1e-12  # A = 1 to round-off at strong friction
    beta, eps = _beta_eps(FLAT, 0.5, 20.0, 1e4)
    t = T.turnover_log_rate(FLAT, np.array([0.5]), beta, eps)
    diffusion = math.log(t["delta"][0]) + T.reduced_log_tst_rate(FLAT, np.array([0.5]), beta, eps)[0]
    assert t["delta"][0] < 0.01
    assert abs(t["log_rate"][0] - diffusion) < 0.1  # A ~ Delta (1 - 0.82 sqrt(Delta))


@pytest.mark.slow
@pytest.mark.parametrize("barrier,r", [(20.0, 1.0), (40.0, 1.0), (20.0, 10.0), (40.0, 10.0), (20.0, 30.0),
                                       (40.0, 100.0)])
def test_turnover_matches_exact_solver(barrier, r):
    # MM is asymptotic in the barrier: its error is O(kT / Delta U) (finite-barrier
    # corrections to kappa and to the energy loss per orbit; measured 1.2% at 20 kT and
    # 0.6% at 40 kT where A = 1): tolerance 0.6 kT / Delta U, plus the exact solver's own
    # error estimate (energy grid at r >= 3: 1e-3 to 2e-3 here, measured errors 10x
    # smaller).  At r = 10 and 30, Delta = 5-30 and A(Delta) = 0.9-1; at r = 100 and 40 kT
    # MM is 1.0% off (3.1% at 20 kT: the O(kT/Delta U) term is larger at weak friction).
    beta, eps = _beta_eps(SPHERE, 0.5, barrier, r)
    mm = T.turnover_log_rate(SPHERE, np.array([0.5]), beta, eps)["log_rate"][0]
    # the exact solver at half its default resolution (estimate a few 1e-3 at most, 4x
    # cheaper): the tolerance is the formula's percent-level error plus that estimate
    ex = U.underdamped_log_rates(SPHERE, np.array([0.5]), beta, eps, 0.5, resolution=0.5, quasi_stationary=False)
    tol = 0.6 / barrier + ex["rel_error"][0]
    assert ex["rel_error"][0] < 0.15
    assert abs(mm + ex["log_mfpt"][0]) < tol, (mm, -ex["log_mfpt"][0], tol)


@pytest.mark.parametrize("geo", ["sphere: {geometry: sphere, E_star: 1.0e6, W: 0.04, R: 100.0e-6}",
                                 "flat: {geometry: flat, E_star: 1.0e6, W: 0.04, punch_radius: 20.0e-6}",
                                 "cone: {geometry: cone, E_star: 1.0e6, W: 0.04, beta_deg: 10}"])
def test_si_rates_equal_kramers_moderate_where_A_is_one(geo):
    # an independent check of the TST rate, kappa and the unit conversion: at strong
    # friction A(Delta) = 1 to round-off and the rate is `kramers_moderate`'s (rates/kramers.py)
    from noisecontact import parse_config
    from noisecontact.methods import get_method

    cfg = parse_config(f"""
contact: {geo.split(': ', 1)[1]}
particle: {{m: 4.2e-9, tau_L: 1.0e-5}}
sweep: {{load: {{reduced: [0.3, 0.5]}}, noise: {{barrier_over_kT: [20, 30]}}}}
method: [kramers_moderate]
""")
    rows = cfg.grid()
    t = T.contact_turnover_rates(cfg.setup, rows)
    m = get_method("kramers_moderate").run(cfg, rows).columns
    assert np.all(t["log_A"] == 0.0)
    np.testing.assert_allclose(t["log_rate"], m["log_rate"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(t["damping_ratio"], m["damping_ratio"], rtol=1e-12)


# ---- Pollak-Grabert-Hanggi (turnover: {theory: pgh}) ----

@pytest.mark.parametrize("ls", [SPHERE, FLAT, CONE], ids=["sphere", "flat", "cone"])
def test_pgh_energy_loss_tends_to_mm_at_weak_friction(ls):
    # gamma -> 0: the unstable mode is the particle (lambda -> omega_b, u00 -> 1, W -> U), so
    # Delta_PGH -> Delta_MM = beta S / sqrt(eps) with a first-order correction in
    # 1/(omega_b tau_L) (measured 1 - ratio ~ 1.9/r sphere, 0.12/r punch, 2.5/r cone)
    dev = []
    for r in (1e3, 1e4):
        beta, eps = _beta_eps(ls, 0.5, 20.0, r)
        pgh = T.pgh_delta(ls, np.array([0.5]), beta, eps)[0]
        mm = beta * T.barrier_orbit_action(ls, np.array([0.5]))[0] / math.sqrt(eps)
        dev.append(1.0 - pgh / mm)
        assert 0 < dev[-1] < 5.0 / r, (r, pgh, mm)
    assert 7.0 < dev[0] / dev[1] < 13.0  # first order in 1/r


def test_pgh_energy_loss_matches_frequency_domain_quadrature():
    # an independent evaluation: the orbit Q(t) in W by DOP853 from the barrier top, its
    # velocity's Fourier transform by FFT, and Delta = beta Gamma / u00^4 (1/pi)
    # int |Qdot~|^2 (w^2 + Lam^2) / (w^2 + C^2) dw (the bath's spectral density projected on
    # the stable modes; the module's time-domain filter must give the same number)
    from scipy.integrate import solve_ivp

    from noisecontact.contact.base import reduced_force

    for ls, r in ((SPHERE, 1.0), (CONE, 3.0)):
        a = ls.analyze(np.array([0.5]))
        c, x1, x2, k1 = a.coeffs[0], float(a.x1[0]), float(a.x2[0]), float(a.k1[0])
        beta, eps = _beta_eps(ls, 0.5, 5.0, r)
        gam = 1 / math.sqrt(eps)
        lam = math.sqrt(gam**2 / 4 + k1) - gam / 2
        u = 2 * lam / (2 * lam + gam)
        C = lam + gam

        def f(_t, z):
            return [z[1], -u * (reduced_force(c, x1 + z[0]) + 0.5 * gam * lam * z[0])]

        def turn(_t, z):
            return z[1]
        turn.terminal, turn.direction = True, -1
        q0 = 1e-9 * (x2 - x1)
        sol = solve_ivp(f, (0, 500 / lam), [q0, lam * q0], method="DOP853", rtol=1e-12, atol=1e-16,
                        events=turn, dense_output=True)
        tm = sol.t[-1]
        t = np.linspace(0, 2 * tm, 2**18)
        qd = np.where(t <= tm, sol.sol(np.minimum(t, tm))[1], -sol.sol(np.clip(2 * tm - t, 0, tm))[1])
        h = t[1] - t[0]
        F = np.fft.rfft(qd, 4 * t.size) * h
        w = 2 * np.pi * np.fft.rfftfreq(4 * t.size, h)
        brute = beta * gam / u**2 * np.sum(np.abs(F) ** 2 * (w**2 + lam**2) / (w**2 + C**2)) * (w[1] - w[0]) / math.pi
        assert abs(T.pgh_delta(ls, np.array([0.5]), beta, eps)[0] / brute - 1) < 1e-6


def test_turnover_section_selects_the_theory():
    from noisecontact import parse_config
    from noisecontact.errors import ConfigError
    from noisecontact.methods import get_method

    text = """
contact: {geometry: cone, E_star: 1.0e6, W: 0.04, beta_deg: 10}
particle: {m: 4.2e-9, tau_L: 0.01}
sweep: {load: {reduced: [0.5]}, noise: {barrier_over_kT: [5, 20]}}
method: [kramers_turnover]
"""
    cols = {}
    for theory in ("mm", "pgh"):
        cfg = parse_config(text + f"turnover: {{theory: {theory}}}\n")
        cols[theory] = get_method("kramers_turnover").run(cfg, cfg.grid()).columns
    default = parse_config(text)
    np.testing.assert_array_equal(get_method("kramers_turnover").run(default, default.grid()).columns["log_rate"],
                                  cols["mm"]["log_rate"])
    # same kappa and TST rate, different Delta: the rates differ exactly by ln A
    np.testing.assert_allclose(cols["pgh"]["kramers_kappa"], cols["mm"]["kramers_kappa"], rtol=1e-14)
    d = cols["pgh"]["log_rate"] - cols["mm"]["log_rate"]
    dA = cols["pgh"]["log_depopulation_factor"] - cols["mm"]["log_depopulation_factor"]
    np.testing.assert_allclose(d, dA, rtol=0, atol=1e-12)
    assert np.all(cols["pgh"]["delta"] != cols["mm"]["delta"])
    with pytest.raises(ConfigError, match=r"turnover\.theory: 'kramers' is not one of mm, pgh"):
        parse_config(text + "turnover: {theory: kramers}\n")
    with pytest.raises(ConfigError, match="turnover"):
        parse_config(text + "turnover: {thoery: pgh}\n")
