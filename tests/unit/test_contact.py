"""Analytic checks of the three landscapes (eqs. 1, 4-5, 9, 11) and property tests."""
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from noisecontact.contact import Cone, FlatPunch, Sphere
from noisecontact.contact.base import reduced_curvature, reduced_energy, reduced_force

PAPER = Sphere(R=100e-6, E_star=1e6, W=0.04)
S = np.array([1e-9, 1e-4, 0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99, 1 - 1e-6, 1 - 1e-9])


def geometries():
    return [PAPER, FlatPunch(punch_radius=20e-6, E_star=1e6, W=0.04), Cone(beta_deg=10.0, E_star=1e6, W=0.04)]


def test_paper_constants():
    # Pc = -3 pi W R / 2 = -18.85 uN; U_b = (6 pi W)^(5/3) R^(4/3) / (10 E*^(2/3)) = 28.99 pJ
    assert PAPER.critical_load == pytest.approx(-18.85e-6, rel=1e-3)
    assert PAPER.energy_scale == pytest.approx(28.99e-12, rel=1e-3)
    assert PAPER.length_scale == pytest.approx((6 * math.pi * 0.04 * 1e-8 / 1e6) ** (1 / 3), rel=1e-14)


@pytest.mark.parametrize("ls", geometries(), ids=lambda g: g.geometry)
def test_stationary_points(ls):
    """dU/da = 0 at a1 (and at a2 for the sphere and cone), relative to the force scale."""
    a = np.linspace(0.01, 3.0, 2000) * ls.length_scale
    for s in S:
        P = s * ls.critical_load
        a1, a2 = ls.contact_radii(P)
        c = ls.coefficients(np.asarray(s))
        x1 = a1 / ls.length_scale
        # relative to the largest term of u'(x1) (the individual terms do not cancel)
        scale = np.max(np.abs(np.array([5 * c[0] * x1**4, 3 * c[1] * x1**2, 2 * c[2] * x1, c[3], c[4] / x1**2])))
        assert abs(reduced_force(c, x1)) <= 1e-10 * scale
        if math.isfinite(ls.x_wall):
            assert a2 == pytest.approx(ls.length_scale)  # the punch edge
        else:
            x2 = a2 / ls.length_scale
            scale2 = np.max(np.abs(np.array([5 * c[0] * x2**4, 3 * c[1] * x2**2, 2 * c[2] * x2, c[3], c[4] / x2**2])))
            assert abs(reduced_force(c, x2)) <= 1e-10 * scale2
        assert a1 < a2


@pytest.mark.parametrize("ls", geometries(), ids=lambda g: g.geometry)
def test_si_energy_matches_paper_equations(ls):
    a = np.linspace(0.2, 1.5, 7) * ls.length_scale
    P = 0.37 * ls.critical_load
    E, W = ls.E_star, ls.W
    if ls.geometry == "sphere":
        R = ls.R
        ref = E * a**5 / (15 * R**2) - P**2 / (3 * E * a) - P * a**2 / (3 * R) - math.pi * W * a**2  # eq. 1
    elif ls.geometry == "flat":
        ref = -P**2 / (3 * E * a) - math.pi * W * a**2  # eq. 9
    else:
        b = math.radians(ls.beta_deg)
        sec, tan = 1 / math.cos(b), math.tan(b)
        ref = (math.pi**2 * sec * tan**2 * E * a**3 / 48 - P**2 * sec / (4 * E * a)
               - math.pi * sec * tan * P * a / 4 - math.pi * W * a**2 * sec)  # eq. 11
    np.testing.assert_allclose(ls.energy(a, P), ref, rtol=1e-12)
    # the derivative is the derivative
    h = 1e-6 * ls.length_scale
    np.testing.assert_allclose(ls.energy_gradient(a, P), (ls.energy(a + h, P) - ls.energy(a - h, P)) / (2 * h), rtol=1e-7)


