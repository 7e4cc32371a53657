"""One grid row of AMS: set-up (`prepare_ams_row`), replicas (`run_replica`: a flux run
and an AMS run on their own stream) until the target error, and the row's results.

Replica r of grid row i draws from SeedSequence([AMS_ID, i, r, root_seed]), so a row's
numbers depend on (seed, row, options) only (except the `max_wall_s` stop).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ... import rowstate, streams
from ...indexed import IndexedTask
from .. import rng
from ..models import LangevinProblem, build_problem, choose_dt
from ..steppers.lanes import UNBOUNDED
from .kernels import DONE, NO_ENTRY, OVERFLOW, new_replica_lanes, run_lanes
from .options import AMSOptions
from .params import AMSParams, build_params, choose_score, score_levels
from .statistics import jackknife_se, pooled_log_p, pooled_log_T, reported_se

AMS_ID = streams.AMS
#: lane-steps per second of the lane kernel (sizes its kernel calls to ~0.2 s)
FLUX_STEPS_PER_S = 5e7
#: initial record-buffer length per particle (grown x4, same stream, when it fills up)
RECORDS_PER_PARTICLE = 1024
#: replicas stepped together by one kernel (lanes)
LANES = 16
#: AMS level iterations per replica before it stops (code 3)
MAX_ITER = 10**8


@dataclass(frozen=True)
class AMSRow:
    """Everything a replica of one grid row needs."""

    problem: LangevinProblem
    dt: float  # model time units
    zA: float
    z1: float
    params: AMSParams
    step: int  # overdamped step index (2 * coordinate + heun)

    @property
    def fam(self) -> int:
        """The kernels' stepper family (`models.Stepper`)."""
        return int(self.problem.model.stepper)


def prepare_ams_row(setup, lopts, aopts: AMSOptions, s: float, K: float) -> AMSRow:
    """The AMS set-up of one row (ConfigError if ams.score does not fit the model)."""
    problem = build_problem(setup, lopts, float(s), float(K))
    dt = choose_dt(problem, lopts)
    score = choose_score(problem.model, aopts)
    params, step = build_params(problem, lopts, dt, score, setup.landscape, float(s))
    zA, z1 = score_levels(problem, float(s), setup.landscape, score, aopts)
    return AMSRow(problem, dt, zA, z1, params, step)


def replica_stream(seed: int, row_index: int, r: int) -> np.random.SeedSequence:
    """The stream of replica r of grid row `row_index` (module docstring)."""
    return np.random.SeedSequence([AMS_ID, int(row_index), int(r), int(seed)])


def _result(fo, ao, N: int, nc: int) -> dict:
    """A replica's raw counts (steps units) from its rows of the kernels' fo and ao."""
    n_ent = int(fo[6])
    log_p = ao[0] + (math.log(ao[1] / N) if ao[1] > 0 else -math.inf)
    return dict(n_fail=fo[0], fail_steps=fo[1], n_succ=fo[2], succ_steps=fo[7], t0_steps=fo[3],
                n_t0=fo[4], flux_steps=fo[5], n_entries=n_ent, log_p=log_p, levels=ao[2],
                ams_steps=ao[3], react_steps=ao[4], code=int(ao[5]), truncated=n_ent < nc)


def run_replicas(row: AMSRow, aopts, max_steps, seqs, N: int, nc: int, between=None,
                 budget: int = UNBOUNDED, lanes: int = LANES) -> list:
    """Replicas of N particles and nc flux cycles (a flux run + an AMS run each), replica
    i on the stream of SeedSequence seqs[i] with the step budget max_steps[i] (or one
    number for all), stepped `lanes` at a time (`kernels.run_lanes`).  Returns one dict
    of raw counts (steps units) per replica, the numbers a replica run alone gets.

    The lanes go in kernel calls of at most `budget` lane-steps; after each,
    `between(done)` (done: the list so far, None where unfinished) may raise (a stop) or
    return True (the row's wall-clock limit): the unfinished replicas are then None.
    A replica whose flux run found no Sigma entry is {"no_entry": True}."""
    R = len(seqs)
    lims = np.broadcast_to(np.asarray(max_steps, dtype=float), (R,)).copy()
    if R == 0:
        return []
    seeds = np.ascontiguousarray(np.concatenate([rng.seed_lanes(ss, 1) for ss in seqs], axis=1))
    out: list = [None] * R
    todo = np.arange(R)
    cap = RECORDS_PER_PARTICLE
    while todo.size:
        fo = np.zeros((todo.size, 8))
        ao = np.zeros((todo.size, 6))
        ost = np.zeros(todo.size, dtype=np.int64)
        L = min(int(lanes), todo.size)
        state = new_replica_lanes(L, L, N, nc, cap)
        sd = np.ascontiguousarray(seeds[:, todo])
        lm = lims[todo].copy()
        while True:
            run_lanes(row.fam, row.step, row.params, row.problem.q0, row.zA, row.z1, N, aopts.kill, MAX_ITER,
                      sd, lm, state, fo, ao, ost, budget)
            finished = state["ctl"][2] == 0
            for j in np.flatnonzero((ost == DONE) | (ost == NO_ENTRY)):
                if out[todo[j]] is None:
                    out[todo[j]] = {"no_entry": True} if ost[j] == NO_ENTRY else _result(fo[j], ao[j], N, nc)
            if finished:
                break
            if between is not None and between(out):
                return out
        # record buffer full: rerun those replicas (same streams, same chains) with a larger one
        todo = todo[ost == OVERFLOW]
        if todo.size:
            cap *= 4
            if cap > 1 << 22:
                raise RuntimeError("ams: record buffer beyond 4M states per particle")
    return out


