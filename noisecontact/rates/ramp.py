"""Rupture under a loading ramp in the adiabatic limit (docs/ramps.md).

The load moves as s(t) = P/Pc = s0 + v t (v = |dP/dt| / |Pc|, 1/s).  When the ramp is slow
against the relaxation in the well, the walker escapes at the constant-load rate k(s) of
the load it feels (any of the paper's rates: eqs. 2/6, or the exact MFPT quadratures), so
the survival and the rupture-load density are

    S(s) = exp(-H(s)),  H(s) = (1/v) int_{s0}^{s} k(s') ds',   p(s) = k(s) / v * S(s),

for s0 <= s < 1, plus the atom S(1) = p_reach_Pc at s = 1: a contact that survives to Pc
ruptures there mechanically (the barrier vanishes, eq. 4: a1 = a2).  In the load P = s Pc
the density is p(P) = p(s) / |Pc| per |dP|.

Moments from the survival (integration by parts; the atom is included):

    E[s] = s0 + int_{s0}^{1} S ds,
    E[(s - c)^2] = 2 int_{s0}^{c} (c - s) F ds + 2 int_{c}^{1} (s - c) S ds,   F = 1 - S,

with c an estimate of the mean (a panel break), so that Var = E[(s - c)^2] - (E[s] - c)^2
loses no digits to cancellation even for a narrow distribution far from s0 (F = -expm1(-H)).

Quadrature.  In tau in [0, 1] with s = 1 - w0^2 (1 - tau)^2 (w0^2 = 1 - s0): near Pc the
barrier behaves as (1 - s)^(3/2) (the fold, docs/physics.md) and ds/dtau vanishes there, so
the integrands are smooth in tau.  A pilot of `PILOT` rates locates the window where
1e-14 < H < 100 (outside it S = 1 or S = 0 to the digits that matter); Gauss-Legendre panels
(`ORDER` points) are placed so that ln k changes by ~1 or less per panel in the window, a
break sits at c, and H at every node comes from the panel's interpolating polynomial
(integration matrix, exact for polynomials of degree < ORDER).  Everything is done in
logarithms: ln H, ln k and ln p stay finite for any rate (k / v from 1e-300 to 1e300),
S underflows to 0 without NaN.  Measured accuracy: moments to < 1e-9 relative against a
dense independent quadrature (tests/unit/test_ramp_exact.py asserts 1e-6).
"""
from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import legendre as _leg

#: Gauss-Legendre points per panel and the number of panels (per row)
ORDER = 8
PANELS = 96
#: pilot rate evaluations (per row) that place the panels
PILOT = 64
#: fine grid (interpolated pilot) on which the window and the mean are first estimated
FINE = 4097
#: the window: H between these (S = 1 to 1e-14 before it, S < e^-100 after it)
H_LOW, H_HIGH = 1e-14, 100.0
#: panels before and after the window (when those parts exist)
PRE_PANELS, POST_PANELS = 6, 14
#: the density grid: uniform in the load between the quantiles where H = these (or Pc)
DENSITY_POINTS = 201
DENSITY_H = (1e-6, 14.0)

_T, _W = _leg.leggauss(ORDER)
GL_T = 0.5 * (_T + 1.0)
GL_W = 0.5 * _W
_VINV = np.linalg.inv(_leg.legvander(_T, ORDER - 1))  # values at nodes -> Legendre coefficients
_VINT = _leg.legint(_VINV, lbnd=-1, axis=0)  # coefficients of int_{-1}^{x} l_j
#: M[i, j] = int_0^{t_i} l_j(t) dt on [0, 1] (l_j the Lagrange polynomial of node j)
INT_MATRIX = 0.5 * _leg.legval(_T, _VINT).T


def tau_to_s(tau, w0):
    """s = 1 - w0^2 (1 - tau)^2 and 1 - s (s < 1 always: no rate is asked at Pc itself)."""
    one_minus = np.maximum((w0 * (1.0 - tau)) ** 2, 2.0**-53)
    return 1.0 - one_minus, one_minus


def _log_cumsum(a, axis=-1):
    with np.errstate(invalid="ignore"):
        return np.logaddexp.accumulate(a, axis=axis)


def _pchip_rows(x, y, xq):
    """Monotone (pchip) interpolation of each row y[i] (on the common x) at xq[i] (any length)."""
    from scipy.interpolate import PchipInterpolator

    return np.stack([PchipInterpolator(x, y[i], extrapolate=True)(xq[i]) for i in range(y.shape[0])])


