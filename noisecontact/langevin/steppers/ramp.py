"""First-rupture kernels under a loading ramp (`protocol: ramp`, docs/ramps.md).

The load moves every step inside the kernel: at step k (model time t = k dt) the reduced
load is s = s0 + vs t (vs = d(P/Pc)/dt in model time units), and the landscape
coefficients are c(s) = A + s (B + s C) - every geometry's power-sum coefficients are
quadratic in s (the P^2 and P a^2 terms of eqs. 1, 9, 11), so (A, B, C) represent them
exactly (`ramp_coefficients`).  The absorbing point moves with the barrier top,
b(s) = absorb_at x1(s), read from a table uniform in s (linear interpolation).  The
coefficients of a step are those at its midpoint load, its absorbing point that at its end
(`_load_point`, the block both kernels share).

One trajectory per lane at a time (each lane its own xoshiro stream), each run from the
well x2(s0) until it ruptures (q <= b(s)), the load reaches Pc (s = 1: mechanical rupture,
code AT_PC) or the pull is stopped after n_stop steps (t_max: right-censored at the load it
survived to, code CENSORED).  The steps are those of the clamp steppers:
`overdamped.guarded_step` (Euler or Heun with the curvature guard; model 0 in x, model 1 in
y = x^2/2 for `contact_overdamped`, with the Brownian-bridge kill and the exact reflection at
a wall) and `underdamped.step` (BAOAB with its guard and elastic wall); the inertial contact
model runs `contact_step`, the clamp's BAOAB step of eq. A4 (steppers/contact.py) written in
the displacement rate w, whose A4 mass e(s) = B + 2 s C and moving frame move with the load
(docs/physics.md, "Eq. A4 under a moving load").

Structure (that of the clamp kernels, overdamped.run_chunk): a vectorised sweep steps every
lane once (the generator's common path, the load point, the step, and a flag for anything
rare: the ziggurat's slow path, a possible rupture, a bridge or wall close by, the end of
the pull); a rare pass redoes the flagged lanes exactly, in lane order (tails, reflection,
bridge draw, rupture, refill).  A lane's draws come in the order of the one-lane-at-a-time
loop (normal, then reflection and bridge uniforms of the same step), and a lane that is not
flagged keeps the sweep's step, which is the exact step's own arithmetic: the results are
bit-identical to that loop.  Kernels run in bounded calls (`budget` lane-steps): the walkers
live in (fields, age, traj, ctl) between calls (`lanes.py`), so any sequence of budgets gives
the numbers of one unbounded call bit for bit (checkpoints, progress, max_wall_s).
Trajectory numbering: overdamped, a lane whose pull ended takes the next trajectory (in lane
order within a sweep); underdamped and contact, lane l runs trajectories l, l + L, l + 2L, ...
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..rng import next_double, normal, normal_finish, ziggurat_fast
from . import FASTMATH
from . import contact as ct
from .lanes import IDLE_AGE, UNBOUNDED, compact_lanes, new_lane_state, refill_lane, restore_lanes, save_lanes
from .overdamped import QMAX, guarded_step
from .underdamped import step as underdamped_step
from .vexp import vexp

#: out_code values: ruptured by noise, reached Pc (mechanical rupture), stopped at t_max
RUPTURED, AT_PC, CENSORED = 0, 1, 2
#: rows of `fields` per lane: overdamped (q), underdamped (x, v), contact (x, w)
N_FIELDS_OVERDAMPED, N_FIELDS_UNDERDAMPED, N_FIELDS_CONTACT = 1, 2, 2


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
def _flat(abc):
    """(A, B, C) as 15 scalars (a tuple: loop-invariant registers, not array loads)."""
    return (abc[0, 0], abc[0, 1], abc[0, 2], abc[0, 3], abc[0, 4], abc[1, 0], abc[1, 1], abc[1, 2], abc[1, 3],
            abc[1, 4], abc[2, 0], abc[2, 1], abc[2, 2], abc[2, 3], abc[2, 4])


@nb.njit(inline="always")
def _coeffs(t, s):
    return (t[0] + s * (t[5] + s * t[10]), t[1] + s * (t[6] + s * t[11]), t[2] + s * (t[7] + s * t[12]),
            t[3] + s * (t[8] + s * t[13]), t[4] + s * (t[9] + s * t[14]))


@nb.njit(inline="always")
def _absorb(btab, s0, inv_ds, s):
    """b(s) by linear interpolation in the table (its ends outside it), branch-free."""
    f = (s - s0) * inv_ds
    n = btab.size - 1
    fc = min(max(f, 0.0), float(n))
    j = min(int(fc), n - 1)
    w = fc - j
    val = btab[j] + w * (btab[j + 1] - btab[j])
    return btab[n] if f >= n else val


@nb.njit(inline="always")
def _load_point(t, btab, s0, vs, dt, inv_ds, k):
    """The load block of step k (both kernels): the coefficients at the step's midpoint load
    s0 + vs (k + 1/2) dt and the absorbing point at its end (`_absorb_at`)."""
    c5, c3, c2, c1, cm = _coeffs(t, s0 + vs * (k + 0.5) * dt)
    return c5, c3, c2, c1, cm, _absorb_at(btab, s0, vs, dt, inv_ds, k)


@nb.njit(inline="always")
def _absorb_at(btab, s0, vs, dt, inv_ds, k):
    """b at the end of step k."""
    return _absorb(btab, s0, inv_ds, s0 + vs * (k + 1) * dt)


@nb.njit(inline="always")
def _gather(btab, s0, vs, dt, inv_ds, age, bl, Le):
    """bl[l] = the absorbing point at the end of lane l's next step: the table read (a gather)
    in a loop of its own, so that the sweep's loop has only lane-indexed memory and vectorises."""
    for l in range(Le):
        bl[l] = _absorb_at(btab, s0, vs, dt, inv_ds, max(age[l], 0))


