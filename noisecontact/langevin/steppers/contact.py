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
reflect elastically at the punch wall.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ...contact import power_sum
from ..rng import normal_finish, normal, took_slow_path, ziggurat_fast
from . import FASTMATH
from .lanes import IDLE_AGE, UNBOUNDED, compact_lanes, new_lane_state, refill_lane, restore_lanes, save_lanes


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _du(x, c):
    """(u'(x), u''(x)), 1/x^2 read as one division (see `power_sum`)."""
    return power_sum.du_d2u(x, c[0], c[1], c[2], c[3], c[4])


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def effective_mass(x, e, eps):
    """mu(x) = eps_c D(x)^2, D = sum_k p_k e_k x^(p_k - 1): the power sum's slope with the
    coefficients e = dc/ds."""
    d = power_sum.du(x, e[0], e[1], e[2], e[3], e[4])
    return eps * d * d


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _geodesic_mu(x, p, mu0, e, eps, tau, xmin):
    """Geodesic A step with mu0 = mu(max(x, xmin)) known; returns (x, p, mu(max(x, xmin)))
    at the new point, so that the next operation need not recompute it."""
    sg = p / math.sqrt(mu0)
    xm = x + 0.5 * tau * sg / math.sqrt(mu0)
    xn = x + tau * sg / math.sqrt(effective_mass(max(xm, xmin), e, eps))
    mun = effective_mass(max(xn, xmin), e, eps)
    return xn, sg * math.sqrt(mun), mun


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _step_fkm(x, p, f, k, mu, z, c, e, eps, xmin, hh, dt, theta, beta, xw):
    """One BAOAB step from (x, p) with f = u'(x), k = u''(x), mu = mu(x) (all at max(x,
    xmin)) known; returns (x, p, f, k, mu) at the new point (first-same-as-last: the
    next step's first kick reuses them).  One u' and four mu evaluations per step."""
    p -= hh * f / (1.0 + max(0.0, dt * dt * k / mu - theta))  # B
    x, p, mu = _geodesic_mu(x, p, mu, e, eps, hh, xmin)  # A
    xc = max(x, xmin)
    cf = math.exp(-dt * xc / mu)  # O: exact OU at fixed x
    p = cf * p + math.sqrt(max(0.0, 1.0 - cf * cf) * mu / (beta * xc)) * z
    x, p, mu = _geodesic_mu(x, p, mu, e, eps, hh, xmin)  # A
    if x > xw:  # elastic wall (flat punch)
        x = 2.0 * xw - x
        p = -p
        mu = effective_mass(max(x, xmin), e, eps)
    f, k = _du(max(x, xmin), c)
    p -= hh * f / (1.0 + max(0.0, dt * dt * k / mu - theta))  # B
    return x, p, f, k, mu


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def step(x, p, z, c, e, eps, xmin, hh, dt, theta, beta, xw):
    """One BAOAB step (x, p) -> (x, p) with standard normal z: the chain `run_batch`
    samples (public: langevin/ams.py steps its walkers with it)."""
    xc = max(x, xmin)
    f, k = _du(xc, c)
    x, p, f, k, mu = _step_fkm(x, p, f, k, effective_mass(xc, e, eps), z, c, e, eps, xmin, hh, dt, theta, beta, xw)
    return x, p


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_chunk(state, c, e, x0, b, xw, beta, eps, dt, n_max, n_traj, theta, out_t, out_cens,
              fields, age_s, traj_s, ctl, budget):
    """`run_batch` in bounded pieces (the contract of `overdamped.run_chunk`: at most
    `budget` swept lane-steps per call, the walkers kept in fields (5, L) = x, p, f, k,
    mu, age_s, traj_s and ctl between calls; the chain is that of one call bit for bit).

    Lane-blocked like `underdamped.run_batch`: one branch-free pass over the lanes (fast
    ziggurat normal, one step, a flag for slow-path normals, absorption and censoring),
    then a fix-up pass over the flagged lanes only; finished lanes are compacted away
    once half are idle.  The chain is the same as `step` applied lane by lane."""
    L = state.shape[1]
    xmin = 0.5 * b
    hh = 0.5 * dt
    x0c = max(x0, xmin)
    f0, k0 = _du(x0c, c)
    mu0 = effective_mass(x0c, e, eps)
    flds = np.empty((5, L))  # per-lane values that move with a lane (compact_lanes)
    x, p, fa, ka, ma = flds[0], flds[1], flds[2], flds[3], flds[4]
    xo = np.empty(L)
    po = np.empty(L)
    age = np.zeros(L, dtype=np.int64)
    traj = np.full(L, -1, dtype=np.int64)
    raw = np.empty(L, dtype=np.uint64)
    flag = np.zeros(L, dtype=np.uint8)
    never = IDLE_AGE
    p_th = math.sqrt(mu0 / (beta * x0))  # Maxwell at the local temperature 1/(beta x0)
    if ctl[0] == 0:
        x[:] = x0
        fa[:] = f0
        ka[:] = k0
        ma[:] = mu0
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
        nflag = 0
        for l in range(Le):
            r, z, slow = ziggurat_fast(state, l)
            raw[l] = r
            xx = x[l]
            pp = p[l]
            xo[l] = xx
            po[l] = pp
            xx, pp, ff, kk, mm = _step_fkm(xx, pp, fa[l], ka[l], ma[l], z, c, e, eps, xmin, hh, dt, theta,
                                           beta, xw)
            fa[l] = ff
            ka[l] = kk
            ma[l] = mm
            a = age[l] + 1
            age[l] = a
            fl = slow | (xx <= b) | (a >= n_max)
            flag[l] = fl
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
                ma[l] = mu0
                age[l] = -never
                continue
            if took_slow_path(raw[l]):  # redo the step with the exact normal
                z = normal_finish(state, l, raw[l])
                xc = max(xo[l], xmin)
                fo, ko = _du(xc, c)
                x[l], p[l], fa[l], ka[l], ma[l] = _step_fkm(xo[l], po[l], fo, ko, effective_mass(xc, e, eps), z, c, e, eps,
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
                ma[l] = mu0
                started, idled = refill_lane(l, traj, age, started, n_traj)
                active -= idled
        if active > 0 and active * 2 <= Le and Le > 8:
            Le = compact_lanes(state, traj, age, flds, Le)
    save_lanes(fields, age_s, traj_s, ctl, flds, age, traj, started, active, Le)
    return steps


#: rows of `fields` a chunked contact batch keeps per lane (x, p, f, k, mu)
N_FIELDS = 5


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_batch(state, c, e, x0, b, xw, beta, eps, dt, n_max, n_traj, theta, out_t, out_cens):
    """n_traj trajectories to absorption (x <= b) or censoring; returns trajectory-steps
    (one `run_chunk` call with an unbounded budget)."""
    fields, age, traj, ctl = new_lane_state(N_FIELDS, state.shape[1])
    return run_chunk(state, c, e, x0, b, xw, beta, eps, dt, n_max, n_traj, theta, out_t, out_cens,
                     fields, age, traj, ctl, UNBOUNDED)
