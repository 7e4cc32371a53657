"""One grid row of `method: langevin` under `protocol: ramp` (docs/ramps.md): N pulls of
the row's Langevin model, each from the well at the start load until it ruptures or the
load reaches Pc, the load moving every step inside the kernel (`steppers.ramp`).

N = min(ceil(1 / target_rel_error^2), max_trajectories) pulls per row (every pull ends, at
Pc at the latest, so there is no censoring and no stop rule), in batches of
batch_trajectories; batch j of row i draws from SeedSequence([RAMP_LANGEVIN, i, j, seed]),
so a row's numbers depend on (seed, row, options) only: any --workers value or shard gives
bit-identical results.

Models: overdamped, contact_overdamped (steppers.overdamped's step) and underdamped
(steppers.underdamped's BAOAB step); the inertial contact model (eq. A4) is not available
under a ramp.  dt: the smallest auto step of the clamp problems at the start load, half-way
to Pc and 90% of the way (the well stiffens toward low loads), or langevin.dt.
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
RAMP_MODELS = ("overdamped", "contact_overdamped", "underdamped")
#: rows of the absorbing-point table b(s) on [s0, 1]
ABSORB_TABLE = 4097


def ramp_problem(setup, opts, s0: float, K: float, loading_rate: float) -> dict:
    """Everything a ramp row's kernel needs (model units), and its scales."""
    ls = setup.landscape
    sb = max(s0, 1e-3)
    probs = [build_problem(setup, opts, s, K) for s in (sb, sb + 0.5 * (1 - sb), sb + 0.9 * (1 - sb))]
    p0 = build_problem(setup, opts, max(s0, SMALLEST_REDUCED_LOAD), K) if s0 < 1e-3 else probs[0]
    dt = min(choose_dt(p, opts) for p in probs)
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


def run_ramp_row(setup, opts, seed: int, row_index: int, s0: float, K: float, loading_rate: float) -> dict:
    """The rupture loads of one ramp row: arrays s (reduced load at rupture), t (s since the
    ramp started), at_pc (bool), and the run's bookkeeping."""
    from .steppers import ramp as rk

    t0 = time.perf_counter()
    rp = ramp_problem(setup, opts, s0, K, loading_rate)
    p = rp["problem"]
    n = int(min(math.ceil(1.0 / opts.target_rel_error**2), opts.max_trajectories))
    if float(n) * rp["n_max"] > opts.max_steps:  # a pull that never ruptures runs to Pc
        raise ValueError(f"{n} pulls of up to {rp['n_max']:.3g} steps each (dt = {rp['dt'] * rp['time_unit']:.3g} s, "
                         f"ramp time {(1 - s0) / rp['vs'] * rp['time_unit']:.3g} s) exceed langevin.max_steps = "
                         f"{opts.max_steps:.3g}; pull faster, raise max_steps or lower the pull count")
    out_t, out_s, out_pc = np.empty(n), np.empty(n), np.empty(n, dtype=np.uint8)
    steps = 0
    for j, lo in enumerate(range(0, n, opts.batch_trajectories)):
        hi = min(lo + opts.batch_trajectories, n)
        state = rng.seed_lanes(np.random.SeedSequence([streams.RAMP_LANGEVIN, int(row_index), j, int(seed)]),
                               min(opts.lanes, hi - lo))
        ot, os_, op = out_t[lo:hi], out_s[lo:hi], out_pc[lo:hi]
        if p.model.stepper is Stepper.UNDERDAMPED:
            steps += int(rk.run_underdamped(state, rp["abc"], rp["q0"], float(s0), rp["vs"], rp["btab"], p.qw,
                                            p.beta, p.eps, rp["dt"], rp["n_max"], THETA, ot, os_, op))
        else:
            model = int(p.model.coordinate)
            steps += int(rk.run_overdamped(model, 1 if opts.scheme == "heun" else 0, state, rp["abc"],
                                           p.calculus.kernel_flag, rp["q0"], float(s0), rp["vs"], rp["btab"],
                                           p.qw, p.beta, rp["dt"], rp["n_max"], opts.crossing_correction,
                                           THETA, ot, os_, op))
    return dict(s=out_s, t=out_t * rp["time_unit"], at_pc=out_pc.astype(bool), n_trajectories=n,
                dt=rp["dt"] * rp["time_unit"], k_dt=rp["dt"] * rp["k_scale"], n_steps=steps,
                wall_time=time.perf_counter() - t0)


def ramp_steps_estimate(setup, opts, s0: float, K: float, loading_rate: float) -> float:
    """Trajectory-steps of a row if every pull reached Pc (an upper bound; the cost estimate)."""
    rp = ramp_problem(setup, opts, s0, K, loading_rate)
    n = min(math.ceil(1.0 / opts.target_rel_error**2), opts.max_trajectories)
    return float(n) * rp["n_max"]