@nb.njit(inline="always")
def _end_pull(out_t, out_s, out_code, i, k, hit, n_max, s0, vs, dt, lag):
    """Record pull i's end after k steps (every kernel): ruptured, dated k - lag steps (lag 0.5:
    the overdamped kernels date a crossing at mid-step; 0: the inertial ones at the step's end),
    at Pc after n_max steps, or censored where it was stopped."""
    if hit:
        out_t[i] = (k - lag) * dt
        out_s[i] = min(s0 + vs * (k - lag) * dt, 1.0)
        out_code[i] = RUPTURED
    elif k >= n_max:
        out_t[i] = (1.0 - s0) / vs
        out_s[i] = 1.0
        out_code[i] = AT_PC
    else:
        out_t[i] = k * dt
        out_s[i] = min(s0 + vs * k * dt, 1.0)
        out_code[i] = CENSORED


@nb.njit(inline="always")
def _start_strided(state, traj, age, x, f, x0, base, scale, n, L):
    """The inertial kernels' first pulls: lane l < n takes pull l from x0 with f = base + scale z
    (its Maxwell velocity), the other lanes idle at (x0, base); returns the pulls started."""
    started = 0
    for l in range(L):
        x[l] = x0
        f[l] = base
        if l < n:
            traj[l] = l
            f[l] = base + scale * normal(state, l)
            started += 1
        else:
            age[l] = -IDLE_AGE
    return started