def _region_breaks(tau_lo, tau_hi, n, xf, lf):
    """n panels on [tau_lo, tau_hi] equidistributing |d ln k| plus a uniform share
    (xf, lf: a fine grid of the pilot's ln k on the region)."""
    if n <= 0:
        return np.empty(0)
    dl = np.abs(np.diff(lf))
    total = dl.sum()
    width = tau_hi - tau_lo
    m = dl + (total + 1.0) * np.diff(xf) / max(width, 1e-300)
    cum = np.concatenate([[0.0], np.cumsum(m)])
    targets = np.linspace(0.0, cum[-1], n + 1)
    b = np.interp(targets, cum, xf)
    b[0], b[-1] = tau_lo, tau_hi
    return np.maximum.accumulate(b)


def _pilot_window(lk_pilot, tau_pilot, s0, log_v):
    """Per row: (tau_a, tau_b, c_est, interpolated ln k on the fine grid)."""
    n = lk_pilot.shape[0]
    w0 = np.sqrt(1.0 - s0)
    tf = np.linspace(0.0, 1.0, FINE)
    lf = _pchip_rows(tau_pilot, lk_pilot, np.broadcast_to(tf, (n, FINE)))
    with np.errstate(divide="ignore"):
        g = lf + np.log(2.0 * w0[:, None] ** 2 * (1.0 - tf)[None, :]) - log_v[:, None]
    h = tf[1] - tf[0]
    seg = np.logaddexp(g[:, :-1], g[:, 1:]) + math.log(0.5 * h)
    lnH = np.concatenate([np.full((n, 1), -np.inf), _log_cumsum(seg, axis=1)], axis=1)
    S = np.exp(-np.exp(lnH))
    ds = 2.0 * w0[:, None] ** 2 * (1.0 - tf)[None, :]
    f = S * ds
    mean = s0 + h * (f.sum(axis=1) - 0.5 * (f[:, 0] + f[:, -1]))
    tau_a = np.empty(n)
    tau_b = np.empty(n)
    for i in range(n):
        ia = np.flatnonzero(lnH[i] >= math.log(H_LOW))
        ib = np.flatnonzero(lnH[i] >= math.log(H_HIGH))
        tau_a[i] = tf[ia[0]] - 2 * h if ia.size else 1.0
        tau_b[i] = tf[ib[0]] + 2 * h if ib.size else 1.0
    return np.clip(tau_a, 0.0, 1.0), np.clip(tau_b, 0.0, 1.0), np.clip(mean, s0, 1.0), lf, tf


def panel_breaks(lk_pilot, tau_pilot, s0, log_v, panels=PANELS):
    """Panel breaks (n, panels + 1) in tau, and the break c (n,) the variance is taken about."""
    n = lk_pilot.shape[0]
    tau_a, tau_b, c_est, lf, tf = _pilot_window(lk_pilot, tau_pilot, s0, log_v)
    w0 = np.sqrt(1.0 - s0)
    out = np.empty((n, panels + 1))
    c = np.empty(n)
    for i in range(n):
        a, b = tau_a[i], tau_b[i]
        if b - a < 1e-12:  # no window (H < 1e-14 all the way): the whole ramp
            a, b = 0.0, 1.0
        n_pre = PRE_PANELS if a > 0 else 0
        n_post = POST_PANELS if b < 1 else 0
        n_win = panels - n_pre - n_post
        parts = []
        for lo, hi, k in ((0.0, a, n_pre), (a, b, n_win), (b, 1.0, n_post)):
            if k == 0:
                continue
            xf = np.linspace(lo, hi, 513)
            lfi = np.interp(xf, tf, lf[i]) if k != n_win else _pchip_rows(tau_pilot, lk_pilot[i:i + 1], xf[None])[0]
            br = _region_breaks(lo, hi, k, xf, lfi)
            parts.append(br if not parts else br[1:])
        br = np.concatenate(parts)
        # the variance's centre as a break (the nearest interior break moves onto it)
        tc = 1.0 - math.sqrt(max(1.0 - c_est[i], 0.0)) / w0[i]
        c[i] = c_est[i]
        if 0.0 < tc < 1.0:
            k = 1 + int(np.argmin(np.abs(br[1:-1] - tc)))
            if br[k - 1] < tc < br[k + 1]:
                br[k] = tc
                c[i] = 1.0 - (w0[i] * (1.0 - tc)) ** 2
        out[i] = br
    return out, c


