"""Benchmark: the Langevin first-passage engine against plain baselines, in one run.

Problem: overdamped JKR sphere (the paper's R, E*, W), P/Pc = 0.5, barrier 4 kT,
absorbing at 0.5 a1, start at a2; exact rate from the `mfpt` quadrature.

    (a) ours          noisecontact.langevin (Heun + Brownian bridge, dt auto; and Euler)
    (b) numpy EM      vectorised Euler-Maruyama over an array of walkers, one
                      Generator.standard_normal call per step, absorbed walkers dropped
    (c) numba+np.rand a numba loop per walker calling np.random.normal each step

All run single-threaded at the same dt (ours: dt auto, dt k = 0.05).  Reported: trajectory
steps per CPU second, wall time to a 1% relative standard error (10^4 ruptures; measured
measured: the baselines also run 10^4 trajectories to completion), and the rate's
deviation from exact with its standard error.
Usage: python scripts/bench_langevin.py [--json PATH]
"""
from __future__ import annotations

import argparse
import math
import time

import numba as nb
import numpy as np

from _benchjson import BenchRecord, Table, add_json_option
from noisecontact import parse_config
from noisecontact.langevin import ensemble, models
from noisecontact.methods import get_method
from noisecontact.testing import config_yaml



def bench_config(scheme: str):
    """The benchmark's row: the paper's sphere at P/Pc = 0.5, barrier 4 kT, this scheme."""
    return parse_config(config_yaml(load=[0.5], noise={"barrier_over_kT": [4]}, method=["mfpt", "langevin"],
                                    langevin={"target_rel_error": 0.01, "store_waiting_times": False,
                                              "scheme": scheme}, seed=2026))


def numpy_em(c, x0, b, beta, dt, n, seed):
    """Plain vectorised Euler-Maruyama over all n walkers at once (a fair, tight NumPy
    version: explicit power-sum force, in-place updates, absorbed walkers compacted
    away); returns (passage times, trajectory-steps)."""
    rng = np.random.default_rng(seed)
    x = np.full(n, x0)
    t_idx = np.arange(n)
    out = np.empty(n)
    sig = math.sqrt(2 * dt / beta)
    a5, a3, a2, a1, am = 5 * c[0] * dt, 3 * c[1] * dt, 2 * c[2] * dt, c[3] * dt, c[4] * dt
    k, steps = 0, 0
    z = np.empty(n)
    while x.size:
        k += 1
        m = x.size
        steps += m
        zz = z[:m]
        rng.standard_normal(out=zz)
        x2 = x * x
        drift = ((a5 * x2 + a3) * x2 + a2 * x + a1) - am / x2
        x -= drift
        x += sig * zz
        hit = x <= b
        if hit.any():
            out[t_idx[hit]] = k * dt
            keep = ~hit
            x, t_idx = x[keep], t_idx[keep]
    return out, steps


@nb.njit(cache=True)
def _numba_np_random(c, x0, b, beta, dt, n, seed):
    np.random.seed(seed)
    out = np.empty(n)
    sig = math.sqrt(2 * dt / beta)
    steps = 0
    for i in range(n):
        x = x0
        k = 0
        while x > b:
            du = 5 * c[0] * x**4 + 3 * c[1] * x**2 + 2 * c[2] * x + c[3] - c[4] / (x * x)
            x = x - du * dt + sig * np.random.normal()
            k += 1
        out[i] = k * dt
        steps += k
    return out, steps


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-trajectories", type=int, default=10000)
    add_json_option(ap, __file__)
    args = ap.parse_args(argv)
    record = BenchRecord(__file__, args, __doc__)

    rows_out = []
    cfg = bench_config("heun")
    rows = cfg.grid()
    exact = get_method("mfpt").run(cfg, rows).columns["rate"][0]
    setup, opts = cfg.setup, cfg.section("langevin")
    s, K = float(rows.reduced_load[0]), float(rows.K[0])
    prob = models.build_problem(setup, opts, s, K)
    dt = models.choose_dt(prob, opts)
    T_exact = 1.0 / (exact * prob.time_unit)

    # warm-up (compiles or loads cached kernels)
    for scheme in ("heun", "euler"):
        o = bench_config(scheme).section("langevin")
        ensemble.run_langevin_row(setup, o.__class__(**{**o.__dict__, "target_rel_error": 0.3}), 1, 0, s, K)
    _numba_np_random(prob.c, prob.q0, prob.b, prob.beta, dt, 2, 1)

    for scheme in ("heun", "euler"):
        o = bench_config(scheme).section("langevin")
        w0, c0 = time.perf_counter(), time.process_time()
        r = ensemble.run_langevin_row(setup, o, cfg.seed, 0, s, K)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        rows_out.append((f"ours ({scheme} + bridge)", r["n_steps"] / cpu, wall, r["rate"] / exact - 1,
                         1 / math.sqrt(r["n_events"]), r["n_events"], r["k_dt"]))
    ours = rows_out[0][1]

    n = args.baseline_trajectories
    w0, c0 = time.perf_counter(), time.process_time()
    t, steps = numpy_em(prob.c, prob.q0, prob.b, prob.beta, dt, n, 1)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    rows_out.append(("numpy EM (vectorised)", steps / cpu, wall * 1e4 / n, T_exact / t.mean() - 1,
                     1 / math.sqrt(n), n, dt * prob.k_scale))
    w0, c0 = time.perf_counter(), time.process_time()
    t, steps = _numba_np_random(prob.c, prob.q0, prob.b, prob.beta, dt, n, 2)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    rows_out.append(("numba + np.random.normal", steps / cpu, wall * 1e4 / n, T_exact / t.mean() - 1,
                     1 / math.sqrt(n), n, dt * prob.k_scale))

    head = (f"overdamped sphere, P/Pc = 0.5, barrier 4 kT, dt k = {dt * prob.k_scale:.3g}, "
            f"exact rate {exact:.6g} 1/s (mfpt), exact MFPT {T_exact:.4g} tau0 = {T_exact / dt:.3g} steps")
    print(head)
    print()
    table = Table("Langevin engine against plain baselines (overdamped sphere, P/Pc = 0.5, 4 kT, "
                  "single thread)",
                  ["engine", "M steps / CPU s", "ours / this (x)", "wall to 1% (s)", "rate - exact",
                   "std. err.", "trajectories"],
                  ["", ".0f", ".1f", "", "+.2%", ".2%", "d"], align=list("lrrrrrr"))
    for name, sps, wall, dev, se, ntraj, _kdt in rows_out:
        extrap = "" if name.startswith("ours") or ntraj >= 10000 else " (extrap.)"
        table.add(name, sps / 1e6, ours / sps, f"{wall:.2f}{extrap}", dev, se, ntraj)
    print(table.markdown())
    record.write(args.json, [table], facts={
        "dt_k": dt * prob.k_scale, "exact_rate_per_s": exact, "exact_mfpt_tau0": T_exact,
        "exact_mfpt_steps": T_exact / dt,
        "steps_per_cpu_s": {name: sps for name, sps, *_ in rows_out}},
        notes=[head, "Same seed in every run, so the rate columns repeat exactly between runs. "
               "Baselines use the same dt without a crossing correction, so their deviation includes "
               "the monitoring bias."])


if __name__ == "__main__":
    main()