def run_replica(row: AMSRow, aopts, max_steps: float, ss, N: int, nc: int, between=None,
                budget: int = UNBOUNDED) -> dict | None:
    """One replica of N particles and nc flux cycles: flux run + AMS run, on the stream of
    SeedSequence `ss` (`run_replicas` on one lane).  Returns a dict of raw counts (steps
    units), or None if `between()` (called after each bounded kernel call) returned True."""
    rep = run_replicas(row, aopts, max_steps, [ss], N, nc, budget=budget, lanes=1,
                       between=None if between is None else (lambda done: between()))[0]
    if rep is not None and rep.get("no_entry"):
        raise RuntimeError("ams: flux run found no interface entry within the step budget")
    return rep


#: the lane kernel's one-replica entry point; a replaced `run_replica` (e.g. a test's law
#: of replicas) is honoured by `run_ams_row`, which then takes its replicas one at a time
_RUN_REPLICA = run_replica


def run_ams_row(setup, lopts, aopts: AMSOptions, seed: int, row_index: int, s: float, K: float,
                control=None, pool=None) -> dict:
    """Everything `method: ams` reports for one grid row (SI units).

    The replicas of a stage run together in lanes (`run_replicas`), in bounded kernel
    calls; with a process pool (`pool`: any object with `.map`, optionally
    `.imap_unordered` and `.workers`; default the row control's `pool`, which the sweep
    sets when it runs a single work unit) they are spread over its workers.  Either
    way replica r draws from its own stream and the replicas are taken in index order
    with the step budget each would have had in a serial run, so the numbers depend on
    (seed, row, options) only.  Between kernel calls (or pool tasks) the row's
    `RowControl` (default `rowstate.current()`) may checkpoint it (the replicas finished
    in index order: a resumed row redoes only the others and ends bit-identical), print
    progress or stop it; `max_wall_s` abandons the replicas in flight (stop_reason =
    max_wall_s)."""
    ctrl = control if control is not None else rowstate.current()
    with ctrl.row("ams", row_index) as rc:
        pool = pool if pool is not None else getattr(ctrl, "pool", None)
        return _run_ams_row(rc, setup, lopts, aopts, seed, row_index, s, K, pool)


def _fits(rep: dict, B: float) -> bool:
    """Whether a replica run with a larger step budget is the one it would have been
    with budget B: its flux run ended within B steps and its AMS run within the rest."""
    if rep.get("no_entry") or rep["truncated"] or rep["flux_steps"] > B:
        return False
    return rep["ams_steps"] < max(B - rep["flux_steps"], 1.0)


def _pool_workers(pool) -> int:
    if pool is None:
        return 1
    return max(1, int(getattr(pool, "workers", 1)))


def _pool_results(pool, tasks):
    """(task, result) pairs as the pool finishes them (in task order with `.map` only)."""
    unordered = getattr(pool, "imap_unordered", None)
    if unordered is None:
        yield from zip(tasks, pool.map(_replicas_task, tasks))
        return
    for i, part in unordered(IndexedTask(_replicas_task), list(enumerate(tasks))):
        yield tasks[i], part


def _replicas_task(args):
    """Pool side: replicas `rs` of one row, in lanes (pure: the same numbers anywhere)."""
    setup, lopts, aopts, seed, row_index, s, K, first, count, B, N, nc = args
    row = prepare_ams_row(setup, lopts, aopts, s, K)
    return run_replicas(row, aopts, B, [replica_stream(seed, row_index, r) for r in range(first, first + count)],
                        N, nc)


