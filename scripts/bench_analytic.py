"""Points per second of the deterministic methods, beside baselines measured in the same run.

    python scripts/bench_analytic.py [--points N] [--json PATH]

kramers: ours (cancellation-free, log-space, all geometries) vs a plain NumPy eq. 4b + 6
         for the sphere (what a user would write; it loses digits near Pc and underflows).
mfpt:    ours (graded spectral quadrature, log space) vs nested scipy.integrate.quad per
         point (an adaptive reference at ~1e-10), both single-threaded; the accuracy of
         ours is printed as the max relative difference to the baseline.
"""
from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")

from _benchjson import BenchRecord, Table, add_json_option  # noqa: E402
from noisecontact.methods import TaskRows, get_method  # noqa: E402
from noisecontact.testing import build_config, nested_quad_log_mfpt  # noqa: E402



def bench_config(geometry: str):
    """The geometry's test contact (testing.GEOMETRIES) at P/Pc = 0.5, barrier 5 kT."""
    return build_config(geometry, load=[0.5], noise={"barrier_over_kT": [5]}, method=["kramers", "mfpt"])


def rows_for(cfg, n, rng):
    ls = cfg.setup.landscape
    s = rng.uniform(0.02, 0.98, n)
    P = s * ls.critical_load
    bkt = rng.uniform(0.5, 60.0, n)
    K = 2 * ls.barrier_height(P) / (cfg.setup.m * cfg.setup.tau_L * bkt)
    return TaskRows(np.arange(n), P, s, K)


def timed(fn, *args, repeat=3):
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn(*args)
        best = min(best, time.perf_counter() - t)
    return best, out


def numpy_eq6(cfg, rows):
    ls = cfg.setup.landscape
    E, W, R, m, tau = ls.E_star, ls.W, ls.R, cfg.setup.m, cfg.setup.tau_L
    P, K = rows.load, rows.K
    root = np.sqrt(6 * np.pi * W * R * P + (3 * np.pi * W * R) ** 2)
    a1 = np.cbrt(R / E * (P + 3 * np.pi * W * R - root))
    a2 = np.cbrt(R / E * (P + 3 * np.pi * W * R + root))
    pref = tau / (2 * np.pi * m) * np.sqrt((P**2 / (E * a1**3) - E * a1**3 / R**2) * (E * a2**3 / R**2 - P**2 / (E * a2**3)))
    expo = -(2 / (m * K * tau)) * (E * (a2**5 - a1**5) / (10 * R**2) + P**2 / (2 * E) * (1 / a2 - 1 / a1))
    return np.log(pref) + expo


def quad_reference(cfg, rows):
    ls = cfg.setup.landscape
    out = np.empty(len(rows))
    for i in range(len(rows)):
        beta = ls.energy_scale / cfg.setup.kT_eff(rows.K[i])
        log_T = nested_quad_log_mfpt(ls, rows.reduced_load[i], beta, cfg.setup.absorb_at, tol=1e-10)
        out[i] = -(log_T + math.log(cfg.setup.time_scale))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=200_000, help="points for the kramers timing")
    ap.add_argument("--mfpt-points", type=int, default=4096)
    ap.add_argument("--quad-points", type=int, default=20, help="points for the scipy.quad baseline")
    add_json_option(ap, __file__)
    args = ap.parse_args()
    record = BenchRecord(__file__, args, __doc__)
    rng = np.random.default_rng(1)
    import warnings

    warnings.filterwarnings("ignore")
    table = Table("Deterministic methods: points per second (single thread, P/Pc uniform in 0.02-0.98, "
                  "barriers 0.5-60 kT)",
                  ["method", "geometry", "points/s", "baseline (same run)", "baseline points/s", "ratio",
                   "accuracy"],
                  ["", "", ".3g", "", ".3g", ".3g", ""])
    print(f"{'method':<8} {'geometry':<7} {'ours pts/s':>12} {'baseline':<22} {'base pts/s':>11} {'ratio':>8}  accuracy")
    for geometry in ("sphere", "flat", "cone"):
        cfg = bench_config(geometry)
        rows = rows_for(cfg, args.points, rng)
        kr = get_method("kramers")
        kr.run(cfg, rows.take(slice(0, 100)))  # compile / warm up
        t_ours, res = timed(kr.run, cfg, rows)
        line = f"{'kramers':<8} {geometry:<7} {args.points / t_ours:12.3g} "
        if geometry == "sphere":
            t_np, base = timed(numpy_eq6, cfg, rows)
            acc = np.max(np.abs(res.columns["log_rate"] - base))
            line += f"{'numpy eq. 4b+6':<22} {args.points / t_np:11.3g} {t_np / t_ours:8.2f}  max|dlog| {acc:.2e}"
            table.add("kramers", geometry, args.points / t_ours, "plain NumPy eq. 4b + 6", args.points / t_np,
                      t_np / t_ours, f"max abs diff in ln rate {acc:.1e}")
        else:
            line += f"{'-':<22} {'-':>11} {'-':>8}"
            table.add("kramers", geometry, args.points / t_ours, None, None, None, None)
        print(line, flush=True)
    for geometry in ("sphere", "flat", "cone"):
        cfg = bench_config(geometry)
        rows = rows_for(cfg, args.mfpt_points, rng)
        mf = get_method("mfpt")
        mf.run(cfg, rows.take(slice(0, 10)))
        t_ours, res = timed(mf.run, cfg, rows, repeat=2)
        sub = rows.take(slice(0, args.quad_points))
        t_q, base = timed(quad_reference, cfg, sub, repeat=1)
        ours_sub = mf.run(cfg, sub).columns["log_rate"]
        acc = np.max(np.abs(np.expm1(ours_sub - base)))
        ratio = (t_q / args.quad_points) / (t_ours / args.mfpt_points)
        print(f"{'mfpt':<8} {geometry:<7} {args.mfpt_points / t_ours:12.3g} {'scipy quad (nested)':<22} "
              f"{args.quad_points / t_q:11.3g} {ratio:8.0f}"
              f"  max rel diff {acc:.1e} (P/Pc 0.02-0.98, 0.5-60 kT)", flush=True)
        table.add("mfpt", geometry, args.mfpt_points / t_ours, "nested scipy quad", args.quad_points / t_q,
                  ratio, f"max rel diff {acc:.0e}")
    print()
    print(table.markdown())
    record.write(args.json, [table], notes=[
        "ratio = ours / baseline in points per second (below 1: the baseline is faster).",
        "Our kramers integrates the barrier near Pc instead of subtracting two nearly equal energies "
        "(the naive form loses all digits as P -> Pc), which is why it is slower than plain NumPy."])


if __name__ == "__main__":
    main()
