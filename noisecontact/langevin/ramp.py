"""One grid row of `method: langevin` under `protocol: ramp` (docs/ramps.md): N pulls of
the row's Langevin model, each from the well at the start load until it ruptures, the load
reaches Pc, or `t_max` has passed (the pull is right-censored at the load it survived to),
the load moving every step inside the kernel (`steppers.ramp`).

N = min(ceil(1 / target_rel_error^2), max_trajectories) pulls per row, in batches of
batch_trajectories; batch j of row i draws from SeedSequence([RAMP_LANGEVIN, i, j, seed]),
so a row's numbers depend on (seed, row, options) only: any --workers value or shard gives
bit-identical results.  Batches run in bounded kernel calls (~0.2 s): between two calls the
row's `RowControl` may checkpoint it (a resumed row continues the same batch on the same lane
states: bit-identical), print progress or stop it, and `max_wall_s` is checked.  A row
stopped by `max_wall_s` keeps its finished pulls, censors the pulls in flight at the load
they reached and drops the pulls not started (stop_reason = max_wall_s; not reproducible,
since it depends on the machine's speed).

Models: overdamped, contact_overdamped (steppers.overdamped's step), underdamped
(steppers.underdamped's BAOAB step) and the inertial contact model, eq. A4 with its moving
load (steppers.ramp.contact_step; docs/physics.md, "Eq. A4 under a moving load").  dt: the
smallest auto step of the clamp problems at the start load, half-way to Pc and 90% of the
way (the well stiffens toward low loads; `contact` also at a start load below 1e-3, where
the flat punch's A4 mass ~ (P/Pc)^2 is smallest), or langevin.dt.
"""
from __future__ import annotations

import math
import time

import numpy as np

from .. import streams
from ..contact.base import SMALLEST_REDUCED_LOAD
from . import rng
from .models import THETA, Stepper, build_problem, choose_dt

#: Langevin models a ramp can run
RAMP_MODELS = ("overdamped", "contact_overdamped", "underdamped", "contact")
#: rows of the absorbing-point table b(s) on [s0, 1]
ABSORB_TABLE = 4097


def ramp_problem(setup, opts, s0: float, K: float, loading_rate: float) -> dict:
    """Everything a ramp row's kernel needs (model units), and its scales."""
    ls = setup.landscape
    sb = max(s0, 1e-3)
    probs = [build_problem(setup, opts, s, K) for s in (sb, sb + 0.5 * (1 - sb), sb + 0.9 * (1 - sb))]
    p0 = build_problem(setup, opts, max(s0, SMALLEST_REDUCED_LOAD), K) if s0 < 1e-3 else probs[0]
    dt = min(choose_dt(p, opts) for p in probs)
    if opts.model == "contact" and 0.0 < s0 < sb:  # the A4 mass is smallest at the start (flat punch)
        dt = min(dt, choose_dt(build_problem(setup, opts, s0, K), opts))
    tu = p0.time_unit
    vs = loading_rate / abs(ls.critical_load) * tu  # d(P/Pc)/dt in model time units
    n_max = int(min(math.floor((1.0 - s0) / (vs * dt)), 2**62))
    s_tab = np.maximum(np.linspace(s0, 1.0, ABSORB_TABLE), SMALLEST_REDUCED_LOAD)
    x1 = ls.equilibria(s_tab).x1
    b = setup.absorb_at * x1
    y = p0.model.coordinate.value == 1
    btab = 0.5 * b * b if y else b
    x2 = float(ls.equilibria(np.array([max(s0, SMALLEST_REDUCED_LOAD)])).x2[0])
    from .steppers.ramp import ramp_coefficients

    return dict(problem=p0, dt=dt, vs=vs, n_max=max(n_max, 1), btab=np.ascontiguousarray(btab),
                abc=ramp_coefficients(ls), q0=0.5 * x2 * x2 if y else x2, time_unit=tu, k_scale=max(p.k_scale for p in probs))


def pull_steps(rp, opts) -> tuple[int, int]:
    """(n_max, n_stop): the steps that take the load to Pc, and those after which a pull is
    stopped: t_max (s) / dt, at least 1, or n_max without t_max (or t_max past the ramp time)."""
    n_max = rp["n_max"]
    if opts.t_max is None:
        return n_max, n_max
    t = opts.t_max / rp["time_unit"] / rp["dt"]
    return n_max, int(max(1, min(float(n_max), math.floor(t))))


def run_ramp_row(setup, opts, seed: int, row_index: int, s0: float, K: float, loading_rate: float,
                 control=None) -> dict:
    """The rupture loads of one ramp row: arrays s (reduced load at rupture, at Pc, or where
    the pull was censored), t (s since the ramp started), code (steppers.ramp RUPTURED, AT_PC,
    CENSORED), and the run's bookkeeping (stop_reason: "complete" or "max_wall_s")."""
    from .. import rowstate

    ctrl = control if control is not None else rowstate.current()
    with ctrl.row("ramp", row_index) as rc:
        return _run_ramp_row(rc, setup, opts, seed, row_index, s0, K, loading_rate)


