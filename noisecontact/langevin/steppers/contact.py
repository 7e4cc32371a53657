"""Inertial contact model, eq. (A4): position-dependent inertia and friction.

    M(a) a'' + (1/2) M'(a) a'^2 = -U'(a) - zeta(a) a' + m gamma(t),
    M(a) = m (d delta/d a)^2,  zeta(a) = m a / c_f,

the Euler-Lagrange equation of L = (1/2) m delta'^2 - U (A1) with the dissipation of
A3.  delta(a) = -dU/dP at fixed a, which is eq. (A2) for the sphere and gives every
geometry its own compliance from the same power sum: delta = -(U_b/Pc) du/ds, so
d delta/d a = -(U_b/(Pc a0)) D(x),  D(x) = sum_k p_k e_k x^(p_k - 1),  e_k = dc_k/ds.

Dimensionless (time unit tau_c and beta_c of contact_overdamped, x = a/a0):

    mu(x) x'' + (1/2) mu'(x) x'^2 = -u'(x) - x x' + sqrt(2/beta_c) xi,
    mu(x) = eps_c D(x)^2,  eps_c = m U_b / (Pc^2 tau_c^2).

The noise enters the momentum equation with a constant coefficient, so Ito and
Stratonovich coincide for this model (the multiplicative-noise question only arises in
its overdamped limit, `contact_overdamped`, which this model tends to as eps_c -> 0).

Integrator (BAOAB in momentum p = mu x', H = p^2/(2 mu) + u):
    B: p -= (h/2) u'(x)
    A: geodesic flow of the kinetic energy for h/2: sigma = p/sqrt(mu) is conserved and
       x' = sigma/sqrt(mu(x)); a midpoint (RK2) step, then p = sigma sqrt(mu(x_new))
    O: exact OU at fixed x: p = c p + sqrt((1 - c^2) mu / (beta x)) xi, c = exp(-h x/mu)
    A, B as above.
Kicks are guarded like the other steppers (divided by 1 + max(0, h^2 u''/mu - theta)).
Walkers start at x2 with a Maxwell momentum at the local temperature, absorb at b,
reflect elastically at the punch wall.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..rng import normal

_FM = {"contract", "arcp", "nsz", "afn", "reassoc"}


@nb.njit(inline="always", fastmath=_FM, error_model="numpy")
def _du(x, c):
    ix2 = 1.0 / (x * x)
    x2 = x * x
    return (5.0 * c[0] * x2 * x2 + 3.0 * c[1] * x2 + 2.0 * c[2] * x + c[3] - c[4] * ix2,
            20.0 * c[0] * x2 * x + 6.0 * c[1] * x + 2.0 * c[2] + 2.0 * c[4] * ix2 / x)


@nb.njit(inline="always", fastmath=_FM, error_model="numpy")
def _mu(x, e, eps):
    x2 = x * x
    d = 5.0 * e[0] * x2 * x2 + 3.0 * e[1] * x2 + 2.0 * e[2] * x + e[3] - e[4] / x2
    return eps * d * d


@nb.njit(inline="always", fastmath=_FM, error_model="numpy")
def _geodesic(x, p, e, eps, tau, xmin):
    mu0 = _mu(max(x, xmin), e, eps)
    sg = p / math.sqrt(mu0)
    xm = x + 0.5 * tau * sg / math.sqrt(mu0)
    xn = x + tau * sg / math.sqrt(_mu(max(xm, xmin), e, eps))
    return xn, sg * math.sqrt(_mu(max(xn, xmin), e, eps))


@nb.njit(cache=True, error_model="numpy", fastmath=_FM)
def run_batch(state, c, e, x0, b, xw, beta, eps, dt, n_max, n_traj, theta, out_t, out_cens):
    """n_traj trajectories to absorption (x <= b) or censoring; returns trajectory-steps."""
    L = state.shape[1]
    xmin = 0.5 * b
    hh = 0.5 * dt
    x = np.full(L, x0)
    p = np.empty(L)
    age = np.zeros(L, dtype=np.int64)
    traj = np.full(L, -1, dtype=np.int64)
    mu0 = _mu(x0, e, eps)
    p_th = math.sqrt(mu0 / (beta * x0))  # Maxwell at the local temperature 1/(beta x0)
    started = 0
    for l in range(L):
        p[l] = p_th * normal(state, l)
        if started < n_traj:
            traj[l] = started
            started += 1
    active = started
    steps = 0
    while active > 0:
        for l in range(L):
            if traj[l] < 0:
                continue
            xx = x[l]
            pp = p[l]
            f, k = _du(max(xx, xmin), c)
            mu = _mu(max(xx, xmin), e, eps)
            pp -= hh * f / (1.0 + max(0.0, dt * dt * k / mu - theta))
            xx, pp = _geodesic(xx, pp, e, eps, hh, xmin)
            xc = max(xx, xmin)
            mu = _mu(xc, e, eps)
            cf = math.exp(-dt * xc / mu)
            pp = cf * pp + math.sqrt(max(0.0, 1.0 - cf * cf) * mu / (beta * xc)) * normal(state, l)
            xx, pp = _geodesic(xx, pp, e, eps, hh, xmin)
            if xx > xw:
                xx = 2.0 * xw - xx
                pp = -pp
            f, k = _du(max(xx, xmin), c)
            mu = _mu(max(xx, xmin), e, eps)
            pp -= hh * f / (1.0 + max(0.0, dt * dt * k / mu - theta))
            age[l] += 1
            steps += 1
            x[l] = xx
            p[l] = pp
            hit = xx <= b
            if hit or age[l] >= n_max:
                i = traj[l]
                out_t[i] = age[l] * dt
                out_cens[i] = 0 if hit else 1
                x[l] = x0
                p[l] = p_th * normal(state, l)
                age[l] = 0
                if started < n_traj:
                    traj[l] = started
                    started += 1
                else:
                    traj[l] = -1
                    active -= 1
    return steps
