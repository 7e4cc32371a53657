"""Exact MFPT of the overdamped contact model (eq. A4 without inertia): `mfpt_contact`.

Eq. (A4) with the inertial terms dropped reads zeta(a) da/dt = -U'(a) + m gamma(t), with
friction zeta(a) = m a / c_f (c_f = m E* / (4 pi sigma0^2 T), `langevin.friction_length`,
paper value 12 ns m) and <gamma gamma'> = K delta.  The noise is multiplicative and read
in the Stratonovich sense (docs/physics.md, "Stratonovich, not Ito").  In y = a^2/2 it is additive:

    dy = -(c_f / m) U'(a) dt + c_f sqrt(K) dW.

Dimensionless (x = a/a0, time unit tau_c = (m a0 / c_f) a0^2 / U_b, beta_c = U_b / kT_c
with kT_c = m K c_f / (2 a0)):  dy = -u'(x) dt + sqrt(2/beta_c) dW, a diffusion with
constant D = 1/beta_c and stationary density p(y) ~ exp(-beta_c V), where

    V(x) = int x u'(x) dx = 5/6 c5 x^6 + 3/4 c3 x^4 + 2/3 c2 x^3 + 1/2 c1 x^2 - c_{-1} ln x.

(V, not u: the steady state of this non-equilibrium model is not Boltzmann in U.)  The
Ito reading of the x-space SDE adds the drift 1/(beta_c x^2) in y, i.e. multiplies p(y)
by x.  The MFPT is coordinate-free; it is evaluated in x with `rates.mfpt.log_mfpt`
using p_x = p_y * x and D_x = D / x^2, absorbing at absorb_at * a1, start at a2,
reflecting at the punch wall or where the density is below e^-60 of its peak.
"""
from __future__ import annotations

import math

import numpy as np

from ..contact.base import reduced_curvature, reduced_force
from .mfpt import graded_breaks, log_mfpt


def reduced_V(c, x):
    """V(x) = int x u'(x) dx (see module doc); c (..., 5) broadcasting against x[..., None]."""
    x = np.asarray(x, dtype=float)
    c = np.asarray(c, dtype=float)
    return (5.0 / 6.0 * c[..., 0] * x**6 + 0.75 * c[..., 1] * x**4 + 2.0 / 3.0 * c[..., 2] * x**3
            + 0.5 * c[..., 3] * x**2 - c[..., 4] * np.log(x))


def contact_overdamped_scales(setup, opts, K):
    """(beta_c, tau_c) of the overdamped A4 model: friction zeta(a) = m a / c_f, noise force
    m gamma(t), kT_c(a0) = m K c_f / (2 a0), tau_c = (m a0 / c_f) a0^2 / U_b."""
    ls = setup.landscape
    a0, Ub = ls.length_scale, ls.energy_scale
    kT_c = setup.m * np.asarray(K, dtype=float) * opts.friction_length / (2.0 * a0)
    tau_c = (setup.m * a0 / opts.friction_length) * a0**2 / Ub
    return Ub / kT_c, tau_c


def contact_overdamped_log_mfpt(landscape, s, beta_c, absorb_at: float, ito: bool = False) -> np.ndarray:
    """log(T / tau_c) of the overdamped contact model, start a2, absorbing at absorb_at a1."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    beta = np.broadcast_to(np.asarray(beta_c, dtype=float), s.shape).copy()
    c = landscape.coefficients(s)
    eq = landscape.equilibria(s)
    x1, x2, gap = eq.x1, eq.x2, eq.gap
    k1 = np.abs(reduced_curvature(c, x1))
    V2 = reduced_V(c, x2)
    w1 = 1.0 / np.sqrt(beta * x1 * k1)
    if math.isfinite(landscape.x_wall):
        w2 = 1.0 / (beta * np.abs(reduced_force(c, x2)))
        R = np.full_like(x2, landscape.x_wall)
    else:
        k2 = np.abs(reduced_curvature(c, x2))
        w2 = 1.0 / np.sqrt(beta * x2 * k2)
        R = x2 + np.maximum(8.0 * w2, 0.05)
        for _ in range(200):
            short = beta * (reduced_V(c, R) - V2) < 60.0
            if not np.any(short):
                break
            R = np.where(short, x2 + 1.6 * (R - x2), R)
    b = absorb_at * x1
    mid = x1 + 0.5 * gap
    h1 = np.minimum(w1, gap) / 3.0
    h2 = np.minimum(w2, gap) / 3.0
    segments = [
        graded_breaks(b, x1, np.minimum(h1, np.maximum(x1 - b, 1e-300)), toward_hi=True, panels=32),
        graded_breaks(x1, mid, h1, toward_hi=False),
        graded_breaks(mid, x2, h2, toward_hi=True),
        graded_breaks(x2, R, h2, toward_hi=False),
    ]
    cc = c[:, None, :]
    bb = beta[:, None]
    w = 2.0 if ito else 1.0

    def log_ps(x):
        return -bb * (reduced_V(cc, x) - V2[:, None]) + w * np.log(x)

    def log_D(x):
        return -np.log(bb) - 2.0 * np.log(x)

    return log_mfpt(log_ps, log_D, segments, n_outer_segments=3)
