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

from .. import streams
from . import estimators, rng
from .models import build_problem, choose_dt

METHOD_ID = streams.LANGEVIN


def run_langevin_row(setup, opts, seed: int, row_index: int, s: float, K: float) -> dict:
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
    run = problem.model.runner(problem, opts)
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
               exact_mean=(problem.T_pred * problem.time_unit if problem.model.exact_method is not None
                           else math.nan))
    out["waiting_times"] = _structured(t, cflag)
    return out


def _structured(t, cflag):
    arr = np.empty(t.size, dtype=[("t", "<f8"), ("censored", "?")])
    arr["t"] = t
    arr["censored"] = cflag
    return arr
