"""Kramers (eqs. 2, 6) and the exact MFPT quadrature against independent references."""
import math

import numpy as np
import pytest
from scipy import integrate

from noisecontact.config import parse_config
from noisecontact.contact import Cone, FlatPunch, Sphere
from noisecontact.methods import get_method
from noisecontact.rates.mfpt import contact_log_mfpt
from noisecontact.testing import Verbatim, build_config, config_yaml, nested_quad_log_mfpt

GEOMS = {
    "sphere": Sphere(100e-6, 1e6, 0.04),
    "flat": FlatPunch(50e-6, 1e6, 0.04),
    "cone": Cone(10.0, 1e6, 0.04),
}


def reference_log_mfpt(ls, s, beta, absorb_at, tol=1e-11):
    """Independent of the spectral quadrature: nested adaptive Gauss-Kronrod."""
    return nested_quad_log_mfpt(ls, s, beta, absorb_at, tol)


CASES = [(g, s, b) for g in GEOMS for s in (0.05, 0.5, 0.95) for b in (0.5, 5.0, 60.0)]
CASES += [("sphere", 0.999, b) for b in (0.5, 5.0, 60.0)] + [("cone", 0.999, b) for b in (0.5, 5.0, 60.0)]


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("geometry,s,barrier_kT", CASES)
def test_mfpt_matches_adaptive_quadrature(geometry, s, barrier_kT):
    """Relative accuracy 1e-6 from 0.5 to 60 kT (the issue's bound; typically 1e-10)."""
    ls = GEOMS[geometry]
    beta = barrier_kT / float(ls.reduced_barrier(np.array(s)))
    ours = contact_log_mfpt(ls, np.array([s]), np.array([beta]), 0.5)[0]
    ref = reference_log_mfpt(ls, s, beta, 0.5)
    assert abs(math.expm1(ours - ref)) < 1e-6


def test_mfpt_flat_near_pc_matches_kramers_boundary_asymptotics():
    """At s = 0.999 (flat) scipy's quad loses accuracy; there we check the harmonic-barrier,
    linear-wall asymptotics T ~ beta * 1/(beta |u'(1)|) * sqrt(2 pi/(beta k1)) e^{beta du}
    whose relative correction is O(1/(beta du)) (a 60 kT barrier: within 3%)."""
    ls = GEOMS["flat"]
    s = 0.999
    du = float(ls.reduced_barrier(np.array(s)))
    beta = 60.0 / du
    k1, _ = ls.reduced_curvatures(np.array(s))
    F2 = float(ls.wall_force(np.array(s)))
    log_asym = math.log(beta) - math.log(beta * F2) + 0.5 * math.log(2 * math.pi / (beta * float(k1))) + beta * du
    ours = contact_log_mfpt(ls, np.array([s]), np.array([beta]), 0.5)[0]
    assert abs(ours - log_asym) < 0.03


def test_mfpt_no_overflow_at_huge_barriers():
    ls = GEOMS["sphere"]
    s = np.array([0.3, 0.6])
    beta = 500.0 / ls.reduced_barrier(s)
    log_T = contact_log_mfpt(ls, s, beta, 0.5)
    assert np.all(np.isfinite(log_T)) and np.all(log_T > 490)


def config_text(geometry="sphere", loads=(0.3, 0.6), noise="barrier_over_kT: [2, 5, 10, 20, 40]", methods="[kramers, mfpt]",
                absorb=0.5, tau_L=0.01):
    """The geometry's test config (testing.GEOMETRIES); noise and methods as YAML text."""
    return config_yaml(geometry, particle={"tau_L": tau_L}, load=loads, noise=Verbatim("{" + noise + "}"),
                       method=Verbatim(methods), absorb_at=absorb)


def run_method(text, name):
    cfg = parse_config(text)
    return get_method(name).run(cfg, cfg.grid()).columns, cfg


def test_kramers_equals_eq6_for_the_sphere():
    """Eq. 2's prefactor tau_L omega1 omega2 / 2 pi with eq. 5 equals eq. 6's bracket."""
    cols, cfg = run_method(config_text(), "kramers")
    ls = cfg.setup.landscape
    m, tau = 4.2e-9, 0.01
    E, R = ls.E_star, ls.R
    P = cols["P"]
    a1, a2 = ls.contact_radii(P)
    pref = tau / (2 * math.pi * m) * np.sqrt((P**2 / (E * a1**3) - E * a1**3 / R**2) * (E * a2**3 / R**2 - P**2 / (E * a2**3)))
    kT = m * cols["K"] * tau / 2
    expo = -(2 / (m * cols["K"] * tau)) * (E * (a2**5 - a1**5) / (10 * R**2) + P**2 / (2 * E) * (1 / a2 - 1 / a1))
    np.testing.assert_allclose(cols["log_rate"], np.log(pref) + expo, rtol=1e-10)
    np.testing.assert_allclose(cols["kT_eff"], kT, rtol=1e-14)


