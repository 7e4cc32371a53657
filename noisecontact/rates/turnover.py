"""Mel'nikov-Meshkov turnover rate of the `underdamped` model (analytic, Ohmic friction).

    nu_MM = A(Delta) * kappa * nu_TST,

kappa = (sqrt(1/4 + r^2) - 1/2) / r with r = omega_b tau_L (Kramers' spatial-diffusion
factor, as `kramers_moderate`), nu_TST the transition-state rate (rates/kramers.py: the
well's partition function is kT / |U'(a_p)| at the punch wall), and the depopulation factor

    A(Delta) = exp[(1/pi) int dy ln(1 - exp(-Delta (1 + y^2) / 4)) / (1 + y^2)],

    Delta = S(E_b) / (tau_L kT_eff),   S(E_b) = m * closed integral of v da

over the orbit at the barrier energy in the well (from a1 to the turning point and back; at
the flat punch the orbit bounces off the wall).  A -> 1 for Delta >> 1 (nu_MM ->
kramers_moderate) and A ~ Delta for Delta << 1 (with kappa -> 1: the energy-diffusion rate
Delta * nu_TST).

Dimensionless (x = a/a2(0), u = U/U_b, time tau0, eps = tau_L/tau0, beta = U_b/kT):
S/(tau_L kT) = beta I / sqrt(eps) with I = closed integral of sqrt(2 (u1 - u(x))) dx.

Accuracy: the formula is asymptotic in the barrier (it neglects O(kT/Delta U) corrections
to both kappa and A, and the energy dependence of the orbit's action near E_b);
tests/unit/test_turnover.py compares it with the exact solver at 20-40 kT.
"""
from __future__ import annotations

import math

import numpy as np

from ..contact.base import reduced_energy, reduced_force

_NQ = 400
_TQ, _WQ = np.polynomial.legendre.leggauss(_NQ)
_THETA = 0.25 * math.pi * (_TQ + 1.0)  # Gauss-Legendre on (0, pi/2)
_WTHETA = 0.25 * math.pi * _WQ
_GL_T, _GL_W = np.polynomial.legendre.leggauss(64)


def log_depopulation_factor(delta) -> np.ndarray:
    """ln A(Delta), vectorised (y = tan theta: the integrand is smooth on (0, pi/2))."""
    d = np.asarray(delta, dtype=float)
    z = d[..., None] / (4.0 * np.cos(_THETA) ** 2)
    with np.errstate(over="ignore", under="ignore"):
        f = np.log(-np.expm1(-z))
    return (2.0 / math.pi) * np.sum(f * _WTHETA, axis=-1)


def barrier_orbit_action(landscape, s) -> np.ndarray:
    """I(s) = closed integral of sqrt(2 (u1 - u(x))) dx over the barrier-energy orbit in the well.

    Turning point x_t > x2 where u(x_t) = u1 (the punch wall, where the orbit bounces).
    At x1 the kinetic energy has a double zero (sqrt gives |x - x1|, smooth); at x_t a simple
    one (a square-root endpoint), which x = x1 + (x_t - x1)(1 - cos t)/2 makes smooth."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    out = np.empty(s.shape)
    for k, sk in enumerate(s.ravel()):
        a = landscape.analyze(np.array([sk]))
        c, x1, x2 = a.coeffs[0], float(a.x1[0]), float(a.x2[0])
        u1 = float(reduced_energy(c, x1))
        if math.isfinite(landscape.x_wall):
            xt = float(landscape.x_wall)
        else:
            lo, hi = x2, x2 + 0.05
            while float(reduced_energy(c, hi)) < u1:
                hi = x2 + 1.5 * (hi - x2)
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if float(reduced_energy(c, mid)) < u1:
                    lo = mid
                else:
                    hi = mid
            xt = 0.5 * (lo + hi)
        t = 0.5 * math.pi * (_GL_T + 1.0)
        x = x1 + (xt - x1) * 0.5 * (1.0 - np.cos(t))
        dx = (xt - x1) * 0.5 * np.sin(t) * 0.5 * math.pi
        ke = np.maximum(u1 - reduced_energy(c, x), 0.0)
        out.ravel()[k] = 2.0 * np.sum(np.sqrt(2.0 * ke) * dx * _GL_W)
    return out


def reduced_log_tst_rate(landscape, s, beta, eps) -> np.ndarray:
    """ln(nu_TST tau0): sqrt(kT/(2 pi m)) / Z_well * e^{-Delta U/kT} in model units."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    beta = np.broadcast_to(np.asarray(beta, dtype=float), s.shape)
    eps = np.broadcast_to(np.asarray(eps, dtype=float), s.shape)
    a = landscape.analyze(s)
    if math.isfinite(landscape.x_wall):
        f2 = np.abs(reduced_force(a.coeffs, np.full(s.shape, landscape.x_wall)))
        log_pref = np.log(beta * f2) - 0.5 * np.log(2.0 * math.pi * beta * eps)
    else:
        log_pref = 0.5 * np.log(a.k2 / eps) - math.log(2.0 * math.pi)
    return log_pref - beta * a.barrier


def turnover_log_rate(landscape, s, beta, eps) -> dict:
    """Mel'nikov-Meshkov rate at reduced loads s, beta = U_b/kT_eff, eps = tau_L/tau0.

    Returns ln(rate tau0) and its parts: ln A, Delta, kappa, r = omega_b tau_L."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    beta = np.broadcast_to(np.asarray(beta, dtype=float), s.shape)
    eps = np.broadcast_to(np.asarray(eps, dtype=float), s.shape)
    a = landscape.analyze(s)
    r = np.sqrt(eps * a.k1)
    kappa = r / (np.sqrt(0.25 + r * r) + 0.5)
    delta = beta * barrier_orbit_action(landscape, s) / np.sqrt(eps)
    log_A = log_depopulation_factor(delta)
    log_rate = log_A + np.log(kappa) + reduced_log_tst_rate(landscape, s, beta, eps)
    return {"log_rate": log_rate, "log_A": log_A, "delta": delta, "kappa": kappa, "damping_ratio": r}


def contact_turnover_rates(setup, rows) -> dict:
    """SI columns of `method: kramers_turnover` for grid rows of a contact setup:
    log_rate (1/s), log_A, delta, kappa, damping_ratio."""
    ls = setup.landscape
    s = np.asarray(rows.reduced_load, dtype=float)
    beta = ls.energy_scale / np.asarray(setup.kT_eff(rows.K), dtype=float)
    eps = np.full(s.shape, setup.tau_L / setup.time_scale)
    out = turnover_log_rate(ls, s, beta, eps)
    out["log_rate"] = out["log_rate"] - math.log(setup.time_scale)
    return out
