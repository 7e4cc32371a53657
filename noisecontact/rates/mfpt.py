"""Exact mean first-passage time of a 1-D diffusion, by quadrature (the ground truth).

For dX = A(X) dt + sqrt(2 D(X)) dW with zero-flux stationary density p_s(x), started at
x0, absorbed at b < x0 and reflected at R > x0, the mean first-passage time is

    T(x0) = int_b^x0 dy  1 / (D(y) p_s(y))  int_y^R p_s(z) dz.

`log_mfpt` evaluates this for a batch of problems at once, entirely in log space
(barriers of hundreds of kT neither overflow nor underflow), on panels graded toward the
barrier top and the well: per panel 16 Chebyshev-Lobatto nodes with a spectral
indefinite-integral matrix for the inner integral and Clenshaw-Curtis weights for the
outer one.  Relative accuracy is ~1e-10 (tests compare with scipy's adaptive quad).

Past the barrier (b < y < a1) the outer integrand is I(y)/p_s(y), a ratio whose
denominator falls by e^{-G} over the segment; panel breakpoints there are placed at
equal steps of G = beta (u1 - u(y)) so that no panel spans more than a factor e^2.5,
and where G > 100 the walker only slides downhill: there the integrand is the Laplace
endpoint series 1/u1 - u2/(beta u1^3) + (3 u2^2 - u1 u3)/(beta^2 u1^5) - ... (u_k the
k-th derivative of u; four terms), exact to terms of relative size 105 (u2/(beta u1^2))^4
and e^{-100}.

The `mfpt` method (methods/mfpt.py) applies it to the overdamped a-coordinate dynamics that Kramers'
formula assumes (mass m, friction m / tau_L, kT_eff = m K tau_L / 2): p_s = e^{-U/kT},
D = kT tau_L / m, start at a2 (a_p for the punch), absorbing at absorb_at * a1.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import chebyshev as C

from ..contact.base import SMALLEST_REDUCED_LOAD, Analysis, reduced_curvature, reduced_energy, reduced_force

NODES = 16  # Chebyshev-Lobatto nodes per panel
PANELS = 16  # panels per graded segment

#: the NODES Chebyshev-Lobatto nodes of a panel, ascending on [-1, 1]
LOBATTO_NODES = -np.cos(np.pi * np.arange(NODES) / (NODES - 1))


def _integration_matrix(t: np.ndarray) -> np.ndarray:
    """S with (S f)_i = int_{t_i}^{1} f, exact for polynomials of degree < len(t)."""
    n = t.size
    V = C.chebvander(t, n - 1)
    Vinv = np.linalg.inv(V)
    S = np.empty((n, n))
    for k in range(n):
        coef = np.zeros(n)
        coef[k] = 1.0
        anti = C.chebint(coef)
        S[:, k] = C.chebval(1.0, anti) - C.chebval(t, anti)
    return S @ Vinv


#: (S f)_i = int_{t_i}^{1} f over the nodes t (the running integral to the panel's end)
SUFFIX_INTEGRAL_MATRIX = _integration_matrix(LOBATTO_NODES)
#: Clenshaw-Curtis weights on [-1, 1] (int_{-1}^{1} f = w . f)
CLENSHAW_CURTIS_WEIGHTS = SUFFIX_INTEGRAL_MATRIX[0].copy()
with np.errstate(divide="ignore"):
    _LOG_W = np.log(CLENSHAW_CURTIS_WEIGHTS)


def graded_breaks(lo, hi, h0, toward_hi: bool, panels: int = PANELS) -> np.ndarray:
    """Panel breakpoints on [lo, hi] (arrays of shape (n,)), the first panel at the `toward`
    end of width ~h0, growing smoothly (a sinh map: uniform near the feature, geometric
    beyond).  Returns shape (n, panels + 1)."""
    lo, hi, h0 = (np.asarray(v, dtype=float) for v in (lo, hi, h0))
    L = hi - lo
    target = np.clip(panels * h0 / np.where(L > 0, L, 1.0), 1e-300, 1.0)
    # solve alpha / sinh(alpha) = target for alpha >= 0 (bisection on the log scale)
    a_lo, a_hi = np.zeros_like(target), np.full_like(target, 750.0)
    for _ in range(60):
        mid = 0.5 * (a_lo + a_hi)
        with np.errstate(over="ignore"):
            val = np.where(mid > 0, mid / np.sinh(np.maximum(mid, 1e-300)), 1.0)
        big = val > target
        a_lo = np.where(big, mid, a_lo)
        a_hi = np.where(big, a_hi, mid)
    alpha = 0.5 * (a_lo + a_hi)[:, None]
    u = np.linspace(0.0, 1.0, panels + 1)[None, :]
    with np.errstate(over="ignore", invalid="ignore"):
        phi = np.where(alpha > 1e-8, np.sinh(alpha * u) / np.sinh(np.maximum(alpha, 1e-300)), u)
    phi[:, -1] = 1.0
    if toward_hi:
        return hi[:, None] - L[:, None] * phi[:, ::-1]
    return lo[:, None] + L[:, None] * phi


def log_mfpt(log_ps, log_D, segments, n_outer_segments: int) -> np.ndarray:
    """log T for a batch of problems.

    log_ps, log_D: callables x (n, M) -> (n, M), vectorised over the batch.
    segments: list of breakpoint arrays (n, k+1) from `graded_breaks`, ascending and
    contiguous from b to R; the first `n_outer_segments` of them cover [b, x0].
    """
    breaks = np.concatenate([segments[0]] + [s[:, 1:] for s in segments[1:]], axis=1)
    counts = [s.shape[1] - 1 for s in segments]
    n_outer_panels = sum(counts[:n_outer_segments])
    left, right = breaks[:, :-1], breaks[:, 1:]
    half = 0.5 * (right - left)  # (n, P)
    x = (0.5 * (left + right))[:, :, None] + half[:, :, None] * LOBATTO_NODES  # (n, P, m)
    n, P, m = x.shape
    g = log_ps(x.reshape(n, -1)).reshape(n, P, m)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
        c = np.max(g, axis=2, keepdims=True)
        e = np.exp(g - c)
        J = half[:, :, None] * np.einsum("npj,ij->npi", e, SUFFIX_INTEGRAL_MATRIX)  # int from node to panel end
        J = np.maximum(J, 0.0)
        logJ = np.log(J) + c  # (n, P, m)
        tot = logJ[:, :, 0]  # log of each panel's integral
        suffix = np.logaddexp.accumulate(tot[:, ::-1], axis=1)[:, ::-1]  # log sum_{k>=j}
        after = np.concatenate([suffix[:, 1:], np.full((n, 1), -np.inf)], axis=1)
        logI = np.logaddexp(logJ, after[:, :, None])  # log int_x^R p_s
        xo = x[:, :n_outer_panels]
        outer = (logI[:, :n_outer_panels] - g[:, :n_outer_panels]
                 - log_D(xo.reshape(n, -1)).reshape(xo.shape)
                 + _LOG_W + np.log(half[:, :n_outer_panels])[:, :, None])
        mx = np.max(outer, axis=(1, 2))
        return mx + np.log(np.sum(np.exp(outer - mx[:, None, None]), axis=(1, 2)))


def _reflect_point(coeffs, x2, u2, beta, width, x_wall: float) -> np.ndarray:
    """R beyond the well where beta (u(R) - u2) >= 60: the reflecting wall at infinity
    truncated where the density is below e^-60 of its peak."""
    if math.isfinite(x_wall):
        return np.full_like(x2, x_wall)
    step = np.maximum(8.0 * width, 0.05)
    R = x2 + step
    for _ in range(200):
        short = beta * (reduced_energy(coeffs, R) - u2) < 60.0
        if not np.any(short):
            break
        R = np.where(short, x2 + 1.6 * (R - x2), R)
    return R


#: G = beta (u1 - u) levels of the panel breakpoints past the barrier top
SLIDE_LEVELS = np.concatenate([0.5 * np.linspace(0.0, 3.2, 11) ** 2, np.arange(7.5, 100.1, 2.5)])
_DEEP = SLIDE_LEVELS[-1]
_GL32_T, _GL32_W = np.polynomial.legendre.leggauss(32)


def _reduced_third(c, x):
    return 60 * c[..., 0] * x**2 + 6 * c[..., 1] - 6 * c[..., 4] / x**4


def _reduced_fourth(c, x):
    return 120 * c[..., 0] * x + 24 * c[..., 4] / x**5


def _levels_to_x(c, beta, u1, b, x1):
    """x in [b, x1] where beta (u1 - u(x)) equals each level (bisection; u monotone)."""
    cc = c[:, None, :]
    G_b = beta * (u1 - reduced_energy(c, b))
    target = np.minimum(SLIDE_LEVELS[None, :], G_b[:, None])
    lo = np.repeat(b[:, None], SLIDE_LEVELS.size, axis=1)
    hi = np.repeat(x1[:, None], SLIDE_LEVELS.size, axis=1)
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        G = beta[:, None] * (u1[:, None] - reduced_energy(cc, mid))
        below = G > target  # too far downhill: move toward x1
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    x = 0.5 * (lo + hi)
    x[:, 0] = x1
    x = np.where(target >= G_b[:, None], b[:, None], x)
    return x[:, ::-1], G_b  # ascending


def _log_deep_slide(c, beta, b, y_deep):
    """log int_b^{y_deep} L(y) dy with the Laplace series for L (see module doc)."""
    half = 0.5 * (y_deep - b)
    y = (0.5 * (y_deep + b))[:, None] + half[:, None] * _GL32_T
    cc = c[:, None, :]
    d1 = reduced_force(cc, y)
    d2 = reduced_curvature(cc, y)
    d3 = _reduced_third(cc, y)
    d4 = _reduced_fourth(cc, y)
    bb = beta[:, None]
    # int_0^inf e^{-phi} = sum_n t^(n+1)(0) for the inverse t(phi) (series reversion)
    L = (1.0 / d1 - d2 / (bb * d1**3) + (3 * d2**2 - d1 * d3) / (bb**2 * d1**5)
         - (15 * d2**3 - 10 * d1 * d2 * d3 + d1**2 * d4) / (bb**3 * d1**7))
    with np.errstate(divide="ignore"):
        return np.log(half * np.sum(L * _GL32_W, axis=1))


def contact_log_mfpt(landscape, s, beta, absorb_at: float) -> np.ndarray:
    """log(T / tau0) of the overdamped a-coordinate model; tau0 = gamma a2(0)^2 / U_b.

    s: reduced loads, beta: U_b / kT_eff (arrays of one shape).  Loads whose barrier is
    below NEAR_PC_BARRIER (close to Pc) are integrated in e = x - x1 with the
    cancellation-free energies of `contact.base.LocalEnergy`; loads below
    SMALLEST_REDUCED_LOAD are taken at it (see there).
    """
    s = np.maximum(np.atleast_1d(np.asarray(s, dtype=float)), SMALLEST_REDUCED_LOAD)
    beta = np.broadcast_to(np.asarray(beta, dtype=float), s.shape).copy()
    an = landscape.analyze(s)
    near = an.barrier < NEAR_PC_BARRIER
    if not np.any(near):
        return _log_mfpt_direct(landscape, s, beta, absorb_at, an.k1, an.k2)
    out = np.empty(s.shape)
    if not np.all(near):
        far = ~near
        out[far] = _log_mfpt_direct(landscape, s[far], beta[far], absorb_at, an.k1[far], an.k2[far])
    sub = Analysis(*(v[near] for v in (an.coeffs, an.x1, an.x2, an.gap, an.barrier, an.k1, an.k2)))
    out[near] = _log_mfpt_near_pc(landscape, s[near], sub, beta[near], absorb_at)
    return out


def _log_mfpt_direct(landscape, s, beta, absorb_at: float, k1, k2) -> np.ndarray:
    """contact_log_mfpt in x itself, energies by direct differences (away from Pc);
    k1, k2 from `Landscape.analyze`."""
    c = landscape.coefficients(s)
    eq = landscape.equilibria(s)
    x1, x2, gap = eq.x1, eq.x2, eq.gap
    u2 = reduced_energy(c, x2)
    w1 = 1.0 / np.sqrt(beta * k1)
    if math.isfinite(landscape.x_wall):
        w2 = 1.0 / (beta * np.abs(reduced_force(c, x2)))
    else:
        w2 = 1.0 / np.sqrt(beta * np.abs(k2))
    u1 = reduced_energy(c, x1)
    b = absorb_at * x1
    mid = x1 + 0.5 * gap
    R = _reflect_point(c, x2, u2, beta, w2, landscape.x_wall)
    h1 = np.minimum(w1, gap) / 3.0
    h2 = np.minimum(w2, gap) / 3.0
    past, G_b = _levels_to_x(c, beta, u1, b, x1)
    y_deep = past[:, 0]
    segments = [
        past,
        graded_breaks(x1, mid, h1, toward_hi=False),
        graded_breaks(mid, x2, h2, toward_hi=True),
        graded_breaks(x2, R, h2, toward_hi=False),
    ]
    cc = c[:, None, :]
    bb = beta[:, None]
    log_beta = np.log(beta)[:, None]

    def log_ps(x):
        return -bb * (reduced_energy(cc, x) - u2[:, None])

    def log_D(x):
        return np.broadcast_to(-log_beta, x.shape)

    log_T = log_mfpt(log_ps, log_D, segments, n_outer_segments=3)
    deep = G_b > _DEEP
    if np.any(deep):
        log_T[deep] = np.logaddexp(log_T[deep], _log_deep_slide(c[deep], beta[deep], b[deep], y_deep[deep]))
    return log_T


#: below this barrier (units of U_b; 1 - P/Pc < ~0.04 for the sphere and the cone, < ~0.09
#: for the punch) the MFPT is integrated in e = x - x1 with cancellation-free energies.
#: The two paths agree to < 1e-11 in ln T from 0.5 to 1000 kT at P/Pc = 0.5-0.95
#: (measured); the direct one is kept above it so that results there stay bit-identical.
NEAR_PC_BARRIER = 0.01
_DEEP_PANELS = 24
_GL16_T, _GL16_W = np.polynomial.legendre.leggauss(16)


def slide_level_points(energy, beta, eb, levels=SLIDE_LEVELS):
    """e in [eb, 0] where -beta energy(e) equals each level (bisection; `energy`, the energy
    above the barrier top in e = x - x1, falls monotonically there), ascending; and
    G_b = -beta energy(eb).  Shared by `mfpt` and `mfpt_contact` (its V) near Pc."""
    G_b = -beta * energy(eb)
    target = np.minimum(levels[None, :], G_b[:, None])
    lo = np.repeat(eb[:, None], levels.size, axis=1)
    hi = np.zeros_like(lo)
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        below = -beta[:, None] * energy(mid) > target  # too far downhill: move toward e = 0
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    e = 0.5 * (lo + hi)
    e[:, 0] = 0.0
    e = np.where(target >= G_b[:, None], eb[:, None], e)
    return e[:, ::-1], G_b


def near_pc_segments(energy, e_well, beta, x1, gap, w1, w2, wall: bool, absorb_at: float):
    """The panels of the near-Pc quadrature in e = x - x1 (`mfpt`'s u and `mfpt_contact`'s V
    alike; docs/physics.md, "Units and dimensionless scales"): `energy(e)` above the barrier
    top, e_well its value at the well (e = gap), w1 and w2 the thermal widths at the
    barrier and the well.  Past the barrier the slide levels down to the absorbing point
    eb = (absorb_at - 1) x1 (`slide_level_points`), graded panels over [0, gap/2] and
    [gap/2, gap], and beyond the well up to the wall (wall: it stands at the well's far
    side, e = gap) or to where beta (energy - e_well) >= 60.  Returns (eb, segments, G_b)."""
    if wall:
        eR = gap.copy()
    else:
        eR = gap + np.maximum(8.0 * w2, 0.05)
        for _ in range(200):
            short = beta * (energy(eR) - e_well) < 60.0
            if not np.any(short):
                break
            eR = np.where(short, gap + 1.6 * (eR - gap), eR)
    eb = (absorb_at - 1.0) * x1
    emid = 0.5 * gap
    zero = np.zeros_like(x1)
    h1 = np.minimum(w1, gap) / 3.0
    h2 = np.minimum(w2, gap) / 3.0
    past, G_b = slide_level_points(energy, beta, eb)
    segments = [
        past,
        graded_breaks(zero, emid, h1, toward_hi=False),
        graded_breaks(emid, gap, h2, toward_hi=True),
        graded_breaks(gap, eR, h2, toward_hi=False),
    ]
    return eb, segments, G_b


def log_spaced_nodes(eb, e_deep):
    """Nodes e and weights (in v = ln(-e)) of 24 panels x 16 Gauss-Legendre points on
    [eb, e_deep] < 0, per row: the deep slide past the panels, where 1/u' varies like 1/e."""
    v_lo, v_hi = np.log(-e_deep), np.log(-eb)
    edges = v_lo[:, None] + (v_hi - v_lo)[:, None] * np.linspace(0.0, 1.0, _DEEP_PANELS + 1)
    half = 0.5 * (edges[:, 1:] - edges[:, :-1])
    v = ((0.5 * (edges[:, 1:] + edges[:, :-1]))[:, :, None] + half[:, :, None] * _GL16_T).reshape(eb.size, -1)
    w = (half[:, :, None] * _GL16_W).reshape(eb.size, -1)
    return -np.exp(v), w