def _run_ams_row(rc, setup, lopts, aopts, seed, row_index, s, K, pool=None) -> dict:
    rs = prepare_ams_row(setup, lopts, aopts, s, K)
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
    saved = rc.restore()
    if saved is not None:
        reps = json.loads(saved["reps"])
        steps, goal, stages, stop = float(saved["steps"]), int(saved["goal"]), int(saved["stages"]), saved["stop"]
    chunk = rc.chunk_budget(FLUX_STEPS_PER_S)
    workers = _pool_workers(pool)

    def take(reps, steps, block, first, B, rerun):
        """Append the block's replicas (first, first + 1, ...) in index order, as a serial
        run would: replica r with budget max(budget - steps so far, 1e3), rerun alone
        with that budget if it would have been cut (`rerun`; None: stop there).
        Returns (reps, steps, stop, replicas taken)."""
        reps = list(reps)
        stop = ""
        n = 0
        for j, rep in enumerate(block):
            if rep is None:
                break
            Br = max(budget - steps, 1e3)
            if Br < B and not _fits(rep, Br):
                if rerun is None:
                    break
                rep = run_replica(rs, aopts, Br, replica_stream(seed, row_index, first + j), N=N, nc=nc)
            if rep.get("no_entry"):
                if rerun is None:
                    break
                raise RuntimeError("ams: flux run found no interface entry within the step budget")
            reps.append(rep)
            n += 1
            steps += rep["flux_steps"] + rep["ams_steps"]
            if rep["code"] == 2 or rep["truncated"] or steps >= budget:
                stop = "max_steps"
                break
        return reps, steps, stop, n

    def snapshot_of(reps, steps, stop):
        return dict(reps=json.dumps(reps), steps=steps, goal=goal, stages=stages, stop=stop)

    # the row at the last replica boundary (what a checkpoint holds)
    snap = snapshot_of(reps, steps, stop)
    live = {}  # the block in flight (finished replicas not yet taken)

    def current():
        if live:
            r2, s2, st2, _n = take(reps, steps, live["done"], live["first"], live["B"], None)
            return snapshot_of(r2, s2, stop or st2)
        return snap

    def between(done=None):
        if done is not None:
            live["done"] = done
        rc.between(current, lambda: (f"{len(reps)} replicas of {goal}, "
                                     f"{steps:.3g} steps, target rel. error {target:g}"))
        return rc.elapsed >= lopts.max_wall_s

    while not stop:
        while len(reps) < goal and not stop:
            first, count = len(reps), goal - len(reps)
            B = max(budget - steps, 1e3)
            live.update(first=first, B=B, done=[None] * count)
            if workers > 1 and count > 1:
                # the stage's replicas over the pool: one task per worker and lane block
                per = max(1, math.ceil(count / (workers * max(1, math.ceil(count / (workers * LANES))))))
                tasks = [(setup, lopts, aopts, seed, row_index, s, K, f, min(per, first + count - f), B, N, nc)
                         for f in range(first, first + count, per)]
                done = [None] * count
                abandoned = False
                for t, part in _pool_results(pool, tasks):
                    done[t[7] - first:t[7] - first + len(part)] = part
                    abandoned = between(done) or abandoned  # a stop raises; the rest drains
            elif run_replica is not _RUN_REPLICA:  # a replaced run_replica (an emulator): one at a time
                abandoned = False
                done = []
                for r in range(first, goal):
                    done.append(run_replica(rs, aopts, B, replica_stream(seed, row_index, r), N=N, nc=nc))
                    if between(done + [None] * (goal - r - 1)):
                        break
                done += [None] * (count - len(done))
            else:
                abandoned = False
                done = run_replicas(rs, aopts, B, [replica_stream(seed, row_index, r) for r in range(first, goal)],
                                    N, nc, between=between, budget=chunk)
            live.clear()
            reps, steps, stop, n = take(reps, steps, done, first, B, True)
            if not stop and (n < count or abandoned or rc.elapsed >= lopts.max_wall_s):
                stop = "max_wall_s"
            snap = snapshot_of(reps, steps, stop)
            between()
        if stop:
            break
        se = reported_se(reps, rs.dt, N)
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
        snap = snapshot_of(reps, steps, stop)
    ok = [r for r in reps if r["code"] == 0 and not r["truncated"]]
    if len(ok) >= 2:
        log_T = pooled_log_T(ok, rs.dt)
        se_jk = jackknife_se(ok, rs.dt)
        se = reported_se(ok, rs.dt, N)
    else:
        log_T, se, se_jk = math.nan, math.nan, math.nan
    tu = rs.problem.time_unit
    log_rate = -(log_T + math.log(tu)) if math.isfinite(log_T) else math.nan
    n_fail = sum(r["n_fail"] for r in ok)
    log_p = pooled_log_p(ok) if ok else math.nan
    log_p = log_p if math.isfinite(log_p) else math.nan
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
        stop_reason=stop, wall_time=rc.elapsed,
        log_rate_ci_low=log_rate - z * se if se == se else math.nan,
        log_rate_ci_high=log_rate + z * se if se == se else math.nan,
    )


#: particles per unit of ln(1/p): keeps the per-replica relative variance of p_hat near
#: 1/8, so that replica estimates are not heavy-tailed and the jackknife error holds
PARTICLES_PER_LN_P = 8


def ln_inv_p_estimate(rs: AMSRow) -> float:
    """A-priori ln(1/p) of a row: ln(T_pred k_scale / 4), at least 0."""
    pb = rs.problem
    return max(0.0, math.log(max(pb.T_pred * max(pb.k_scale, 1e-12) / 4.0, 1.0)))


def replica_size(rs, aopts) -> tuple[int, int]:
    """(N, flux cycles) per replica: N = max(ams.particles, 8 ln(1/p_est)) (rounded up to
    a multiple of 10; p_est from the predicted MFPT, a deterministic function of the row),
    flux cycles scaled by the same factor."""
    N = aopts.particles
    want = PARTICLES_PER_LN_P * ln_inv_p_estimate(rs)
    if want > N:
        N = int(10 * math.ceil(want / 10))
    return N, int(math.ceil(aopts.flux_cycles * N / aopts.particles))
