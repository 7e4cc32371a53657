"""numba kernels of AMS: replicas (a flux run, then an AMS run) stepped many at a time in
lanes; the method is described in `langevin/ams/__init__.py`.

Lanes (`run_lanes`): each lane runs one replica at a time on its own xoshiro stream (the
stream of that replica, `driver.replica_stream`), through the same chain as a replica
run alone: the flux run (one walker restarted at x2 after each absorption, sampling
Sigma entries and cycle times) and the AMS run (N particles from i.i.d. entries, then
the level iterations with their branched particles), in the same order and with the
same random draws.  A lane that finishes its replica takes the next one of the call.
So a replica's numbers depend on its stream alone - not on the lanes, the other
replicas, the kernel-call budgets or the worker that ran it - and the lanes only change
how fast they come out.

Each sweep draws one exact normal per lane (the vectorised ziggurat, then the ~1.5% of
slow-path draws finished on their lanes), then makes one branch-free pass over the lanes
(one step of the lane's walker, its score, and a flag for anything that is not a plain
step: a wall or bridge draw, absorption, a Sigma entry (flux run), a new running maximum
or a return to A (AMS), the step budget); the flagged lanes then take their event, one
at a time (a record inline, anything else `_event`: the state machine of one replica).

Step interface: one step of a walker of stepper family `fam` (`models.Stepper`: 0
additive overdamped in q, the engine's `steppers.overdamped` guarded step `step` with its
Brownian bridge; 1 underdamped BAOAB `steppers.underdamped.step`; 2 the inertial contact
model `steppers.contact.step`) with parameters `p` (`params.AMSParams`): one `_step_*`
function per (family, step), one lane kernel per (family, step, score) (`LANE_KERNELS`).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ...contact import power_sum
from ..rng import next_double, normal, normal_finish, took_slow_path, ziggurat_fast
from ..steppers import FASTMATH
from ..steppers import contact as ct
from ..steppers import overdamped as od
from ..steppers import underdamped as ud
from .levels import select_level
from .params import SCORE_ENERGY_CONTACT, SCORE_ENERGY_UNDERDAMPED, SCORE_POSITION, SCORE_PROJECTED

QMAX = od.QMAX

#: the AMS kernels compile with IEEE arithmetic (no fast-math): the vectorised sweep, the
#: scalar event path (`_finish`, `score`) and a scalar reference of the one-replica
#: algorithm then give the same bits for the same step, so a replica's numbers depend on
#: its stream only, not on its lane (with reassociation LLVM rounded the loop-invariant
#: factors of the underdamped step differently in the sweep and in the scalar code)
EXACT_MATH = False

#: the lane kernels and the event functions they call compile without numba's reference
#: counting (`_nrt=False`; they allocate nothing: every array, scratch included, comes
#: from `new_replica_lanes`).  With it, each array handed to an inlined helper (a sweep
#: takes ~25) cost an atomic incref / decref pair per call: ~250 ns per sweep, ~90% of a
#: 16-lane sweep's time under perf.  The arithmetic is the same, so are the bits.
NO_NRT = False


#: the projected score stays below 1 until the walker is actually absorbed
_ZCAP = 0.999


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _score(kind, q, v, p, q0, den):
    """`score` for a literal score code `kind` (the lane sweep's branch-free form)."""
    sp = (q0 - q) / den
    if kind == SCORE_PROJECTED:
        return min((q0 - q - v / max(q, p.qmin)) / den, _ZCAP)
    if kind == SCORE_POSITION:
        return sp
    x = q
    u = power_sum.u(x, p.c[0], p.c[1], p.c[2], p.c[3], p.c[4])
    if kind == SCORE_ENERGY_UNDERDAMPED:
        kin = 0.5 * p.eps * v * v
    else:  # contact: momentum v = mu(x) x', kinetic energy v^2 / (2 mu)
        kin = 0.5 * v * v / ct.effective_mass(max(x, p.qmin), p.e, p.eps)
    e = (u + kin - p.u2) / p.du
    se = p.zb * min(1.0, max(0.0, e))
    return sp if q < p.x1 else se


@nb.njit(cache=True, error_model="numpy", fastmath=EXACT_MATH)
def score(q, v, p, q0, den):
    """Reaction coordinate in [0, 1]: position (q0 - q) / (q0 - b); with an energy score
    (p.score = SCORE_ENERGY_*), on the well side x >= x1 it is z_b min(1, (H - u2) / du),
    H = u(x) + kinetic energy the mechanical energy and z_b the position score of the
    barrier top, so that slow energy diffusion (weak friction) is what the levels track;
    with the projected score (contact, SCORE_PROJECTED) it is the position score of
    x + p / x (p the momentum v), capped at _ZCAP below 1 (only absorption scores 1)."""
    # contact, projected position: in eq. A4's units the momentum p decays at rate x / mu
    # and carries the walker p / x further before friction stops it
    if p.score == SCORE_PROJECTED:
        return _score(SCORE_PROJECTED, q, v, p, q0, den)
    if p.score == SCORE_POSITION:
        return _score(SCORE_POSITION, q, v, p, q0, den)
    if p.score == SCORE_ENERGY_UNDERDAMPED:
        return _score(SCORE_ENERGY_UNDERDAMPED, q, v, p, q0, den)
    return _score(SCORE_ENERGY_CONTACT, q, v, p, q0, den)


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _near(q, qn, p):
    """Whether the overdamped step q -> qn needs a wall-reflection or a bridge draw."""
    idd = p.beta_over_dt
    return ((p.qw - q) * (p.qw - qn) * idd < QMAX) | (p.bridge & ((q - p.b) * (qn - p.b) * idd < QMAX))


# The step of each (family, step): one small inline function each, with no branch on
# the family or step.  numba inlines an inline="always" function by expanding its body,
# every branch and their inline callees included, before it prunes the branches its
# literal arguments rule out (a non-inline function with literal arguments too: the
# pruning does not read their values), so a `_move(fam, step)` with every step in it
# was expanded whole (4 guarded overdamped steps of 4 variants each, BAOAB, the contact
# step) wherever it was used: each sweep, the carried sweep's copy, `_finish`.  The
# lane loop takes its step as a function argument (`_lanes`, `_lane_sweep`, `_finish`:
# numba inlines the function it is given, and only that one).  Each returns (q', v',
# needs a wall or bridge draw, the carry (f', k') at q'), from the walker (q, v), the
# normal z and the carry (f, k) at q (underdamped only; `_carry`).

@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _od(model, scheme, q, z, p):
    """The engine's guarded overdamped step (`steppers.overdamped.guarded_step`; model
    0 = x, 1 = y; scheme 0 = Euler, 1 = Heun)."""
    c5, c3, c2, c1, cm = p.c[0], p.c[1], p.c[2], p.c[3], p.c[4]
    return od.guarded_step(model, scheme, q, z, c5, c3, c2, c1, cm, p.ito_beta, p.qmin, p.dt, p.sig, p.theta)


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _step_od_x_euler(q, v, z, f, k, p):
    qn = _od(0, 0, q, z, p)
    return qn, 0.0, _near(q, qn, p), 0.0, 0.0


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _step_od_x_heun(q, v, z, f, k, p):
    qn = _od(0, 1, q, z, p)
    return qn, 0.0, _near(q, qn, p), 0.0, 0.0


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _step_od_y_euler(q, v, z, f, k, p):
    qn = _od(1, 0, q, z, p)
    return qn, 0.0, _near(q, qn, p), 0.0, 0.0


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _step_od_y_heun(q, v, z, f, k, p):
    qn = _od(1, 1, q, z, p)
    return qn, 0.0, _near(q, qn, p), 0.0, 0.0


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _step_ud(q, v, z, f, k, p):
    """BAOAB from the carry (`steppers.underdamped.step_fk`; the same bits as
    `steppers.underdamped.step`)."""
    c5, c3, c2, c1, cm = p.c[0], p.c[1], p.c[2], p.c[3], p.c[4]
    xn, vn, fn, kn = ud.step_fk(q, v, f, k, z, c5, c3, c2, c1, cm, p.qmin, p.hk, p.h2e, p.theta,
                                p.hh, p.cfr, p.sv, p.qw)
    return xn, vn, False, fn, kn


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _step_ct(q, v, z, f, k, p):
    """`steppers.contact.step` (uncarried: carried, the contact sweep ran at 0.55x, its
    sweep apparently no longer vectorised with more lane arrays)."""
    xx, pp = ct.step(q, v, z, p.c, p.e, p.eps, p.qmin, p.hh, p.dt, p.theta, p.beta, p.qw)
    return xx, pp, False, 0.0, 0.0


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _finish(move, q, z, st, l, p):
    """One whole overdamped step of lane l's walker with the normal z already drawn: the
    step `move` (a `_step_od_*`), then the engine's exact reflection at a wall (Lepingle)
    and Brownian-bridge absorption, in the order of the slow path of
    `steppers.overdamped.run_batch`.  Returns (q', absorbed)."""
    qn, _v, _near, _f, _k = move(q, 0.0, z, 0.0, 0.0, p)
    b = p.b
    qw = p.qw
    idd = p.beta_over_dt
    sig = p.sig
    if (qw - q) * (qw - qn) * idd < QMAX:
        u = next_double(st, l)
        d = qn - q
        mm = 0.5 * (q + qn + math.sqrt(d * d - 2.0 * sig * sig * math.log1p(-u)))
        qn = qn - max(0.0, mm - qw)
    hit = qn <= b
    if not hit and p.bridge:
        qq = (q - b) * (qn - b) * idd
        if qq < QMAX:
            hit = next_double(st, l) < math.exp(-qq)
    return qn, hit


@nb.njit(cache=True, error_model="numpy", fastmath=EXACT_MATH)
def one_step(fam, step, q, v, st, p):
    """One step of the walker on lane 0 of `st`, as the lanes take it: a normal, then
    (family 0: `step` = 2 * model + scheme) `_finish`; family 1 BAOAB
    (`steppers.underdamped.step`, uncarried: the same bits), 2 `steppers.contact.step`,
    both absorbed at x <= b.  Returns (q', v', absorbed)."""
    z = normal(st, 0)
    if fam == 1:
        c5, c3, c2, c1, cm = p.c[0], p.c[1], p.c[2], p.c[3], p.c[4]
        xn, vn = ud.step(q, v, z, c5, c3, c2, c1, cm, p.qmin, p.hk, p.h2e, p.theta, p.hh, p.cfr, p.sv, p.qw)
        return xn, vn, xn <= p.b
    if fam == 2:
        xn, vn, _nr, _f, _k = _step_ct(q, v, z, 0.0, 0.0, p)
        return xn, vn, xn <= p.b
    if step == 0:
        qn, hit = _finish(_step_od_x_euler, q, z, st, 0, p)
    elif step == 1:
        qn, hit = _finish(_step_od_x_heun, q, z, st, 0, p)
    elif step == 2:
        qn, hit = _finish(_step_od_y_euler, q, z, st, 0, p)
    else:
        qn, hit = _finish(_step_od_y_heun, q, z, st, 0, p)
    return qn, 0.0, hit


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _carry(q, p):
    """What the underdamped BAOAB step needs at its start point q and computes at its end
    anyway (first-same-as-last, as the brute-force kernel carries it): (f, k) = (-u'(x),
    u''(x)) of `steppers.underdamped`.  The same function of q as the step's own
    evaluation, so carrying it changes no bit.  (Only this family carries: the contact
    step carried ran at 0.55x, its sweep apparently no longer vectorised with more lane
    arrays.)"""
    return ud.force(q, p.c[0], p.c[1], p.c[2], p.c[3], p.c[4], p.qmin)


# ----------------------------------------------------------------------------------
# replicas in lanes

#: lane modes (li[L_MODE]): the flux run, the AMS run (a particle being simulated), idle
FLUX, SIM, IDLE = 0, 1, 2
#: rows of the per-lane float state `lf`: the walker (q, v) and the three levels the
#: sweep compares its new score with.  A lane stops (is flagged) when sc > hi or sc <= lo;
#: otherwise hi becomes hz where sc <= re.  AMS: hi = the particle's running maximum,
#: lo = z_A, re = -inf; flux run: hi = the largest double below z_1 while the walker has
#: visited A since its last entry (else inf), lo = -inf, re = z_A; idle: hi = inf,
#: lo = re = -inf.  lim: the lane's step limit.  F_F, F_K: the underdamped step's carry at
#: q (`_carry`; the sweep keeps it, every other change of q recomputes it: `_set_carry`).
F_Q, F_V, F_HI, F_LO, F_RE, F_LIM, F_F, F_K = range(8)
N_LF = 8
#: rows of the sweep's results `sw` (the step it took and its score)
W_Q, W_V, W_SC = 0, 1, 2
N_SW = 3
#: rows of the per-lane int state `li`: mode, steps of the phase (flux steps / AMS steps),
#: time (flux: steps since the cycle's start at x2; AMS: the particle's age), the lane's
#: slot in the per-replica buffers
L_MODE, L_CNT, L_TT, L_SLOT = 0, 1, 2, 3
N_LI = 4
#: columns of the per-slot int state `si` (the replica a lane runs)
(S_REP, S_PHASE, S_CYC0, S_NENT, S_NFAIL, S_FAILS, S_NSUCC, S_SUCCS, S_T0S, S_NT0, S_FLUXSTEPS,
 S_STAGE, S_CUR, S_J, S_ITERS, S_NS) = range(16)
N_SI = 16
#: columns of the per-slot float state `sf`: ln of the level weights, the level Z, the
#: AMS step budget
S_LOGW, S_Z, S_AMSLIM = 0, 1, 2
N_SF = 3
#: replica status (`ost`): not finished, finished, record buffer full (rerun it with a
#: larger one: same stream, same chain), no Sigma entry within the step budget
PENDING, DONE, OVERFLOW, NO_ENTRY = 0, 1, 2, 3
#: ctl: initialised, replicas started, active lanes, swept width
N_CTL = 4
#: sweeps narrower than this take the scalar lane loop (`_lanes`)
NARROW = 16
#: fewest live lanes swept in a full vector (`_width`, the kernels with `wide`): below,
#: the scalar loop on the live lanes alone costs less than NARROW lanes in the vector loop
MIN_WIDE = 6


@nb.njit(inline="always")
def _width(wide, live, Le):
    """The swept width for `live` lanes among the first Le.  wide: a multiple of NARROW
    (the vector loop's width, no scalar remainder) down to MIN_WIDE live lanes, the live
    lanes alone below (measured side by side, 20 replicas in 16 lanes at 12 kT, outputs
    identical: overdamped in x 1.32x, underdamped 1.65x the other rule); else max(live,
    8) once at most half the lanes live (in y and the inertial contact model that rule
    was the faster: the wide one ran at 0.86x and 0.81x)."""
    if wide:
        if live < MIN_WIDE:
            return live
        return min(Le, NARROW * ((live + NARROW - 1) // NARROW))
    if live * 2 <= Le and Le > 8:
        return max(live, 8)
    return Le


def new_replica_lanes(L: int, n_slots: int, N: int, nc: int, cap: int):
    """The state of a `run_lanes` call sequence on L lanes (zeros = not started)."""
    return dict(
        st=np.zeros((4, L), dtype=np.uint64), lf=np.zeros((N_LF, L)), li=np.zeros((N_LI, L), dtype=np.int64),
        si=np.zeros((n_slots, N_SI), dtype=np.int64), sf=np.zeros((n_slots, N_SF)),
        ent_q=np.empty((n_slots, nc)), ent_v=np.empty((n_slots, nc)),
        rq=np.empty((n_slots, N, cap)), rv=np.empty((n_slots, N, cap)), rs=np.empty((n_slots, N, cap)),
        ra=np.empty((n_slots, N, cap), dtype=np.int64), nrec=np.zeros((n_slots, N), dtype=np.int64),
        mx=np.zeros((n_slots, N)), surv=np.zeros((n_slots, N), dtype=np.int64),
        ctl=np.zeros(N_CTL, dtype=np.int64),
        # the lane kernels' scratch (allocated here: the kernels run without NRT, `NO_NRT`)
        raw=np.empty(L, dtype=np.uint64), zz=np.empty(L), flag=np.zeros(L, dtype=np.uint8),
        sw=np.zeros((N_SW, L)), srt=np.empty(N))


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _set_carry(l, p, lf):
    """Lane l's underdamped carry (`_carry`) at its walker's q, after anything but a plain
    sweep step."""
    f, k = _carry(lf[F_Q, l], p)
    lf[F_F, l] = f
    lf[F_K, l] = k


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _start_particle(l, s, i, j, zA, lf, li, si, rq, rv, rs, ra):
    """Lane l continues particle i of its replica from record j (`simulate`'s start)."""
    lf[F_Q, l] = rq[s, i, j]
    lf[F_V, l] = rv[s, i, j]
    lf[F_HI, l] = rs[s, i, j]
    lf[F_LO, l] = zA
    lf[F_RE, l] = -np.inf
    li[L_TT, l] = ra[s, i, j]
    li[L_MODE, l] = SIM
    si[s, S_CUR] = i
    si[s, S_J] = j


@nb.njit(cache=True, error_model="numpy", fastmath=EXACT_MATH, _nrt=NO_NRT)
def _start_replica(l, fam, p, q0, zA, z1m, seeds, lims, st, lf, li, si, sf, ctl):
    """Lane l takes the next replica of the call (its stream: seeds[:, r]), or idles."""
    r = ctl[1]
    s = li[L_SLOT, l]
    if r >= seeds.shape[1]:
        li[L_MODE, l] = IDLE
        lf[F_Q, l] = q0
        lf[F_V, l] = 0.0
        lf[F_HI, l] = np.inf
        lf[F_LO, l] = -np.inf
        lf[F_RE, l] = -np.inf
        lf[F_LIM, l] = np.inf
        ctl[2] -= 1
        return
    ctl[1] = r + 1
    for w in range(4):
        st[w, l] = seeds[w, r]
    for c in range(N_SI):
        si[s, c] = 0
    for c in range(N_SF):
        sf[s, c] = 0.0
    si[s, S_REP] = r
    lf[F_Q, l] = q0
    lf[F_V, l] = p.vth * normal(st, l) if fam >= 1 else 0.0
    lf[F_HI, l] = z1m  # the walker starts in A
    lf[F_LO, l] = -np.inf
    lf[F_RE, l] = zA
    lf[F_LIM, l] = lims[r]
    li[L_MODE, l] = FLUX
    li[L_CNT, l] = 0
    li[L_TT, l] = 0


@nb.njit(cache=True, error_model="numpy", fastmath=EXACT_MATH, _nrt=NO_NRT)
def _event(l, fam, q, v, hit, sc_new, p, q0, zA, z1, z1m, N, k, max_iter, seeds, lims, st, lf, li, si, sf,
           ent_q, ent_v, rq, rv, rs, ra, nrec, mx, surv, srt, fo, ao, ost, ctl):
    """A flagged lane (other than a plain AMS record, which `_record` takes) that took
    the step to q, v (absorbed: hit; its score sc_new): whatever that step means for
    its replica - the lines of the one-replica algorithm (flux run: restart after
    absorption, Sigma entries, the end of the flux run; AMS: records, the end of a
    particle, the level step and the branching of the killed particles, the end of the
    run)."""
    md = li[L_MODE, l]
    if md == IDLE:  # keep an idle lane harmless
        lf[F_Q, l] = q0
        lf[F_V, l] = 0.0
        return
    s = li[L_SLOT, l]
    r = si[s, S_REP]
    den = q0 - p.b
    cap = rq.shape[2]
    n = li[L_CNT, l] + 1
    t = li[L_TT, l] + 1
    if md == FLUX:
        ina = lf[F_HI, l] < np.inf
        if hit:
            if si[s, S_PHASE] == 1:
                si[s, S_NSUCC] += 1
                si[s, S_SUCCS] += t - si[s, S_CYC0]
            q = q0
            v = p.vth * normal(st, l) if fam >= 1 else 0.0
            ina = True
            si[s, S_PHASE] = 0
            t = 0
        else:
            sc = sc_new
            if sc <= zA:
                ina = True
            elif ina and sc >= z1:
                if si[s, S_PHASE] == 0:
                    si[s, S_T0S] += t
                    si[s, S_NT0] += 1
                    si[s, S_PHASE] = 1
                else:
                    si[s, S_NFAIL] += 1
                    si[s, S_FAILS] += t - si[s, S_CYC0]
                si[s, S_CYC0] = t
                e = si[s, S_NENT]
                ent_q[s, e] = q
                ent_v[s, e] = v
                si[s, S_NENT] = e + 1
                ina = False
        lf[F_Q, l] = q
        lf[F_V, l] = v
        lf[F_HI, l] = z1m if ina else np.inf
        li[L_CNT, l] = n
        li[L_TT, l] = t
        n_ent = si[s, S_NENT]
        if n_ent < ent_q.shape[1] and n < lf[F_LIM, l]:
            return
        # the flux run is over
        fo[r, 0] = si[s, S_NFAIL]
        fo[r, 1] = si[s, S_FAILS]
        fo[r, 2] = si[s, S_NSUCC]
        fo[r, 3] = si[s, S_T0S]
        fo[r, 4] = si[s, S_NT0]
        fo[r, 5] = n
        fo[r, 6] = n_ent
        fo[r, 7] = si[s, S_SUCCS]
        if n_ent == 0:
            ost[r] = NO_ENTRY
            _start_replica(l, fam, p, q0, zA, z1m, seeds, lims, st, lf, li, si, sf, ctl)
            return
        si[s, S_FLUXSTEPS] = n
        sf[s, S_AMSLIM] = max(lf[F_LIM, l] - n, 1.0)
        lf[F_LIM, l] = sf[s, S_AMSLIM]
        li[L_CNT, l] = 0
        si[s, S_STAGE] = 0
        i = -1  # the next particle to start is 0
        code = 0
    else:
        # AMS: one step of particle i (`simulate`)
        i = si[s, S_CUR]
        j = si[s, S_J]
        m = lf[F_HI, l]
        done = False
        code = 0
        if hit:
            j += 1
            if j >= cap:
                code = 1
            else:
                rq[s, i, j] = q
                rv[s, i, j] = v
                rs[s, i, j] = 1.0
                ra[s, i, j] = t
                nrec[s, i] = j + 1
                mx[s, i] = 1.0
                done = True
        else:
            sc = sc_new
            if sc > m:
                if sc >= 1.0:  # rounding at b: absorbed
                    sc = 1.0
                j += 1
                if j >= cap:
                    code = 1
                else:
                    m = sc
                    rq[s, i, j] = q
                    rv[s, i, j] = v
                    rs[s, i, j] = sc
                    ra[s, i, j] = t
                    nrec[s, i] = j + 1
                    if sc >= 1.0:
                        mx[s, i] = 1.0
                        done = True
            elif sc <= zA:
                mx[s, i] = m
                done = True
            if code == 0 and not done and n >= lf[F_LIM, l]:
                mx[s, i] = m
                code = 2
        li[L_CNT, l] = n
        if code == 0 and not done:  # the particle goes on
            lf[F_Q, l] = q
            lf[F_V, l] = v
            lf[F_HI, l] = m
            li[L_TT, l] = t
            si[s, S_J] = j
            return
    # the replica's next particle, level or end (the loops of `ams_run`)
    n_ent = si[s, S_NENT]
    steps = li[L_CNT, l]
    Z = sf[s, S_Z]
    while code == 0:
        if si[s, S_STAGE] == 0:  # the N starting particles
            i += 1
            if i < N:
                e = min(int(next_double(st, l) * n_ent), n_ent - 1)
                qe = ent_q[s, e]
                rq[s, i, 0] = qe
                rv[s, i, 0] = ent_v[s, e]
                rs[s, i, 0] = score(qe, ent_v[s, e], p, q0, den)
                ra[s, i, 0] = 0
                nrec[s, i] = 1
                _start_particle(l, s, i, 0, zA, lf, li, si, rq, rv, rs, ra)
                return
            si[s, S_STAGE] = 1
            i = N  # a level step next
        if i >= N:  # a level step
            if si[s, S_ITERS] >= max_iter and si[s, S_STAGE] == 2:
                code = 3
                break
            si[s, S_STAGE] = 2
            Z, ns = select_level(mx[s], k, srt, surv[s])
            if Z >= 1.0:
                break
            if ns == 0:  # extinction: every particle at the same level
                sf[s, S_LOGW] = -np.inf
                break
            sf[s, S_LOGW] += math.log1p(-(N - ns) / N)
            si[s, S_ITERS] += 1
            si[s, S_NS] = ns
            sf[s, S_Z] = Z
            i = -1
        ns = si[s, S_NS]
        i += 1
        while i < N:  # the killed particles of this level, in index order
            if mx[s, i] > Z:
                i += 1
                continue
            sv = surv[s, min(int(next_double(st, l) * ns), ns - 1)]
            j = 0
            while rs[s, sv, j] <= Z:
                j += 1
            for c in range(j + 1):
                rq[s, i, c] = rq[s, sv, c]
                rv[s, i, c] = rv[s, sv, c]
                rs[s, i, c] = rs[s, sv, c]
                ra[s, i, c] = ra[s, sv, c]
            nrec[s, i] = j + 1
            if rs[s, sv, j] >= 1.0:
                mx[s, i] = 1.0
                i += 1
                continue
            _start_particle(l, s, i, j, zA, lf, li, si, rq, rv, rs, ra)
            return
        # i == N: this level is done; the next one (or the iteration limit)
    # the AMS run is over
    ao[r, 2] = si[s, S_ITERS]
    ao[r, 3] = steps
    ao[r, 5] = code
    if code == 0 or code == 3:
        n_abs = 0
        age = 0.0
        for ii in range(N):
            if mx[s, ii] >= 1.0:
                n_abs += 1
                age += ra[s, ii, nrec[s, ii] - 1]
        ao[r, 0] = sf[s, S_LOGW]
        ao[r, 1] = n_abs
        ao[r, 4] = age / n_abs if n_abs > 0 else 0.0
    ost[r] = OVERFLOW if code == 1 else DONE
    _start_replica(l, fam, p, q0, zA, z1m, seeds, lims, st, lf, li, si, sf, ctl)


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _lane_sweep(fam, move, kind, p, q0, den, z1m, st, raw, wz, flag, wq, wv, ws, fq, fv, fhi, flo, fre, flim, cnt, tt,
                cf, ck, Le):
    """One sweep over lanes [0, Le): normals (`wz`), then step, score and flag in one
    vector loop.  A lane that is
    not flagged took a plain step (no event: the step is committed here); a flagged lane
    keeps its old walker for the event pass.  Literal fam and kind and the step function
    `move` (a `_step_*`): the lane loop has no branch (selects only).  The per-lane
    arrays are rows of the lane state.  The underdamped family steps from the carry (cf,
    ck: `_carry` at q) and leaves the carry at the new point (a flagged lane's event
    recomputes it: `_set_carry`)."""
    nslow = 0
    for l in range(Le):  # the normals (the generators fuse into one vector loop)
        r, z, slow = ziggurat_fast(st, l)
        raw[l] = r
        wz[l] = z
        nslow += slow
    if nslow:  # the ~1.5% that fail the rectangle test: finished on their own lane
        for l in range(Le):
            if took_slow_path(raw[l]):
                wz[l] = normal_finish(st, l, raw[l])
    nflag = 0
    b = p.b
    for l in range(Le):
        z = wz[l]
        q = fq[l]
        v = fv[l]
        qn, vn, near, fn, kn = move(q, v, z, cf[l], ck[l], p)
        if fam == 1:
            cf[l] = fn
            ck[l] = kn
        sc = _score(kind, qn, vn, p, q0, den)
        hi = fhi[l]
        c = cnt[l] + 1
        fl = near | (qn <= b) | (sc > hi) | (sc <= flo[l]) | (c >= flim[l])
        flag[l] = fl
        nflag += fl
        wq[l] = qn
        wv[l] = vn
        ws[l] = sc
        fq[l] = q if fl else qn
        if fam != 0:  # (overdamped: v stays 0; this select of a constant kept LLVM from vectorising)
            fv[l] = v if fl else vn
        fhi[l] = z1m if (sc <= fre[l]) & (not fl) else hi
        cnt[l] = c - fl
        tt[l] += 1 - fl
    return nflag


@nb.njit(cache=True, _nrt=NO_NRT)
def _compact(wide, st, lf, li, Le):
    """Move the live lanes (not IDLE) among the first Le to the front (each with its
    generator, walker and slot); returns the new swept width (`_width`)."""
    j = 0
    for l in range(Le):
        if li[L_MODE, l] != IDLE:
            if j != l:
                for w in range(4):
                    st[w, j], st[w, l] = st[w, l], st[w, j]
                for w in range(N_LF):
                    lf[w, j], lf[w, l] = lf[w, l], lf[w, j]
                for w in range(N_LI):
                    li[w, j], li[w, l] = li[w, l], li[w, j]
            j += 1
    return _width(wide, j, Le)


@nb.njit(cache=True, error_model="numpy", fastmath=EXACT_MATH, _nrt=NO_NRT)
def _begin(fam, p, q0, zA, z1m, seeds, lims, st, lf, li, si, sf, ctl):
    """First call of a call sequence: every lane takes a replica (or idles)."""
    if ctl[0] == 0:
        L = st.shape[1]
        ctl[0] = 1
        ctl[1] = 0
        ctl[2] = L
        ctl[3] = L
        for l in range(L):
            li[L_SLOT, l] = l
            _start_replica(l, fam, p, q0, zA, z1m, seeds, lims, st, lf, li, si, sf, ctl)


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _record(l, fam, p, sw, lf, li, si, rq, rv, rs, ra, nrec):
    """The common event of a flagged lane, taken without a call: a plain step (no
    wall / bridge draw) to a new running maximum of an AMS particle
    below 1, within its step limit and record buffer - a record, appended to the
    particle's records.  Returns whether it was that (else `_event` takes the lane)."""
    if li[L_MODE, l] != SIM:
        return False
    q = sw[W_Q, l]
    sc = sw[W_SC, l]
    c = li[L_CNT, l] + 1
    s = li[L_SLOT, l]
    j = si[s, S_J] + 1
    if not (sc > lf[F_HI, l] and sc < 1.0 and q > p.b and c < lf[F_LIM, l] and j < rq.shape[2]):
        return False
    if fam == 0 and _near(lf[F_Q, l], q, p):
        return False
    i = si[s, S_CUR]
    t = li[L_TT, l] + 1
    v = sw[W_V, l]
    rq[s, i, j] = q
    rv[s, i, j] = v
    rs[s, i, j] = sc
    ra[s, i, j] = t
    nrec[s, i] = j + 1
    si[s, S_J] = j
    lf[F_Q, l] = q
    lf[F_V, l] = v
    lf[F_HI, l] = sc
    li[L_CNT, l] = c
    li[L_TT, l] = t
    return True


@nb.njit(inline="always", error_model="numpy", fastmath=EXACT_MATH)
def _lanes(fam, move, kind, wide, p, a, S, budget):
    """The lane loop of one (stepper family, step function `move`, score, width rule
    `wide`: `_width`), all literal:
    sweeps, each followed by the events of its flagged lanes in lane order (a record inline, anything
    else by `_event`; the underdamped carry recomputed after either), until every replica
    is done or `budget` lane-steps are spent; the swept width shrinks (`_compact`) as
    lanes fall idle.  a: the scalars (q0, zA, z1, z1m, N, k, max_iter); S: the arrays
    (seeds, lims, fo, ao, ost, then the lane state of `new_replica_lanes` in `STATE`
    order): see `run_lanes`."""
    q0, zA, z1, z1m, N, k, max_iter = a
    (seeds, lims, fo, ao, ost, st, lf, li, si, sf, ent_q, ent_v, rq, rv, rs, ra, nrec, mx, surv, ctl,
     raw, zz, flag, sw, srt) = S
    L = st.shape[1]
    den = q0 - p.b
    _begin(fam, p, q0, zA, z1m, seeds, lims, st, lf, li, si, sf, ctl)
    if fam == 1:
        for l in range(L):
            _set_carry(l, p, lf)
    Le = ctl[3]
    steps = 0
    work = 0
    while ctl[2] > 0 and work < budget:
        # the same sweep twice: LLVM then compiles the narrow one (fewer lanes than one
        # vector iteration, ~16) without the vector loop and its run-time alias checks,
        # and the wide one ran 2x faster than a single sweep call here (underdamped, 12
        # kT, 16 lanes; the lone call's alias checks spilled, measured side by side)
        if Le >= NARROW:
            nflag = _lane_sweep(fam, move, kind, p, q0, den, z1m, st, raw, zz, flag, sw[W_Q], sw[W_V], sw[W_SC],
                                lf[F_Q], lf[F_V], lf[F_HI], lf[F_LO], lf[F_RE], lf[F_LIM], li[L_CNT], li[L_TT],
                                lf[F_F], lf[F_K], Le)
        else:
            nflag = _lane_sweep(fam, move, kind, p, q0, den, z1m, st, raw, zz, flag, sw[W_Q], sw[W_V], sw[W_SC],
                                lf[F_Q], lf[F_V], lf[F_HI], lf[F_LO], lf[F_RE], lf[F_LIM], li[L_CNT], li[L_TT],
                                lf[F_F], lf[F_K], min(Le, NARROW - 1))
        work += Le
        steps += ctl[2]
        if nflag == 0:
            continue
        for l in range(Le):
            if flag[l]:
                if not _record(l, fam, p, sw, lf, li, si, rq, rv, rs, ra, nrec):
                    q = sw[W_Q, l]
                    v = sw[W_V, l]
                    hit = q <= p.b
                    sc = sw[W_SC, l]
                    if fam == 0 and li[L_MODE, l] != IDLE and _near(lf[F_Q, l], q, p):
                        # the step with its wall / bridge draws, from the sweep's normal
                        q, hit = _finish(move, lf[F_Q, l], zz[l], st, l, p)
                        sc = 0.0 if hit else score(q, v, p, q0, den)
                    _event(l, fam, q, v, hit, sc, p, q0, zA, z1, z1m, N, k, max_iter, seeds, lims, st, lf, li, si,
                           sf, ent_q, ent_v, rq, rv, rs, ra, nrec, mx, surv, srt, fo, ao, ost, ctl)
                if fam == 1:
                    _set_carry(l, p, lf)
        if ctl[2] > 0 and _width(wide, ctl[2], Le) < Le:
            Le = _compact(wide, st, lf, li, Le)
    ctl[3] = Le
    return steps


# One kernel per (stepper family, step, score): a row compiles (or loads from the cache)
# only the lane loop it runs.  Before, one kernel per family held a sweep per step or
# score, each with every family's step expanded in it: a cold compile of the overdamped
# AMS family cost 222 CPU-s, now 31 (`python -m noisecontact.warm --only ams_overdamped`
# on an empty cache, load ~3).

_LANE_KERNEL = nb.njit(cache=True, error_model="numpy", fastmath=EXACT_MATH, _nrt=NO_NRT)


@_LANE_KERNEL
def lanes_od_x_euler(p, a, S, budget):
    """Overdamped in x, Euler (step 0), position score."""
    return _lanes(0, _step_od_x_euler, SCORE_POSITION, True, p, a, S, budget)


@_LANE_KERNEL
def lanes_od_x_heun(p, a, S, budget):
    """Overdamped in x, Heun (step 1), position score."""
    return _lanes(0, _step_od_x_heun, SCORE_POSITION, True, p, a, S, budget)


@_LANE_KERNEL
def lanes_od_y_euler(p, a, S, budget):
    """Overdamped in y, Euler (step 2), position score."""
    return _lanes(0, _step_od_y_euler, SCORE_POSITION, False, p, a, S, budget)


@_LANE_KERNEL
def lanes_od_y_heun(p, a, S, budget):
    """Overdamped in y, Heun (step 3), position score."""
    return _lanes(0, _step_od_y_heun, SCORE_POSITION, False, p, a, S, budget)


@_LANE_KERNEL
def lanes_ud_position(p, a, S, budget):
    """Underdamped BAOAB, position score."""
    return _lanes(1, _step_ud, SCORE_POSITION, True, p, a, S, budget)


@_LANE_KERNEL
def lanes_ud_energy(p, a, S, budget):
    """Underdamped BAOAB, energy score."""
    return _lanes(1, _step_ud, SCORE_ENERGY_UNDERDAMPED, True, p, a, S, budget)


@_LANE_KERNEL
def lanes_ct_projected(p, a, S, budget):
    """Inertial contact, projected score."""
    return _lanes(2, _step_ct, SCORE_PROJECTED, False, p, a, S, budget)


@_LANE_KERNEL
def lanes_ct_position(p, a, S, budget):
    """Inertial contact, position score."""
    return _lanes(2, _step_ct, SCORE_POSITION, False, p, a, S, budget)


@_LANE_KERNEL
def lanes_ct_energy(p, a, S, budget):
    """Inertial contact, energy score."""
    return _lanes(2, _step_ct, SCORE_ENERGY_CONTACT, False, p, a, S, budget)


#: the lane kernel of (stepper family, step, score); the inertial families have one step
#: (keyed 0)
LANE_KERNELS = {(0, 0, SCORE_POSITION): lanes_od_x_euler, (0, 1, SCORE_POSITION): lanes_od_x_heun,
                (0, 2, SCORE_POSITION): lanes_od_y_euler, (0, 3, SCORE_POSITION): lanes_od_y_heun,
                (1, 0, SCORE_POSITION): lanes_ud_position, (1, 0, SCORE_ENERGY_UNDERDAMPED): lanes_ud_energy,
                (2, 0, SCORE_PROJECTED): lanes_ct_projected, (2, 0, SCORE_POSITION): lanes_ct_position,
                (2, 0, SCORE_ENERGY_CONTACT): lanes_ct_energy}
#: the lane state arrays a lane kernel takes (after seeds, lims, fo, ao, ost), in its order
STATE = ("st", "lf", "li", "si", "sf", "ent_q", "ent_v", "rq", "rv", "rs", "ra", "nrec", "mx", "surv", "ctl",
         "raw", "zz", "flag", "sw", "srt")


def run_lanes(fam: int, step: int, p, q0: float, zA: float, z1: float, N: int, k: int, max_iter: int,
              seeds, lims, state: dict, fo, ao, ost, budget: int) -> int:
    """Advance the replicas of one call sequence (streams seeds (4, R), step budgets lims
    (R,)) by at most `budget` lane-steps on the lanes of `state` (`new_replica_lanes`); results
    go to fo (R, 8) (flux run: n_fail, fail_steps, n_success, t0_steps, n_t0, steps,
    n_entries, success_steps), ao (R, 6) (AMS run: log_w, n_absorbed, iterations,
    steps, mean age of the absorbed, code) and ost (R,) (PENDING ... NO_ENTRY).
    Returns the trajectory-steps of this call; all are done when state["ctl"][2] == 0.
    Any sequence of budgets gives the same numbers."""
    kernel = LANE_KERNELS[(int(fam), int(step) if fam == 0 else 0, int(p.score))]
    z1m = float(np.nextafter(float(z1), -np.inf))  # sc > z1m is sc >= z1
    a = (float(q0), float(zA), float(z1), z1m, int(N), int(k), int(max_iter))
    return int(kernel(p, a, (seeds, lims, fo, ao, ost) + tuple(state[name] for name in STATE), np.int64(budget)))