def _near_deep_slide(loc, c, beta, eb, e_deep):
    """log int_{eb}^{e_deep} L de (the Laplace series of `_log_deep_slide`) in v = ln(-e):
    near Pc 1/u' varies by up to (x1 / (x2 - x1))^2 ~ 1/(1 - P/Pc) over the slide."""
    e, w = log_spaced_nodes(eb, e_deep)
    y = loc.x1[:, None] + e
    cc = c[:, None, :]
    d1 = loc.force(e)
    d2 = loc.curvature(e)
    d3 = _reduced_third(cc, y)
    d4 = _reduced_fourth(cc, y)
    bb = beta[:, None]
    L = (1.0 / d1 - d2 / (bb * d1**3) + (3 * d2**2 - d1 * d3) / (bb**2 * d1**5)
         - (15 * d2**3 - 10 * d1 * d2 * d3 + d1**2 * d4) / (bb**3 * d1**7))
    return np.log(np.sum(L * (-e) * w, axis=1))


def _log_mfpt_near_pc(landscape, s, an, beta, absorb_at: float) -> np.ndarray:
    """contact_log_mfpt near Pc: the same panels and Laplace tail as `_log_mfpt_direct`,
    in the variable e = x - x1 (exact at the nodes) with u - u2 = (u - u1) + Delta u from
    `LocalEnergy` (docs/physics.md, "Units and dimensionless scales")."""
    loc = landscape.local_energy(an)
    c, x1, gap, du = an.coeffs, an.x1, an.gap, an.barrier
    w1 = 1.0 / np.sqrt(beta * an.k1)
    wall = math.isfinite(landscape.x_wall)
    w2 = 1.0 / (beta * landscape.wall_force(s)) if wall else 1.0 / np.sqrt(beta * np.abs(an.k2))
    eb, segments, G_b = near_pc_segments(loc.energy, -du, beta, x1, gap, w1, w2, wall, absorb_at)
    past = segments[0]
    bb = beta[:, None]
    du_ = du[:, None]
    log_beta = np.log(beta)[:, None]

    def log_ps(e):
        return -bb * (loc.energy(e) + du_)

    def log_D(e):
        return np.broadcast_to(-log_beta, e.shape)

    log_T = log_mfpt(log_ps, log_D, segments, n_outer_segments=3)
    deep = G_b > _DEEP
    if np.any(deep):
        sub = type(loc)(*(v[deep] for v in (loc.x1, loc.gap, loc.a2, loc.a3, loc.a4, loc.a5, loc.cm)))
        log_T[deep] = np.logaddexp(log_T[deep], _near_deep_slide(sub, c[deep], beta[deep], eb[deep], past[deep, 0]))
    return log_T
