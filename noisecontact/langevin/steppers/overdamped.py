"""Overdamped first-passage kernel (additive noise), lane-parallel, one batch per call.

Models (all dimensionless, Landscape units; docs/physics.md "Units and dimensionless scales"):

* model 0, `overdamped` (the a-coordinate Smoluchowski dynamics behind eq. 2):
      dx = -u'(x) dt + sqrt(2/beta) dW,     time unit tau0 = gamma a0^2 / U_b.
* model 1, `contact_overdamped` (eq. A4 without inertia, friction zeta(a) = m a / c_f,
  Stratonovich, docs/physics.md "Stratonovich, not Ito"), written in y = x^2/2 where
  the noise is additive:
      dy = [-u'(x) + ito / (beta x^2)] dt + sqrt(2/beta_c) dW,   x = sqrt(2 y),
  time unit tau_c = (m a0 / c_f) a0^2 / U_b; ito = 1 adds the Ito-reading drift
  (the x-space Ito SDE dx = -u'/x dt + sigma/x dW), ito = 0 is the Stratonovich default.

Scheme: scheme 0 Euler-Maruyama, scheme 1 stochastic Heun (predictor-corrector with the
same Gaussian: weak order 2 for additive noise, Kloeden & Platen sec. 15.1).

Step guard: the drift increment is divided by 1 + max(0, dt k(q) - theta), k the local
curvature of the potential (u'' or u''/x in y).  It is exactly 1 wherever dt k < theta
(everywhere a walker normally goes: dt k ~ 0.01-0.03 there), and turns the step into
a linearly implicit (Rosenbrock) one on the stiff a^5 wall under strong noise, where an
explicit step would overshoot and blow up.

Discrete monitoring: with `bridge`, a walker that stays above b over a step is killed
with the Brownian-bridge crossing probability exp(-(q_n - b)(q_{n+1} - b) / (D dt)),
D = 1/beta (exact for Brownian motion with constant drift across the step).  Crossings
are dated at the middle of the step.

Reflecting wall (the flat punch; q_wall = inf otherwise): a walker near the wall takes
the exact reflected step for constant drift, X = Y - max(0, M - q_wall) with Y the free
endpoint and M the maximum of the Brownian bridge from q_n to Y, sampled exactly as
(q_n + Y + sqrt((Y - q_n)^2 - 2 sigma^2 dt ln U)) / 2 (Lepingle 1995).  A plain mirror
step is biased by several percent for the punch, whose well is the wall (a boundary
layer of width 1/(beta |u'(1)|)).

Walkers start at q0 (the well, x2), are absorbed at b and right-censored after n_max
steps.  Lanes refill with new
trajectories until n_traj have been started; every started trajectory is finished.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ...contact import power_sum
from ...contact.power_sum import reduced_curvature
from ..rng import normal_finish, next_double, ziggurat_fast
from . import FASTMATH
from .lanes import IDLE_AGE, UNBOUNDED, compact_lanes, new_lane_state, refill_lane, restore_lanes, save_lanes

QMAX = 23.0  # bridge kill probabilities below e^-23 (1e-10) are not drawn


# Step functions.  `model` and `scheme` are arguments, but every call site passes them
# as literals (run_batch branches once, outside the lane loop, and `guarded_step` once,
# at its top), so after inlining each (model, scheme) compiles to its own branch-free
# code.  model 0: q = x; model 1: q = y = x^2/2 (x = sqrt(2 y), Ito drift ito_beta / x^2,
# ito_beta = 0 for the Stratonovich reading); scheme 0 Euler-Maruyama, 1 Heun.
# The sweep's drift takes 1/x^2 as one division and the guarded step as (1/x)^2 (the
# two readings of `power_sum`; they have always differed so, see there).


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _coordinate(model, q, qmin):
    """x from the kernel coordinate q (x itself, or y = x^2/2), floored at qmin."""
    if model == 0:
        return max(q, qmin)
    return math.sqrt(2.0 * max(q, qmin))


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _drift(model, q, c5, c3, c2, c1, cm, ito_beta, qmin):
    """dq/dt without noise: -u'(x), in y with the Ito term ito_beta / x^2."""
    x = _coordinate(model, q, qmin)
    f = -power_sum.du(x, c5, c3, c2, c1, cm)
    if model == 0:
        return f
    return f + ito_beta * (1.0 / (x * x))


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _drift_curvature(model, q, c5, c3, c2, c1, cm, ito_beta, qmin):
    """(drift, k): k = d(-drift)/dq, the local curvature the step guard reads."""
    x = _coordinate(model, q, qmin)
    du, d2u = power_sum.du_d2u_inv(x, c5, c3, c2, c1, cm)
    if model == 0:
        return -du, d2u
    ix = 1.0 / x
    ix2 = ix * ix
    return -du + ito_beta * ix2, d2u * ix + 2.0 * ito_beta * ix2 * ix2


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _fast_step(model, q, z, c5, c3, c2, c1, cm, ito_beta, qmin, dt, sig, w1, w2):
    """Branch-free step for the sweep: Euler (w1, w2) = (1, 0), Heun (1/2, 1/2);
    returns (q_next, q_predictor)."""
    f = _drift(model, q, c5, c3, c2, c1, cm, ito_beta, qmin)
    noise = sig * z
    qp = q + f * dt + noise
    f2 = _drift(model, qp, c5, c3, c2, c1, cm, ito_beta, qmin)
    return q + (w1 * f + w2 * f2) * dt + noise, qp


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _guarded(model, scheme, q, z, c5, c3, c2, c1, cm, ito_beta, qmin, dt, sig, theta):
    f, k = _drift_curvature(model, q, c5, c3, c2, c1, cm, ito_beta, qmin)
    g = 1.0 / (1.0 + max(0.0, dt * k - theta))
    noise = sig * z
    qn = q + g * f * dt + noise
    if scheme == 0:
        return qn
    f2, k2 = _drift_curvature(model, qn, c5, c3, c2, c1, cm, ito_beta, qmin)
    g2 = 1.0 / (1.0 + max(0.0, dt * k2 - theta))
    return q + 0.5 * (g * f + g2 * f2) * dt + noise


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def guarded_step(model, scheme, q, z, c5, c3, c2, c1, cm, ito_beta, qmin, dt, sig, theta):
    """One step with the curvature guard (the drift divided by 1 + max(0, dt k - theta)):
    q_next.  Agrees with the sweep's fast step to rounding wherever dt k <= theta.  Used
    by the rare pass of `run_batch` and by AMS."""
    if model == 0:
        if scheme == 0:
            return _guarded(0, 0, q, z, c5, c3, c2, c1, cm, ito_beta, qmin, dt, sig, theta)
        return _guarded(0, 1, q, z, c5, c3, c2, c1, cm, ito_beta, qmin, dt, sig, theta)
    if scheme == 0:
        return _guarded(1, 0, q, z, c5, c3, c2, c1, cm, ito_beta, qmin, dt, sig, theta)
    return _guarded(1, 1, q, z, c5, c3, c2, c1, cm, ito_beta, qmin, dt, sig, theta)


