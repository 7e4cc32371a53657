"""Exact overdamped drift velocity on a tilted periodic potential (appendix, eqs. A5-A6).

In the strong-friction limit eq. A5 becomes the Smoluchowski equation of a particle of
friction gamma = m / tau_L (the rolling inertia factor 7/5 multiplies only the inertia
and drops out) in the potential

    V(x) = (U_b / 2) sin(2 pi x / lambda) - F x,     Fc = pi U_b / lambda   (docs/physics.md, "Rolling on a tilted periodic potential")

at temperature kT_eff = m K tau_L / 2.  Its stationary drift velocity is the
Stratonovich formula (Risken ch. 11; Reimann, Phys. Rep. 361 (2002) eq. 2.42):

    v = lambda (1 - e^{-f}) D / (lambda^2 J),   D = kT_eff tau_L / m,   f = F lambda / kT_eff,
    J = int_0^1 dx int_0^1 dy exp[phi(x) - phi(x - y)],   phi(x) = V(lambda x) / kT_eff.

Because phi(z - 1) = phi(z) + f, the inner integral over one period behind x is
e^{phi(x)} [ A(x) + e^{-f} (A(a + 1) - A(x)) ] with the running integral
A(x) = int_a^x e^{-phi}, for any window [a, a + 1].  So J is a single sweep of running
integrals, evaluated here in log space (no overflow at any barrier) on panels that
equidistribute a monitor (phi changes by at most ~3 per panel; the quadratic and cubic
widths of phi at its extrema span a panel), each with 16 Chebyshev-Lobatto nodes (the
same spectral integration matrices as `rates.mfpt`).  The work grows like the total
variation of phi over a period, ~2 U_b / kT + f: ~100 panels at moderate
barriers, ~4e4 (0.2 s) at U_b / kT_eff = 4e4 (40 kT at F/Fc = 0.99).  Points needing more
than HARD_PANELS = 3e5 panels (U_b / kT_eff + F lambda / kT_eff beyond ~1e6: a nearly
deterministic slide) raise ValueError rather than return an unverified number (relaxing
the resolution in the steep stretches was tried and is not safe: e^{phi(x)} times an
under-resolved running integral overflows by the e-folds per panel).  Relative accuracy is better
than 1e-9 from free drift to barriers of hundreds of kT_eff (tests compare with a direct
double integral and with high-precision mpmath quadrature).

Limits (tested): as U_b -> 0, v -> F tau_L / m (free drift); at high barrier,
v -> lambda (k+ - k-) with Kramers' overdamped k+ = sqrt(V''_min |V''_max|) / (2 pi gamma)
e^{-Delta V / kT} and backflow k- = k+ e^{-f}.

`drift_mobility(b, f)` is the dimensionless core (v over the free drift F tau_L / m);
`drift_exact(F, K, wavelength, U_b, m, tau_L)` takes SI values.
"""
from __future__ import annotations

import math

import numpy as np

from .mfpt import CLENSHAW_CURTIS_WEIGHTS, LOBATTO_NODES, SUFFIX_INTEGRAL_MATRIX

NODES_AUX = 2048  # auxiliary grid on which the panel layout is equidistributed
MAX_NODES = 1 << 22  # nodes evaluated at once (memory bound of a vectorised block)
HARD_PANELS = 3e5  # beyond: ValueError (nearly deterministic sliding, kT_eff << U_b)

_SP = CLENSHAW_CURTIS_WEIGHTS[None, :] - SUFFIX_INTEGRAL_MATRIX  # (_SP f)_i = int_{-1}^{t_i} f (prefix within a panel)
_LOG_W = np.log(CLENSHAW_CURTIS_WEIGHTS)


def _phi(b, f, x):
    return 0.5 * b * np.sin(2.0 * math.pi * x) - f * x


def _barrier(b, f):
    """Delta V / kT_eff = b (sin theta - s theta), 0 at or beyond Fc."""
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(b > 0, f / (np.pi * np.maximum(b, 1e-300)), np.inf)
    th = np.arccos(np.clip(np.where(s < 1.0, s, 1.0), -1.0, 1.0))
    return np.where(s < 1.0, b * (np.sin(th) - np.cos(th) * th), 0.0)


