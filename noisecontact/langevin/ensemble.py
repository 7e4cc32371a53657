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
    return out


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