def guard_threshold(c, model: int, ito_beta: float, dt: float, theta: float, x_from: float,
                    x_to: float) -> float:
    """q_hi: below it (and above the barrier region) dt k(q) < theta, so the guard is
    inactive and the fast step is exact.  Scans a fine grid from x_from (the barrier top)
    outward; conservative (returns the last grid point before dt k >= 0.9 theta)."""
    if not math.isfinite(theta):
        return math.inf
    x = np.geomspace(x_from, x_to, 8193)
    k = reduced_curvature(c, x)
    if model == 1:
        k = k / x + 2.0 * ito_beta / x**4
    bad = np.flatnonzero(dt * k >= 0.9 * theta)
    xh = x[max(bad[0] - 1, 0)] if bad.size else x_to
    return float(xh if model == 0 else 0.5 * xh * xh)


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _sweep(model, state, q, qo, raw, flag, age, Le, c5, c3, c2, c1, cm, ito_beta, qmin, dt, sig, w1,
           w2, b, qw, inv_ddt, n_max, bridge, q_hi):
    """One vectorised sweep over lanes [0, Le) (RNG + fast step + flags); returns the
    flag count.  Called with a literal model, so the lane loop has no model branch."""
    nflag = 0
    for l in range(Le):
        r, z, slow = ziggurat_fast(state, l)
        raw[l] = r
        x = q[l]
        qo[l] = x
        xn, xp = _fast_step(model, x, z, c5, c3, c2, c1, cm, ito_beta, qmin, dt, sig, w1, w2)
        a = age[l] + 1
        age[l] = a
        qq = (x - b) * (xn - b) * inv_ddt
        ww = (qw - x) * (qw - xn) * inv_ddt  # inf without a wall
        fl = (slow | (xn <= b) | (a >= n_max) | (bridge & (qq < QMAX)) | (ww < QMAX)
              | (max(x, xp) > q_hi))
        flag[l] = fl
        nflag += fl
        q[l] = xn
    return nflag


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_chunk(model, scheme, state, c, ito, q0, b, qw, beta, dt, n_max, n_traj, bridge, theta,
              q_hi, out_t, out_cens, fields, age_s, traj_s, ctl, budget):
    """`run_batch` in bounded pieces: sweeps lanes until the batch is done or `budget`
    lane-steps (swept lanes, idle ones included) have been spent, then returns the
    trajectory-steps done in this call.  The walkers' state between calls lives in
    `fields` ((1, L) float64), `age_s`, `traj_s` ((L,) int64) and `ctl` (int64:
    initialised, started, active, swept width; zeros = a fresh batch), the generator in
    `state`: calling again continues the same chain, so any sequence of budgets gives
    the numbers of one `run_batch` call bit for bit.  The batch is finished when
    ctl[2] (active lanes) is 0.  The hot loop works on local copies (the code LLVM
    sees is that of a single call)."""
    L = state.shape[1]
    c5, c3, c2, c1, cm = c[0], c[1], c[2], c[3], c[4]
    ito_beta = ito / beta
    qmin = 0.5 * b
    w1, w2 = (1.0, 0.0) if scheme == 0 else (0.5, 0.5)
    sig = math.sqrt(2.0 * dt / beta)
    inv_ddt = beta / dt
    never = IDLE_AGE
    flds = np.full((1, L), q0)  # per-lane values that move with a lane (compact_lanes)
    q = flds[0]
    qo = np.empty(L)
    age = np.zeros(L, dtype=np.int64)
    traj = np.full(L, -1, dtype=np.int64)
    raw = np.empty(L, dtype=np.uint64)
    flag = np.zeros(L, dtype=np.uint8)
    if ctl[0] == 0:
        started = 0
        for l in range(L):
            if started < n_traj:
                traj[l] = started
                started += 1
        active = started
        Le = L  # lanes [0, Le) are swept; compaction keeps the live ones in front
        for l in range(L):
            if traj[l] < 0:
                age[l] = -never
    else:
        started, active, Le = restore_lanes(flds, age, traj, fields, age_s, traj_s, ctl)
    steps = 0
    work = 0
    while active > 0:
        if work >= budget:
            break
        # the vectorised sweep (RNG + step + flags); the model branch sits outside the lane loop
        if model == 0:
            nflag = _sweep(0, state, q, qo, raw, flag, age, Le, c5, c3, c2, c1, cm, ito_beta, qmin, dt,
                           sig, w1, w2, b, qw, inv_ddt, n_max, bridge, q_hi)
        else:
            nflag = _sweep(1, state, q, qo, raw, flag, age, Le, c5, c3, c2, c1, cm, ito_beta, qmin, dt,
                           sig, w1, w2, b, qw, inv_ddt, n_max, bridge, q_hi)
        steps += active
        work += Le
        if nflag == 0:
            continue
        for l in range(Le):  # rare: exact Gaussian tails, absorption, refill
            if flag[l] == 0:
                continue
            if traj[l] < 0:  # idle lane: keep it harmless
                q[l] = q0
                age[l] = -never
                continue
            xo_l = qo[l]
            z = normal_finish(state, l, raw[l])  # the sweep's z, or its exact tail
            # the guarded step: the fast one (to rounding) wherever the guard is inactive
            xn = guarded_step(model, scheme, xo_l, z, c5, c3, c2, c1, cm, ito_beta, qmin, dt, sig, theta)
            q[l] = xn
            if (qw - xo_l) * (qw - xn) * inv_ddt < QMAX:
                # exact reflection for a constant drift over the step (Skorokhod map of
                # the free path): X = Y - max(0, M - qw), M the maximum of the Brownian
                # bridge from xo to the free endpoint Y, sampled exactly
                u = next_double(state, l)
                d = xn - xo_l
                m = 0.5 * (xo_l + xn + math.sqrt(d * d - 2.0 * sig * sig * math.log1p(-u)))
                xn = xn - max(0.0, m - qw)
                q[l] = xn
            hit = xn <= b
            if not hit and bridge:
                qq = (xo_l - b) * (xn - b) * inv_ddt
                if qq < QMAX:
                    hit = next_double(state, l) < math.exp(-qq)
            done = hit or age[l] >= n_max
            if done:
                i = traj[l]
                if hit:
                    out_t[i] = (age[l] - 0.5) * dt
                    out_cens[i] = 0
                else:
                    out_t[i] = age[l] * dt
                    out_cens[i] = 1
                q[l] = q0
                started, idled = refill_lane(l, traj, age, started, n_traj)
                active -= idled
        # compaction: when at most half the swept lanes live, move them to the front
        if active > 0 and active * 2 <= Le and Le > 8:
            Le = compact_lanes(state, traj, age, flds, Le)
    save_lanes(fields, age_s, traj_s, ctl, flds, age, traj, started, active, Le)
    return steps