@nb.njit(inline="always")
def _next_strided(state, l, i, L, n, traj, age, x, f, x0, base, scale):
    """After pull i on lane l (inertial kernels): the lane's next pull i + L (its own stream)
    from (x0, base + scale z), or the lane idles at (x0, base); returns (started, idled)."""
    nxt = i + L
    x[l] = x0
    if nxt < n:
        traj[l] = nxt
        age[l] = 0
        f[l] = base + scale * normal(state, l)
        return 1, 0
    traj[l] = -1
    age[l] = -IDLE_AGE
    f[l] = base
    return 0, 1


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _od_sweep(model, scheme, state, q, qo, raw, flag, age, Le, abc, bl, s0, vs, dt, inv_ds, ito_beta, sig,
              theta, qw, inv_ddt, n_end, bridge):
    """One vectorised sweep of the overdamped ramp kernel over lanes [0, Le); returns the
    flag count (called with literal model and scheme)."""
    nflag = 0
    for l in range(Le):
        r, z, slow = ziggurat_fast(state, l)
        raw[l] = r
        x = q[l]
        qo[l] = x
        a = age[l]
        c5, c3, c2, c1, cm = _coeffs(abc, s0 + vs * (max(a, 0) + 0.5) * dt)
        b = bl[l]
        xn = guarded_step(model, scheme, x, z, c5, c3, c2, c1, cm, ito_beta, 0.5 * b, dt, sig, theta)
        a += 1
        age[l] = a
        qq = (x - b) * (xn - b) * inv_ddt
        ww = (qw - x) * (qw - xn) * inv_ddt  # inf without a wall
        fl = slow | (xn <= b) | (a >= n_end) | (bridge & (qq < QMAX)) | (ww < QMAX)
        flag[l] = fl
        nflag += fl
        q[l] = xn
    return nflag


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def overdamped_chunk(model, scheme, state, abc, ito, q0, s0, vs, btab, qw, beta, dt, n_max, n_stop, bridge,
                     theta, out_t, out_s, out_code, fields, age_s, traj_s, ctl, budget):
    """Overdamped walkers (model 0: x, 1: y) under the ramp for at most `budget` lane-steps;
    out_t (model time units), out_s (reduced load at rupture, at Pc, or at the stop) and
    out_code (RUPTURED, AT_PC, CENSORED) per trajectory.  n_max steps take the load to Pc;
    a pull still intact after n_stop <= n_max steps is censored there.  The batch (out_t.size
    trajectories) is finished when ctl[2] == 0.  Returns the trajectory-steps of this call."""
    L = state.shape[1]
    n = out_t.size
    sig = math.sqrt(2.0 * dt / beta)
    inv_ddt = beta / dt
    ito_beta = ito / beta
    inv_ds = (btab.size - 1) / (1.0 - s0)
    n_end = min(n_max, n_stop)
    flds = np.full((1, L), q0)
    q = flds[0]
    qo = np.empty(L)
    age = np.zeros(L, dtype=np.int64)
    traj = np.full(L, -1, dtype=np.int64)
    raw = np.empty(L, dtype=np.uint64)
    flag = np.zeros(L, dtype=np.uint8)
    bl = np.empty(L)
    ab = _flat(abc)
    if ctl[0] == 0:
        started = 0
        for l in range(L):
            if started < n:
                traj[l] = started
                started += 1
            else:
                age[l] = -IDLE_AGE
        active = started
        Le = L
    else:
        started, active, Le = restore_lanes(flds, age, traj, fields, age_s, traj_s, ctl)
    steps = 0
    work = 0
    while active > 0 and work < budget:
        _gather(btab, s0, vs, dt, inv_ds, age, bl, Le)
        if model == 0:
            if scheme == 0:
                nflag = _od_sweep(0, 0, state, q, qo, raw, flag, age, Le, ab, bl, s0, vs, dt, inv_ds, ito_beta,
                                  sig, theta, qw, inv_ddt, n_end, bridge)
            else:
                nflag = _od_sweep(0, 1, state, q, qo, raw, flag, age, Le, ab, bl, s0, vs, dt, inv_ds, ito_beta,
                                  sig, theta, qw, inv_ddt, n_end, bridge)
        else:
            if scheme == 0:
                nflag = _od_sweep(1, 0, state, q, qo, raw, flag, age, Le, ab, bl, s0, vs, dt, inv_ds, ito_beta,
                                  sig, theta, qw, inv_ddt, n_end, bridge)
            else:
                nflag = _od_sweep(1, 1, state, q, qo, raw, flag, age, Le, ab, bl, s0, vs, dt, inv_ds, ito_beta,
                                  sig, theta, qw, inv_ddt, n_end, bridge)
        steps += active
        work += Le
        if nflag == 0:
            continue
        for l in range(Le):  # rare: exact Gaussian tails, wall, bridge, rupture, refill
            if flag[l] == 0:
                continue
            i = traj[l]
            if i < 0:  # idle lane: keep it harmless
                q[l] = q0
                age[l] = -IDLE_AGE
                continue
            k = age[l]  # steps done, this one included
            xo = qo[l]
            z = normal_finish(state, l, raw[l])  # the sweep's z, or its exact tail
            c5, c3, c2, c1, cm, b = _load_point(ab, btab, s0, vs, dt, inv_ds, k - 1)
            xn = guarded_step(model, scheme, xo, z, c5, c3, c2, c1, cm, ito_beta, 0.5 * b, dt, sig, theta)
            if (qw - xo) * (qw - xn) * inv_ddt < QMAX:  # exact reflection (overdamped.run_chunk)
                u = next_double(state, l)
                d = xn - xo
                m = 0.5 * (xo + xn + math.sqrt(d * d - 2.0 * sig * sig * math.log1p(-u)))
                xn = xn - max(0.0, m - qw)
            hit = xn <= b
            if not hit and bridge:
                qq = (xo - b) * (xn - b) * inv_ddt
                if qq < QMAX:
                    hit = next_double(state, l) < math.exp(-qq)
            q[l] = xn
            if hit or k >= n_end:
                _end_pull(out_t, out_s, out_code, i, k, hit, n_max, s0, vs, dt, 0.5)
                q[l] = q0
                started, idled = refill_lane(l, traj, age, started, n)
                active -= idled
        if active > 0 and active * 2 <= Le and Le > 8:
            Le = compact_lanes(state, traj, age, flds, Le)
    save_lanes(fields, age_s, traj_s, ctl, flds, age, traj, started, active, Le)
    return steps


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _ud_sweep(state, x, v, xo, vo, raw, flag, age, Le, abc, bl, s0, vs, dt, inv_ds, hk, h2e, theta, hh, cfr, sv,
              xw, n_end):
    """One vectorised sweep of the underdamped ramp kernel over lanes [0, Le)."""
    nflag = 0
    for l in range(Le):
        r, z, slow = ziggurat_fast(state, l)
        raw[l] = r
        x0 = x[l]
        v0 = v[l]
        xo[l] = x0
        vo[l] = v0
        a = age[l]
        c5, c3, c2, c1, cm = _coeffs(abc, s0 + vs * (max(a, 0) + 0.5) * dt)
        b = bl[l]
        xn, vn = underdamped_step(x0, v0, z, c5, c3, c2, c1, cm, 0.5 * b, hk, h2e, theta, hh, cfr, sv, xw)
        a += 1
        age[l] = a
        fl = slow | (xn <= b) | (a >= n_end)
        flag[l] = fl
        nflag += fl
        x[l] = xn
        v[l] = vn
    return nflag


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def underdamped_chunk(state, abc, x0, s0, vs, btab, xw, beta, eps, dt, n_max, n_stop, theta, out_t, out_s, out_code,
                      fields, age_s, traj_s, ctl, budget):
    """Underdamped (BAOAB) walkers under the ramp, started at x0 with a Maxwell velocity;
    outputs and bounded calls as `overdamped_chunk` (ruptures dated at the end of the step)."""
    L = state.shape[1]
    n = out_t.size
    hh = 0.5 * dt
    hk = hh / eps
    h2e = dt * dt / eps
    cfr = math.exp(-dt / eps)
    sv = math.sqrt(max(0.0, 1.0 - cfr * cfr) / (beta * eps))
    v_th = math.sqrt(1.0 / (beta * eps))
    inv_ds = (btab.size - 1) / (1.0 - s0)
    n_end = min(n_max, n_stop)
    flds = np.zeros((2, L))
    x = flds[0]
    v = flds[1]
    xo = np.empty(L)
    vo = np.empty(L)
    age = np.zeros(L, dtype=np.int64)
    traj = np.full(L, -1, dtype=np.int64)
    raw = np.empty(L, dtype=np.uint64)
    flag = np.zeros(L, dtype=np.uint8)
    bl = np.empty(L)
    ab = _flat(abc)
    if ctl[0] == 0:
        started = _start_strided(state, traj, age, x, v, x0, 0.0, v_th, n, L)
        active = started
        Le = L
    else:
        started, active, Le = restore_lanes(flds, age, traj, fields, age_s, traj_s, ctl)
    steps = 0
    work = 0
    while active > 0 and work < budget:
        _gather(btab, s0, vs, dt, inv_ds, age, bl, Le)
        nflag = _ud_sweep(state, x, v, xo, vo, raw, flag, age, Le, ab, bl, s0, vs, dt, inv_ds, hk, h2e, theta, hh,
                          cfr, sv, xw, n_end)
        steps += active
        work += Le
        if nflag == 0:
            continue
        for l in range(Le):
            if flag[l] == 0:
                continue
            i = traj[l]
            if i < 0:
                x[l] = x0
                v[l] = 0.0
                age[l] = -IDLE_AGE
                continue
            k = age[l]
            z = normal_finish(state, l, raw[l])
            c5, c3, c2, c1, cm, b = _load_point(ab, btab, s0, vs, dt, inv_ds, k - 1)
            xn, vn = underdamped_step(xo[l], vo[l], z, c5, c3, c2, c1, cm, 0.5 * b, hk, h2e, theta, hh, cfr, sv, xw)
            x[l] = xn
            v[l] = vn
            hit = xn <= b
            if hit or k >= n_end:
                _end_pull(out_t, out_s, out_code, i, k, hit, n_max, s0, vs, dt, 0.0)
                st, idled = _next_strided(state, l, i, L, n, traj, age, x, v, x0, 0.0, v_th)
                started += st
                active -= idled
        if active > 0 and active * 2 <= Le and Le > 8:
            Le = compact_lanes(state, traj, age, flds, Le)
    save_lanes(fields, age_s, traj_s, ctl, flds, age, traj, started, active, Le)
    return steps


