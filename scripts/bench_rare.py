"""Rare events: cost of a 5% rate at 5..25 kT_eff, AMS against brute force.

Overdamped JKR sphere (the paper's R, E*, W, m, tau_L), P/Pc = 0.5, absorb_at = 0.5,
dt: auto (Heun + Brownian bridge, the engine's calibrated step).  For each barrier:

* AMS (`method: ams`, defaults: 100 particles, k = 1, 200 flux cycles per replica,
  replicas until the jackknife relative error <= 5%): measured steps, wall time, levels,
  and its deviation from the exact MFPT in units of its reported error;
* brute force (`method: langevin` engine, 400 trajectories for 5%): measured where the
  predicted cost is below --bf-max-steps, otherwise extrapolated as
  (exact MFPT / dt) x 400 trajectories at the measured brute-force throughput;
* plain NumPy Euler-Maruyama throughput (vectorised over 4096 walkers), the baseline
  the team rules ask every benchmark to print.

Usage: python scripts/bench_rare.py [--quick] [--bf-max-steps 3e8] [--json PATH]
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _benchjson import BenchRecord, Table, add_json_option  # noqa: E402
from noisecontact.langevin import ams, ensemble, models  # noqa: E402
from noisecontact.rates.mfpt import contact_log_mfpt  # noqa: E402
from noisecontact.testing import build_config  # noqa: E402



def bench_config(barrier_over_kT: float, target: float):
    """The overdamped sphere at P/Pc = 0.5, one barrier, AMS to this relative error."""
    return build_config(name="bench-rare", load=[0.5], noise={"barrier_over_kT": [barrier_over_kT]}, method=["ams"],
                        absorb_at=0.5, langevin={"model": "overdamped", "target_rel_error": target})


def numpy_throughput(cfg, n_walkers=4096, n_steps=400):
    """Steps per second of a plain vectorised NumPy Euler-Maruyama on the same model."""
    rows = cfg.grid()
    p = models.build_problem(cfg.setup, cfg.section("langevin"), float(rows.reduced_load[0]), float(rows.K[0]))
    dt = models.choose_dt(p, cfg.section("langevin"))
    c = p.c
    rng = np.random.default_rng(0)
    x = np.full(n_walkers, p.q0)
    sig = math.sqrt(2 * dt / p.beta)
    t = time.perf_counter()
    for _ in range(n_steps):
        f = -(5 * c[0] * x**4 + 3 * c[1] * x**2 + 2 * c[2] * x + c[3] - c[4] / x**2)
        x = x + f * dt + sig * rng.standard_normal(n_walkers)
        x = np.where(x <= p.b, p.q0, x)
    return n_walkers * n_steps / (time.perf_counter() - t)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="barriers 5, 15, 25 only")
    ap.add_argument("--target", type=float, default=0.05)
    ap.add_argument("--bf-max-steps", type=float, default=3e8)
    add_json_option(ap, __file__)
    a = ap.parse_args(argv)
    record = BenchRecord(__file__, a, __doc__)
    barriers = [5, 15, 25] if a.quick else [5, 10, 15, 20, 25]
    # warm-up (compile / load caches) outside the timings
    w = bench_config(5, 0.5)
    wr = w.grid()
    ams.run_ams_row(w.setup, w.section("langevin"), w.section("ams"), 0, 0, wr.reduced_load[0], wr.K[0])
    ensemble.run_langevin_row(w.setup, w.section("langevin"), 0, 0, wr.reduced_load[0], wr.K[0])
    np_rate = numpy_throughput(w)
    bf_rate = None
    rows_out = []
    for bk in barriers:
        cfg = bench_config(bk, a.target)
        rows = cfg.grid()
        setup, lo, ao = cfg.setup, cfg.section("langevin"), cfg.section("ams")
        beta = setup.landscape.energy_scale / setup.kT_eff(rows.K)
        exact = -(contact_log_mfpt(setup.landscape, rows.reduced_load, beta, setup.absorb_at)[0]
                  + math.log(setup.time_scale))
        t = time.perf_counter()
        r = ams.run_ams_row(setup, lo, ao, 1, 0, rows.reduced_load[0], rows.K[0])
        ams_wall = time.perf_counter() - t
        p = models.build_problem(setup, lo, float(rows.reduced_load[0]), float(rows.K[0]))
        dt = models.choose_dt(p, lo)
        bf_pred = p.T_pred / dt * math.ceil(1 / a.target**2)
        if bf_pred <= a.bf_max_steps:
            t = time.perf_counter()
            b = ensemble.run_langevin_row(setup, lo, 1, 0, rows.reduced_load[0], rows.K[0])
            bf_wall = time.perf_counter() - t
            bf_steps = b["n_steps"]
            bf_rate = bf_steps / bf_wall
            bf_kind = "measured"
            bf_dev = (math.log(b["rate"]) - exact) / (b["rate_stderr"] / b["rate"])
        else:
            bf_steps = bf_pred
            bf_wall = bf_pred / bf_rate
            bf_kind = "extrapolated"
            bf_dev = math.nan
        rows_out.append((bk, r, ams_wall, exact, bf_steps, bf_wall, bf_kind, bf_dev))
    head = (f"overdamped sphere, P/Pc = 0.5, target {a.target:.0%} relative error, dt: auto "
            f"(k dt = {rows_out[0][1]['k_dt']:.3g})")
    ams_rate = float(np.mean([x[1]['n_steps'] / x[2] for x in rows_out]))
    thr = (f"throughput: brute-force engine {bf_rate:.3g} steps/s, AMS kernel "
           f"{ams_rate:.3g} steps/s, plain NumPy EM "
           f"{np_rate:.3g} steps/s (engine/NumPy = {bf_rate / np_rate:.1f}x)")
    print("# " + head)
    print("# " + thr)
    table = Table("Cost of a rate at target relative error: AMS against brute force (" + head + ")",
                  ["dU/kT", "ln p(reach)", "AMS levels", "AMS replicas", "AMS steps", "AMS wall (s)",
                   "AMS error", "(AMS - exact)/se", "brute-force steps", "brute-force wall (s)", "brute force",
                   "speed-up (wall)"],
                  ["g", ".2f", ".0f", "d", ".3g", ".2f", ".3f", "+.2f", ".3g", ".3g", "", ".3g"])
    for bk, r, aw, exact, bs, bw, kind, bdev in rows_out:
        dev = (r["log_rate"] - exact) / r["log_rate_stderr"]
        table.add(bk, r["log_p_reach"], r["n_levels"], int(r["n_replicas"]), r["n_steps"], aw,
                  r["log_rate_stderr"], dev, bs, bw, kind, bw / aw)
    print(table.markdown())
    thr_table = Table("Throughput in the same run", ["kernel", "steps/s"], ["", ".2g"])
    thr_table.add("brute-force engine", bf_rate)
    thr_table.add("AMS kernel (scalar, one walker at a time)", ams_rate)
    thr_table.add("plain vectorised NumPy Euler-Maruyama", np_rate)
    lo_, hi_ = rows_out[0], rows_out[-1]
    slope = math.log(hi_[1]["n_steps"] / lo_[1]["n_steps"]) / math.log(hi_[0] / lo_[0])
    growth = (f"AMS steps grow like (dU/kT)^{slope:.2f} from {lo_[0]} to {hi_[0]} kT; brute force like "
              f"exp(dU/kT) (x{hi_[4] / lo_[4]:.3g})")
    print("# " + growth)
    record.write(a.json, [table, thr_table],
                 facts={"ams_steps_exponent": slope, "brute_force_steps_per_s": bf_rate,
                        "ams_steps_per_s": ams_rate, "numpy_steps_per_s": np_rate},
                 notes=[thr, growth, "Brute force is measured where its predicted cost is below "
                        "--bf-max-steps and extrapolated beyond as (exact MFPT / dt) x 1/target^2 "
                        "trajectories at the measured brute-force throughput."])


if __name__ == "__main__":
    main()