def test_sphere_eq4b_and_equal_frequencies():
    E, W, R = PAPER.E_star, PAPER.W, PAPER.R
    for s in (0.1, 0.5, 0.9):
        P = s * PAPER.critical_load
        a1, a2 = PAPER.contact_radii(P)
        root = math.sqrt(6 * math.pi * W * R * P + (3 * math.pi * W * R) ** 2)
        assert a2**3 == pytest.approx(R / E * (P + 3 * math.pi * W * R + root), rel=1e-12)
        assert a1**3 == pytest.approx(R / E * (P + 3 * math.pi * W * R - root), rel=1e-9)
        k1, k2 = PAPER.spring_constants(P)
        # eq. 5: m omega_i^2 = |E a^3 / R^2 - P^2 / (E a^3)|; omega1 = omega2 for the sphere
        assert k1 == pytest.approx(abs(E * a1**3 / R**2 - P**2 / (E * a1**3)), rel=1e-9)
        assert k2 == pytest.approx(abs(E * a2**3 / R**2 - P**2 / (E * a2**3)), rel=1e-9)
        assert k1 == pytest.approx(k2, rel=1e-12)


def test_sphere_eq6_exponent():
    """The barrier equals eq. 6's compact exponent E(a2^5-a1^5)/(10R^2) + P^2/(2E)(1/a2-1/a1)."""
    E, R = PAPER.E_star, PAPER.R
    for s in (0.2, 0.6):
        P = s * PAPER.critical_load
        a1, a2 = PAPER.contact_radii(P)
        eq6 = E * (a2**5 - a1**5) / (10 * R**2) + P**2 / (2 * E) * (1 / a2 - 1 / a1)
        assert PAPER.barrier_height(P) == pytest.approx(eq6, rel=1e-10)


@pytest.mark.parametrize("ls", geometries(), ids=lambda g: g.geometry)
def test_barrier_limits(ls):
    # -> U_b as P -> 0
    assert ls.reduced_barrier(np.array(1e-9)) == pytest.approx(1.0, abs=1e-5)
    q = np.array([1e-3, 1e-4, 1e-5, 1e-6])
    du = ls.reduced_barrier(1 - q)
    n = np.diff(np.log(du)) / np.diff(np.log(q))
    expected = 2.0 if ls.geometry == "flat" else 1.5
    np.testing.assert_allclose(n, expected, atol=2e-3)


def test_flat_barrier_closed_form_and_eq10_discrepancy():
    ls = FlatPunch(punch_radius=20e-6, E_star=1e6, W=0.04)
    s = np.array([0.1, 0.5, 0.9])
    np.testing.assert_allclose(ls.reduced_barrier(s), 1 + 2 * s**2 - 3 * s ** (4 / 3), rtol=1e-12)
    assert ls.critical_load**2 == pytest.approx(6 * math.pi * 0.04 * 1e6 * (20e-6) ** 3, rel=1e-12)
    # eq. 10 is eq. 9 with pi replaced by 4/9 (0.89 = 2 x 0.44 ~ 8/9): the ratio is 9 pi / 4
    # up to the rounding of 0.89 and 0.44 (ratio checked where the rounding matters < 3%)
    for s in (0.1, 0.3, 0.5):
        P = s * ls.critical_load
        assert ls.barrier_height(P) / ls.paper_eq10_barrier(P) == pytest.approx(9 * math.pi / 4, rel=0.03)


