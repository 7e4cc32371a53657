"""One grid row of `method: langevin`: run batches of trajectories of the row's model
(`models.py`: problem, dt, kernel) until the rate's relative standard error reaches the
target.

Streams: batch j of grid row i draws from SeedSequence([METHOD_ID, i, j, root_seed])
(ids first, root last), so a row's numbers depend on (seed, row, options) only: any
--workers value, shard or order gives bit-identical results.  The stop rule depends only
on those numbers, except `max_wall_s`, which depends on the machine's speed: a row that
stopped for it records stop_reason = "max_wall_s" and is not reproducible (documented).
"""
from __future__ import annotations

import math
import time

import numpy as np

from .. import rowstate, streams
from . import estimators, rng
from .models import build_problem, choose_dt

METHOD_ID = streams.LANGEVIN


def run_langevin_row(setup, opts, seed: int, row_index: int, s: float, K: float, control=None) -> dict:
    """Everything `method: langevin` reports for one grid row.

    Batches run in bounded kernel calls (`BatchKernel.chunk`, ~0.2 s each at the
    model's measured speed); between calls the row's `RowControl` (`control`, default
    `rowstate.current()`) may checkpoint it, print progress or stop it (RowStopped),
    and `max_wall_s` is checked.  A row resumed from its checkpoint continues the same
    batch on the same lane states, so its numbers are those of an uninterrupted run.

    `max_wall_s` stops a row inside a batch: the trajectories in flight are censored at
    their current age and the ones not started are dropped (stop_reason = max_wall_s).
    The censored-rate MLE stays consistent (docs/langevin.md, "Bounded kernel calls")."""
    ctrl = control if control is not None else rowstate.current()
    with ctrl.row("langevin", row_index) as rc:
        return _run_row(rc, setup, opts, seed, row_index, s, K)


def _run_row(rc, setup, opts, seed, row_index, s, K) -> dict:
    problem = build_problem(setup, opts, float(s), float(K))
    dt = choose_dt(problem, opts)
    if opts.t_max is None:
        t_max = 50.0 * problem.T_pred
    else:
        t_max = opts.t_max / problem.time_unit
    n_max = int(min(max(1.0, math.ceil(t_max / dt)), opts.max_steps / min(opts.lanes, opts.max_trajectories), 2**62))
    t_max = n_max * dt
    run = problem.model.runner(problem, opts)
    want = math.ceil(1.0 / opts.target_rel_error**2)
    budget = rc.chunk_budget(problem.model.steps_per_cpu_s)
    # the row's state at the last batch boundary (replaced as a whole, never mutated)
    done = ((), (), 0, 0, 0, 0)  # times, cens (tuples of arrays), n_done, d, steps, batch
    fly = None  # the batch in flight: (n, state, out_t, out_c, lanes, steps so far)
    saved = rc.restore()
    if saved is not None:
        done = ((saved["times"],), (saved["cens"],), int(saved["n_done"]), int(saved["d"]), int(saved["steps"]),
                int(saved["batch"]))
        if "fly_state" in saved:
            fly = (int(saved["fly_n"]), saved["fly_state"].copy(), saved["fly_t"].copy(), saved["fly_c"].copy(),
                   tuple(saved[f"fly_lanes{k}"].copy() for k in range(4)), int(saved["fly_steps"]))

    def snapshot():
        times, cens, n_done, d, steps, batch = done
        out = dict(times=_cat(times, float), cens=_cat(cens, np.uint8), n_done=n_done, d=d, steps=steps, batch=batch)
        if fly is not None:
            n, state, out_t, out_c, lanes, fsteps = fly
            out.update(fly_n=n, fly_state=state, fly_t=out_t, fly_c=out_c, fly_steps=fsteps,
                       **{f"fly_lanes{k}": a for k, a in enumerate(lanes)})
        return out

    def progress():
        _t, _c, n_done, d, _s, _b = done
        n_fly = int(fly[4][3][1]) if fly is not None else 0
        err = 1.0 / math.sqrt(d) if d else math.inf
        return (f"{n_done} trajectories finished (+{n_fly} started in batch {done[5]}), {d} events, "
                f"rel. error {err:.3g} (target {opts.target_rel_error:g})")

    stop = ""
    while True:
        times, cens, n_done, d, steps, batch = done
        if fly is None:
            if d >= want and n_done:
                stop = "target"
                break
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
            fly = (n, state, np.empty(n), np.empty(n, dtype=np.uint8), run.new_lanes(opts.lanes), 0)
        n, state, out_t, out_c, lanes, fsteps = fly
        t_call = time.perf_counter()
        fsteps += int(run.chunk(state, dt, n_max, n, out_t, out_c, lanes, budget))
        budget = _next_budget(budget, time.perf_counter() - t_call, rc.ctrl.chunk_s)
        if run.finished(lanes):
            done = (times + (out_t,), cens + (out_c,), n_done + n,
                    d + int(n - out_c.sum()), steps + fsteps, batch + 1)
            fly = None
        else:
            fly = (n, state, out_t, out_c, lanes, fsteps)
        rc.between(snapshot, progress)
        if fly is None:
            times, cens, n_done, d, steps, batch = done
            if d >= want:
                stop = "target"
                break
            if n_done >= opts.max_trajectories:
                stop = "max_trajectories"
                break
            if steps >= opts.max_steps:
                stop = "max_steps"
                break
        if rc.elapsed >= opts.max_wall_s:
            if fly is not None:  # censor the trajectories in flight at their current age
                n, state, out_t, out_c, lanes, fsteps = fly
                _fields, age, traj, ctl = lanes
                live = traj >= 0
                out_t[traj[live]] = age[live] * dt
                out_c[traj[live]] = 1
                k = int(ctl[1])  # trajectories started (numbered 0 .. k-1)
                done = (times + (out_t[:k],), cens + (out_c[:k],), n_done + k,
                        d + int(k - out_c[:k].sum()), steps + fsteps, batch + 1)
                fly = None
            stop = "max_wall_s"
            break
    times, cens, n_done, d, steps, batch = done
    t = _cat(times, float) * problem.time_unit
    cflag = _cat(cens, np.uint8).astype(bool)
    est = estimators.censored_rate(t, cflag, opts.ci_level)
    mean, cv = estimators.waiting_time_moments(t, cflag)
    z, p = estimators.exponential_score_test(t, cflag)
    out = dict(est)
    out.update(n_trajectories=n_done, mean_waiting_time=mean, cv_waiting_time=cv,
               exp_test_z=z, exp_test_pvalue=p, dt=dt * problem.time_unit, n_steps=steps,
               t_max=t_max * problem.time_unit, stop_reason=stop, bias_bound=opts.max_bias,
               wall_time=rc.elapsed, k_dt=dt * problem.k_scale,
               exact_mean=(problem.T_pred * problem.time_unit if problem.model.exact_method is not None
                           else math.nan))
    out["waiting_times"] = _structured(t, cflag)
    # the censoring bias (not a column: for the warning in methods/langevin.py)
    rate_model = est["rate"] * problem.time_unit if est["rate"] == est["rate"] else math.nan
    lag, bias = censoring_bias(problem, rate_model, t_max) if cflag.any() else (math.nan, math.nan)
    out["_censoring"] = dict(t_rel=relaxation_time(problem) * problem.time_unit, lag=lag * problem.time_unit,
                             bias=bias)
    return out