@pytest.mark.parametrize("geometry", ["sphere", "flat", "cone"])
def test_kramers_over_exact_tends_to_one(geometry):
    """Kramers' formula is the large-barrier limit of the exact MFPT (absorbing past the
    barrier): the log-ratio shrinks like 1/barrier."""
    text = config_text(geometry, loads=(0.5,), noise="barrier_over_kT: [40, 80, 160]")
    kr, _ = run_method(text, "kramers")
    ex, _ = run_method(text, "mfpt")
    err = np.abs(kr["log_rate"] - ex["log_rate"])
    assert np.all(np.diff(err) < 0)
    assert err[-1] < 0.01
    # the leading correction is O(kT / barrier): halving kT halves the error (to 25%)
    assert err[-1] / err[-2] == pytest.approx(0.5, rel=0.25)
    assert err[-2] / err[-3] == pytest.approx(0.5, rel=0.25)


def test_kramers_moderate_limits():
    """kramers_moderate -> kramers at strong friction, and below it (kappa < omega_b tau_L)."""
    strong = config_text(tau_L=1e-6)
    kr, _ = run_method(strong, "kramers")
    km, _ = run_method(strong, "kramers_moderate")
    assert np.all(kr["damping_ratio"] < 0.02)
    np.testing.assert_allclose(km["log_rate"], kr["log_rate"], atol=0.02)
    weak = config_text(tau_L=0.01)
    kr, _ = run_method(weak, "kramers")
    km, _ = run_method(weak, "kramers_moderate")
    assert np.all(km["log_rate"] < kr["log_rate"])


def test_warning_when_kramers_is_outside_strong_friction():
    cfg = parse_config(config_text())
    res = get_method("kramers").run(cfg, cfg.grid())
    assert res.warnings and "omega_b*tau_L" in res.warnings[0]
    cfg = parse_config(config_text(tau_L=1e-7))
    assert get_method("kramers").run(cfg, cfg.grid()).warnings == []


def test_log_rate_finite_when_rate_underflows():
    text = config_text(noise="barrier_over_kT: [800, 2000]")
    for name in ("kramers", "mfpt"):
        cols, _ = run_method(text, name)
        assert np.all(cols["rate"] == 0.0)
        assert np.all(np.isfinite(cols["log_rate"])) and np.all(cols["log_rate"] < -700)


def test_absorb_at_barrier_top_halves_the_time_at_high_barrier():
    """Absorbing at a1 counts walkers that would recross as escaped: the rate doubles as
    the barrier grows (docs/physics.md, "The absorbing point": the factor up to ~2), with a correction that falls like
    sqrt(kT / barrier) (checked: quadrupling the barrier halves it, to 20%)."""
    noise = "barrier_over_kT: [40, 160, 640]"
    a, _ = run_method(config_text(noise=noise, absorb=1.0), "mfpt")
    b, _ = run_method(config_text(noise=noise, absorb=0.5), "mfpt")
    gap = math.log(2) - (a["log_rate"] - b["log_rate"])
    gap = gap.reshape(2, 3)  # two loads x three barriers
    assert np.all(gap > 0)
    np.testing.assert_allclose(gap[:, 1:] / gap[:, :-1], 0.5, rtol=0.2)


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from noisecontact.methods import TaskRows  # noqa: E402


@settings(max_examples=60, deadline=None)
@given(R=st.floats(1e-8, 1e-2), E=st.floats(1e3, 1e10), W=st.floats(1e-4, 1.0),
       s=st.floats(1e-6, 1 - 1e-6), bkt=st.floats(0.5, 200.0), geometry=st.sampled_from(["sphere", "flat", "cone"]),
       absorb=st.floats(0.05, 1.0))
def test_property_rates_finite_and_ordered(R, E, W, s, bkt, geometry, absorb):
    """Across decades of parameters: finite log-rates and columns, barrier >= 0, and at
    high barrier Kramers within the absorbing-point factor of the exact rate."""
    size = {"sphere": {"R": R}, "flat": {"punch_radius": R}, "cone": {"beta_deg": 20.0}}[geometry]
    cfg = build_config(geometry, contact={"E_star": E, "W": W, **size}, particle={"m": 1.0e-9, "tau_L": 1.0e-3},
                       load=[s], noise={"barrier_over_kT": [bkt]}, method=["kramers", "mfpt"], absorb_at=absorb)
    rows = cfg.grid()
    out = {}
    for name in ("kramers", "kramers_moderate", "mfpt"):
        cols = get_method(name).run(cfg, rows).columns
        for key in ("log_rate", "barrier", "kT_eff", "damping_ratio"):
            assert np.all(np.isfinite(cols[key])), (name, key)
        out[name] = cols["log_rate"][0]
        assert cols["barrier"][0] >= 0
    if bkt > 50:
        # Kramers is the high-barrier limit of the exact rate; absorbing at the top at most
        # doubles the rate (docs/physics.md, "The absorbing point"), with corrections O(sqrt(kT/barrier)) < 0.15 here
        assert abs(out["kramers"] - out["mfpt"]) < math.log(2) + 0.15