def _run_ramp_row(rc, setup, opts, seed, row_index, s0, K, loading_rate) -> dict:
    from .steppers import ramp as rk

    rp = ramp_problem(setup, opts, s0, K, loading_rate)
    p = rp["problem"]
    n = int(min(math.ceil(1.0 / opts.target_rel_error**2), opts.max_trajectories))
    n_max, n_stop = pull_steps(rp, opts)
    if float(n) * n_stop > opts.max_steps:  # a pull that never ruptures runs to Pc (or t_max)
        raise ValueError(f"{n} pulls of up to {n_stop:.3g} steps each (dt = {rp['dt'] * rp['time_unit']:.3g} s, "
                         f"ramp time {(1 - s0) / rp['vs'] * rp['time_unit']:.3g} s) exceed langevin.max_steps = "
                         f"{opts.max_steps:.3g}; pull faster, raise max_steps, set t_max or lower the pull count")
    ud = p.model.stepper is Stepper.UNDERDAMPED
    contact = p.model.stepper is Stepper.CONTACT
    model_name = "underdamped" if ud else "contact" if contact else "overdamped"
    scheme = 1 if opts.scheme == "heun" else 0
    out_t, out_s, out_c = np.empty(n), np.empty(n), np.empty(n, dtype=np.uint8)
    budget = rc.chunk_budget(RAMP_STEPS_PER_CPU_S[opts.model])
    # state at the last batch boundary: (pulls done, steps, next batch); and the batch in flight
    done = (0, 0, 0)
    fly = None  # (lo, hi, state, lanes, steps so far)
    saved = rc.restore()
    if saved is not None and saved["t"].size == n:
        out_t[:], out_s[:], out_c[:] = saved["t"], saved["s"], saved["code"]
        done = (int(saved["n_done"]), int(saved["steps"]), int(saved["batch"]))
        if "fly_state" in saved:
            fly = (int(saved["fly_lo"]), int(saved["fly_hi"]), saved["fly_state"].copy(),
                   tuple(saved[f"fly_lanes{k}"].copy() for k in range(4)), int(saved["fly_steps"]))

    def snapshot():
        out = dict(t=out_t, s=out_s, code=out_c, n_done=done[0], steps=done[1], batch=done[2])
        if fly is not None:
            lo, hi, state, lanes, fsteps = fly
            out.update(fly_lo=lo, fly_hi=hi, fly_state=state, fly_steps=fsteps,
                       **{f"fly_lanes{k}": a for k, a in enumerate(lanes)})
        return out

    def progress():
        n_fly = int(fly[3][3][1]) if fly is not None else 0
        return f"{done[0]} of {n} pulls finished (+{n_fly} started in batch {done[2]})"

    stop = "complete"
    while done[0] < n or fly is not None:
        n_done, steps, batch = done
        if fly is None:
            lo, hi = n_done, min(n_done + opts.batch_trajectories, n)
            state = rng.seed_lanes(np.random.SeedSequence([streams.RAMP_LANGEVIN, int(row_index), batch, int(seed)]),
                                   min(opts.lanes, hi - lo))
            fly = (lo, hi, state, rk.new_lanes(model_name, state.shape[1]), 0)
        lo, hi, state, lanes, fsteps = fly
        ot, os_, oc = out_t[lo:hi], out_s[lo:hi], out_c[lo:hi]
        t_call = time.perf_counter()
        if contact:
            fsteps += int(rk.contact_chunk(state, rp["abc"], rp["q0"], float(s0), rp["vs"], rp["btab"], p.qw, p.beta,
                                           p.eps, rp["dt"], n_max, n_stop, THETA, ot, os_, oc, *lanes, budget))
        elif ud:
            fsteps += int(rk.underdamped_chunk(state, rp["abc"], rp["q0"], float(s0), rp["vs"], rp["btab"], p.qw,
                                               p.beta, p.eps, rp["dt"], n_max, n_stop, THETA, ot, os_, oc, *lanes,
                                               budget))
        else:
            fsteps += int(rk.overdamped_chunk(int(p.model.coordinate), scheme, state, rp["abc"],
                                              p.calculus.kernel_flag, rp["q0"], float(s0), rp["vs"], rp["btab"],
                                              p.qw, p.beta, rp["dt"], n_max, n_stop, opts.crossing_correction,
                                              THETA, ot, os_, oc, *lanes, budget))
        budget = _call_budget(budget, time.perf_counter() - t_call, rc.ctrl.chunk_s)
        if lanes[3][2] == 0:  # the batch is finished
            done = (hi, steps + fsteps, batch + 1)
            fly = None
        else:
            fly = (lo, hi, state, lanes, fsteps)
        rc.between(snapshot, progress)
        if rc.elapsed >= opts.max_wall_s and (fly is not None or done[0] < n):
            n_done, steps, batch = done
            if fly is not None:  # censor the pulls in flight at the load they reached
                lo, hi, state, lanes, fsteps = fly
                _fields, age, traj, ctl = lanes
                live = traj >= 0
                i = lo + traj[live]
                out_t[i] = age[live] * rp["dt"]
                out_s[i] = np.minimum(s0 + rp["vs"] * age[live] * rp["dt"], 1.0)
                out_c[i] = rk.CENSORED
                k = _started(lanes, model_name, hi - lo, state.shape[1])
                keep = np.concatenate([np.arange(n_done), lo + k])
                done = (keep.size, steps + fsteps, batch + 1)
                fly = None
            else:
                keep = np.arange(n_done)
            out_t, out_s, out_c = out_t[keep], out_s[keep], out_c[keep]
            stop = "max_wall_s"
            break
    return dict(s=out_s, t=out_t * rp["time_unit"], code=out_c, at_pc=out_c == rk.AT_PC,
                censored=out_c == rk.CENSORED, n_trajectories=int(out_s.size), dt=rp["dt"] * rp["time_unit"],
                k_dt=rp["dt"] * rp["k_scale"], n_steps=done[1], stop_reason=stop, wall_time=rc.elapsed,
                t_stop=min(n_stop, n_max) * rp["dt"] * rp["time_unit"] if n_stop < n_max else math.inf)