def relaxation_time(problem) -> float:
    """In-well relaxation time t_rel (model time units) of the a-coordinate models, NaN for
    the others: the decay time of the start distribution's (x2, Maxwell velocities)
    departure from the well's equilibrium, in the harmonic well.

    The Fokker-Planck operator of the damped harmonic well (curvature k2 = m omega2^2,
    friction gamma = 1/tau_L per mass) has eigenvalues n lambda+ + m lambda- with
    lambda+- = gamma/2 +- sqrt(gamma^2/4 - omega2^2); the start (at x2, velocities
    even) excites only n + m even, so t_rel = 1 / (2 Re lambda_slow):
    tau_L at weak friction (omega2 tau_L > 1/2: energy relaxes at the friction rate) and
    1 / (2 omega2^2 tau_L) at strong friction (the position variance; overdamped model:
    1 / (2 k2) in its time unit).  Flat punch: the wall's exponential layer, k2 -> beta
    u'(x_w)^2 (the same stiffness `dt: auto` uses)."""
    name = problem.model.name
    if name not in ("overdamped", "underdamped"):
        return math.nan
    from ..contact.base import reduced_curvature, reduced_force

    if math.isfinite(problem.qw):
        k2 = problem.beta * float(reduced_force(problem.c, problem.qw)) ** 2
    else:
        k2 = float(reduced_curvature(problem.c, problem.q0))
    if name == "overdamped":
        return 0.5 / k2
    g = 1.0 / problem.eps  # friction per mass in tau0 units; omega2^2 = k2 / eps
    disc = 0.25 * g * g - k2 / problem.eps
    slow = 0.5 * g - math.sqrt(disc) if disc > 0 else 0.5 * g
    return 0.5 / slow