def _window_start(b, f):
    """The well bottom (tilted, F < Fc) or the bottleneck x = 0 (no minimum)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(b > 0, f / (np.pi * np.maximum(b, 1e-300)), np.inf)
    theta = np.arccos(np.clip(np.where(s < 1.0, s, 1.0), -1.0, 1.0))
    return -theta / (2 * math.pi)


def _monitor(b, f, x):
    """Panels per unit length: phi varies by at most ~3 per panel and the quadratic and
    cubic widths of phi at its extrema are resolved by a panel each."""
    w = 2.0 * math.pi * x
    d1 = np.abs(math.pi * b * np.cos(w) - f)
    d2 = np.abs(2.0 * math.pi**2 * b * np.sin(w))
    d3 = np.abs(4.0 * math.pi**3 * b * np.cos(w))
    return 4.0 + d1 / 3.0 + np.sqrt(d2) / 1.5 + np.cbrt(d3) / 1.5


def panels_needed(b, f) -> np.ndarray:
    """Panels the quadrature uses per point (drift_exact refuses more than HARD_PANELS)."""
    b = np.atleast_1d(np.asarray(b, dtype=float))
    f = np.atleast_1d(np.asarray(f, dtype=float))
    b, f = np.broadcast_arrays(b, f)
    x = _window_start(b, f)[..., None] + np.linspace(0.0, 1.0, NODES_AUX)
    return np.mean(_monitor(b[..., None], f[..., None], x), axis=-1)


def _layouts(b, f):
    """Breakpoints of one window [a, a + 1] per point, equidistributing `_monitor`."""
    a = _window_start(b, f)
    u = np.linspace(0.0, 1.0, NODES_AUX)
    x = a[:, None] + u[None, :]
    M = _monitor(b[:, None], f[:, None], x)
    need = np.mean(M, axis=1)
    if np.any(need > HARD_PANELS):
        i = int(np.argmax(need))
        raise ValueError(f"drift_exact: U_b/kT_eff = {b[i]:.4g}, F lambda/kT_eff = {f[i]:.4g} (barrier "
                         f"{_barrier(b, f)[i]:.3g} kT_eff): the quadrature needs "
                         f"{need[i]:.3g} panels (limit {HARD_PANELS:g}); lower U_b/kT_eff (raise K)")
    cum = np.concatenate([np.zeros((b.size, 1)),
                          np.cumsum(0.5 * (M[:, 1:] + M[:, :-1]) / (NODES_AUX - 1), axis=1)], axis=1)
    npan = np.ceil(cum[:, -1]).astype(np.int64)
    # invert every row's cumulative monitor at once: rows are offset so that the
    # concatenation is one increasing array (np.interp row by row is ~3x slower)
    n = b.size
    span = cum[:, -1] + 1.0
    offset = np.concatenate([[0.0], np.cumsum(span)[:-1]])
    flat_c = (cum + offset[:, None]).ravel()
    flat_x = x.ravel()
    counts = npan + 1
    row = np.repeat(np.arange(n), counts)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    k = np.arange(row.size) - start[row]
    targets = cum[row, -1] * k / npan[row] + offset[row]
    j = np.clip(np.searchsorted(flat_c, targets, side="right") - 1, 0, flat_c.size - 2)
    j = np.minimum(j, (row + 1) * NODES_AUX - 2)  # stay inside the row
    c0, c1 = flat_c[j], flat_c[j + 1]
    w = np.clip((targets - c0) / np.where(c1 > c0, c1 - c0, 1.0), 0.0, 1.0)
    br = flat_x[j] + w * (flat_x[j + 1] - flat_x[j])
    br[start] = a
    br[start + npan] = a + 1.0
    return np.split(br, np.cumsum(counts)[:-1])


def _log_J_block(b, f, breaks):
    """log J for points sharing a panel count; breaks (n, P + 1)."""
    left, right = breaks[:, :-1], breaks[:, 1:]
    half = 0.5 * (right - left)
    x = (0.5 * (left + right))[:, :, None] + half[:, :, None] * LOBATTO_NODES  # (n, P, m)
    bb, ff = b[:, None, None], f[:, None, None]
    phi = _phi(bb, ff, x)
    g = -phi  # log of the inner integrand e^{-phi}
    n = b.size
    with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
        c = np.max(g, axis=2, keepdims=True)
        e = np.exp(g - c)
        pre = np.maximum(half[:, :, None] * np.einsum("npj,ij->npi", e, _SP), 0.0)
        suf = np.maximum(half[:, :, None] * np.einsum("npj,ij->npi", e, SUFFIX_INTEGRAL_MATRIX), 0.0)
        tot = np.log(half * np.einsum("npj,j->np", e, CLENSHAW_CURTIS_WEIGHTS)) + c[:, :, 0]
        ninf = np.full((n, 1), -np.inf)
        prefix = np.logaddexp.accumulate(tot, axis=1)
        before = np.concatenate([ninf, prefix[:, :-1]], axis=1)
        suffix = np.logaddexp.accumulate(tot[:, ::-1], axis=1)[:, ::-1]
        after = np.concatenate([suffix[:, 1:], ninf], axis=1)
        # e^{phi(x)} times the running integrals, combined in log space
        logA = np.logaddexp(np.log(pre) + c, before[:, :, None])  # int_a^x e^{-phi}
        logB = np.logaddexp(np.log(suf) + c, after[:, :, None])  # int_x^{a+1} e^{-phi}
        inner = np.logaddexp(logA, logB - ff)
        outer = phi + inner + _LOG_W + np.log(half)[:, :, None]
        mx = np.max(outer, axis=(1, 2))
        return mx + np.log(np.sum(np.exp(outer - mx[:, None, None]), axis=(1, 2)))


def log_J(b, f) -> np.ndarray:
    """log of the Stratonovich double integral J(b, f) (see module doc), vectorised."""
    b = np.atleast_1d(np.asarray(b, dtype=float))
    f = np.atleast_1d(np.asarray(f, dtype=float))
    shape = np.broadcast(b, f).shape
    b, f = (np.broadcast_to(v, shape).ravel() for v in (b, f))
    out = np.empty(b.size)
    layouts = _layouts(b, f)
    counts = np.array([br.size - 1 for br in layouts])
    for P in np.unique(counts):
        idx = np.flatnonzero(counts == P)
        per = max(1, MAX_NODES // (P * LOBATTO_NODES.size))
        for k in range(0, idx.size, per):
            sel = idx[k:k + per]
            breaks = np.stack([layouts[i] for i in sel])
            out[sel] = _log_J_block(b[sel], f[sel], breaks)
    return out.reshape(shape)


def _log_one_minus_exp(f):
    """log(1 - e^{-f}) for f > 0, accurate for tiny and huge f."""
    f = np.asarray(f, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(f < 0.6931, np.log(-np.expm1(-f)), np.log1p(-np.exp(-f)))


def log_drift_mobility(b, f) -> np.ndarray:
    """log(v / v_free), v_free = F tau_L / m: b = U_b / kT_eff >= 0, f = F lambda / kT_eff > 0."""
    b = np.atleast_1d(np.asarray(b, dtype=float))
    f = np.atleast_1d(np.asarray(f, dtype=float))
    if np.any(~np.isfinite(b)) or np.any(b < 0) or np.any(~np.isfinite(f)) or np.any(f <= 0):
        raise ValueError("drift: need finite U_b / kT_eff >= 0 and F lambda / kT_eff > 0")
    return _log_one_minus_exp(f) - np.log(f) - log_J(b, f)


def drift_mobility(b, f) -> np.ndarray:
    """v / (F tau_L / m) in (0, 1]."""
    return np.exp(log_drift_mobility(b, f))


def log_drift_exact(F, K, wavelength, U_b, m, tau_L) -> np.ndarray:
    """log of the exact overdamped drift velocity (m/s) for SI inputs (see module doc)."""
    F = np.asarray(F, dtype=float)
    kT = 0.5 * m * np.asarray(K, dtype=float) * tau_L
    b = U_b / kT
    f = F * wavelength / kT
    return np.log(F * tau_L / m) + log_drift_mobility(b, f).reshape(np.broadcast(b, f).shape)


def drift_exact(F, K, wavelength, U_b, m, tau_L) -> np.ndarray:
    """Exact overdamped drift velocity (m/s): F (N), K (m^2/s^3), wavelength (m), U_b
    (J, peak-to-peak of the periodic potential), m (kg), tau_L (s)."""
    return np.exp(log_drift_exact(F, K, wavelength, U_b, m, tau_L))


def kramers_drift(F, K, wavelength, U_b, m, tau_L) -> np.ndarray:
    """High-barrier limit: lambda (k+ - k-) with overdamped Kramers k+ and backflow k- = k+ e^{-f}.

    Only for F < Fc.  Used by tests and the reproduction script as a reference.
    """
    F = np.asarray(F, dtype=float)
    kT = 0.5 * m * np.asarray(K, dtype=float) * tau_L
    s = F * wavelength / (math.pi * U_b)
    theta = np.arccos(s)
    dV = U_b * (np.sin(theta) - s * theta)
    k = 2.0 * math.pi**2 * U_b / wavelength**2 * np.sin(theta)  # |V''| at both extrema
    gamma = m / tau_L
    kplus = k / (2 * math.pi * gamma) * np.exp(-dV / kT)
    return wavelength * kplus * (-np.expm1(-F * wavelength / kT))