@nb.njit(inline="always")
def _ecoeffs(t, s):
    """e(s) = dc/ds = B + 2 s C: the compliance coefficients at load s (the A4 mass, `contact`)."""
    s2 = 2.0 * s
    return (t[5] + s2 * t[10], t[6] + s2 * t[11], t[7] + s2 * t[12], t[8] + s2 * t[13], t[9] + s2 * t[14])


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _frame(x, ix, g5, g3, g2, g1, gm, sev):
    """a(x) = sqrt(eps_c) v d_s(x), d_s = d^2u/ds^2 = sum_k 2 C_k x^p_k (independent of s:
    u is quadratic in s), given 1/x: the displacement rate of a walker at rest in x."""
    x2 = x * x
    return sev * (((g5 * x2 + g3) * x + g2) * x2 + g1 * x + gm * ix)


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _ct_drift(x, w, v0, e5, e3, e2, e1, em, g5, g3, g2, g1, gm, sev, ise, xmin, hh):
    """The A step for h/2 under the moving load: w (the scaled displacement rate) is kept and
    x' = (w - a(x)) / sqrt(mu(x)); midpoint (RK2) from the velocity v0 at x, as the clamp's
    `_half_drift` (one division: 1/x and 1/|Q| from 1/(x Q))."""
    xm = max(x + (0.5 * hh) * v0, xmin)
    q = ct.q_poly(xm, e5, e3, e2, e1, em)
    iq = 1.0 / (xm * q)
    ixm = q * iq
    return x + (hh * ise) * (w - _frame(xm, ixm, g5, g3, g2, g1, gm, sev)) * (xm * xm) * (xm * abs(iq))


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def contact_step(guard, x, w, z, c5, c3, c2, c1, cm, e5, e3, e2, e1, em, g5, g3, g2, g1, gm, sev, se, ise, xmin,
                 hh, dt, theta, beta, xw):
    """One BAOAB step of eq. A4 under the moving load (docs/physics.md, "Eq. A4 under a moving
    load") in (x, w), w = sqrt(eps_c) (D x' + v d_s) = sqrt(mu) x' + a(x) the scaled rate of
    the displacement delta: B kicks w by -(h/2) u'/sqrt(mu); A moves x at fixed w with
    x' = (w - a(x))/sqrt(mu(x)) (the free flight delta'' = 0 of the kinetic term); O is the
    exact OU of the velocity at fixed x, w = a + c (w - a) + sqrt((1 - c^2) / (beta x)) z,
    c = exp(-h x / mu).  Landscape c and compliance e of the step's midpoint load, g = 2 C
    (d_s), sev = sqrt(eps_c) v.  At v = 0 this is the clamp's `contact.step` in sigma = w
    (to rounding).  Guard and elastic wall as there (at the wall x' -> -x': the restitution
    of the contact radius, which the wall holds fixed).  Returns (x, w, act)."""
    dt2 = dt * dt
    xc = max(x, xmin)
    f, k, s, rs, ix = ct.point(xc, c5, c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise)
    act = dt2 * k > theta * (s * s)
    if guard:
        w -= hh * f * rs / (1.0 + max(0.0, dt2 * k / (s * s) - theta))  # B
    else:
        w -= hh * f * rs
    x = _ct_drift(x, w, (w - _frame(xc, ix, g5, g3, g2, g1, gm, sev)) * rs, e5, e3, e2, e1, em, g5, g3, g2, g1,
                  gm, sev, ise, xmin, hh)  # A
    xc = max(x, xmin)
    _f, _k, s, rs, ix = ct.point(xc, c5, c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise)  # (f, k unused)
    a = _frame(xc, ix, g5, g3, g2, g1, gm, sev)
    cf = vexp(-dt * xc * (rs * rs))  # O: exact OU of the velocity at fixed x, rate x / mu
    w = a + cf * (w - a) + math.sqrt(max(0.0, 1.0 - cf * cf) * ix / beta) * z
    x = _ct_drift(x, w, (w - a) * rs, e5, e3, e2, e1, em, g5, g3, g2, g1, gm, sev, ise, xmin, hh)  # A
    if x > xw:  # elastic wall (flat punch): x' -> -x'
        x = 2.0 * xw - x
        xc = max(x, xmin)
        f, k, s, rs, ix = ct.point(xc, c5, c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise)
        a = _frame(xc, ix, g5, g3, g2, g1, gm, sev)
        w = 2.0 * a - w
    else:
        f, k, s, rs, ix = ct.point(max(x, xmin), c5, c3, c2, c1, cm, e5, e3, e2, e1, em, se, ise)
    act = act | (dt2 * k > theta * (s * s))
    if guard:
        w -= hh * f * rs / (1.0 + max(0.0, dt2 * k / (s * s) - theta))  # B
    else:
        w -= hh * f * rs
    return x, w, act


