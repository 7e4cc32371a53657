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

Rows with a long slide past the barrier (beta_c (V(a1) - V(absorb_at a1)) > DIRECT_SLIDE_LIMIT),
a small barrier (near Pc) or a load below SMALLEST_REDUCED_LOAD are integrated in e = x - x1
with the cancellation-free V of `LocalV` (`contact_log_mfpt_local`, as `mfpt` does near Pc);
the others keep the direct path (docs/rates.md, `mfpt_contact`).
"""
from __future__ import annotations

import math

import numpy as np

from ..contact.base import SMALLEST_REDUCED_LOAD, Analysis, reduced_curvature, reduced_force
from .mfpt import NEAR_PC_BARRIER, SLIDE_LEVELS, graded_breaks, log_mfpt, log_spaced_nodes, near_pc_segments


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


#: rows whose slide past the barrier, beta_c (V(a1) - V(absorb_at a1)), exceeds this (kT_c),
#: or whose barrier is below NEAR_PC_BARRIER U_b, or whose load is below SMALLEST_REDUCED_LOAD
#: (taken at it, as `mfpt` does; the direct path gave NaN there), are integrated by
#: `contact_log_mfpt_local`;
#: the direct path below is kept elsewhere so that results there stay bit-identical.  The
#: direct path's error, measured against the local one: < 3e-14 in ln T up to a slide of
#: 110 kT_c, 1.5e-6 at 320, 12 at 410 and thousands beyond (32 graded panels cannot follow
#: a density that changes by e^-G over the slide; docs/rates.md, `mfpt_contact`).
DIRECT_SLIDE_LIMIT = 50.0


def contact_overdamped_log_mfpt(landscape, s, beta_c, absorb_at: float, ito: bool = False) -> np.ndarray:
    """log(T / tau_c) of the overdamped contact model, start a2, absorbing at absorb_at a1."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    beta = np.broadcast_to(np.asarray(beta_c, dtype=float), s.shape).copy()
    s_eff = np.maximum(s, SMALLEST_REDUCED_LOAD)
    an = landscape.analyze(s_eff)
    c, x1 = an.coeffs, an.x1
    with np.errstate(over="ignore", invalid="ignore"):
        slide = beta * (reduced_V(c, x1) - reduced_V(c, absorb_at * x1))
    local = ~(slide <= DIRECT_SLIDE_LIMIT) | (an.barrier < NEAR_PC_BARRIER) | (s < SMALLEST_REDUCED_LOAD)
    if not np.any(local):
        return _contact_log_mfpt_direct(landscape, s, beta, absorb_at, ito)
    out = np.empty(s.shape)
    if not np.all(local):
        far = ~local
        out[far] = _contact_log_mfpt_direct(landscape, s[far], beta[far], absorb_at, ito)
    out[local] = contact_log_mfpt_local(landscape, s_eff[local], beta[local], absorb_at, ito)
    return out


def _contact_log_mfpt_direct(landscape, s, beta, absorb_at: float, ito: bool) -> np.ndarray:
    """`contact_overdamped_log_mfpt` in x with direct differences of V (the original path)."""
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


# ---- near Pc and long slides: the quadrature in e = x - x1 (docs/rates.md, `mfpt_contact`) ----

# the panel breakpoints past the barrier top sit at the G = beta_c (V1 - V) levels of `mfpt`
# (mfpt.SLIDE_LEVELS: no panel spans more than a factor e^2.5 of the density)

#: terms of the series of L4 (below): the remainder is < 2e-15 of L4 for |r| < 0.1
_L4_TERMS = 14


class LocalV:
    """V about the barrier top, cancellation-free near Pc: with e = x - x1 and V'(x1) = 0,

        V(x1 + e) - V(x1) = e^2 (b2 + e (b3 + e (b4 + e (b5 + e b6)))) - c_{-1} L4(e / x1),

    an identity for V = 5/6 c5 x^6 + 3/4 c3 x^4 + 2/3 c2 x^3 + 1/2 c1 x^2 - c_{-1} ln x, with
    b2 = V''(x1)/2 = -x1 k1 / 2 (k1 from the cancellation-free curvature, `Landscape.analyze`),
    b3..b6 the Taylor coefficients of the polynomial (plus -c_{-1}/(3 x1^3) in b3) and
    L4(r) = ln(1 + r) - r + r^2/2 - r^3/3 = -r^4 sum_k (-r)^k / (k + 4), by its series for
    |r| < 0.1 (no cancellation) and directly beyond (a relative error below ~4e-13 of L4).  Forces and
    curvatures come from `contact.base.LocalEnergy` (V' = x u', V'' = u' + x u'')."""

    def __init__(self, landscape, an):
        self.loc = landscape.local_energy(an)
        c = an.coeffs
        x1 = an.x1
        A6, A4, A3 = 5.0 / 6.0 * c[..., 0], 0.75 * c[..., 1], 2.0 / 3.0 * c[..., 2]
        self.c, self.x1, self.cm = c, x1, c[..., 4]
        self.b = (-0.5 * x1 * an.k1, 20 * A6 * x1**3 + 4 * A4 * x1 + A3 - self.cm / (3 * x1**3),
                  15 * A6 * x1**2 + A4, 6 * A6 * x1, A6)

    def _col(self, v, e):
        return np.reshape(v, np.shape(v) + (1,) * (np.ndim(e) - np.ndim(v)))

    def dV(self, e):
        """V(x1 + e) - V(x1); e of the loads' shape plus trailing axes."""
        e = np.asarray(e, dtype=float)
        b2, b3, b4, b5, b6 = (self._col(v, e) for v in self.b)
        x1, cm = self._col(self.x1, e), self._col(self.cm, e)
        r = e / x1
        small = np.abs(r) < 0.1
        rs = np.where(small, r, 0.0)
        acc = np.zeros_like(rs)
        for k in range(_L4_TERMS - 1, -1, -1):  # -r^4 sum_k (-r)^k / (k + 4), Horner
            acc = acc * -rs + 1.0 / (k + 4)
        L4_small = -rs**4 * acc
        with np.errstate(divide="ignore", invalid="ignore"):
            rl = np.where(small, 0.5, r)
            L4_large = np.log1p(rl) - rl + rl**2 / 2 - rl**3 / 3
        L4 = np.where(small, L4_small, L4_large)
        return e * e * (b2 + e * (b3 + e * (b4 + e * (b5 + e * b6)))) - cm * L4

    def derivatives(self, e):
        """(V', V'', V''', V'''') at x1 + e."""
        x = self._col(self.x1, e) + e
        c = self.c.reshape(self.c.shape[:-1] + (1,) * (np.ndim(e) - np.ndim(self.x1)) + (5,))
        c5, c3, cm = c[..., 0], c[..., 1], c[..., 4]
        u1, u2 = self.loc.force(e), self.loc.curvature(e)
        u3 = 60 * c5 * x**2 + 6 * c3 - 6 * cm / x**4
        u4 = 120 * c5 * x + 24 * cm / x**5
        return x * u1, u1 + x * u2, 2 * u2 + x * u3, 3 * u3 + x * u4