#: rows of `fields` a chunked overdamped batch keeps per lane (the coordinate q)
N_FIELDS = 1


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_batch(model, scheme, state, c, ito, q0, b, qw, beta, dt, n_max, n_traj, bridge, theta,
              q_hi, out_t, out_cens):
    """Run n_traj trajectories to absorption or censoring; return trajectory-steps done.

    model (0: x, 1: y) selects one of two vectorised sweeps (the branch is outside the
    lane loop); scheme (0: Euler, 1: Heun) enters the sweep as arithmetic weights (one
    cached kernel for all cases; Euler pays for an unused second drift evaluation) and
    selects the exact guarded step in the rare pass.

    state: (4, L) lane generators (advanced in place).  out_t[i] (time units of the
    model) and out_cens[i] (1 if censored at n_max steps) for trajectory i.  One
    `run_chunk` call with an unbounded budget.
    """
    L = state.shape[1]
    fields, age, traj, ctl = new_lane_state(N_FIELDS, L)
    return run_chunk(model, scheme, state, c, ito, q0, b, qw, beta, dt, n_max, n_traj, bridge, theta,
                     q_hi, out_t, out_cens, fields, age, traj, ctl, UNBOUNDED)


def kernel(model: int, scheme: int):
    """The batch runner for one (model, scheme): (state, c, ito, q0, b, qw, beta, dt, n_max,
    n_traj, bridge, theta, q_hi, out_t, out_cens) -> trajectory-steps."""
    def run(*args):
        return run_batch(model, scheme, *args)
    return run


KERNELS = {(m, s): kernel(m, s) for m in (0, 1) for s in (0, 1)}


def chunk_kernel(model: int, scheme: int):
    """The chunked runner for one (model, scheme): `kernel`'s arguments, then (fields,
    age, traj, ctl, budget) -> trajectory-steps of this call (see `run_chunk`)."""
    def run(*args):
        return run_chunk(model, scheme, *args)
    return run


CHUNK_KERNELS = {(m, s): chunk_kernel(m, s) for m in (0, 1) for s in (0, 1)}
