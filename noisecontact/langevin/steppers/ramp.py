"""First-rupture kernels under a loading ramp (`protocol: ramp`, docs/ramps.md).

The load moves every step inside the kernel: at step k (model time t = k dt) the reduced
load is s = s0 + vs t (vs = d(P/Pc)/dt in model time units), and the landscape
coefficients are c(s) = A + s (B + s C) - every geometry's power-sum coefficients are
quadratic in s (the P^2 and P a^2 terms of eqs. 1, 9, 11), so (A, B, C) represent them
exactly (`ramp_coefficients`).  The absorbing point moves with the barrier top,
b(s) = absorb_at x1(s), read from a table uniform in s (linear interpolation).

One trajectory per lane at a time (a lane whose pull ended takes the next one; each lane
its own xoshiro stream), each run from the well x2(s0) until it ruptures (q <= b(s)) or the
load reaches Pc (s = 1: mechanical rupture, `at_pc`).  The steps are those of the clamp steppers:
`overdamped.guarded_step` (Euler or Heun with the curvature guard; model 0 in x, model 1 in
y = x^2/2 for `contact_overdamped`, with the Brownian-bridge kill and the exact reflection at
a wall) and `underdamped.step` (BAOAB with its guard and elastic wall).  The coefficients of
a step are those at its midpoint load.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..rng import next_double, normal, normal_finish, ziggurat_fast
from . import FASTMATH
from .overdamped import QMAX, guarded_step
from .underdamped import step as underdamped_step


def ramp_coefficients(landscape) -> np.ndarray:
    """(3, 5) array (A, B, C) with coefficients(s) = A + s B + s^2 C for every s (exact: the
    coefficients are quadratic in s; checked at s = 0.3, 0.7 to rounding)."""
    s = np.array([0.0, 0.5, 1.0])
    c0, ch, c1 = landscape.coefficients(s)
    A = c0
    C = 2.0 * (c1 - 2.0 * ch + c0)
    B = c1 - c0 - C
    out = np.stack([A, B, C])
    for t in (0.3, 0.7):
        want = landscape.coefficients(np.array([t]))[0]
        got = A + t * (B + t * C)
        if not np.allclose(got, want, rtol=1e-12, atol=1e-14):
            raise ValueError(f"{landscape.geometry}: coefficients are not quadratic in P/Pc")
    return out


@nb.njit(inline="always")
def _coeffs(abc, s):
    a, b, c = abc[0], abc[1], abc[2]
    return (a[0] + s * (b[0] + s * c[0]), a[1] + s * (b[1] + s * c[1]), a[2] + s * (b[2] + s * c[2]),
            a[3] + s * (b[3] + s * c[3]), a[4] + s * (b[4] + s * c[4]))


@nb.njit(inline="always")
def _absorb(btab, s0, inv_ds, s):
    f = (s - s0) * inv_ds
    n = btab.size - 1
    if f <= 0.0:
        return btab[0]
    if f >= n:
        return btab[n]
    j = int(f)
    w = f - j
    return btab[j] + w * (btab[j + 1] - btab[j])


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_overdamped(model, scheme, state, abc, ito, q0, s0, vs, btab, qw, beta, dt, n_max, bridge, theta,
                   out_t, out_s, out_pc):
    """Overdamped walkers (model 0: x, 1: y) under the ramp; out_t (model time units), out_s
    (reduced load at rupture) and out_pc (1: reached Pc) per trajectory.  n_max steps take the
    load to Pc.  Lanes are swept together (one step of every live lane per sweep); a lane
    whose pull ended takes the next trajectory.  Returns the trajectory-steps done."""
    L = state.shape[1]
    n = out_t.size
    sig = math.sqrt(2.0 * dt / beta)
    inv_ddt = beta / dt
    ito_beta = ito / beta
    inv_ds = (btab.size - 1) / (1.0 - s0)
    q = np.full(L, q0)
    age = np.zeros(L, dtype=np.int64)
    traj = np.full(L, -1, dtype=np.int64)
    started = 0
    for l in range(L):
        if started < n:
            traj[l] = started
            started += 1
    active = started
    steps = 0
    while active > 0:
        for l in range(L):
            i = traj[l]
            if i < 0:
                continue
            k = age[l]
            qo = q[l]
            s = s0 + vs * (k + 0.5) * dt
            c5, c3, c2, c1, cm = _coeffs(abc, s)
            b = _absorb(btab, s0, inv_ds, s0 + vs * (k + 1) * dt)
            r, z, slow = ziggurat_fast(state, l)  # = rng.normal, its common path inlined
            if slow:
                z = normal_finish(state, l, r)
            qn = guarded_step(model, scheme, qo, z, c5, c3, c2, c1, cm, ito_beta, 0.5 * b, dt, sig, theta)
            if (qw - qo) * (qw - qn) * inv_ddt < QMAX:  # exact reflection (overdamped.run_chunk)
                u = next_double(state, l)
                d = qn - qo
                m = 0.5 * (qo + qn + math.sqrt(d * d - 2.0 * sig * sig * math.log1p(-u)))
                qn = qn - max(0.0, m - qw)
            k += 1
            hit = qn <= b
            if not hit and bridge:
                qq = (qo - b) * (qn - b) * inv_ddt
                if qq < QMAX:
                    hit = next_double(state, l) < math.exp(-qq)
            q[l] = qn
            age[l] = k
            if hit or k >= n_max:
                steps += k
                if hit:
                    out_t[i] = (k - 0.5) * dt
                    out_s[i] = min(s0 + vs * (k - 0.5) * dt, 1.0)
                    out_pc[i] = 0
                else:
                    out_t[i] = (1.0 - s0) / vs
                    out_s[i] = 1.0
                    out_pc[i] = 1
                q[l] = q0
                age[l] = 0
                if started < n:
                    traj[l] = started
                    started += 1
                else:
                    traj[l] = -1
                    active -= 1
    return steps


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_underdamped(state, abc, x0, s0, vs, btab, xw, beta, eps, dt, n_max, theta, out_t, out_s, out_pc):
    """Underdamped (BAOAB) walkers under the ramp, started at x0 with a Maxwell velocity;
    outputs as `run_overdamped` (ruptures dated at the end of the step)."""
    L = state.shape[1]
    n = out_t.size
    hh = 0.5 * dt
    hk = hh / eps
    h2e = dt * dt / eps
    cfr = math.exp(-dt / eps)
    sv = math.sqrt(max(0.0, 1.0 - cfr * cfr) / (beta * eps))
    v_th = math.sqrt(1.0 / (beta * eps))
    inv_ds = (btab.size - 1) / (1.0 - s0)
    steps = 0
    for l in range(L):
        i = l
        while i < n:
            x = x0
            v = v_th * normal(state, l)
            k = 0
            hit = False
            while k < n_max:
                s = s0 + vs * (k + 0.5) * dt
                c5, c3, c2, c1, cm = _coeffs(abc, s)
                b = _absorb(btab, s0, inv_ds, s0 + vs * (k + 1) * dt)
                r, z, slow = ziggurat_fast(state, l)  # = rng.normal, its common path inlined
                if slow:
                    z = normal_finish(state, l, r)
                x, v = underdamped_step(x, v, z, c5, c3, c2, c1, cm, 0.5 * b, hk, h2e, theta, hh, cfr, sv, xw)
                k += 1
                if x <= b:
                    hit = True
                    break
            steps += k
            if hit:
                out_t[i] = k * dt
                out_s[i] = min(s0 + vs * k * dt, 1.0)
                out_pc[i] = 0
            else:
                out_t[i] = (1.0 - s0) / vs
                out_s[i] = 1.0
                out_pc[i] = 1
            i += L
    return steps