def _started(lanes, model_name: str, n_batch: int, L: int) -> np.ndarray:
    """The trajectory numbers (within the batch) a stopped batch had started: 0 .. started-1
    (overdamped: a lane takes the next trajectory), or, underdamped, the pulls r, r + L, ...
    of each sequence r up to the one in flight (all of them if none is: the sequence's lane
    finished; lanes move when compacted, their trajectory numbers with them); contact as
    underdamped."""
    _fields, age, traj, ctl = lanes
    if model_name not in ("underdamped", "contact"):
        return np.arange(int(ctl[1]))
    idx = np.arange(n_batch)
    last = np.full(L, -1, dtype=np.int64)
    np.maximum.at(last, idx % L, idx)  # the last pull of each sequence
    live = traj[traj >= 0]
    last[live % L] = live
    return idx[idx <= last[idx % L]]


def _call_budget(budget: int, seconds: float, target: float) -> int:
    """The next kernel call's budget, scaled by target / seconds of the last call (by 1/8 to 2
    per call; results never depend on it)."""
    f = min(max(target / max(seconds, 1e-9), 0.125), 2.0)
    return int(min(max(budget * f, 10_000), 1 << 40))


#: ramp kernel speed of each model (trajectory-steps per CPU-s, one thread): the vectorised
#: sweep + rare pass of steppers/ramp.py, scripts/bench_ramp.py --quick on the quiet machine
#: (docs/benchmarks/bench_ramp.json of 2026-12-21, JKR sphere: 90.7, 72.4, 90.6 and 43.0 M;
#: they were all taken as 5e7).  The first kernel call's budget assumes it (the budget then
#: follows the measured time of each call; results never depend on it), and so does the
#: dry-run cost of `langevin` under a ramp (methods/ramp.py)
RAMP_STEPS_PER_CPU_S = {"overdamped": 9.0e7, "contact_overdamped": 7.2e7, "underdamped": 9.0e7, "contact": 4.3e7}
#: ... times this with a finite x_wall (the flat punch's reflecting wall): 15 M steps/CPU-s
#: against ~50 M for the sphere and cone, measured side by side in one process when the
#: vectorised ramp kernels landed (load ~10; not re-measured on the quiet machine)
RAMP_WALL_FACTOR = 15.0 / 50.0


def ramp_steps_per_cpu_s(model: str, x_wall: float) -> float:
    """The dry-run's ramp kernel speed (trajectory-steps per CPU-s) of `model` on a geometry
    with its wall at x_wall (inf: none)."""
    speed = RAMP_STEPS_PER_CPU_S.get(model, min(RAMP_STEPS_PER_CPU_S.values()))
    return speed * RAMP_WALL_FACTOR if math.isfinite(x_wall) else speed


def ramp_steps_estimate(setup, opts, s0: float, K: float, loading_rate: float) -> float:
    """Trajectory-steps of a row if every pull reached Pc (an upper bound; the cost estimate)."""
    rp = ramp_problem(setup, opts, s0, K, loading_rate)
    n = min(math.ceil(1.0 / opts.target_rel_error**2), opts.max_trajectories)
    return float(n) * rp["n_max"]
