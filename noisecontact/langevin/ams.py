"""Rare-event rates by adaptive multilevel splitting (AMS), on the Langevin steppers.

At weak noise the mean waiting time grows like exp(dU / kT_eff) and brute force costs
~T/dt steps per trajectory.  AMS estimates the same quantity at a cost polynomial in
the barrier, with the same discrete-time dynamics (same jitted step functions, same dt,
same Brownian-bridge absorption) as `method: langevin`, so it converges to the same
number as a brute-force ensemble of that model.

Decomposition (renewal-reward; no independence of successive cycles is assumed).
Score xi(q) = (q0 - q) / (q0 - b): 0 at the
well q0 (x2), 1 at the absorbing point b (absorb_at * x1), in the model coordinate q
(x, or y = x^2/2 for contact_overdamped).  Region A = {xi <= z_A} around the well and an
interface Sigma = {xi >= z_1} with z_A < z_1.  A *cycle* starts at an entry into Sigma
(the first step with xi >= z_1 after a visit to A) and ends at the next entry (failure)
or at absorption (success).  With p = P(absorbed before A | Sigma entry), averaged over
the entry states,

    T = t0 + E[tau_fail] (1 - p) / p + E[tau_success],         rate = 1 / T,

t0 the time from the start (x2) to the first entry.  A *flux run* (one trajectory
restarted at x2 after an absorption) samples t0, the failed-cycle durations and the
entry states; p is estimated by AMS started from those entry states.  Why this is exact
for the restarted process even when successive entries are correlated (underdamped
walkers remember their energy): over a long run with S absorptions and n_t0 = S first
entries, n_fail failed cycles and n_ent = S + n_fail entries, the fraction of entries
followed by success tends to the entry-averaged p (strong Markov property at each
entry: a martingale law of large numbers), so (1 - p) / p -> n_fail / S and the
formula equals total time / S, the mean first-passage time.  What remains is an edge
term O(1/flux_cycles) from the flux run's single start at x2.

AMS (Cerou & Guyader 2007, in the generalised unbiased form of Brehier, Gazeau, Goudenege,
Lelievre & Rousset 2016, Ann. Appl. Probab. 26:3559): N particles run from entry states
until they return to A or are absorbed; each keeps its running maximum score M_i.  At
each iteration the level Z is the k-th smallest M_i; *every* particle with M_i <= Z is
killed (ties included: this is what keeps the estimator unbiased in discrete time, where
several particles can share a level), and each is replaced by a copy of a survivor
(chosen uniformly among those with M > Z) up to the survivor's first state with score
> Z, continued with fresh random numbers.  Stop when Z >= 1 (absorbed) or all particles
share the level (extinction, p = 0).  The estimator

    p_hat = prod_j (1 - K_j / N) * (#absorbed / N)

is unbiased for p for any N, k and score.  Branch points are exact: each particle keeps
its record states (each step where its running maximum increased, with velocity and age),
and the first state of a path with score > Z is always such a record.

Error bars: R independent replicas (each: its own flux run and AMS run, its own stream
SeedSequence([AMS_ID, row, replica, root_seed])).  The pooled estimate uses the pooled
flux statistics and the mean of the replica p_hat (unbiased); its standard error is the
jackknife over replicas of log T, bounded below by the idealised-AMS error (`ideal_se`).
Replicas are added until the relative standard error reaches the target (at least
`min_replicas`, for a stable error estimate).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba as nb
import numpy as np

from .. import streams
from ..readers import check_keys, join, read_choice, read_float, read_int
from ..contact.base import reduced_energy
from ..errors import ConfigError
from ..methods import COMMON_COLUMNS, Method, MethodResult, stack_row_values
from ..rates.common import contact_scales, rate_columns
from . import rng
from .rng import next_double, normal
from .steppers import overdamped as od
from .steppers import contact as ct
from .steppers import underdamped as ud

AMS_ID = streams.AMS
_FM = {"contract", "arcp", "nsz", "afn", "reassoc"}
QMAX = od.QMAX
#: the engine's guarded overdamped steps as module globals (so the kernels below cache):
#: _S<model><scheme>, model 0 = x, 1 = y; scheme 0 = Euler, 1 = Heun.  Kernel argument
#: `step` selects one: step = 2 * model + scheme.
_S00, _S01, _S10, _S11 = (od.STEPS[(m, sc)][1] for m in (0, 1) for sc in (0, 1))

# ----------------------------------------------------------------------------------
# options: the `ams:` section


@dataclass(frozen=True)
class AMSOptions:
    """`ams:` config section (all optional).

    particles: N, particles per AMS replica; kill: k, particles killed per level (at
    least; ties kill more); flux_cycles: Sigma entries sampled per replica by the flux
    run; min_replicas / max_replicas: replica count bounds; region_kT / interface_kT:
    A and Sigma as energies above the well in kT_eff (clipped to at most 0.25 / 0.5 of
    the well-to-barrier distance); target_rel_error and max_steps default to the
    `langevin:` values; score: auto (energy for underdamped, projected for contact,
    position otherwise) | position | energy (underdamped and contact only) | projected
    (contact only: the position x + p / x where friction alone would stop the walker).
    """

    particles: int = 200
    kill: int = 1
    flux_cycles: int = 400
    min_replicas: int = 10
    max_replicas: int = 2000
    region_kT: float = 1.0
    interface_kT: float = 2.0
    target_rel_error: float | None = None
    max_steps: float | None = None
    score: str = "auto"

    def describe(self) -> dict:
        return {k: ("langevin" if v is None else v) for k, v in self.__dict__.items()}


def parse_ams(raw, path: str = "ams") -> AMSOptions:
    if raw is None:
        return AMSOptions()
    check_keys(raw, path, set(AMSOptions.__dataclass_fields__))
    kw = {}
    ints = dict(particles=(2, 10**6), kill=(1, 10**6), flux_cycles=(1, 10**8),
                min_replicas=(2, 10**6), max_replicas=(2, 10**7))
    for key, (lo, hi) in ints.items():
        if key in raw:
            kw[key] = read_int(raw[key], join(path, key), low=lo, high=hi)
    for key in ("region_kT", "interface_kT"):
        if key in raw:
            kw[key] = read_float(raw[key], join(path, key), low=0, high=50, unit="kT_eff")
    if raw.get("target_rel_error") is not None:
        kw["target_rel_error"] = read_float(raw["target_rel_error"], join(path, "target_rel_error"),
                                            low=1e-3, high=1, low_open=False)
    if raw.get("max_steps") is not None:
        kw["max_steps"] = read_float(raw["max_steps"], join(path, "max_steps"), low=1e3, high=1e15,
                                     low_open=False, high_open=False)
    if "score" in raw:
        kw["score"] = read_choice(raw["score"], join(path, "score"), ("auto", "position", "energy", "projected"))
    o = AMSOptions(**kw)
    if o.kill >= o.particles:
        raise ConfigError(join(path, "kill"), f"{o.kill} must be smaller than ams.particles = {o.particles}")
    if o.interface_kT <= o.region_kT:
        raise ConfigError(join(path, "interface_kT"),
                          f"{o.interface_kT} must exceed ams.region_kT = {o.region_kT}")
    if o.max_replicas < o.min_replicas:
        raise ConfigError(join(path, "max_replicas"),
                          f"{o.max_replicas} must be >= ams.min_replicas = {o.min_replicas}")
    return o



# ----------------------------------------------------------------------------------
# kernels.  Kernel interface: one step of a walker of model family `fam` (0: additive
# overdamped in q, the engine's `steppers.overdamped` step `step` with its Brownian
# bridge; 1: underdamped BAOAB `steppers.underdamped.step`) with parameters `prm`
# (see _params), on lane 0 of the xoshiro state; returns (q', v', absorbed).

_P_C, _P_ITO, _P_QMIN, _P_DT, _P_SIG, _P_TH, _P_QW, _P_B, _P_IDD, _P_BR = 0, 5, 6, 7, 8, 9, 10, 11, 12, 13
_P_HK, _P_H2E, _P_HH, _P_CFR, _P_SV, _P_VTH = 14, 15, 16, 17, 18, 19
_P_ES, _P_U2, _P_DU, _P_X1, _P_EPS, _P_ZB = 20, 21, 22, 23, 24, 25
_P_E, _P_BETA = 26, 31  # contact: dc/ds (5 slots), beta_c
_NPRM = 32


#: the projected score stays below 1 until the walker is actually absorbed
_ZCAP = 0.999


@nb.njit(inline="always", error_model="numpy", fastmath=_FM)
def _score(q, v, prm, q0, den):
    """Reaction coordinate in [0, 1]: position (q0 - q) / (q0 - b); with the energy score
    (underdamped, prm[_P_ES] = 1), on the well side x >= x1 it is z_b min(1, (H - u2) /
    du), H = u(x) + eps v^2 / 2 the mechanical energy and z_b the position score of the
    barrier top, so that slow energy diffusion (weak friction) is what the levels track;
    with the projected score (contact, prm[_P_ES] = 3) it is the position score of
    x + p / x, capped at _ZCAP below 1 (only absorption scores 1)."""
    sp = (q0 - q) / den
    # contact, projected position: in eq. A4's units the momentum p decays at rate x / mu
    # and carries the walker p / x further before friction stops it
    if prm[_P_ES] == 3.0:
        return min((q0 - q - v / max(q, prm[_P_QMIN])) / den, _ZCAP)
    if prm[_P_ES] == 0.0 or q < prm[_P_X1]:
        return sp
    x = q
    u = prm[0] * x**5 + prm[1] * x**3 + prm[2] * x * x + prm[3] * x + prm[4] / x
    if prm[_P_ES] == 1.0:
        kin = 0.5 * prm[_P_EPS] * v * v
    else:  # contact: momentum v = mu(x) x', kinetic energy v^2 / (2 mu)
        kin = 0.5 * v * v / ct.effective_mass(max(x, prm[_P_QMIN]), prm[_P_E:_P_E + 5], prm[_P_EPS])
    e = (u + kin - prm[_P_U2]) / prm[_P_DU]
    return prm[_P_ZB] * min(1.0, max(0.0, e))


@nb.njit(inline="always", error_model="numpy", fastmath=_FM)
def _one_step(fam, step, q, v, st, prm):
    """Family 0: the engine's guarded overdamped step (`steppers.overdamped.STEPS[..][1]`,
    identical to its fast step wherever the guard is inactive), then the engine's exact
    reflection at a wall (Lepingle) and Brownian-bridge absorption, in the same order
    as the slow path of `steppers.overdamped.run_batch`.  Family 1: BAOAB
    (`steppers.underdamped.step`), absorbed when x <= b."""
    z = normal(st, 0)
    c5, c3, c2, c1, cm = prm[0], prm[1], prm[2], prm[3], prm[4]
    b = prm[_P_B]
    if fam == 0:
        qw = prm[_P_QW]
        idd = prm[_P_IDD]
        sig = prm[_P_SIG]
        ito, qmin, dt, th = prm[_P_ITO], prm[_P_QMIN], prm[_P_DT], prm[_P_TH]
        if step == 1:
            qn = _S01(q, z, c5, c3, c2, c1, cm, ito, qmin, dt, sig, th)
        elif step == 3:
            qn = _S11(q, z, c5, c3, c2, c1, cm, ito, qmin, dt, sig, th)
        elif step == 0:
            qn = _S00(q, z, c5, c3, c2, c1, cm, ito, qmin, dt, sig, th)
        else:
            qn = _S10(q, z, c5, c3, c2, c1, cm, ito, qmin, dt, sig, th)
        if (qw - q) * (qw - qn) * idd < QMAX:
            u = next_double(st, 0)
            d = qn - q
            mm = 0.5 * (q + qn + math.sqrt(d * d - 2.0 * sig * sig * math.log1p(-u)))
            qn = qn - max(0.0, mm - qw)
        hit = qn <= b
        if not hit and prm[_P_BR] != 0.0:
            qq = (q - b) * (qn - b) * idd
            if qq < QMAX:
                hit = next_double(st, 0) < math.exp(-qq)
        return qn, 0.0, hit
    if fam == 1:
        xn, vn = ud.step(q, v, z, c5, c3, c2, c1, cm, prm[_P_QMIN], prm[_P_HK], prm[_P_H2E], prm[_P_TH],
                          prm[_P_HH], prm[_P_CFR], prm[_P_SV], prm[_P_QW])
        return xn, vn, xn <= b
    # family 2, the inertial contact model: the step of steppers.contact.run_batch
    xx, pp = ct.step(q, v, z, prm[0:5], prm[_P_E:_P_E + 5], prm[_P_EPS], prm[_P_QMIN], prm[_P_HH],
                     prm[_P_DT], prm[_P_TH], prm[_P_BETA], prm[_P_QW])
    return xx, pp, xx <= b


@nb.njit(cache=True, error_model="numpy", fastmath=_FM)
def flux_run(fam, step, prm, q0, zA, z1, n_cycles, max_steps, st, ent_q, ent_v, out):
    """Sample Sigma entries.  out: [n_fail, fail_steps, n_success, t0_steps, n_t0, steps,
    n_entries, success_steps] (floats).  Stops after n_cycles entries or max_steps."""
    b = prm[_P_B]
    den = q0 - b
    vth = prm[_P_VTH]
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
    while n_ent < n_cycles and steps < max_steps:
        q, v, hit = _one_step(fam, step, q, v, st, prm)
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
        sc = _score(q, v, prm, q0, den)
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
    out[0] = n_fail
    out[1] = fail_steps
    out[2] = n_succ
    out[3] = t0_steps
    out[4] = n_t0
    out[5] = steps
    out[6] = n_ent
    out[7] = succ_steps


@nb.njit(inline="always", error_model="numpy", fastmath=_FM)
def _simulate(i, fam, step, prm, q0, den, zA, st, rq, rv, rs, ra, nrec, mx, max_steps, steps0):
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
        q, v, hit = _one_step(fam, step, q, v, st, prm)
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
        sc = _score(q, v, prm, q0, den)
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


@nb.njit(cache=True, error_model="numpy", fastmath=_FM)
def ams_run(fam, step, prm, q0, zA, N, k, ent_q, ent_v, n_ent, max_steps, max_iter, st,
            rq, rv, rs, ra, nrec, mx, out):
    """One AMS run for p = P(absorbed before A | Sigma entry).
    out: [log_w, n_absorbed, iterations, steps, mean age of absorbed (steps), code]."""
    b = prm[_P_B]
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
        rs[i, 0] = _score(q, ent_v[e], prm, q0, den)
        ra[i, 0] = 0
        nrec[i] = 1
        n, code = _simulate(i, fam, step, prm, q0, den, zA, st, rq, rv, rs, ra, nrec, mx,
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
        srt[:] = mx
        srt.sort()
        Z = srt[k - 1]
        if Z >= 1.0:
            break
        ns = 0
        for i in range(N):
            if mx[i] > Z:
                surv[ns] = i
                ns += 1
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
            n, code = _simulate(i, fam, step, prm, q0, den, zA, st, rq, rv, rs, ra, nrec, mx,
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
    raise ConfigError("langevin.model", f"AMS has no kernel for model {model!r} "
                                        "(supported: overdamped, underdamped, contact, contact_overdamped)")


def _params(problem, opts, dt: float, score: str = "position", landscape=None, s: float = 0.0):
    from .ensemble import THETA

    fam = _family(problem.model)
    prm = np.zeros(_NPRM)
    prm[:5] = problem.c
    prm[_P_ITO] = problem.ito / problem.beta
    prm[_P_QMIN] = 0.5 * problem.b
    prm[_P_DT] = dt
    prm[_P_SIG] = math.sqrt(2.0 * dt / problem.beta)
    prm[_P_TH] = THETA
    prm[_P_QW] = problem.qw
    prm[_P_B] = problem.b
    prm[_P_IDD] = problem.beta / dt
    prm[_P_BR] = 1.0 if (fam == 0 and opts.crossing_correction) else 0.0
    step = 2 * (0 if problem.model == "overdamped" else 1) + (1 if opts.scheme == "heun" else 0)
    if fam == 2:
        prm[_P_BR] = 0.0
        prm[_P_HH] = 0.5 * dt
        prm[_P_EPS] = problem.eps
        prm[_P_E:_P_E + 5] = problem.e
        prm[_P_BETA] = problem.beta
        mu0 = float(ct.effective_mass(problem.q0, np.asarray(problem.e, dtype=float), problem.eps))
        prm[_P_VTH] = math.sqrt(mu0 / (problem.beta * problem.q0))  # Maxwell, local temperature
    if fam == 1:
        eps = problem.eps
        cfr = math.exp(-dt / eps)
        prm[_P_HH] = 0.5 * dt
        prm[_P_HK] = 0.5 * dt / eps
        prm[_P_H2E] = dt * dt / eps
        prm[_P_CFR] = cfr
        prm[_P_SV] = math.sqrt(max(0.0, 1.0 - cfr * cfr) / (problem.beta * eps))
        prm[_P_VTH] = math.sqrt(1.0 / (problem.beta * eps))
    if score == "energy":  # inertial families only (checked in `prepare`)
        eq = landscape.equilibria(np.array([s]))
        x1, x2 = float(eq.x1[0]), float(eq.x2[0])
        u2 = float(reduced_energy(problem.c, x2))
        prm[_P_ES] = 1.0 if fam == 1 else 2.0  # how _score gets the kinetic energy
        prm[_P_U2] = u2
        prm[_P_DU] = float(reduced_energy(problem.c, x1)) - u2
        prm[_P_X1] = x1
        prm[_P_EPS] = problem.eps
        prm[_P_ZB] = (problem.q0 - x1) / (problem.q0 - problem.b)
    elif score == "projected":  # contact only (checked in `prepare`)
        prm[_P_ES] = 3.0
    return prm, step, fam


def _score_kind(model: str, aopts: AMSOptions) -> str:
    """auto: the energy score for `underdamped` (weak friction: energy diffusion); the
    projected position x + p / x for `contact` (strong friction with inertia: where the
    momentum alone would carry the walker; 40x fewer steps than the position score at
    20 kT_c for the same error, README "Rare events"); the position score otherwise."""
    if aopts.score == "auto":
        return {"underdamped": "energy", "contact": "projected"}.get(model, "position")
    return aopts.score


def score_levels(problem, s: float, landscape, aopts: AMSOptions) -> tuple[float, float]:
    """(z_A, z_1): score levels of A and Sigma, where beta (u - u_well) = region_kT and
    interface_kT on the barrier side of the well, clipped to 1/4 and 1/2 of the score of
    the barrier top."""
    eq = landscape.equilibria(np.array([s]))
    x1, x2 = float(eq.x1[0]), float(eq.x2[0])
    c = problem.c
    u2 = float(reduced_energy(c, x2))
    to_q = (lambda x: 0.5 * x * x) if problem.model == "contact_overdamped" else (lambda x: x)
    den = problem.q0 - problem.b

    def z_of(x):
        return (problem.q0 - to_q(x)) / den

    def x_at(e):  # beta (u(x) - u2) = e on [x1, x2] (u decreasing there)
        lo, hi = x1, x2
        if problem.beta * (float(reduced_energy(c, x1)) - u2) <= e:
            return x1
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            if problem.beta * (float(reduced_energy(c, mid)) - u2) > e:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    zb = z_of(x1)
    if _score_kind(problem.model, aopts) == "energy":
        bdu = problem.beta * (float(reduced_energy(c, x1)) - u2)
        zA = zb * min(aopts.region_kT / bdu, 0.25)
        z1 = zb * min(aopts.interface_kT / bdu, 0.5)
        return zA, max(z1, 1.5 * zA)
    zA = min(z_of(x_at(aopts.region_kT)), 0.25 * zb)
    z1 = min(z_of(x_at(aopts.interface_kT)), 0.5 * zb)
    return zA, max(z1, 1.5 * zA)


def _replica(fam, step, prm, q0, zA, z1, aopts, max_steps, ss, cap0=1024, N=None, nc=None):
    """One replica: flux run + AMS run.  Returns a dict of raw counts (steps units)."""
    cap = cap0
    N = aopts.particles if N is None else N
    nc = aopts.flux_cycles if nc is None else nc
    while True:
        st = rng.seed_lanes(ss, 1)
        ent_q = np.empty(nc)
        ent_v = np.empty(nc)
        fo = np.zeros(8)
        flux_run(fam, step, prm, q0, zA, z1, nc, max_steps, st, ent_q, ent_v, fo)
        n_ent = int(fo[6])
        if n_ent == 0:
            raise RuntimeError("ams: flux run found no interface entry within the step budget")
        rq = np.empty((N, cap))
        rv = np.empty((N, cap))
        rs = np.empty((N, cap))
        ra = np.empty((N, cap), dtype=np.int64)
        nrec = np.zeros(N, dtype=np.int64)
        mx = np.zeros(N)
        ao = np.zeros(6)
        ams_run(fam, step, prm, q0, zA, N, aopts.kill, ent_q, ent_v, n_ent,
                max(max_steps - fo[5], 1.0), 10**8, st, rq, rv, rs, ra, nrec, mx, ao)
        if int(ao[5]) == 1:  # record buffer full: rerun the same replica (same stream)
            cap *= 4
            if cap > 1 << 22:
                raise RuntimeError("ams: record buffer beyond 4M states per particle")
            continue
        break
    log_p = ao[0] + (math.log(ao[1] / N) if ao[1] > 0 else -math.inf)
    return dict(n_fail=fo[0], fail_steps=fo[1], n_succ=fo[2], succ_steps=fo[7], t0_steps=fo[3],
                n_t0=fo[4], flux_steps=fo[5], n_entries=n_ent, log_p=log_p, levels=ao[2],
                ams_steps=ao[3], react_steps=ao[4], code=int(ao[5]), truncated=n_ent < nc)


def _pooled_log_T(reps: list[dict], dt: float) -> float:
    """log T (model time units) from pooled replica statistics (see module doc)."""
    n_fail = sum(r["n_fail"] for r in reps)
    fail = sum(r["fail_steps"] for r in reps)
    n_t0 = sum(r["n_t0"] for r in reps)
    t0 = sum(r["t0_steps"] for r in reps) / max(n_t0, 1)
    lp = np.array([r["log_p"] for r in reps])
    # mean of p in log space (p may be far below 1e-300)
    if np.all(np.isneginf(lp)):
        return math.inf
    m = lp.max()
    log_pbar = m + math.log(np.mean(np.exp(lp - m)))
    w = np.exp(lp - m)
    tau_s = float(np.sum(w * np.array([r["react_steps"] for r in reps])) / np.sum(w))
    tau_f = fail / n_fail if n_fail > 0 else 0.0
    # T = t0 + tau_f (1 - p) / p + tau_s, in log space
    one_minus = -math.expm1(log_pbar)
    big = math.log(tau_f * one_minus) - log_pbar if tau_f * one_minus > 0 else -math.inf
    return math.log(dt) + np.logaddexp(big, math.log(t0 + tau_s) if t0 + tau_s > 0 else -math.inf)


def ideal_se(log_p: float, N: int, R: int) -> float:
    """Standard error of ln(mean p_hat) over R replicas of N particles in the idealised
    setting (score = committor, continuous levels, k = 1), where p_hat = (1 - 1/N)^J with
    J ~ Poisson(N ln 1/p): Var(p_hat) / p^2 = p^(-1/N) - 1.  For large N this is the
    smallest variance any score achieves: the asymptotic variance of AMS is
    p^2 ln(1/p) / N plus a non-negative term that vanishes only for the committor
    (Cerou, Delyon, Guyader & Rousset 2019, SIAM/ASA J. Uncertainty Quantification 7:1;
    continuous levels.  For this discrete-time chain the bound is checked by measurement
    in tests/rare/test_calibration.py).  It bounds the reported
    error from below, so that a pilot of replicas that happen to agree closely (10 of
    them can, for a right-skewed p_hat) cannot report an error several times too small."""
    if not (math.isfinite(log_p) and N > 0 and R > 0):
        return math.nan
    return math.sqrt(math.expm1(max(0.0, -log_p) / N) / R)


def _pooled_log_p(reps) -> float:
    lp = np.array([r["log_p"] for r in reps])
    if not np.any(np.isfinite(lp)):
        return -math.inf
    m = lp.max()
    return float(m + math.log(np.mean(np.exp(lp - m))))


def _reported_se(reps, dt, log_T, N) -> float:
    """max(jackknife over replicas, ideal-AMS floor `ideal_se`) for ln T."""
    se = _jackknife_se(reps, dt, log_T)
    floor = ideal_se(_pooled_log_p(reps), N, len(reps))
    return max(se, floor) if math.isfinite(floor) else se


def _jackknife_se(reps, dt, full):
    R = len(reps)
    if R < 2:
        return math.inf
    loo = np.array([_pooled_log_T(reps[:i] + reps[i + 1:], dt) for i in range(R)])
    if not np.all(np.isfinite(loo)):
        return math.inf
    return float(math.sqrt((R - 1) / R * np.sum((loo - loo.mean()) ** 2)))


@dataclass(frozen=True)
class RowSetup:
    problem: object
    dt: float  # model time units
    zA: float
    z1: float
    fam: int
    prm: np.ndarray
    step: object


def prepare(setup, lopts, aopts, s: float, K: float) -> RowSetup:
    from .ensemble import build_problem, choose_dt

    problem = build_problem(setup, lopts, float(s), float(K))
    _family(problem.model)
    dt = choose_dt(problem, lopts)
    if aopts.score == "energy" and problem.model not in ("underdamped", "contact"):
        raise ConfigError("ams.score", f"'energy' needs langevin.model: underdamped or contact (got {problem.model!r})")
    if aopts.score == "projected" and problem.model != "contact":
        raise ConfigError("ams.score", f"'projected' needs langevin.model: contact (got {problem.model!r})")
    score = _score_kind(problem.model, aopts)
    prm, step, fam = _params(problem, lopts, dt, score, setup.landscape, float(s))
    zA, z1 = score_levels(problem, float(s), setup.landscape, aopts)
    return RowSetup(problem, dt, zA, z1, fam, prm, step)


def run_row(setup, lopts, aopts: AMSOptions, seed: int, row_index: int, s: float, K: float) -> dict:
    """Everything `method: ams` reports for one grid row (SI units)."""
    wall0 = time.perf_counter()
    rs = prepare(setup, lopts, aopts, s, K)
    target = aopts.target_rel_error if aopts.target_rel_error is not None else lopts.target_rel_error
    budget = aopts.max_steps if aopts.max_steps is not None else lopts.max_steps
    reps: list[dict] = []
    steps = 0.0
    stop = ""
    # Two-stage design (a pilot of min_replicas, then the number the pilot's per-replica
    # variance asks for; at most 3 extensions): stopping at the first replica whose
    # running error estimate dips below the target would bias the reported error low.
    goal = aopts.min_replicas
    stages = 0
    N, nc = replica_size(rs, aopts)
    while not stop:
        while len(reps) < goal:
            ss = np.random.SeedSequence([AMS_ID, int(row_index), len(reps), int(seed)])
            rep = _replica(rs.fam, rs.step, rs.prm, rs.problem.q0, rs.zA, rs.z1, aopts,
                           max(budget - steps, 1e3), ss, N=N, nc=nc)
            reps.append(rep)
            steps += rep["flux_steps"] + rep["ams_steps"]
            if rep["code"] == 2 or rep["truncated"] or steps >= budget:
                stop = "max_steps"
                break
            if time.perf_counter() - wall0 >= lopts.max_wall_s:
                stop = "max_wall_s"
                break
        if stop:
            break
        log_T = _pooled_log_T(reps, rs.dt)
        se = _reported_se(reps, rs.dt, log_T, N)
        if se <= target:
            stop = "target"
            break
        if len(reps) >= aopts.max_replicas:
            stop = "max_replicas"
            break
        if stages >= 3:
            stop = "stages"
            break
        stages += 1
        need = len(reps) * (se / target) ** 2 * 1.1 if math.isfinite(se) else 4 * len(reps)
        goal = int(min(aopts.max_replicas, max(len(reps) + 2, math.ceil(need))))
    ok = [r for r in reps if r["code"] == 0 and not r["truncated"]]
    if len(ok) >= 2:
        log_T = _pooled_log_T(ok, rs.dt)
        se_jk = _jackknife_se(ok, rs.dt, log_T)
        se = _reported_se(ok, rs.dt, log_T, N)
    else:
        log_T, se, se_jk = math.nan, math.nan, math.nan
    tu = rs.problem.time_unit
    log_rate = -(log_T + math.log(tu)) if math.isfinite(log_T) else math.nan
    n_fail = sum(r["n_fail"] for r in ok)
    log_p = _pooled_log_p(ok) if ok else math.nan
    log_p = log_p if math.isfinite(log_p) else math.nan
    from scipy import stats

    # CI on ln rate: Student t with (replicas - 1) dof while the jackknife (an estimate
    # with that many dof) sets the error; the normal quantile when the idealised floor
    # does, which is a property of N and p, not an estimate from the replicas
    # (scripts/calibrate_ams.py measures the coverage of both)
    level = 0.5 + 0.5 * lopts.ci_level
    if se == se and se_jk == se_jk and se > se_jk:
        z = float(stats.norm.ppf(level))
    else:
        z = float(stats.t.ppf(level, max(len(ok) - 1, 1)))
    return dict(
        log_rate=log_rate, log_rate_stderr=se, log_rate_stderr_jackknife=se_jk,
        rate=math.exp(log_rate) if math.isfinite(log_rate) and log_rate < 700 else (0.0 if log_rate == log_rate else math.nan),
        log_p_reach=log_p,
        cycle_time=(sum(r["fail_steps"] for r in ok) / n_fail * rs.dt * tu) if n_fail else math.nan,
        n_replicas=len(reps), n_particles=N,
        n_levels=float(np.mean([r["levels"] for r in ok])) if ok else math.nan,
        n_steps=int(steps), dt=rs.dt * tu, k_dt=rs.dt * rs.problem.k_scale,
        z_region=rs.zA, z_interface=rs.z1, bias_bound=lopts.max_bias,
        stop_reason=stop, wall_time=time.perf_counter() - wall0,
        log_rate_ci_low=log_rate - z * se if se == se else math.nan,
        log_rate_ci_high=log_rate + z * se if se == se else math.nan,
    )


#: particles per unit of ln(1/p): keeps the per-replica relative variance of p_hat near
#: 1/8, so that replica estimates are not heavy-tailed and the jackknife error holds
PARTICLES_PER_LN_P = 8


def _ln_inv_p_est(rs) -> float:
    pb = rs.problem
    return max(0.0, math.log(max(pb.T_pred * max(pb.k_scale, 1e-12) / 4.0, 1.0)))


def replica_size(rs, aopts) -> tuple[int, int]:
    """(N, flux cycles) per replica: N = max(ams.particles, 8 ln(1/p_est)) (rounded up to
    a multiple of 10; p_est from the predicted MFPT, a deterministic function of the row),
    flux cycles scaled by the same factor."""
    N = aopts.particles
    want = PARTICLES_PER_LN_P * _ln_inv_p_est(rs)
    if want > N:
        N = int(10 * math.ceil(want / 10))
    return N, int(math.ceil(aopts.flux_cycles * N / aopts.particles))


def expected_steps(setup, lopts, aopts, s: float, K: float, target: float) -> float:
    """A-priori AMS cost in steps for relative error `target` (for `auto` and --dry-run):
    per replica (flux_cycles + particles (1 + ln(1/p) / k)) excursions of ~ (2 / k_well) / dt
    steps, and ~ (2 / flux_cycles + 1.5 (1 + ln 1/p) / particles) / target^2 replicas, with
    p ~ T_cycle / T_pred.  Within a factor ~3 of the measured cost (scripts/bench_rare.py)."""
    rs = prepare(setup, lopts, aopts, s, K)
    pb = rs.problem
    k_well = max(pb.k_scale, 1e-12)
    exc = max(20.0, 4.0 / (k_well * rs.dt))
    if pb.model == "underdamped":
        exc *= max(1.0, math.sqrt(pb.eps * pb.k_scale))
    ln_inv_p = _ln_inv_p_est(rs)
    N, nc = replica_size(rs, aopts)
    per_rep = exc * (nc + N * (1.0 + ln_inv_p / aopts.kill))
    relvar = 2.0 / nc + 1.5 * (1.0 + ln_inv_p) / N
    reps = max(aopts.min_replicas, relvar / target**2)
    return per_rep * reps


# ----------------------------------------------------------------------------------
# method: ams

EXTRA_COLUMNS = {
    "log_rate_stderr": "1",
    "log_rate_stderr_jackknife": "1",
    "rate_ci_low": "1/s",
    "rate_ci_high": "1/s",
    "log_p_reach": "1",
    "cycle_time": "s",
    "n_replicas": "1",
    "n_particles": "1",
    "n_levels": "1",
    "n_steps": "1",
    "dt": "s",
    "k_dt": "1",
    "z_region": "1",
    "z_interface": "1",
    "bias_bound": "1",
    "wall_time": "s",
    "stop_reason": "",
}
COLUMNS = {**COMMON_COLUMNS, **EXTRA_COLUMNS}
_INT = ("n_replicas", "n_particles", "n_steps")


def rows_to_columns(config, rows, per_row: list[dict]) -> tuple[dict, list[str]]:
    """MethodResult columns (and warnings) from per-row `run_row` dicts."""
    _du, _beta, _k1, _k2, columns = contact_scales(config.setup, rows)
    log_rate = np.array([r["log_rate"] for r in per_row], dtype=float)
    se = np.array([r["log_rate_stderr"] for r in per_row], dtype=float)
    cols = rate_columns(log_rate)
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        cols["rate_stderr"] = cols["rate"] * se
        columns["rate_ci_low"] = np.exp(np.array([r["log_rate_ci_low"] for r in per_row], dtype=float))
        columns["rate_ci_high"] = np.exp(np.array([r["log_rate_ci_high"] for r in per_row], dtype=float))
    columns.update(cols)
    names = [n for n in EXTRA_COLUMNS if n not in ("rate_ci_low", "rate_ci_high")]
    columns.update(stack_row_values(per_row, names, ints=_INT, strings=("stop_reason",)))
    warnings = []
    for i, r in zip(rows.index, per_row):
        if not math.isfinite(r["log_rate"]):
            warnings.append(f"ams: row {i}: no estimate (stop_reason {r['stop_reason']}); rate is NaN")
        elif r["stop_reason"] != "target":
            warnings.append(f"ams: row {i}: stopped by {r['stop_reason']} at relative stderr "
                            f"{r['log_rate_stderr']:.3g} (target not reached)")
    return columns, warnings


def run_ams(config, rows) -> MethodResult:
    lopts = config.section("langevin")
    aopts = config.section("ams")
    per_row = [run_row(config.setup, lopts, aopts, config.seed, int(i), float(s), float(K))
               for i, s, K in zip(rows.index, rows.reduced_load, rows.K)]
    columns, warnings = rows_to_columns(config, rows, per_row)
    return MethodResult(columns, warnings=warnings)


#: measured AMS throughput (steps per CPU-second, scalar kernel; scripts/bench_rare.py)
STEPS_PER_CPU_S = 1.1e7


def _cost(config, rows):
    lopts = config.section("langevin")
    aopts = config.section("ams")
    target = aopts.target_rel_error if aopts.target_rel_error is not None else lopts.target_rel_error
    out = np.empty(len(rows))
    for j, (s, K) in enumerate(zip(rows.reduced_load, rows.K)):
        try:
            out[j] = expected_steps(config.setup, lopts, aopts, float(s), float(K), target) / STEPS_PER_CPU_S
        except Exception:  # noqa: BLE001 - a cost estimate must never fail a dry run
            out[j] = 1.0
    return out


AMS = (Method("ams", run_ams, COLUMNS, stochastic=True, batch_size=1, cost=_cost,
                sections=("langevin", "ams"),
                description="rare-event rate by adaptive multilevel splitting on the Langevin "
                            "steppers (flux x AMS probability), stderr from replicas"))
