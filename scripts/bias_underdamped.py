"""Time-step bias of the underdamped (BAOAB) engine against the exact phase-space solver.

The `underdamped` model at weak friction (the paper's sphere, tau_L = 0.01 s: omega_b tau_L
= 113 at P/Pc = 0.5; and omega_b tau_L = 30), started at the well with a Maxwell velocity,
absorbed at 0.5 a1.  For each step omega dt (omega = sqrt(k_scale / eps), the fastest local
angular frequency that `dt: auto` reads) a brute-force row to --target relative standard
error; its rate against `mfpt_underdamped` (rates/underdamped_mfpt.py, 1/MFPT, error
estimate ~0.2%).  `dt: auto` for BAOAB (langevin/models.py, KDT["baoab"]) is set from this
table: the largest omega dt whose bias stays within max_bias = 0.5% at every point.

Usage: python scripts/bias_underdamped.py [--quick] [--target 0.01] [--json PATH]
(--quick: 4 and 6 kT at omega_b tau_L = 113 only, 3 steps, target 3%: ~1 CPU-minute).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import time

from _benchjson import BenchRecord, Table, add_json_option
from noisecontact.langevin import ensemble, models
from noisecontact.methods import get_method
from noisecontact.testing import Verbatim, build_config

R_PAPER = 112.6674  # omega_b tau_L of the sphere at P/Pc = 0.5 with tau_L = 0.01 s


def config(tau_L, barrier, seed):
    return build_config("sphere", particle={"tau_L": tau_L}, load=[0.5], noise={"barrier_over_kT": [barrier]},
                        method=["mfpt_underdamped", "langevin"], absorb_at=0.5,
                        langevin=Verbatim("{store_waiting_times: false, model: underdamped}"), seed=seed)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--target", type=float, default=None, help="relative standard error per row")
    ap.add_argument("--wdt", type=float, nargs="+", default=None, help="the steps omega dt to run")
    ap.add_argument("--points", default=None, help="omega_b tau_L:barrier pairs, e.g. 113:4,30:4")
    add_json_option(ap, __file__)
    args = ap.parse_args(argv)
    record = BenchRecord(__file__, args, __doc__)
    target = args.target or (0.03 if args.quick else 0.01)
    points = [(R_PAPER, 4.0), (R_PAPER, 6.0)] + ([] if args.quick else [(30.0, 4.0)])
    if args.points:
        points = [(R_PAPER if abs(float(r) - 113) < 1 else float(r), float(bk))
                  for r, bk in (p.split(":") for p in args.points.split(","))]
    wdts = args.wdt or ([0.05, 0.2, 0.4] if args.quick else [0.05, 0.1, 0.2, 0.3, 0.4, 0.6])
    table = Table(f"BAOAB rate bias against dt, sphere P/Pc = 0.5, absorb at 0.5 a1 (target {target:.0%})",
                  ["omega_b tau_L", "barrier/kT", "omega dt", "dt / tau_L", "trajectories", "events",
                   "rate / exact - 1", "std. err.", "exact error est.", "CPU s"],
                  [".3g", ".3g", ".3g", ".3g", "d", "d", "+.2%", ".2%", ".2%", ".1f"])
    for r, barrier in points:
        tau_L = 0.01 * r / R_PAPER
        cfg = config(tau_L, barrier, 101)
        rows = cfg.grid()
        ex = get_method("mfpt_underdamped").run(cfg, rows).columns
        exact, ex_err = float(ex["rate"][0]), float(ex["rate_error_estimate"][0])
        opts = dataclasses.replace(cfg.section("langevin"), target_rel_error=target)
        s, K = float(rows.reduced_load[0]), float(rows.K[0])
        prob = models.build_problem(cfg.setup, opts, s, K)
        omega = math.sqrt(prob.k_scale / prob.eps)
        for wdt in wdts:
            dt = wdt / omega
            o = dataclasses.replace(opts, dt=dt * prob.time_unit)
            c0 = time.process_time()
            res = ensemble.run_langevin_row(cfg.setup, o, cfg.seed, 0, s, K)
            cpu = time.process_time() - c0
            dev = res["rate"] / exact - 1
            se = 1 / math.sqrt(max(res["n_events"], 1))
            table.add(float(ex["damping_ratio"][0]), barrier, wdt, dt * prob.time_unit / tau_L,
                      res["n_trajectories"], res["n_events"], dev, se, ex_err, cpu)
            print(table.row_markdown(table.rows[-1]), flush=True)
    print()
    print(table.markdown())
    record.write(args.json, [table], notes=[
        "omega = sqrt(k_scale / eps): k_scale is the largest curvature a walker meets (the barrier, the well "
        "and the a^5 wall up to 3 kT above the well), eps = tau_L / tau0; dt: auto is dt = KDT['baoab'] / omega "
        "(and at most 2 eps KDT at strong friction).",
        "std. err. = 1/sqrt(events); exact error est. is the solver's own error estimate."])


if __name__ == "__main__":
    main()
