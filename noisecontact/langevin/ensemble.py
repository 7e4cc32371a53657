"""One grid row of `method: langevin`: set up the model, pick dt, run batches of
trajectories until the rate's relative standard error reaches the target.

Start: every trajectory starts in the well, at x2 (the stable contact radius a2(P);
a_p for the flat punch), with a Maxwell velocity for the inertial model.  Absorbing
point: absorb_at * x1, the same point the `mfpt` quadrature uses, so `mfpt` is the
exact reference of the `overdamped` model and `mfpt_contact` that of
`contact_overdamped`.

Streams: batch j of grid row i draws from SeedSequence([METHOD_ID, i, j, root_seed])
(ids first, root last), so a row's numbers depend on (seed, row, options) only: any
--workers value, shard or order gives bit-identical results.  The stop rule depends only
on those numbers, except `max_wall_s`, which depends on the machine's speed: a row that
stopped for it records stop_reason = "max_wall_s" and is not reproducible (documented).

dt: auto picks dt = kdt / k_scale, k_scale the fastest local relaxation rate of the
region a walker visits (barrier curvature |u''(x1)|, well curvature u''(x2), the largest
curvature below beta (u - u2) = 3 above the well (the a^5 wall under strong noise), and
beta F_wall^2 for a well at the punch wall), with kdt calibrated against the exact MFPT
to keep the rate bias below max_bias (docs/sections/langevin.md, scripts/bench_accuracy.py).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..contact.base import reduced_curvature, reduced_energy, reduced_force
from ..rates.contact_mfpt import contact_overdamped_scales
from .. import streams
from . import estimators, rng

METHOD_ID = streams.LANGEVIN
THETA = 0.5  # step guard threshold (dt k): never reached where kdt is auto-chosen

#: kdt at max_bias = 0.005 for each scheme (measured: Heun + bridge stays within
#: 0.7% up to kdt = 0.2 and within 0.3% at 0.05; Euler + bridge has bias ~ -0.24 kdt)
KDT = {"heun": 0.05, "euler": 0.02, "baoab": 0.05}


@dataclass(frozen=True)
class Problem:
    model: str
    c: np.ndarray  # (5,) coefficients of u(x)
    q0: float  # start (model coordinate)
    b: float  # absorbing point (model coordinate)
    qw: float  # reflecting wall (model coordinate; inf if none)
    beta: float  # U_b / kT of the model
    time_unit: float  # seconds per model time unit
    k_scale: float  # fastest local rate, 1 / model time unit
    T_pred: float  # predicted mean waiting time, model time units
    q_barrier: float = 0.0  # barrier top x1 (model coordinate)
    eps: float = 0.0  # underdamped: tau_L / tau0; contact: eps_c = m U_b / (Pc^2 tau_c^2)
    ito: float = 0.0
    e: np.ndarray | None = None  # contact: dc/ds (the compliance delta = -(U_b/Pc) du/ds)


def _thermal_curvature(c, x1, x2, beta, x_wall, in_y: bool) -> float:
    """Largest u'' (or u''/x in y) on [x1, x_hi], beta (u(x_hi) - u2) = 3 (or the wall)."""
    u2 = float(reduced_energy(c, x2))
    if math.isfinite(x_wall):
        hi = x_wall
    else:
        hi = x2 + 0.05
        for _ in range(200):
            if beta * (float(reduced_energy(c, hi)) - u2) >= 3.0:
                break
            hi = x2 + 1.5 * (hi - x2)
    x = np.linspace(x1, hi, 257)
    k = np.abs(reduced_curvature(c, x))
    if in_y:
        k = k / x
    return float(k.max())


def build_problem(setup, opts, s: float, K: float) -> Problem:
    from ..rates.mfpt import contact_log_mfpt

    ls = setup.landscape
    sa = np.array([s])
    c = ls.coefficients(sa)[0]
    eq = ls.equilibria(sa)
    x1, x2 = float(eq.x1[0]), float(eq.x2[0])
    k1, k2 = (float(v[0]) for v in ls.reduced_curvatures(sa))
    xw = ls.x_wall
    b = setup.absorb_at * x1
    if opts.model in ("overdamped", "underdamped"):
        beta = float(ls.energy_scale / setup.kT_eff(K))
        kw = beta * float(reduced_force(c, xw)) ** 2 if math.isfinite(xw) else k2
        k_scale = max(k1, kw, _thermal_curvature(c, x1, x2, beta, xw, False))
        T = math.exp(float(contact_log_mfpt(ls, sa, np.array([beta]), setup.absorb_at)[0]))
        if opts.model == "overdamped":
            return Problem("overdamped", c, x2, b, xw, beta, setup.time_scale, k_scale, T, q_barrier=x1)
        eps = setup.tau_L / setup.time_scale
        r = math.sqrt(eps * k1)
        kappa = r / (math.sqrt(0.25 + r * r) + 0.5)
        # energy-diffusion regime (r >> 1) is slower than kramers_moderate: pad by (1 + r)
        T_pred = T * r / kappa * (1.0 + 0.1 * r)
        return Problem("underdamped", c, x2, b, xw, beta, setup.time_scale, k_scale, T_pred, q_barrier=x1,
                       eps=eps)
    if opts.model == "contact_overdamped":
        from ..rates.contact_mfpt import contact_overdamped_log_mfpt

        beta_c, tau_c = contact_overdamped_scales(setup, opts, K)
        beta_c = float(beta_c)
        ito = 1.0 if opts.interpretation == "ito" else 0.0
        kw = beta_c * float(reduced_force(c, xw)) ** 2 if math.isfinite(xw) else k2 / x2
        k_scale = max(k1 / x1, kw, _thermal_curvature(c, x1, x2, beta_c, xw, True))
        T = math.exp(float(contact_overdamped_log_mfpt(ls, sa, np.array([beta_c]), setup.absorb_at,
                                                       ito=bool(ito))[0]))
        qw = 0.5 * xw * xw if math.isfinite(xw) else math.inf
        return Problem("contact_overdamped", c, 0.5 * x2 * x2, 0.5 * b * b, qw, beta_c, tau_c,
                       k_scale, T, q_barrier=0.5 * x1 * x1, ito=ito)
    if opts.model == "contact":
        from ..rates.contact_mfpt import contact_overdamped_log_mfpt

        beta_c, tau_c = contact_overdamped_scales(setup, opts, K)
        beta_c = float(beta_c)
        h = 1e-6
        e = (ls.coefficients(np.array([s + h]))[0] - ls.coefficients(np.array([s - h]))[0]) / (2 * h)
        eps_c = setup.m * ls.energy_scale / (ls.critical_load**2 * tau_c**2)
        x_hi = xw if math.isfinite(xw) else _thermal_edge(c, x2, beta_c)
        xs = np.linspace(x1, x_hi, 257)
        d = sum(p * e[i] * xs ** (p - 1) for i, p in enumerate((5, 3, 2, 1, -1)))
        mu = eps_c * d * d
        kk = np.abs(reduced_curvature(c, xs))
        tmin = float(np.min(np.minimum(mu / xs, np.sqrt(mu / np.maximum(kk, 1e-300)))))
        T = math.exp(float(contact_overdamped_log_mfpt(ls, sa, np.array([beta_c]), setup.absorb_at)[0]))
        return Problem("contact", c, x2, b, xw, beta_c, tau_c, 1.0 / tmin, 3.0 * T, q_barrier=x1,
                       eps=eps_c, e=e)
    raise ValueError(f"unknown langevin model {opts.model!r}")


def _thermal_edge(c, x2, beta) -> float:
    u2 = float(reduced_energy(c, x2))
    hi = x2 + 0.05
    for _ in range(200):
        if beta * (float(reduced_energy(c, hi)) - u2) >= 3.0:
            break
        hi = x2 + 1.5 * (hi - x2)
    return hi


def choose_dt(problem: Problem, opts) -> float:
    """Time step in model units (explicit opts.dt is in seconds)."""
    if opts.dt is not None:
        return opts.dt / problem.time_unit
    scheme = "baoab" if problem.model in ("underdamped", "contact") else opts.scheme
    kdt = KDT[scheme] * math.sqrt(opts.max_bias / 0.005) if scheme != "euler" else KDT["euler"] * opts.max_bias / 0.005
    kdt = min(kdt, 0.2 if scheme != "euler" else 0.1)
    if problem.model == "contact":
        return kdt / problem.k_scale  # k_scale = 1 / min(mu/x, 1/omega) over the well
    if problem.model == "underdamped":
        omega = math.sqrt(problem.k_scale / problem.eps)
        return kdt * min(problem.eps * 2.0, 1.0 / omega)
    return kdt / problem.k_scale


def _kernel(problem: Problem, opts):
    if problem.model == "contact":
        from .steppers import contact as ct

        def run(state, dt, n_max, n, out_t, out_c):
            return ct.run_batch(state, problem.c, problem.e, problem.q0, problem.b, problem.qw, problem.beta,
                                problem.eps, dt, n_max, n, THETA, out_t, out_c)
        return run
    if problem.model == "underdamped":
        from .steppers import underdamped as ud

        def run(state, dt, n_max, n, out_t, out_c):
            return ud.run_batch(state, problem.c, problem.q0, problem.b, problem.qw, problem.beta,
                                problem.eps, dt, n_max, n, THETA, out_t, out_c)
        return run
    from .steppers import overdamped as od

    model = 0 if problem.model == "overdamped" else 1
    kernel = od.KERNELS[(model, 1 if opts.scheme == "heun" else 0)]
    x_from = math.sqrt(2.0 * problem.q_barrier) if model else problem.q_barrier
    x_to = 1.0 if math.isfinite(problem.qw) else 100.0 * x_from

    def run(state, dt, n_max, n, out_t, out_c):
        q_hi = od.guard_threshold(problem.c, model, problem.ito / problem.beta, dt, THETA, x_from, x_to)
        return kernel(state, problem.c, problem.ito, problem.q0, problem.b, problem.qw, problem.beta,
                      dt, n_max, n, opts.crossing_correction, THETA, q_hi, out_t, out_c)
    return run


def run_row(setup, opts, seed: int, row_index: int, s: float, K: float) -> dict:
    """Everything `method: langevin` reports for one grid row."""
    wall0 = time.perf_counter()
    problem = build_problem(setup, opts, float(s), float(K))
    dt = choose_dt(problem, opts)
    if opts.t_max is None:
        t_max = 50.0 * problem.T_pred
    else:
        t_max = opts.t_max / problem.time_unit
    n_max = int(min(max(1.0, math.ceil(t_max / dt)), opts.max_steps / min(opts.lanes, opts.max_trajectories), 2**62))
    t_max = n_max * dt
    run = _kernel(problem, opts)
    want = math.ceil(1.0 / opts.target_rel_error**2)
    times, cens = [], []
    n_done = d = steps = 0
    batch = 0
    stop = ""
    while True:
        # batch size: enough for the target at the observed event fraction (deterministic)
        frac = 1.0 if n_done == 0 else max(d, 1) / n_done
        n = math.ceil(max(want - d, 1) / frac * 1.05)
        n = min(n, opts.batch_trajectories, opts.max_trajectories - n_done)
        if n_done:
            per = steps / n_done
            n = min(n, int((opts.max_steps - steps) / max(per, 1.0)))
        if n <= 0:
            stop = "max_steps" if n_done < opts.max_trajectories else "max_trajectories"
            break
        state = rng.seed_lanes(np.random.SeedSequence([METHOD_ID, int(row_index), batch, int(seed)]),
                               opts.lanes)
        out_t = np.empty(n)
        out_c = np.empty(n, dtype=np.uint8)
        steps += int(run(state, dt, n_max, n, out_t, out_c))
        times.append(out_t)
        cens.append(out_c)
        n_done += n
        d += int(n - out_c.sum())
        batch += 1
        if d >= want:
            stop = "target"
            break
        if n_done >= opts.max_trajectories:
            stop = "max_trajectories"
            break
        if steps >= opts.max_steps:
            stop = "max_steps"
            break
        if time.perf_counter() - wall0 >= opts.max_wall_s:
            stop = "max_wall_s"
            break
    t = np.concatenate(times) * problem.time_unit
    cflag = np.concatenate(cens).astype(bool)
    est = estimators.censored_rate(t, cflag, opts.ci_level)
    mean, cv = estimators.waiting_time_moments(t, cflag)
    z, p = estimators.exponential_score_test(t, cflag)
    out = dict(est)
    out.update(n_trajectories=n_done, mean_waiting_time=mean, cv_waiting_time=cv,
               exp_test_z=z, exp_test_pvalue=p, dt=dt * problem.time_unit, n_steps=steps,
               t_max=t_max * problem.time_unit, stop_reason=stop, bias_bound=opts.max_bias,
               wall_time=time.perf_counter() - wall0, k_dt=dt * problem.k_scale,
               exact_mean=problem.T_pred * problem.time_unit if "overdamped" in problem.model else math.nan)
    out["waiting_times"] = _structured(t, cflag)
    return out


def _structured(t, cflag):
    arr = np.empty(t.size, dtype=[("t", "<f8"), ("censored", "?")])
    arr["t"] = t
    arr["censored"] = cflag
    return arr
