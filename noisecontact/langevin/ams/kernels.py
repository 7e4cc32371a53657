"""numba kernels of AMS: the flux run (samples interface entries and cycle times) and
one AMS run (estimates p = P(absorbed before A | Sigma entry)); the method is described
in `langevin/ams/__init__.py`.

Kernel interface: one step of a walker of stepper family `fam` (`models.Stepper`: 0
additive overdamped in q, the engine's `steppers.overdamped` step `step` with its
Brownian bridge; 1 underdamped BAOAB `steppers.underdamped.step`; 2 the inertial
contact model `steppers.contact.step`) with parameters `p` (`params.AMSParams`), on lane
0 of the xoshiro state; returns (q', v', absorbed).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ...contact import power_sum
from ..rng import next_double, normal
from ..steppers import FASTMATH
from ..steppers import contact as ct
from ..steppers import overdamped as od
from ..steppers import underdamped as ud
from .levels import select_level
from .params import SCORE_ENERGY_UNDERDAMPED, SCORE_POSITION, SCORE_PROJECTED

QMAX = od.QMAX


#: the projected score stays below 1 until the walker is actually absorbed
_ZCAP = 0.999


@nb.njit(inline="always", error_model="numpy", fastmath=FASTMATH)
def score(q, v, p, q0, den):
    """Reaction coordinate in [0, 1]: position (q0 - q) / (q0 - b); with an energy score
    (p.score = SCORE_ENERGY_*), on the well side x >= x1 it is z_b min(1, (H - u2) / du),
    H = u(x) + kinetic energy the mechanical energy and z_b the position score of the
    barrier top, so that slow energy diffusion (weak friction) is what the levels track;
    with the projected score (contact, SCORE_PROJECTED) it is the position score of
    x + p / x (p the momentum v), capped at _ZCAP below 1 (only absorption scores 1)."""
    sp = (q0 - q) / den
    # contact, projected position: in eq. A4's units the momentum p decays at rate x / mu
    # and carries the walker p / x further before friction stops it
    if p.score == SCORE_PROJECTED:
        return min((q0 - q - v / max(q, p.qmin)) / den, _ZCAP)
    if p.score == SCORE_POSITION or q < p.x1:
        return sp
    x = q
    u = power_sum.u(x, p.c[0], p.c[1], p.c[2], p.c[3], p.c[4])
    if p.score == SCORE_ENERGY_UNDERDAMPED:
        kin = 0.5 * p.eps * v * v
    else:  # contact: momentum v = mu(x) x', kinetic energy v^2 / (2 mu)
        kin = 0.5 * v * v / ct.effective_mass(max(x, p.qmin), p.e, p.eps)
    e = (u + kin - p.u2) / p.du
    return p.zb * min(1.0, max(0.0, e))


@nb.njit(inline="always", error_model="numpy", fastmath=FASTMATH)
def one_step(fam, step, q, v, st, p):
    """Family 0: the engine's guarded overdamped step (`steppers.overdamped.guarded_step`,
    `step` = 2 * model + scheme; model 0 = x, 1 = y; scheme 0 = Euler, 1 = Heun), which
    agrees with its fast step to rounding wherever the guard is inactive, then the engine's exact
    reflection at a wall (Lepingle) and Brownian-bridge absorption, in the same order
    as the slow path of `steppers.overdamped.run_batch`.  Family 1: BAOAB
    (`steppers.underdamped.step`), family 2: `steppers.contact.step`, absorbed when x <= b."""
    z = normal(st, 0)
    c5, c3, c2, c1, cm = p.c[0], p.c[1], p.c[2], p.c[3], p.c[4]
    b = p.b
    if fam == 0:
        qw = p.qw
        idd = p.beta_over_dt
        sig = p.sig
        ito, qmin, dt, th = p.ito_beta, p.qmin, p.dt, p.theta
        if step == 1:
            qn = od.guarded_step(0, 1, q, z, c5, c3, c2, c1, cm, ito, qmin, dt, sig, th)
        elif step == 3:
            qn = od.guarded_step(1, 1, q, z, c5, c3, c2, c1, cm, ito, qmin, dt, sig, th)
        elif step == 0:
            qn = od.guarded_step(0, 0, q, z, c5, c3, c2, c1, cm, ito, qmin, dt, sig, th)
        else:
            qn = od.guarded_step(1, 0, q, z, c5, c3, c2, c1, cm, ito, qmin, dt, sig, th)
        if (qw - q) * (qw - qn) * idd < QMAX:
            u = next_double(st, 0)
            d = qn - q
            mm = 0.5 * (q + qn + math.sqrt(d * d - 2.0 * sig * sig * math.log1p(-u)))
            qn = qn - max(0.0, mm - qw)
        hit = qn <= b
        if not hit and p.bridge:
            qq = (q - b) * (qn - b) * idd
            if qq < QMAX:
                hit = next_double(st, 0) < math.exp(-qq)
        return qn, 0.0, hit
    if fam == 1:
        xn, vn = ud.step(q, v, z, c5, c3, c2, c1, cm, p.qmin, p.hk, p.h2e, p.theta,
                          p.hh, p.cfr, p.sv, p.qw)
        return xn, vn, xn <= b
    # family 2, the inertial contact model: the step of steppers.contact.run_batch
    xx, pp = ct.step(q, v, z, p.c, p.e, p.eps, p.qmin, p.hh,
                     p.dt, p.theta, p.beta, p.qw)
    return xx, pp, xx <= b


#: length of the `fs` array of `flux_chunk` (the flux walker between calls)
FLUX_STATE = 16


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def flux_chunk(fam, step, p, q0, zA, z1, n_cycles, max_steps, st, ent_q, ent_v, out, fs, budget):
    """`flux_run` in bounded calls: at most `budget` steps per call; the walker and the
    counters live in `fs` (float64, FLUX_STATE; zeros = not started) between calls, so
    any sequence of calls samples the chain of one `flux_run` call bit for bit.  `out`
    holds the counts so far after every call.  Returns True once finished."""
    b = p.b
    den = q0 - b
    vth = p.vth
    if fs[15] == 0.0:
        q = q0
        v = vth * normal(st, 0) if fam >= 1 else 0.0
        in_a = True
        phase = 0
        t = 0
        cyc0 = 0
        steps = 0
        n_ent = 0
        n_fail = 0
        fail_steps = 0
        n_succ = 0
        succ_steps = 0
        t0_steps = 0
        n_t0 = 0
    else:  # counters are integers below 2^53: exact in float64
        q = fs[0]
        v = fs[1]
        in_a = fs[2] != 0.0
        phase = np.int64(fs[3])
        t = np.int64(fs[4])
        cyc0 = np.int64(fs[5])
        steps = np.int64(fs[6])
        n_ent = np.int64(fs[7])
        n_fail = np.int64(fs[8])
        fail_steps = np.int64(fs[9])
        n_succ = np.int64(fs[10])
        succ_steps = np.int64(fs[11])
        t0_steps = np.int64(fs[12])
        n_t0 = np.int64(fs[13])
    k = 0
    while n_ent < n_cycles and steps < max_steps:
        if k >= budget:
            break
        k += 1
        q, v, hit = one_step(fam, step, q, v, st, p)
        steps += 1
        t += 1
        if hit:
            if phase == 1:
                n_succ += 1
                succ_steps += t - cyc0
            q = q0
            v = vth * normal(st, 0) if fam >= 1 else 0.0
            in_a = True
            phase = 0
            t = 0
            continue
        sc = score(q, v, p, q0, den)
        if sc <= zA:
            in_a = True
        elif in_a and sc >= z1:
            if phase == 0:
                t0_steps += t
                n_t0 += 1
                phase = 1
            else:
                n_fail += 1
                fail_steps += t - cyc0
            cyc0 = t
            ent_q[n_ent] = q
            ent_v[n_ent] = v
            n_ent += 1
            in_a = False
    fs[0] = q
    fs[1] = v
    fs[2] = 1.0 if in_a else 0.0
    fs[3] = phase
    fs[4] = t
    fs[5] = cyc0
    fs[6] = steps
    fs[7] = n_ent
    fs[8] = n_fail
    fs[9] = fail_steps
    fs[10] = n_succ
    fs[11] = succ_steps
    fs[12] = t0_steps
    fs[13] = n_t0
    fs[15] = 1.0
    out[0] = n_fail
    out[1] = fail_steps
    out[2] = n_succ
    out[3] = t0_steps
    out[4] = n_t0
    out[5] = steps
    out[6] = n_ent
    out[7] = succ_steps
    return not (n_ent < n_cycles and steps < max_steps)


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def flux_run(fam, step, p, q0, zA, z1, n_cycles, max_steps, st, ent_q, ent_v, out):
    """Sample Sigma entries.  out: [n_fail, fail_steps, n_success, t0_steps, n_t0, steps,
    n_entries, success_steps] (floats).  Stops after n_cycles entries or max_steps.
    One `flux_chunk` call with an unbounded budget."""
    fs = np.zeros(FLUX_STATE)
    flux_chunk(fam, step, p, q0, zA, z1, n_cycles, max_steps, st, ent_q, ent_v, out, fs, np.int64(1) << np.int64(62))


@nb.njit(inline="always", error_model="numpy", fastmath=FASTMATH)
def simulate(i, fam, step, p, q0, den, zA, st, rq, rv, rs, ra, nrec, mx, max_steps, steps0):
    """Continue particle i from its last record until A or absorption.
    Returns (steps used, code): code 0 done, 1 record buffer full, 2 step budget."""
    cap = rq.shape[1]
    j = nrec[i] - 1
    q = rq[i, j]
    v = rv[i, j]
    a = ra[i, j]
    m = rs[i, j]
    n = 0
    while True:
        q, v, hit = one_step(fam, step, q, v, st, p)
        a += 1
        n += 1
        if hit:
            j += 1
            if j >= cap:
                return n, 1
            rq[i, j] = q
            rv[i, j] = v
            rs[i, j] = 1.0
            ra[i, j] = a
            nrec[i] = j + 1
            mx[i] = 1.0
            return n, 0
        sc = score(q, v, p, q0, den)
        if sc > m:
            if sc >= 1.0:  # rounding at b: absorbed
                sc = 1.0
            j += 1
            if j >= cap:
                return n, 1
            m = sc
            rq[i, j] = q
            rv[i, j] = v
            rs[i, j] = sc
            ra[i, j] = a
            nrec[i] = j + 1
            if sc >= 1.0:
                mx[i] = 1.0
                return n, 0
        elif sc <= zA:
            mx[i] = m
            return n, 0
        if steps0 + n >= max_steps:
            mx[i] = m
            return n, 2


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def ams_run(fam, step, p, q0, zA, N, k, ent_q, ent_v, n_ent, max_steps, max_iter, st,
            rq, rv, rs, ra, nrec, mx, out):
    """One AMS run for p = P(absorbed before A | Sigma entry).
    out: [log_w, n_absorbed, iterations, steps, mean age of absorbed (steps), code]."""
    b = p.b
    den = q0 - b
    steps = 0
    code = 0
    for i in range(N):
        # i.i.d. starts drawn uniformly from the recorded entries: the setting in which
        # the estimator is proven unbiased (for the mean of p over the entry law) and the
        # idealised variance `ideal_se` is a lower bound
        e = min(int(next_double(st, 0) * n_ent), n_ent - 1)
        q = ent_q[e]
        rq[i, 0] = q
        rv[i, 0] = ent_v[e]
        rs[i, 0] = score(q, ent_v[e], p, q0, den)
        ra[i, 0] = 0
        nrec[i] = 1
        n, code = simulate(i, fam, step, p, q0, den, zA, st, rq, rv, rs, ra, nrec, mx,
                            max_steps, steps)
        steps += n
        if code != 0:
            out[3] = steps
            out[5] = code
            return
    log_w = 0.0
    iters = 0
    srt = np.empty(N)
    surv = np.empty(N, dtype=np.int64)
    while True:
        Z, ns = select_level(mx, k, srt, surv)
        if Z >= 1.0:
            break
        if ns == 0:  # extinction: every particle at the same level
            log_w = -np.inf
            break
        log_w += math.log1p(-(N - ns) / N)
        iters += 1
        for i in range(N):
            if mx[i] > Z:
                continue
            s = surv[min(int(next_double(st, 0) * ns), ns - 1)]
            j = 0
            while rs[s, j] <= Z:
                j += 1
            for r in range(j + 1):
                rq[i, r] = rq[s, r]
                rv[i, r] = rv[s, r]
                rs[i, r] = rs[s, r]
                ra[i, r] = ra[s, r]
            nrec[i] = j + 1
            if rs[s, j] >= 1.0:
                mx[i] = 1.0
                continue
            n, code = simulate(i, fam, step, p, q0, den, zA, st, rq, rv, rs, ra, nrec, mx,
                                max_steps, steps)
            steps += n
            if code != 0:
                out[2] = iters
                out[3] = steps
                out[5] = code
                return
        if iters >= max_iter:
            code = 3
            break
    n_abs = 0
    age = 0.0
    for i in range(N):
        if mx[i] >= 1.0:
            n_abs += 1
            age += ra[i, nrec[i] - 1]
    out[0] = log_w
    out[1] = n_abs
    out[2] = iters
    out[3] = steps
    out[4] = age / n_abs if n_abs > 0 else 0.0
    out[5] = code


# ----------------------------------------------------------------------------------
# one grid row


def _family(model: str) -> int:
    if model in ("overdamped", "contact_overdamped"):
        return 0
    if model == "underdamped":
        return 1
    if model == "contact":
        return 2