@nb.njit(inline="always", fastmath=FASTMATH, error_model="numpy")
def _ct_sweep(guard, state, x, w, xo, wo, raw, flag, age, Le, abc, bl, s0, vs, dt, sev, se, ise, hh, theta, beta,
              xw, n_end):
    """One vectorised sweep of the contact ramp kernel over lanes [0, Le) (unguarded kicks;
    a lane whose guard would act is flagged and redone in the rare pass)."""
    nflag = 0
    g5, g3, g2, g1, gm = 2.0 * abc[10], 2.0 * abc[11], 2.0 * abc[12], 2.0 * abc[13], 2.0 * abc[14]
    for l in range(Le):
        r, z, slow = ziggurat_fast(state, l)
        raw[l] = r
        x0 = x[l]
        w0 = w[l]
        xo[l] = x0
        wo[l] = w0
        a = age[l]
        sm = s0 + vs * (max(a, 0) + 0.5) * dt
        c5, c3, c2, c1, cm = _coeffs(abc, sm)
        e5, e3, e2, e1, em = _ecoeffs(abc, sm)
        b = bl[l]
        xn, wn, act = contact_step(guard, x0, w0, z, c5, c3, c2, c1, cm, e5, e3, e2, e1, em, g5, g3, g2, g1, gm,
                                   sev, se, ise, 0.5 * b, hh, dt, theta, beta, xw)
        a += 1
        age[l] = a
        fl = slow | act | (xn <= b) | (a >= n_end)
        flag[l] = fl
        nflag += fl
        x[l] = xn
        w[l] = wn
    return nflag


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def contact_chunk(state, abc, x0, s0, vs, btab, xw, beta, eps, dt, n_max, n_stop, theta, out_t, out_s, out_code,
                  fields, age_s, traj_s, ctl, budget):
    """The inertial contact model (eq. A4, `contact_step`) under the ramp, walkers started at
    x0 = x2(s0) with a Maxwell velocity at the local temperature 1/(beta x0) (w = a(x0) +
    z / sqrt(beta x0)); trajectory numbering, outputs and bounded calls as
    `underdamped_chunk` (ruptures dated at the end of the step; lanes keep (x, w))."""
    L = state.shape[1]
    n = out_t.size
    hh = 0.5 * dt
    se = math.sqrt(eps)
    ise = 1.0 / se
    sev = se * vs
    inv_ds = (btab.size - 1) / (1.0 - s0)
    n_end = min(n_max, n_stop)
    ab = _flat(abc)
    g5, g3, g2, g1, gm = 2.0 * ab[10], 2.0 * ab[11], 2.0 * ab[12], 2.0 * ab[13], 2.0 * ab[14]
    w_frame = _frame(x0, 1.0 / x0, g5, g3, g2, g1, gm, sev)
    w_th = math.sqrt(1.0 / (beta * x0))
    flds = np.zeros((N_FIELDS_CONTACT, L))
    x = flds[0]
    w = flds[1]
    xo = np.empty(L)
    wo = np.empty(L)
    age = np.zeros(L, dtype=np.int64)
    traj = np.full(L, -1, dtype=np.int64)
    raw = np.empty(L, dtype=np.uint64)
    flag = np.zeros(L, dtype=np.uint8)
    bl = np.empty(L)
    if ctl[0] == 0:
        started = _start_strided(state, traj, age, x, w, x0, w_frame, w_th, n, L)
        active = started
        Le = L
    else:
        started, active, Le = restore_lanes(flds, age, traj, fields, age_s, traj_s, ctl)
    steps = 0
    work = 0
    while active > 0 and work < budget:
        _gather(btab, s0, vs, dt, inv_ds, age, bl, Le)
        nflag = _ct_sweep(False, state, x, w, xo, wo, raw, flag, age, Le, ab, bl, s0, vs, dt, sev, se, ise, hh,
                          theta, beta, xw, n_end)
        steps += active
        work += Le
        if nflag == 0:
            continue
        for l in range(Le):  # rare: exact Gaussian tails, guarded kicks, rupture, refill
            if flag[l] == 0:
                continue
            i = traj[l]
            if i < 0:
                x[l] = x0
                w[l] = w_frame
                age[l] = -IDLE_AGE
                continue
            k = age[l]
            z = normal_finish(state, l, raw[l])
            sm = s0 + vs * (k - 0.5) * dt
            c5, c3, c2, c1, cm = _coeffs(ab, sm)
            e5, e3, e2, e1, em = _ecoeffs(ab, sm)
            b = _absorb_at(btab, s0, vs, dt, inv_ds, k - 1)
            xn, wn, _act = contact_step(True, xo[l], wo[l], z, c5, c3, c2, c1, cm, e5, e3, e2, e1, em, g5, g3, g2,
                                        g1, gm, sev, se, ise, 0.5 * b, hh, dt, theta, beta, xw)
            x[l] = xn
            w[l] = wn
            hit = xn <= b
            if hit or k >= n_end:
                _end_pull(out_t, out_s, out_code, i, k, hit, n_max, s0, vs, dt, 0.0)
                st, idled = _next_strided(state, l, i, L, n, traj, age, x, w, x0, w_frame, w_th)
                started += st
                active -= idled
        if active > 0 and active * 2 <= Le and Le > 8:
            Le = compact_lanes(state, traj, age, flds, Le)
    save_lanes(fields, age_s, traj_s, ctl, flds, age, traj, started, active, Le)
    return steps


