"""drift_exact: the Stratonovich/Risken drift on a tilted periodic potential (eqs. A5-A6)."""
import math

import numpy as np
import pytest

from noisecontact.rates.drift import (drift_exact, drift_mobility, kramers_drift, log_drift_exact,
                                      log_drift_mobility, log_J)
from noisecontact.testing import direct_log_J

LAM, UB, M, TAU = 50e-6, 0.06e-12, 4.2e-9, 1e-3
FC = math.pi * UB / LAM


@pytest.mark.parametrize("b,f", [(0.0, 1.0), (1.0, 0.5), (5.0, 3.0), (20.0, 30.0), (40.0, 20.0),
                                 (100.0, 300.0), (60.0, 0.01), (0.0, 300.0), (10.0, 40.0), (30.0, 200.0)])
def test_matches_direct_double_integral(b, f):
    # the reference is itself converged to ~1e-12 at these parameters; 1e-9 leaves margin
    assert log_J(b, f)[0] == pytest.approx(direct_log_J(b, f), abs=1e-9)


def test_free_drift_limit():
    """U_b -> 0: v -> F tau_L / m (the particle slides freely at its friction-limited speed)."""
    F = 0.3 * FC
    K = 1e-3
    for ub in (0.0, 1e-30):
        b = ub / (0.5 * M * K * TAU)
        assert drift_mobility(b, F * LAM / (0.5 * M * K * TAU))[0] == pytest.approx(1.0, abs=1e-12)
    # small barrier: 1 - mobility ~ b^2 / 8 (second-order perturbation), here ~1e-9
    mob = drift_mobility(1e-4, 0.7)[0]
    assert 0 < 1 - mob < 1e-8
    # SI: vanishing U_b at fixed F
    v = drift_exact(F, K, LAM, 1e-12 * UB, M, TAU)
    assert v == pytest.approx(F * TAU / M, rel=1e-6)


@pytest.mark.parametrize("s", [0.02, 0.3, 0.9, 0.99])
def test_kramers_limit_with_backflow(s):
    """At high barrier v -> lambda (k+ - k-): the relative deviation falls like 1/barrier
    (next order of the Laplace expansion), checked at 20, 40, 80 kT."""
    th = math.acos(s)
    dv = UB * (math.sin(th) - s * th)
    devs = []
    for bar in (20, 40, 80):
        kT = dv / bar
        K = 2 * kT / (M * TAU)
        e = drift_exact(s * FC, K, LAM, UB, M, TAU)
        k = kramers_drift(s * FC, K, LAM, UB, M, TAU)
        devs.append(abs(e / k - 1))
        assert abs(e / k - 1) < 12.0 / bar  # measured: 0.28-0.53 / barrier
    assert devs[1] < 0.6 * devs[0] and devs[2] < 0.6 * devs[1]


def test_backflow_matters_at_small_bias():
    """At F/Fc = 0.02 and 40 kT the backward hops (e^{-f} = 8%) must be subtracted."""
    s, bar = 0.02, 40
    th = math.acos(s)
    kT = UB * (math.sin(th) - s * th) / bar
    K = 2 * kT / (M * TAU)
    e = drift_exact(s * FC, K, LAM, UB, M, TAU)
    k = kramers_drift(s * FC, K, LAM, UB, M, TAU)
    backflow = math.exp(-s * FC * LAM / kT)
    assert backflow > 0.05
    assert abs(e / k - 1) < 0.02
    assert abs(e / (k / (1 - backflow)) - 1) > 0.05  # without backflow it is off by > 5%


def test_no_overflow_at_40_and_400kT():
    """Log space throughout: finite at 40 kT down to 1 - F/Fc = 0.01 and at 400 kT; at
    high barrier it agrees with Kramers (with backflow) to its ~0.5/barrier error."""
    for bar, s in ((40.0, np.array([0.99, 0.9, 0.5, 0.05])), (400.0, np.array([0.9, 0.5, 0.05]))):
        th = np.arccos(s)
        kT = UB * (np.sin(th) - s * th) / bar
        lm = log_drift_mobility(UB / kT, s * FC * LAM / kT)
        assert np.all(np.isfinite(lm))
        ref = -bar + np.log(2 * np.pi**2 * np.sin(th) / (2 * np.pi) * LAM**2 / (s * FC * LAM)
                            * UB / LAM**2 * (-np.expm1(-s * FC * LAM / kT)))
        assert np.all(np.abs(lm - ref) < 1.0 / bar * 1.5)


def test_refuses_nearly_deterministic_slides():
    with pytest.raises(ValueError, match="panels"):
        log_drift_mobility(1.4e6, np.pi * 1.4e6 * 0.999)


def test_supercritical_and_monotone():
    """Beyond Fc there is no barrier: mobility rises toward 1 with the bias; below Fc it
    falls with the barrier; always within (0, 1]."""
    b = 20.0
    s = np.array([0.2, 0.5, 0.9, 1.0, 1.1, 2.0, 10.0])
    mob = drift_mobility(b, np.pi * b * s)
    assert np.all((mob > 0) & (mob <= 1))
    assert np.all(np.diff(mob) > 0)
    # far beyond Fc: v / v_free -> sqrt(1 - 1/s^2) (deterministic washboard limit), kT -> 0
    big_b = 2000.0
    mob2 = drift_mobility(big_b, np.pi * big_b * 2.0)[0]
    assert mob2 == pytest.approx(math.sqrt(1 - 0.25), rel=2e-3)


def test_bad_input():
    with pytest.raises(ValueError):
        log_drift_mobility(-1.0, 1.0)
    with pytest.raises(ValueError):
        log_drift_mobility(1.0, 0.0)