def test_cone_scales():
    ls = Cone(beta_deg=10.0, E_star=1e6, W=0.04)
    b = math.radians(10.0)
    # U_b ~ W^3 / E*^2: doubling W multiplies it by 8, doubling E* divides by 4
    assert Cone(10.0, 1e6, 0.08).energy_scale / ls.energy_scale == pytest.approx(8.0, rel=1e-12)
    assert Cone(10.0, 2e6, 0.04).energy_scale / ls.energy_scale == pytest.approx(0.25, rel=1e-12)
    # Pc found independently by minimising the load over the critical points numerically
    from scipy.optimize import brentq, minimize_scalar

    E, W = 1e6, 0.04
    sec, tan = 1 / math.cos(b), math.tan(b)

    def dU(a, P):
        return (3 * math.pi**2 * sec * tan**2 * E * a**2 / 48 + P**2 * sec / (4 * E * a**2)
                - math.pi * sec * tan * P / 4 - 2 * math.pi * W * a * sec)

    def P_of_a(a):  # the negative load for which a is a critical point
        return brentq(lambda P: dU(a, P), -1.0, 0.0) if dU(a, -1e-30) < 0 else 0.0

    res = minimize_scalar(lambda a: P_of_a(a), bounds=(1e-9, ls.length_scale), method="bounded",
                          options={"xatol": 1e-16})
    assert res.fun == pytest.approx(ls.critical_load, rel=1e-6)


finite = dict(allow_nan=False, allow_infinity=False)


@given(R=st.floats(1e-8, 1e-2), E=st.floats(1e3, 1e10), W=st.floats(1e-4, 1.0),
       s=st.floats(1e-9, 1 - 1e-9), geometry=st.sampled_from(["sphere", "flat", "cone"]),
       beta_deg=st.floats(1.0, 80.0))
def test_property_landscape(R, E, W, s, geometry, beta_deg):
    ls = {"sphere": Sphere(R, E, W), "flat": FlatPunch(R, E, W), "cone": Cone(beta_deg, E, W)}[geometry]
    P = s * ls.critical_load
    a1, a2 = ls.contact_radii(P)
    dU = ls.barrier_height(P)
    k1, k2 = ls.spring_constants(P)
    for v in (a1, a2, dU, k1, k2, ls.critical_load, ls.energy_scale):
        assert np.all(np.isfinite(v))
    assert a1 < a2 or (geometry == "flat" and a1 <= a2)
    assert dU >= 0
    assert dU <= ls.energy_scale * (1 + 1e-12)
    # decreasing in P/Pc
    s2 = min(s * 1.01 + 1e-12, 1 - 1e-12)
    assert ls.reduced_barrier(np.array(s2)) <= ls.reduced_barrier(np.array(s)) * (1 + 1e-9)
    # stationarity of a1 in dimensionless form
    c = ls.coefficients(np.asarray(s))
    x1 = a1 / ls.length_scale
    scale = np.max(np.abs(np.array([5 * c[0] * x1**4, 3 * c[1] * x1**2, 2 * c[2] * x1, c[3], c[4] / x1**2])))
    assert abs(reduced_force(c, x1)) <= 1e-9 * scale


@given(s=st.floats(1e-9, 1 - 1e-9), geometry=st.sampled_from(["sphere", "flat", "cone"]))
def test_property_barrier_matches_direct_difference(s, geometry):
    """The cancellation-free barrier agrees with the direct difference where that is exact enough."""
    ls = {"sphere": PAPER, "flat": FlatPunch(20e-6, 1e6, 0.04), "cone": Cone(10.0, 1e6, 0.04)}[geometry]
    eq = ls.equilibria(np.array(s))
    c = ls.coefficients(np.array(s))
    direct = reduced_energy(c, eq.x1) - reduced_energy(c, eq.x2)
    du = ls.reduced_barrier(np.array(s))
    assert abs(du - direct) <= 1e-13 * 10 + 1e-9 * du


@pytest.mark.parametrize("ls", geometries(), ids=lambda g: g.geometry)
def test_barrier_near_pc_is_cancellation_free(ls):
    """(1 - s)^n scaling holds down to 1 - s = 1e-9, where direct differences lose all digits."""
    q = np.array([1e-7, 1e-8, 1e-9])
    du = ls.reduced_barrier(1 - q)
    n = 2.0 if ls.geometry == "flat" else 1.5
    ratio = du / q**n
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-4)
    k1, k2 = ls.reduced_curvatures(1 - q)
    assert np.all(k1 > 0) and np.all(np.isfinite(k2))