def new_lanes(model: str, L: int):
    """The between-calls lane state of a fresh batch of `model` on L lanes."""
    nf = {"underdamped": N_FIELDS_UNDERDAMPED, "contact": N_FIELDS_CONTACT}.get(model, N_FIELDS_OVERDAMPED)
    return new_lane_state(nf, L)


def run_overdamped(model, scheme, state, abc, ito, q0, s0, vs, btab, qw, beta, dt, n_max, bridge, theta,
                   out_t, out_s, out_pc):
    """A whole batch in one call (no t_max stop): `overdamped_chunk` with an unbounded budget."""
    fields, age, traj, ctl = new_lane_state(N_FIELDS_OVERDAMPED, state.shape[1])
    return overdamped_chunk(model, scheme, state, abc, ito, q0, s0, vs, btab, qw, beta, dt, n_max, n_max, bridge,
                            theta, out_t, out_s, out_pc, fields, age, traj, ctl, UNBOUNDED)


def run_underdamped(state, abc, x0, s0, vs, btab, xw, beta, eps, dt, n_max, theta, out_t, out_s, out_pc):
    """A whole batch in one call (no t_max stop): `underdamped_chunk` with an unbounded budget."""
    fields, age, traj, ctl = new_lane_state(N_FIELDS_UNDERDAMPED, state.shape[1])
    return underdamped_chunk(state, abc, x0, s0, vs, btab, xw, beta, eps, dt, n_max, n_max, theta, out_t, out_s,
                             out_pc, fields, age, traj, ctl, UNBOUNDED)
