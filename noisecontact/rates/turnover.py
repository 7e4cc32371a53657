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

Pollak-Grabert-Hanggi (`turnover: {theory: pgh}`, `pgh_delta`): the same form, kappa A(Delta)
nu_TST, with the energy loss taken along the unstable normal mode of particle + Ohmic bath at
the barrier instead of along the particle's own frictionless orbit.  For Ohmic friction
gamma = 1/tau_L the unstable mode has the Grote-Hynes frequency lambda (lambda^2 + gamma lambda
= omega_b^2, lambda / omega_b = kappa) and projection u00^2 = 2 lambda / (2 lambda + gamma) on a.
Its orbit Q(t) = u00 rho(t) (Q = a - a1) at the barrier energy moves in

    W(Q) = u00^2 [U(a1 + Q) - U(a1) + (m gamma lambda / 4) Q^2] / m,

and the energy it loses to the stable modes (the bath projected on them has spectral density
(2 gamma omega^2 / pi) / |omega^2 + i gamma omega - omega_b^2|^2; force spectrum of the
nonlinearity (omega^2 + lambda^2) Q~(omega) / u00^2) is, with c = lambda + gamma,

    Delta E / m = (gamma / u00^4) [int Qdot^2 dt
                  - (gamma (2 lambda + gamma) / (2 c)) int int Qdot(t) e^{-c |t - t'|} Qdot(t') dt dt'],

Delta_PGH = Delta E / kT_eff.  As gamma -> 0: lambda -> omega_b, u00 -> 1, W -> U and Delta_PGH
-> Delta_MM (tested).  At strong friction Delta_PGH stays of order the barrier in kT (MM's Delta
grows like 1/(omega_b tau_L)), so PGH keeps a depopulation factor below 1 at low barriers
where MM's is 1.  The double integral is integrated along the orbit as the causal filter
y' = -c y + Qdot (int int = 2 int Qdot y dt), with the exponential tails at the barrier top
in closed form.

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


def _pgh_orbit_integrals(landscape, sk, eps):
    """(K, J) of the PGH orbit at load sk (time s = t / sqrt(eps), x = a / a2(0)):
    K = int Q'^2 ds and J = int int Q'(s) e^{-C |s - s'|} Q'(s') ds ds' over the
    frictionless orbit in W from the barrier top into the well and back (bouncing off the
    punch wall), and (Lam, Gam, u00sq): Lambda = lambda sqrt(eps), Gamma = 1/sqrt(eps)."""
    from scipy.integrate import solve_ivp

    a = landscape.analyze(np.array([sk]))
    c, x1, x2, k1 = a.coeffs[0], float(a.x1[0]), float(a.x2[0]), float(a.k1[0])
    Gam = 1.0 / math.sqrt(eps)
    Lam = math.sqrt(0.25 * Gam * Gam + k1) - 0.5 * Gam
    u00sq = 2.0 * Lam / (2.0 * Lam + Gam)
    C = Lam + Gam
    u1 = float(reduced_energy(c, x1))
    wall = landscape.x_wall if math.isfinite(landscape.x_wall) else math.inf

    def minus_w(q):  # -W(Q) >= 0 on the orbit
        return u00sq * ((u1 - reduced_energy(c, x1 + q)) - 0.25 * Gam * Lam * q * q)

    # start on the unstable manifold at q0 (the tail from the barrier top is in closed form,
    # relative O(q0) there); the orbit is time-symmetric about its turning point (or the
    # punch wall), so the first half is integrated and the second half is its mirror image
    q0 = 1e-4 * (x2 - x1)
    p0 = math.sqrt(2.0 * max(float(minus_w(q0)), 0.0))
    y0 = p0 / (C + Lam)
    state = [q0, p0, y0, Lam * q0 * q0 / 2.0, p0 * p0 / (Lam * (C + Lam))]

    def rhs(_s, z):
        q, pq, y = z[0], z[1], z[2]
        force = -u00sq * (reduced_force(c, x1 + q) + 0.5 * Gam * Lam * q)  # reduced_force = du/dx
        return [pq, force, -C * y + pq, pq * pq, 2.0 * pq * y]

    def turn(_s, z):
        return z[1]
    turn.terminal, turn.direction = True, -1

    def at_wall(_s, z):
        return z[0] - (wall - x1)
    at_wall.terminal, at_wall.direction = True, 1

    span = 200.0 / Lam
    tol = dict(rtol=1e-10, atol=1e-13)
    sol = solve_ivp(rhs, (0.0, span), state, method="LSODA", events=[turn, at_wall] if math.isfinite(wall) else [turn],
                    dense_output=True, **tol)
    if sol.status != 1:
        raise FloatingPointError("PGH orbit: no turning point or wall reached")
    tm = float(sol.t[-1])
    half = sol.y[:, -1]

    def rhs2(t, z):  # the mirrored second half: Q'(t) = -Q'(2 tm - t)
        pq = -float(sol.sol(2.0 * tm - t)[1])
        return [-C * z[0] + pq, pq * pq, 2.0 * pq * z[0]]

    sol2 = solve_ivp(rhs2, (tm, 2.0 * tm), [half[2], half[3], half[4]], method="LSODA", **tol)
    ye, K, J = sol2.y[:, -1]
    # exit tail: Q' = qv e^{-Lam tau} beyond q0 (qv = -p0), the filter state continues
    qv = -p0
    K = K + Lam * q0 * q0 / 2.0
    J = J + 2.0 * (qv * ye / (Lam + C) + qv * qv / (C - Lam) * (0.5 / Lam - 1.0 / (Lam + C)))
    return K, J, Lam, Gam, u00sq


def pgh_delta(landscape, s, beta, eps) -> np.ndarray:
    """Pollak-Grabert-Hanggi's reduced energy loss Delta_PGH along the unstable normal mode
    (Ohmic friction; module docstring), at reduced loads s, beta = U_b/kT, eps = tau_L/tau0.
    The orbit depends on (s, eps) only: computed once per distinct pair."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    beta = np.broadcast_to(np.asarray(beta, dtype=float), s.shape)
    eps = np.broadcast_to(np.asarray(eps, dtype=float), s.shape)
    cache, out = {}, np.empty(s.shape)
    for k in np.ndindex(s.shape):
        key = (float(s[k]), float(eps[k]))
        if key not in cache:
            K, J, Lam, Gam, u00sq = _pgh_orbit_integrals(landscape, *key)
            C = Lam + Gam
            cache[key] = Gam / u00sq**2 * (K - Gam * (2.0 * Lam + Gam) / (2.0 * C) * J)
        out[k] = beta[k] * cache[key]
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


def turnover_log_rate(landscape, s, beta, eps, theory: str = "mm") -> dict:
    """Mel'nikov-Meshkov (theory "mm") or Pollak-Grabert-Hanggi ("pgh") rate at reduced
    loads s, beta = U_b/kT_eff, eps = tau_L/tau0.

    Returns ln(rate tau0) and its parts: ln A, Delta, kappa, r = omega_b tau_L."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    beta = np.broadcast_to(np.asarray(beta, dtype=float), s.shape)
    eps = np.broadcast_to(np.asarray(eps, dtype=float), s.shape)
    a = landscape.analyze(s)
    r = np.sqrt(eps * a.k1)
    kappa = r / (np.sqrt(0.25 + r * r) + 0.5)
    if theory == "pgh":
        delta = pgh_delta(landscape, s, beta, eps)
    else:
        delta = beta * barrier_orbit_action(landscape, s) / np.sqrt(eps)
    log_A = log_depopulation_factor(delta)
    log_rate = log_A + np.log(kappa) + reduced_log_tst_rate(landscape, s, beta, eps)
    return {"log_rate": log_rate, "log_A": log_A, "delta": delta, "kappa": kappa, "damping_ratio": r}


THEORIES = ("mm", "pgh")  # turnover.theory (the section is read in methods/underdamped.py)


def contact_turnover_rates(setup, rows, theory: str = "mm") -> dict:
    """SI columns of `method: kramers_turnover` for grid rows of a contact setup:
    log_rate (1/s), log_A, delta, kappa, damping_ratio; theory "mm" or "pgh"."""
    ls = setup.landscape
    s = np.asarray(rows.reduced_load, dtype=float)
    beta = ls.energy_scale / np.asarray(setup.kT_eff(rows.K), dtype=float)
    eps = np.full(s.shape, setup.tau_L / setup.time_scale)
    out = turnover_log_rate(ls, s, beta, eps, theory)
    out["log_rate"] = out["log_rate"] - math.log(setup.time_scale)
    return out
