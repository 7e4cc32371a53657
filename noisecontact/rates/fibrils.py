"""Sequential rupture of fibrils under equal load sharing (eqs. 13-15).

A bundle of N fibrils carries a total load N P; while k are attached each carries
N P / k, i.e. the reduced load s0 N / k with s0 = P / Pc (Pc of one fibril).  A fibril
with reduced load s detaches at the single-contact rate nu(s) (`single_rate`):

    kramers     eq. 2/6 at the per-fibril load (rates.kramers)
    mfpt        1 / exact MFPT of the overdamped a-coordinate model (rates.mfpt)
    paper_eq14  eq. 14 as printed: nu0 exp[-2 U_b (1 - s)^{3/2} / (m K tau_L)],
                nu0 = W tau_L / m (docs/physics.md, "Fibrils")

Mean field (eq. 13, d phi / dt = -phi nu(P / phi)): with s = s0 / phi,

    T = int_{s0}^{1} d phi / (phi nu(s0 / phi)) = int_{s0}^{1} ds / (s nu(s))     (eq. 15)

the integral stopping where the per-fibril load reaches Pc (the avalanche).  Near s = 1
the Kramers prefactor of the sphere and the cone vanishes like (1 - s)^{1/2}, so 1 / nu
has an integrable (1 - s)^{-1/2} end point; the substitution s = 1 - t^2 removes it and
the integral in t is smooth.  It is evaluated in log space with Gauss-Legendre panels
graded toward t0 = sqrt(1 - s0), where e^{Delta U / kT} peaks.  (For the flat punch,
whose Kramers prefactor vanishes like (1 - s), eq. 15 with `kramers` diverges
logarithmically; the config parser refuses that combination.)

Bundle (finite N): the attached fibrils are identical, so the exact stochastic process
is a pure death chain k -> k - 1 with total rate Lambda_k = k nu(s0 N / k), for
k = N, ..., k_a + 1, and the avalanche (every remaining fibril at or beyond Pc, k <=
k_a = floor(s0 N)) takes no time.  An event-driven (Gillespie) realisation is exactly
T = sum_k E_k / Lambda_k with independent unit exponentials E_k: no time step.  The
exact moments are sum 1/Lambda_k and sum 1/Lambda_k^2, reported beside the samples.
As N -> inf the mean is a Riemann sum of eq. 15 and tends to it; it does not where
1/(N nu(s0)) exceeds the width of the peak of 1/(s nu(s)) at s0 (weak noise, small N),
where the bundle waits for its first rupture and then avalanches.
"""
from __future__ import annotations

import math

import numpy as np

from .kramers import kramers_log_rate
from .mfpt import contact_log_mfpt, graded_breaks

SINGLE_RATES = ("kramers", "mfpt", "paper_eq14")
PANELS = 16
_GL_T, _GL_W = np.polynomial.legendre.leggauss(16)
_LOG_GL_W = np.log(_GL_W)