def ramp_rupture(log_rate, s0, v, *, panels: int = PANELS, density_points: int = DENSITY_POINTS) -> dict:
    """The adiabatic rupture-load distribution of n ramps (vectorised over the rows).

    log_rate(s) -> ln k (1/s) for an (n, m) array of reduced loads (row i at row i's noise);
    s0: (n,) start loads P0/Pc in [0, 1); v: (n,) d(P/Pc)/dt in 1/s.  Returns (arrays over
    rows) mean_s, std_s, mode_s, p_reach_Pc, log_p_reach_Pc (= -H(1)), and the density on a
    load grid: density_s (n, density_points) reduced loads and log_density_s (ln p per unit
    s, the continuous part); n_rate_evaluations per row."""
    s0 = np.asarray(s0, dtype=float)
    v = np.asarray(v, dtype=float)
    n = s0.size
    log_v = np.log(v)
    w0 = np.sqrt(1.0 - s0)
    tau_p = np.concatenate([np.arange(PILOT - 1) / (PILOT - 1) * (1.0 - 1.0 / (4 * PILOT)), [1.0 - 1.0 / (8 * PILOT)]])
    sp, _ = tau_to_s(tau_p[None, :], w0[:, None])
    lk_p = np.asarray(log_rate(sp), dtype=float)
    lk_p = np.where(np.isfinite(lk_p), lk_p, -745.0 * 4)  # a rate that underflows its own log: negligible
    br, c = panel_breaks(lk_p, tau_p, s0, log_v, panels)
    h = np.diff(br, axis=1)  # (n, P)
    tau = br[:, :-1, None] + h[:, :, None] * GL_T  # (n, P, G)
    s, one_minus = tau_to_s(tau, w0[:, None, None])
    lk = np.asarray(log_rate(s.reshape(n, -1)), dtype=float).reshape(s.shape)
    if not np.all(np.isfinite(lk) | (lk == -np.inf)):
        raise FloatingPointError("ramp_exact: the rate method returned NaN at some load")
    dsdt = 2.0 * w0[:, None, None] * np.sqrt(one_minus)  # ds/dtau = 2 w0^2 (1 - tau)
    with np.errstate(divide="ignore"):
        logf = lk + np.log(dsdt) - log_v[:, None, None]
        gmax = np.max(logf, axis=2)  # (n, P)
        gmax_f = np.where(np.isfinite(gmax), gmax, 0.0)
        e = np.exp(logf - gmax_f[:, :, None])
        tot = h * np.sum(e * GL_W, axis=2)
        lnI = np.where(tot > 0, np.log(np.where(tot > 0, tot, 1.0)) + gmax_f, -np.inf)
        part = h[:, :, None] * np.einsum("ij,npj->npi", INT_MATRIX, e)
        lpart = np.where(part > 0, np.log(np.where(part > 0, part, 1.0)) + gmax_f[:, :, None], -np.inf)
    lnHs = np.concatenate([np.full((n, 1), -np.inf), _log_cumsum(lnI, axis=1)[:, :-1]], axis=1)
    lnH = np.logaddexp(lnHs[:, :, None], lpart)
    lnH = np.maximum.accumulate(lnH.reshape(n, -1), axis=1).reshape(lnH.shape)  # H grows with s
    lnH_tot = np.logaddexp.reduce(lnI, axis=1)
    with np.errstate(over="ignore"):
        H = np.exp(lnH)
        S = np.exp(-H)
        F = -np.expm1(-H)
    wq = h[:, :, None] * GL_W
    mean = s0 + np.sum(wq * S * dsdt, axis=(1, 2))
    below = s < c[:, None, None]
    e2 = 2.0 * np.sum(wq * dsdt * np.where(below, (c[:, None, None] - s) * F, (s - c[:, None, None]) * S), axis=(1, 2))
    var = np.maximum(e2 - (mean - c) ** 2, 0.0)
    with np.errstate(over="ignore"):
        log_p_reach = -np.exp(lnH_tot)
    p_reach = np.exp(log_p_reach)
    # the mode of the continuous part: the largest ln p = ln k - ln v - H at the nodes,
    # refined by the parabola through it and its neighbours (at an end: that end)
    lp = (lk - log_v[:, None, None] - H).reshape(n, -1)
    sf = s.reshape(n, -1)
    mode = np.empty(n)
    for i in range(n):
        j = int(np.argmax(lp[i]))
        if j == lp.shape[1] - 1:
            mode[i] = 1.0
        elif j == 0:
            mode[i] = s0[i] if lp[i, 1] < lp[i, 0] else sf[i, 0]
        else:
            x0, x2 = sf[i, j - 1], sf[i, j + 1]
            # refined on 33 loads of [x0, x2] from the panel polynomials (no rate evaluations)
            sg = np.linspace(x0, x2, 33)
            lkg, lnHg = eval_row(i, sg, br, lk, lnHs, gmax_f, e, h, w0)
            with np.errstate(over="ignore"):
                yg = lkg - np.exp(lnHg)
            k = int(np.clip(np.argmax(yg), 1, 31))
            (x0, x1, x2), (y0, y1, y2) = sg[k - 1:k + 2], yg[k - 1:k + 2]
            num = (x1 - x0) ** 2 * (y1 - y2) - (x1 - x2) ** 2 * (y1 - y0)
            den = (x1 - x0) * (y1 - y2) - (x1 - x2) * (y1 - y0)
            mode[i] = float(np.clip(x1 - 0.5 * num / den, x0, x2)) if den != 0 else x1
    grid_s, grid_lp = _density_grid(br, lk, lnHs, lpart, gmax_f, e, h, lnH, tau, s0, w0, log_v, density_points)
    return {"mean_s": mean, "std_s": np.sqrt(var), "mode_s": mode, "p_reach_Pc": p_reach,
            "log_p_reach_Pc": log_p_reach, "density_s": grid_s, "log_density_s": grid_lp,
            "n_rate_evaluations": np.full(n, PILOT + lk.shape[1] * lk.shape[2])}