def start_lag(problem) -> float:
    """Lag L (model time units) of the start at the well bottom: T(x2) - T(QSD), the mean
    first-passage time from x2 minus that from the quasi-stationary distribution (= 1/lambda;
    taken as the equilibrium density restricted to the well, exact to O(e^-barrier)).  For
    the overdamped dynamics dx = -u' dt + sqrt(2/beta) dW (and the underdamped model at
    strong friction, omega2 tau_L < 1/2, whose position obeys it in the time unit tau0):

        T'(y) = beta e^{beta u(y)} int_y^R e^{-beta u},   L = int_well p_eq(x) (T(x2) - T(x)) dx,

    on a fine grid (relative error ~1e-4).  At weak friction the energy relaxes in tau_L:
    L = t_rel Ein(barrier / kT) from the harmonic well (`relaxation_time`).  NaN for the
    contact models."""
    from scipy.special import exp1

    name = problem.model.name
    t_rel = relaxation_time(problem)
    if not math.isfinite(t_rel):
        return math.nan
    B = problem.beta * reduced_energy_gap(problem)
    strong = name == "overdamped" or t_rel > problem.eps * (1.0 + 1e-12)
    if not B > 0:
        return math.nan
    if not strong or B > 300.0:  # weak friction; or a barrier whose e^B would overflow below
        return t_rel * (float(exp1(B)) + math.log(B) + np.euler_gamma)
    from ..contact.base import reduced_energy

    # only T differences inside the well enter, i.e. T' on [x1, R]: the grid starts at x1
    c, beta, x2, x1 = problem.c, problem.beta, problem.q0, problem.q_barrier
    u2 = float(reduced_energy(c, x2))
    if math.isfinite(problem.qw):
        hi = problem.qw
    else:  # where the far side of the well is 40 kT above its bottom
        hi = x2 + 0.05
        while beta * (float(reduced_energy(c, hi)) - u2) < 40.0:
            hi = x2 + 1.5 * (hi - x2)
    x = np.linspace(x1, hi, 40001)
    h = x[1] - x[0]
    e = beta * (reduced_energy(c, x) - u2)  # in [0, B] on the well
    w = np.exp(-e)
    tail = np.concatenate([np.cumsum(0.5 * (w[1:] + w[:-1])[::-1])[::-1] * h, [0.0]])  # int_x^R w
    tp = beta * np.exp(e) * tail
    T = np.concatenate([[0.0], np.cumsum(0.5 * (tp[1:] + tp[:-1])) * h])
    T2 = float(np.interp(x2, x, T))
    return T2 - float(np.sum(w * T) / np.sum(w))


def censoring_bias(problem, rate_model: float, t_max_model: float) -> tuple[float, float]:
    """(lag, relative bias) of the censored-exponential MLE (model time units).

    Started at the well bottom, a walker escapes at the quasi-stationary rate lambda only
    after its distribution has spread to the barrier: the time lost is the lag
    L = T(x2) - 1/lambda (`start_lag`).  With survival 1 up to L and e^{-lambda (t - L)}
    after, the MLE (events / total time, censored at t_max) estimates
    lambda (1 - q) / (lambda L + 1 - q), q = e^{-lambda (t_max - L)}, against the rate
    1/MFPT = lambda / (1 + lambda L): relative bias ~ -L / t_max when t_max << MFPT (none
    without censoring).  rate_model (the observed rate) stands in for 1/MFPT.  NaN where
    the lag is not known."""
    lag = start_lag(problem)
    if not (math.isfinite(lag) and lag > 0 and rate_model > 0 and t_max_model > 0):
        return math.nan, math.nan
    lam = rate_model / max(1.0 - rate_model * lag, 1e-3)  # lambda from 1/MFPT = lambda / (1 + lambda L)
    if t_max_model <= lag:
        return lag, -1.0
    q = math.exp(-lam * (t_max_model - lag))
    ratio = (1.0 + lam * lag) * (-math.expm1(-lam * (t_max_model - lag))) / (lam * lag + 1.0 - q)
    return lag, ratio - 1.0


def reduced_energy_gap(problem) -> float:
    """u(x1) - u(start): the barrier (reduced units) seen from the start."""
    from ..contact.base import reduced_energy

    return float(reduced_energy(problem.c, problem.q_barrier) - reduced_energy(problem.c, problem.q0))


def _cat(parts, dtype):
    return np.concatenate(parts) if parts else np.empty(0, dtype=dtype)


def _next_budget(budget: int, seconds: float, target: float) -> int:
    """The next kernel call's budget: scaled by target / seconds of the last call (by a
    factor 1/8 to 2 per call), so calls stay near `target` seconds on a machine slower
    or faster than the measured speed.  Results never depend on it (`BatchKernel.chunk`)."""
    f = min(max(target / max(seconds, 1e-9), 0.125), 2.0)
    return int(min(max(budget * f, 10_000), 1 << 40))


def _structured(t, cflag):
    arr = np.empty(t.size, dtype=[("t", "<f8"), ("censored", "?")])
    arr["t"] = t
    arr["censored"] = cflag
    return arr
