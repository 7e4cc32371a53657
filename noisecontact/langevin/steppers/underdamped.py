"""Underdamped (inertial) first-passage kernel: BAOAB splitting, lane-parallel.

Model `underdamped`, the a-coordinate with inertia (the paper's parameters are
underdamped; docs/physics.md "Two inertias: the a-coordinate mass and eq. A4"),
dimensionless with time unit tau0 = gamma a0^2 / U_b, friction 1:

    dx = v dt,    eps dv = -u'(x) dt - v dt + sqrt(2 / beta) dW,    eps = tau_L / tau0

(eps = (omega_b tau_L)^2 / k1: the damping ratio r = omega_b tau_L = sqrt(eps k1)).

BAOAB (Leimkuhler & Matthews 2013), step h:
    B: v += (h/2) f(x)/eps;  A: x += (h/2) v;  O: v = c v + sqrt((1 - c^2)/(beta eps)) xi,
    c = exp(-h/eps) (exact OU);  A: x += (h/2) v;  B: v += (h/2) f(x)/eps.
Configurational sampling is second order; the O step is exact at any friction.

Step guard: each kick is divided by 1 + max(0, h^2 u''(x)/eps - theta) (exactly 1 where
h omega < sqrt(theta)), so that walkers thrown up the stiff a^5 wall by strong noise
cannot blow the Verlet part up.

Monitoring: positions are C^1 in time, so a crossing missed between steps costs O(h^2)
in the passage time (no Brownian-bridge term; the position has no Brownian part).
Walkers start at x2 with a Maxwell velocity, are absorbed when x <= b (dated at the end
of the step), reflected elastically (v -> -v) at the punch wall.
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
def _force(x, c5, c3, c2, c1, cm, xmin):
    """(-u'(x), u''(x)) at max(x, xmin), 1/x^2 read as (1/x)^2 (see `power_sum`)."""
    du, d2u = power_sum.du_d2u_inv(max(x, xmin), c5, c3, c2, c1, cm)
    return -du, d2u


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_chunk(state, c, x0, b, xw, beta, eps, dt, n_max, n_traj, theta, out_t, out_cens,
              fields, age_s, traj_s, ctl, budget):
    """`run_batch` in bounded pieces (the contract of `overdamped.run_chunk`: at most
    `budget` swept lane-steps per call, the walkers kept in fields (4, L) = x, v, f, k,
    age_s, traj_s and ctl between calls; the chain is that of one call bit for bit)."""
    L = state.shape[1]
    c5, c3, c2, c1, cm = c[0], c[1], c[2], c[3], c[4]
    xmin = 0.5 * b
    hh = 0.5 * dt
    hk = hh / eps  # kick factor
    h2e = dt * dt / eps  # (h omega)^2 = h^2 u''/eps
    cfr = math.exp(-dt / eps)
    sv = math.sqrt(max(0.0, 1.0 - cfr * cfr) / (beta * eps))
    v_th = math.sqrt(1.0 / (beta * eps))
    f0, k0 = _force(x0, c5, c3, c2, c1, cm, xmin)
    flds = np.empty((4, L))  # per-lane values that move with a lane (compact_lanes)
    x, v, fa, ka = flds[0], flds[1], flds[2], flds[3]
    xo = np.empty(L)
    vo = np.empty(L)
    age = np.zeros(L, dtype=np.int64)
    traj = np.full(L, -1, dtype=np.int64)
    raw = np.empty(L, dtype=np.uint64)
    flag = np.zeros(L, dtype=np.uint8)
    never = IDLE_AGE
    if ctl[0] == 0:
        x[:] = x0
        fa[:] = f0
        ka[:] = k0
        started = 0
        for l in range(L):
            v[l] = v_th * normal(state, l)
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
            vv = v[l]
            xo[l] = xx
            vo[l] = vv
            xx, vv, ff, kk = _step_fk(xx, vv, fa[l], ka[l], z, c5, c3, c2, c1, cm, xmin, hk, h2e, theta, hh,
                                   cfr, sv, xw)
            fa[l] = ff
            ka[l] = kk
            a = age[l] + 1
            age[l] = a
            fl = slow | (xx <= b) | (a >= n_max)
            flag[l] = fl
            nflag += fl
            x[l] = xx
            v[l] = vv
        steps += active
        work += Le
        if nflag == 0:
            continue
        for l in range(Le):
            if flag[l] == 0:
                continue
            if traj[l] < 0:
                x[l] = x0
                v[l] = 0.0
                fa[l] = f0
                ka[l] = k0
                age[l] = -never
                continue
            if took_slow_path(raw[l]):
                z = normal_finish(state, l, raw[l])
                fo, ko = _force(xo[l], c5, c3, c2, c1, cm, xmin)
                x[l], v[l], fa[l], ka[l] = _step_fk(xo[l], vo[l], fo, ko, z, c5, c3, c2, c1, cm, xmin, hk,
                                                 h2e, theta, hh, cfr, sv, xw)
            hit = x[l] <= b
            if hit or age[l] >= n_max:
                i = traj[l]
                out_t[i] = age[l] * dt
                out_cens[i] = 0 if hit else 1
                x[l] = x0
                v[l] = v_th * normal(state, l)
                fa[l] = f0
                ka[l] = k0
                started, idled = refill_lane(l, traj, age, started, n_traj)
                active -= idled
        if active > 0 and active * 2 <= Le and Le > 8:
            Le = compact_lanes(state, traj, age, flds, Le)
    save_lanes(fields, age_s, traj_s, ctl, flds, age, traj, started, active, Le)
    return steps


#: rows of `fields` a chunked underdamped batch keeps per lane (x, v, f, k)
N_FIELDS = 4


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def run_batch(state, c, x0, b, xw, beta, eps, dt, n_max, n_traj, theta, out_t, out_cens):
    """n_traj trajectories to absorption (x <= b) or censoring; returns trajectory-steps
    (one `run_chunk` call with an unbounded budget)."""
    fields, age, traj, ctl = new_lane_state(N_FIELDS, state.shape[1])
    return run_chunk(state, c, x0, b, xw, beta, eps, dt, n_max, n_traj, theta, out_t, out_cens,
                     fields, age, traj, ctl, UNBOUNDED)


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def step(x, v, z, c5, c3, c2, c1, cm, xmin, hk, h2e, theta, hh, cfr, sv, xw):
    """One BAOAB step from (x, v) -> (x, v) (used by AMS)."""
    f, k = _force(x, c5, c3, c2, c1, cm, xmin)
    x, v, f, k = _step_fk(x, v, f, k, z, c5, c3, c2, c1, cm, xmin, hk, h2e, theta, hh, cfr, sv, xw)
    return x, v


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _step_fk(x, v, f, k, z, c5, c3, c2, c1, cm, xmin, hk, h2e, theta, hh, cfr, sv, xw):
    """One BAOAB step from (x, v) with the force f = -u'(x) and curvature k = u''(x)
    already known; returns (x, v, f, k) at the new position."""
    v = v + hk * f / (1.0 + max(0.0, h2e * k - theta))  # B
    x = x + hh * v  # A
    v = cfr * v + sv * z  # O (exact)
    x = x + hh * v  # A
    if x > xw:  # elastic wall (flat punch)
        x = 2.0 * xw - x
        v = -v
    f, k = _force(x, c5, c3, c2, c1, cm, xmin)
    v = v + hk * f / (1.0 + max(0.0, h2e * k - theta))  # B
    return x, v, f, k


#: the force and the step from a carried force under public names, for the AMS lane
#: kernel (langevin/ams/kernels.py: it carries (f, k) between steps as run_chunk does)
force, step_fk = _force, _step_fk