def _series_div(a, b):
    """Taylor coefficients of a / b (lists of arrays, truncated to len(a))."""
    q = []
    for k in range(len(a)):
        acc = a[k]
        for j in range(1, k + 1):
            acc = acc - b[j] * q[k - j]
        q.append(acc / b[0])
    return q


def _slide_integrand(lv, e, beta, w):
    """L = I(y) / (D p(y)) deep past the barrier (y = x1 + e), where the walker only slides:
    beta y^2 int_0^inf f(h) e^{-phi(h)} dh with phi = beta (V(y + h) - V(y)), f = (1 + h/y)^w,
    = beta y^2 sum_n g_n(0), g_0 = f / phi', g_{n+1} = g_n' / phi' (Watson's lemma; four
    terms, leading term y / u'(y)), by truncated Taylor arithmetic in h."""
    d = lv.derivatives(e)
    y = lv._col(lv.x1, e) + e
    phi1 = [beta * d[0], beta * d[1], beta * d[2] / 2.0, beta * d[3] / 6.0]  # Taylor of phi'
    one = np.ones_like(y)
    f = [one, w / y, (w * (w - 1) / 2.0) / y**2, (w * (w - 1) * (w - 2) / 6.0) / y**3]
    g = _series_div(f, phi1)
    total = g[0]
    for n in range(3):
        dg = [k * g[k] for k in range(1, len(g))]
        g = _series_div(dg, phi1[:len(dg)])
        total = total + g[0]
    return beta * y * y * total


def _contact_log_deep_slide(lv, beta, eb, e_deep, w):
    """log int_{eb}^{e_deep} L de in v = ln(-e) (24 panels x 16 Gauss-Legendre nodes)."""
    e, wt = log_spaced_nodes(eb, e_deep)
    L = _slide_integrand(lv, e, beta[:, None], w)
    return np.log(np.sum(L * (-e) * wt, axis=1))


def contact_log_mfpt_local(landscape, s, beta_c, absorb_at: float, ito: bool = False) -> np.ndarray:
    """log(T / tau_c) of the overdamped contact model in e = x - x1 with V from `LocalV`:
    panels past the barrier at equal steps of G = beta_c (V1 - V) up to 100, the Laplace
    series of `_slide_integrand` beyond; the rest as `contact_overdamped_log_mfpt`."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    beta = np.broadcast_to(np.asarray(beta_c, dtype=float), s.shape).copy()
    an = landscape.analyze(s)
    lv = LocalV(landscape, an)
    x1, gap = an.x1, an.gap
    dV2 = lv.dV(gap)  # V(x2) - V(x1) < 0
    k1 = an.k1
    w1 = 1.0 / np.sqrt(beta * x1 * k1)
    wall = math.isfinite(landscape.x_wall)
    if wall:
        w2 = 1.0 / (beta * landscape.x_wall * landscape.wall_force(s))
    else:
        w2 = 1.0 / np.sqrt(beta * an.x2 * np.abs(an.k2))
    eb, segments, G_b = near_pc_segments(lv.dV, dV2, beta, x1, gap, w1, w2, wall, absorb_at)
    past = segments[0]
    bb = beta[:, None]
    x1_ = x1[:, None]
    dV2_ = dV2[:, None]
    wexp = 2.0 if ito else 1.0
    log_beta = np.log(beta)[:, None]

    def log_ps(e):
        return -bb * (lv.dV(e) - dV2_) + wexp * np.log(x1_ + e)

    def log_D(e):
        return -log_beta - 2.0 * np.log(x1_ + e)

    log_T = log_mfpt(log_ps, log_D, segments, n_outer_segments=3)
    deep = G_b > SLIDE_LEVELS[-1]
    if np.any(deep):
        sub = Analysis(*(v[deep] for v in (an.coeffs, an.x1, an.x2, an.gap, an.barrier, an.k1, an.k2)))
        lvd = LocalV(landscape, sub)
        log_T[deep] = np.logaddexp(log_T[deep], _contact_log_deep_slide(lvd, beta[deep], eb[deep], past[deep, 0], wexp))
    return log_T
