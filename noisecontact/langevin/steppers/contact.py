"""Inertial contact model, eq. (A4): position-dependent inertia and friction.

    M(a) a'' + (1/2) M'(a) a'^2 = -U'(a) - zeta(a) a' + m gamma(t),
    M(a) = m (d delta/d a)^2,  zeta(a) = m a / c_f,

the Euler-Lagrange equation of L = (1/2) m delta'^2 - U (A1) with the dissipation of
A3.  delta(a) = -dU/dP at fixed a, which is eq. (A2) for the sphere and gives every
geometry its own compliance from the same power sum: delta = -(U_b/Pc) du/ds, so
d delta/d a = -(U_b/(Pc a0)) D(x),  D(x) = sum_k p_k e_k x^(p_k - 1),  e_k = dc_k/ds.

Dimensionless (time unit tau_c and beta_c of contact_overdamped, x = a/a0):

    mu(x) x'' + (1/2) mu'(x) x'^2 = -u'(x) - x x' + sqrt(2/beta_c) xi,
    mu(x) = eps_c D(x)^2,  eps_c = m U_b / (Pc^2 tau_c^2).

The noise enters the momentum equation with a constant coefficient, so Ito and
Stratonovich coincide for this model (the multiplicative-noise question only arises in
its overdamped limit, `contact_overdamped`, which this model tends to as eps_c -> 0).

Integrator (BAOAB in momentum p = mu x', H = p^2/(2 mu) + u):
    B: p -= (h/2) u'(x)
    A: geodesic flow of the kinetic energy for h/2: sigma = p/sqrt(mu) is conserved and
       x' = sigma/sqrt(mu(x)); a midpoint (RK2) step, then p = sigma sqrt(mu(x_new))
    O: exact OU at fixed x: p = c p + sqrt((1 - c^2) mu / (beta x)) xi, c = exp(-h x/mu)
    A, B as above.
Kicks are guarded like the other steppers (divided by 1 + max(0, h^2 u''/mu - theta)).
Walkers start at x2 with a Maxwell momentum at the local temperature, absorb at b,
reflect elastically at the punch wall (x -> 2 x_w - x, sigma -> -sigma, so the kinetic
energy sigma^2/2 is kept).

Speed (docs/langevin.md, "Speed").  The lane loop vectorises: the O step's exponential
is `vexp` (our polynomial exp, the same bits on every machine; Intel SVML would depend
on the CPU and runtime), the kicks are unguarded in the sweep and a lane whose guard
would act (h^2 u'' > theta mu, only on the stiff wall under strong noise) is flagged and
its step redone exactly in the rare pass, like a ziggurat tail.  sqrt(mu) = sqrt(eps_c)
|Q(x)| / x^2 with the polynomial Q = x^2 D needs no square root, and one division
1/(x Q) gives both 1/x and 1/Q: four divisions and one square root per step (there were
ten and five, with a libm exp).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ...contact import power_sum
from ..rng import normal_finish, normal, took_slow_path, ziggurat_fast
from . import FASTMATH
from .lanes import IDLE_AGE, UNBOUNDED, compact_lanes, new_lane_state, refill_lane, restore_lanes, save_lanes
from .vexp import vexp


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def effective_mass(x, e, eps):
    """mu(x) = eps_c D(x)^2, D = sum_k p_k e_k x^(p_k - 1): the power sum's slope with the
    coefficients e = dc/ds."""
    d = power_sum.du(x, e[0], e[1], e[2], e[3], e[4])
    return eps * d * d


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _q(x, e5, e3, e2, e1, em):
    """Q(x) = x^2 D(x) = 5 e5 x^6 + 3 e3 x^4 + 2 e2 x^3 + e1 x^2 - em, a polynomial (no
    division): sqrt(mu(x)) = sqrt(eps_c) |Q(x)| / x^2."""
    x2 = x * x
    return ((5.0 * e5 * x2 + 3.0 * e3) * x2 + 2.0 * e2 * x + e1) * x2 - em


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _point(x, c5, c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise):
    """At x (already floored at xmin): (u'(x), u''(x), s = sqrt(mu(x)), 1/s, 1/x) from one
    division, w = 1/(x Q(x)): 1/x = Q w and 1/|Q| = x |w| (se = sqrt(eps_c), ise = 1/se).
    u' and u'' are the power sum's (`contact.power_sum`) with 1/x^2 = (1/x)^2."""
    q = _q(x, e5, e3, e2, e1, em)
    w = 1.0 / (x * q)
    ix = q * w
    ix2 = ix * ix
    x2 = x * x
    f = 5.0 * c5 * x2 * x2 + 3.0 * c3 * x2 + 2.0 * c2 * x + c1 - cm * ix2
    k = 20.0 * c5 * x2 * x + 6.0 * c3 * x + 2.0 * c2 + 2.0 * cm * ix2 * ix
    return f, k, se * abs(q) * ix2, ise * x2 * x * abs(w), ix


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _half_drift(x, sg, rs, e5, e3, e2, e1, em, ise, xmin, hh):
    """The geodesic A step for h/2 from x with sigma = p/sqrt(mu) and rs = 1/sqrt(mu(x)):
    midpoint (RK2) for x' = sigma / sqrt(mu(x)), 1/sqrt(mu(xm)) = xm^2 / (se |Q(xm)|);
    returns the new x (one division)."""
    xm = max(x + (0.5 * hh) * sg * rs, xmin)
    return x + (hh * ise) * sg * (xm * xm) / abs(_q(xm, e5, e3, e2, e1, em))


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _baoab(guard, x, p, f, k, s, rs, z, c5, c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise, xmin, hh, dt, theta,
           beta, xw):
    """One BAOAB step from (x, p) with f = u'(x), k = u''(x), s = sqrt(mu(x)) and rs = 1/s
    (at max(x, xmin)) known; returns (x, p, f, k, s, rs, act) at the new point
    (first-same-as-last) and whether a kick's guard acts (dt^2 u'' > theta mu).  guard (a
    literal): True divides the kicks by 1 + max(0, dt^2 u''/mu - theta) (exactly 1 where
    act is False, so the two agree bit for bit there); False kicks plainly (the sweep:
    acting lanes are redone).  Four divisions and one square root per step."""
    dt2 = dt * dt
    act = dt2 * k > theta * (s * s)
    if guard:
        p -= hh * f / (1.0 + max(0.0, dt2 * k / (s * s) - theta))  # B
    else:
        p -= hh * f
    sg = p * rs
    x = _half_drift(x, sg, rs, e5, e3, e2, e1, em, ise, xmin, hh)  # A
    xc = max(x, xmin)
    _f, _k, s, rs, ix = _point(xc, c5, c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise)  # (f, k unused)
    cf = vexp(-dt * xc * (rs * rs))  # O: exact OU at fixed x, rate x / mu
    p = cf * (sg * s) + s * math.sqrt(max(0.0, 1.0 - cf * cf) * ix / beta) * z
    sg = p * rs
    x = _half_drift(x, sg, rs, e5, e3, e2, e1, em, ise, xmin, hh)  # A
    if x > xw:  # elastic wall (flat punch)
        x = 2.0 * xw - x
        sg = -sg
    f, k, s, rs, _ix = _point(max(x, xmin), c5, c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise)
    p = sg * s
    act = act | (dt2 * k > theta * (s * s))
    if guard:
        p -= hh * f / (1.0 + max(0.0, dt2 * k / (s * s) - theta))  # B
    else:
        p -= hh * f
    return x, p, f, k, s, rs, act


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def step(x, p, z, c, e, eps, xmin, hh, dt, theta, beta, xw):
    """One (guarded) BAOAB step (x, p) -> (x, p) with standard normal z: the chain
    `run_batch` samples (public: langevin/ams steps its walkers with it)."""
    c5, c3, c2, c1, cm = c[0], c[1], c[2], c[3], c[4]
    e5, e3, e2, e1, em = e[0], e[1], e[2], e[3], e[4]
    se = math.sqrt(eps)
    ise = 1.0 / se
    f, k, s, rs, _ix = _point(max(x, xmin), c5, c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise)
    x, p, f, k, s, rs, act = _baoab(True, x, p, f, k, s, rs, z, c5, c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise,
                                    xmin, hh, dt, theta, beta, xw)
    return x, p


#: the point evaluation and Q polynomial under public names, for the ramp kernel (steppers/ramp.py);
#: the BAOAB step from a carried point for the AMS lane kernel (langevin/ams/kernels.py)
point, q_poly, baoab = _point, _q, _baoab

#: rows of `fields` a chunked contact batch keeps per lane (x, p, f, k, s = sqrt(mu), 1/s)
N_FIELDS = 6


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_chunk(state, c, e, x0, b, xw, beta, eps, dt, n_max, n_traj, theta, out_t, out_cens,
              fields, age_s, traj_s, ctl, budget):
    """`run_batch` in bounded pieces (the contract of `overdamped.run_chunk`: at most
    `budget` swept lane-steps per call, the walkers kept in fields (6, L) = x, p, f, k,
    sqrt(mu), 1/sqrt(mu), age_s, traj_s and ctl between calls; the chain is that of one call bit for bit).

    Lane-blocked, three passes per sweep: the lanes' Gaussians (the vectorised ziggurat,
    then the exact tails of the ~1% that need one), one branch-free pass of unguarded
    steps with a flag for acting guards, absorption and censoring, then a fix-up pass over
    the flagged lanes only (guarded redo, absorption, refill); finished lanes are
    compacted away once half are idle.  Each lane draws its Gaussians in the order of
    `step` applied lane by lane (the chain is that of `step`, to rounding)."""
    L = state.shape[1]
    xmin = 0.5 * b
    hh = 0.5 * dt
    c5, c3, c2, c1, cm = c[0], c[1], c[2], c[3], c[4]
    e5, e3, e2, e1, em = e[0], e[1], e[2], e[3], e[4]
    se = math.sqrt(eps)
    ise = 1.0 / se
    f0, k0, s0, rs0, _ix = _point(max(x0, xmin), c5, c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise)
    mu0 = s0 * s0
    flds = np.empty((N_FIELDS, L))  # per-lane values that move with a lane (compact_lanes)
    x, p, fa, ka, sa, ra = flds[0], flds[1], flds[2], flds[3], flds[4], flds[5]
    xo = np.empty(L)
    po = np.empty(L)
    age = np.zeros(L, dtype=np.int64)
    traj = np.full(L, -1, dtype=np.int64)
    raw = np.empty(L, dtype=np.uint64)
    zz = np.empty(L)
    flag = np.zeros(L, dtype=np.uint8)
    never = IDLE_AGE
    p_th = math.sqrt(mu0 / (beta * x0))  # Maxwell at the local temperature 1/(beta x0)
    if ctl[0] == 0:
        x[:] = x0
        fa[:] = f0
        ka[:] = k0
        sa[:] = s0
        ra[:] = rs0
        started = 0
        for l in range(L):
            p[l] = p_th * normal(state, l)
            if started < n_traj:
                traj[l] = started
                started += 1
            else:
                age[l] = -never
        active = started
        Le = L
    else:
        started, active, Le = restore_lanes(flds, age, traj, fields, age_s, traj_s, ctl)
    steps = 0
    work = 0
    while active > 0:
        if work >= budget:
            break
        nslow = 0
        for l in range(Le):  # vectorised: the Gaussians of this sweep
            r, zl, slow = ziggurat_fast(state, l)
            zz[l] = zl
            raw[l] = r
            nslow += slow
        if nslow:  # their exact tails (~1% of draws), before the step: no step is redone for them
            for l in range(Le):
                if took_slow_path(raw[l]):
                    zz[l] = normal_finish(state, l, raw[l])
        nflag = 0
        for l in range(Le):  # vectorised: the unguarded step, flags
            xx = x[l]
            pp = p[l]
            xo[l] = xx
            po[l] = pp
            xx, pp, ff, kk, ss, rr, act = _baoab(False, xx, pp, fa[l], ka[l], sa[l], ra[l], zz[l], c5, c3, c2, c1,
                                                 cm, e5, e3, e2, e1, em, se, ise, xmin, hh, dt, theta, beta, xw)
            fa[l] = ff
            ka[l] = kk
            sa[l] = ss
            ra[l] = rr
            a = age[l] + 1
            age[l] = a
            fl = act | (xx <= b) | (a >= n_max)
            flag[l] = fl | (np.uint8(act) << np.uint8(1))
            nflag += fl
            x[l] = xx
            p[l] = pp
        steps += active
        work += Le
        if nflag == 0:
            continue
        for l in range(Le):
            if flag[l] == 0:
                continue
            if traj[l] < 0:  # idle lane (age -never): keep it harmless
                x[l] = x0
                p[l] = 0.0
                fa[l] = f0
                ka[l] = k0
                sa[l] = s0
                ra[l] = rs0
                age[l] = -never
                continue
            if flag[l] & 2:  # a guard acts: redo the step with the guarded kicks
                fo, ko, so, ro, _ix = _point(max(xo[l], xmin), c5, c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise)
                x[l], p[l], fa[l], ka[l], sa[l], ra[l], _act = _baoab(True, xo[l], po[l], fo, ko, so, ro, zz[l], c5,
                                                                      c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise,
                                                                      xmin, hh, dt, theta, beta, xw)
            hit = x[l] <= b
            if hit or age[l] >= n_max:
                i = traj[l]
                out_t[i] = age[l] * dt
                out_cens[i] = 0 if hit else 1
                x[l] = x0
                p[l] = p_th * normal(state, l)
                fa[l] = f0
                ka[l] = k0
                sa[l] = s0
                ra[l] = rs0
                started, idled = refill_lane(l, traj, age, started, n_traj)
                active -= idled
        if active > 0 and active * 2 <= Le and Le > 8:
            Le = compact_lanes(state, traj, age, flds, Le)
    save_lanes(fields, age_s, traj_s, ctl, flds, age, traj, started, active, Le)
    return steps





@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_batch(state, c, e, x0, b, xw, beta, eps, dt, n_max, n_traj, theta, out_t, out_cens):
    """n_traj trajectories to absorption (x <= b) or censoring; returns trajectory-steps
    (one `run_chunk` call with an unbounded budget)."""
    fields, age, traj, ctl = new_lane_state(N_FIELDS, state.shape[1])
    return run_chunk(state, c, e, x0, b, xw, beta, eps, dt, n_max, n_traj, theta, out_t, out_cens,
                     fields, age, traj, ctl, UNBOUNDED)