def single_log_rate(setup, s, K, kind: str) -> np.ndarray:
    """log of one fibril's detachment rate (1/s) at reduced loads s in (0, 1) and noise K.

    setup: a contact setup (landscape, m, tau_L, absorb_at, kT_eff, time_scale).
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    K = np.broadcast_to(np.asarray(K, dtype=float), s.shape)
    shape = s.shape
    s, K = s.ravel(), K.ravel()
    ls = setup.landscape
    if kind == "kramers":
        return kramers_log_rate(setup, s, K).reshape(shape)
    if kind == "mfpt":
        beta = ls.energy_scale / setup.kT_eff(K)
        log_T = contact_log_mfpt(ls, s, beta, setup.absorb_at)
        return (-(log_T + math.log(setup.time_scale))).reshape(shape)
    if kind == "paper_eq14":
        nu0 = ls.W * setup.tau_L / setup.m
        return (math.log(nu0) - 2.0 * ls.energy_scale * (1.0 - s) ** 1.5
                / (setup.m * K * setup.tau_L)).reshape(shape)
    raise ValueError(f"unknown single_rate {kind!r}; one of {SINGLE_RATES}")


def endpoint_exponent(setup, kind: str) -> float:
    """alpha in nu ~ (1 - s)^alpha as s -> 1 (K-independent); eq. 15 converges iff alpha < 1."""
    d = np.array([1e-6, 1e-8])
    K = 2.0 * setup.landscape.energy_scale / (setup.m * setup.tau_L)  # kT_eff = U_b
    lr = single_log_rate(setup, 1.0 - d, np.full(2, K), kind)
    return float((lr[0] - lr[1]) / (math.log(d[0]) - math.log(d[1])))


def meanfield_log_time(setup, s0, K, kind: str) -> np.ndarray:
    """log T (s) of eq. 15 for reduced loads s0 in (0, 1) (vectorised)."""
    s0 = np.atleast_1d(np.asarray(s0, dtype=float))
    K = np.broadcast_to(np.asarray(K, dtype=float), s0.shape).copy()
    shape = s0.shape
    s0, K = s0.ravel(), K.ravel()
    n = s0.size
    t0 = np.sqrt(1.0 - s0)

    def log_integrand(t, KK):
        s = 1.0 - t * t
        return math.log(2.0) + np.log(t) - np.log(s) - single_log_rate(setup, s, KK, kind)

    # width of the peak at t0: 1 / |d log(integrand) / dt| there (one-sided difference)
    dt = 1e-4 * t0
    g0 = log_integrand(t0 * (1 - 1e-4), K)
    g1 = log_integrand(t0 * (1 - 1e-4) - dt, K)
    slope = np.abs(g0 - g1) / dt
    h0 = np.minimum(1.0 / np.maximum(slope, 1e-300), t0) / 3.0
    breaks = graded_breaks(np.zeros(n), t0, h0, toward_hi=True, panels=PANELS)
    left, right = breaks[:, :-1], breaks[:, 1:]
    half = 0.5 * (right - left)
    t = (0.5 * (left + right))[:, :, None] + half[:, :, None] * _GL_T  # (n, P, 16)
    KK = np.broadcast_to(K[:, None, None], t.shape)
    g = log_integrand(t.reshape(-1), KK.reshape(-1)).reshape(t.shape)
    with np.errstate(divide="ignore"):
        terms = g + _LOG_GL_W + np.log(half)[:, :, None]
    mx = np.max(terms, axis=(1, 2))
    return (mx + np.log(np.sum(np.exp(terms - mx[:, None, None]), axis=(1, 2)))).reshape(shape)


def bundle_levels(s0: float, N: int):
    """Attached counts k = N, ..., k_a + 1 that take time, their per-fibril reduced loads
    s0 N / k (< 1), and the avalanche size k_a = floor(s0 N) (k with s0 N / k >= 1)."""
    k_a = int(math.floor(s0 * N))
    k = np.arange(N, k_a, -1, dtype=np.int64)
    s = s0 * N / k
    keep = s < 1.0  # guards the rounding of s0 * N at an integer
    return k[keep], s[keep], int(N - keep.sum())


def bundle_log_rates(setup, s0: float, K: float, N: int, kind: str):
    """log Lambda_k = log(k nu(s0 N / k)) of the death chain, with k and the avalanche size."""
    k, s, k_a = bundle_levels(s0, N)
    if k.size == 0:
        return k, np.empty(0), k_a
    return k, np.log(k) + single_log_rate(setup, s, np.full(s.size, K), kind), k_a


def exact_moments(log_lam: np.ndarray):
    """(log mean, log variance) of T = sum E_k / Lambda_k (exact, log space)."""
    if log_lam.size == 0:
        return -np.inf, -np.inf
    a = -log_lam
    mx = np.max(a)
    log_mean = mx + math.log(np.sum(np.exp(a - mx)))
    log_var = 2 * mx + math.log(np.sum(np.exp(2 * (a - mx))))
    return log_mean, log_var


def sample_rupture_times(log_lam: np.ndarray, n: int, rng: np.random.Generator,
                         block_numbers: int = 1 << 22) -> tuple[np.ndarray, float]:
    """n realisations of the total rupture time, returned scaled as (T / e^M, M) with
    M = max(-log Lambda) so that nothing overflows; T = 0 if every level avalanches."""
    if log_lam.size == 0:
        return np.zeros(n), 0.0
    a = -log_lam
    M = float(np.max(a))
    inv = np.exp(a - M)  # 1 / Lambda_k in units of e^M
    L = inv.size
    out = np.empty(n)
    per = max(1, block_numbers // L)
    for i in range(0, n, per):
        m = min(per, n - i)
        out[i:i + m] = rng.standard_exponential((m, L)) @ inv
    return out, M