def _density_grid(br, lk, lnHs, lpart, gmax, e, h, lnH, tau, s0, w0, log_v, m):
    """The density on m loads uniform in s between the quantiles where H = DENSITY_H (or Pc):
    ln k and H from each panel's interpolating polynomial (no further rate evaluations)."""
    n = br.shape[0]
    lo_lev, hi_lev = (math.log(x) for x in DENSITY_H)
    lnH_f = lnH.reshape(n, -1)
    tau_f = tau.reshape(n, -1)
    grid_s = np.empty((n, m))
    grid_lp = np.empty((n, m))
    for i in range(n):
        ys = np.maximum.accumulate(np.where(np.isfinite(lnH_f[i]), lnH_f[i], -1e300))
        t_lo = float(np.interp(lo_lev, ys, tau_f[i], left=0.0, right=1.0))
        t_hi = float(np.interp(hi_lev, ys, tau_f[i], left=0.0, right=1.0)) if ys[-1] >= hi_lev else 1.0
        s_lo, _ = tau_to_s(t_lo, w0[i])
        s_hi, _ = tau_to_s(t_hi, w0[i])
        if s_hi <= s_lo:
            s_hi = min(1.0, s_lo + 1e-12)
        sg = np.linspace(s_lo, s_hi, m)
        sg[-1] = min(sg[-1], np.nextafter(1.0, 0.0))
        lk_g, lnHg = eval_row(i, sg, br, lk, lnHs, gmax, e, h, w0)
        with np.errstate(over="ignore"):
            grid_lp[i] = lk_g - log_v[i] - np.exp(lnHg)
        grid_s[i] = sg
    return grid_s, grid_lp


def eval_row(i, sg, br, lk, lnHs, gmax, e, h, w0):
    """(ln k, ln H) of row i at reduced loads sg from the panels' interpolating polynomials."""
    tg = np.clip(1.0 - np.sqrt(np.maximum(1.0 - sg, 0.0)) / w0[i], 0.0, 1.0)
    p = np.clip(np.searchsorted(br[i], tg, side="right") - 1, 0, br.shape[1] - 2)
    t = np.where(h[i, p] > 0, (tg - br[i, p]) / np.where(h[i, p] > 0, h[i, p], 1.0), 0.0)
    x = 2.0 * t - 1.0
    lag = _leg.legval(x, _VINV)  # (G, m): l_j at t (Lagrange basis)
    lk_g = np.einsum("jm,mj->m", lag, lk[i, p])
    wint = 0.5 * _leg.legval(x, _VINT)  # (G, m): int_0^t l_j
    part = h[i, p] * np.einsum("jm,mj->m", wint, e[i, p])
    with np.errstate(divide="ignore"):
        lpt = np.where(part > 0, np.log(np.where(part > 0, part, 1.0)) + gmax[i, p], -np.inf)
    return lk_g, np.logaddexp(lnHs[i, p], lpt)
