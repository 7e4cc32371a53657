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
from .. import rng
from ..models import LangevinProblem, build_problem, choose_dt
from .kernels import FLUX_STATE, ams_run, flux_chunk
from .options import AMSOptions
from .params import AMSParams, build_params, choose_score, score_levels
from .statistics import jackknife_se, pooled_log_p, pooled_log_T, reported_se

AMS_ID = streams.AMS
#: single-walker steps per second of the flux run (sizes its kernel calls to ~0.2 s;
#: the speed `cost.STEPS_PER_CPU_S` of the AMS cost model)
FLUX_STEPS_PER_S = 1.1e7
#: initial record-buffer length per particle (grown x4, same stream, when it fills up)
RECORDS_PER_PARTICLE = 1024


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


def run_replica(row: AMSRow, aopts, max_steps: float, ss, N: int, nc: int, between=None,
                budget: int = 1 << 62) -> dict | None:
    """One replica of N particles and nc flux cycles: flux run + AMS run, on the stream of
    SeedSequence `ss`.  Returns a dict of raw counts (steps units).

    The flux run goes in kernel calls of at most `budget` steps (`flux_chunk`: the same
    chain as one call); after each, `between()` may raise (a stop) or return True (the
    row's wall-clock limit), which abandons the replica: None is returned."""
    fam, step, prm, q0, zA, z1 = row.fam, row.step, row.params, row.problem.q0, row.zA, row.z1
    cap = RECORDS_PER_PARTICLE
    while True:
        st = rng.seed_lanes(ss, 1)
        ent_q = np.empty(nc)
        ent_v = np.empty(nc)
        fo = np.zeros(8)
        fs = np.zeros(FLUX_STATE)
        while not flux_chunk(fam, step, prm, q0, zA, z1, nc, max_steps, st, ent_q, ent_v, fo, fs, budget):
            if between is not None and between():
                return None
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


def run_ams_row(setup, lopts, aopts: AMSOptions, seed: int, row_index: int, s: float, K: float,
                control=None) -> dict:
    """Everything `method: ams` reports for one grid row (SI units).

    Between replicas (and between the bounded kernel calls of a flux run) the row's
    `RowControl` (`control`, default `rowstate.current()`) may checkpoint it (the
    finished replicas: replica r always draws from its own stream, so a resumed row
    redoes only the replica in flight and ends bit-identical), print progress or stop
    it; `max_wall_s` abandons the replica in flight (stop_reason = max_wall_s)."""
    ctrl = control if control is not None else rowstate.current()
    with ctrl.row("ams", row_index) as rc:
        return _run_ams_row(rc, setup, lopts, aopts, seed, row_index, s, K)


def _run_ams_row(rc, setup, lopts, aopts, seed, row_index, s, K) -> dict:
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
    # the row at the last replica boundary (what a checkpoint holds)
    snap = dict(reps=json.dumps(reps), steps=steps, goal=goal, stages=stages, stop=stop)
    chunk = rc.chunk_budget(FLUX_STEPS_PER_S)

    def between():
        rc.between(lambda: snap, lambda: (f"{len(reps)} replicas of {goal}, "
                                          f"{steps:.3g} steps, target rel. error {target:g}"))
        return rc.elapsed >= lopts.max_wall_s

    while not stop:
        while len(reps) < goal and not stop:
            ss = np.random.SeedSequence([AMS_ID, int(row_index), len(reps), int(seed)])
            rep = run_replica(rs, aopts, max(budget - steps, 1e3), ss, N=N, nc=nc, between=between, budget=chunk)
            if rep is None:
                stop = "max_wall_s"
                break
            reps.append(rep)
            steps += rep["flux_steps"] + rep["ams_steps"]
            if rep["code"] == 2 or rep["truncated"] or steps >= budget:
                stop = "max_steps"
            elif rc.elapsed >= lopts.max_wall_s:
                stop = "max_wall_s"
            snap = dict(reps=json.dumps(reps), steps=steps, goal=goal, stages=stages, stop=stop)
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
        snap = dict(reps=json.dumps(reps), steps=steps, goal=goal, stages=stages, stop=stop)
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
