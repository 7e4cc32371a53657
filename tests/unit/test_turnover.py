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
    ex = U.underdamped_log_rates(SPHERE, np.array([0.5]), beta, eps, 0.5, quasi_stationary=False)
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
