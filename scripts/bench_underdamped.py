"""Exact underdamped solver (rates/underdamped_mfpt.py): accuracy and CPU time per point
over omega_b tau_L x barrier x geometry, beside brute-force BAOAB at the same accuracy.

For each point: the solver at resolution 1 (its rate, its error estimate, CPU seconds) and,
with --ref, a solve at --ref-res (default 1.5; docs/rates.md's table used 2) whose
difference is the measured error.  "grid" is (nx, nw) of the (x, w) grid below
omega_b tau_L = 3 and (nx, 0) of the energy grid above (its levels: EGRID_* in
rates/underdamped_mfpt.py).
BAOAB (`langevin`, model underdamped, dt auto): a short run to --baoab-target relative
standard error gives CPU seconds per trajectory-step and steps per trajectory; the CPU time
for a 1e-3 relative error is then (steps per trajectory) x 1e6 trajectories x (seconds per
step), measured where the run was made and extrapolated with the exact MFPT (steps per
trajectory ~ MFPT / dt) at the other barriers (marked "extrapolated").

Prints a markdown table and writes JSON (--json, default bench_underdamped.json).
Usage: python scripts/bench_underdamped.py [--full] [--ref] [--baoab]
(default: sphere, 5 and 20 kT, omega_b tau_L = 0.01, 1, 100: about a minute of CPU).
"""
from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from noisecontact import parse_config
from noisecontact.langevin import ensemble
from noisecontact.langevin.options import parse_langevin
from noisecontact.rates.turnover import turnover_log_rate
from noisecontact.rates.underdamped_mfpt import grid_sizes, underdamped_log_rates

GEOS = {
    "sphere": "{geometry: sphere, E_star: 1.0e6, W: 0.04, R: 100.0e-6}",
    "flat": "{geometry: flat, E_star: 1.0e6, W: 0.04, punch_radius: 20.0e-6}",
    "cone": "{geometry: cone, E_star: 1.0e6, W: 0.04, beta_deg: 10}",
}


def _config(geo, s, barrier, tau_L):
    return parse_config(f"""
contact: {GEOS[geo]}
particle: {{m: 4.2e-9, tau_L: {tau_L}}}
sweep: {{load: {{reduced: [{s}]}}, noise: {{barrier_over_kT: [{barrier}]}}}}
method: [mfpt]
""")


def _point(geo, s, barrier, r):
    """Config with omega_b tau_L = r, and the solver's (beta, eps)."""
    c0 = _config(geo, s, barrier, 0.01)
    ls = c0.setup.landscape
    k1 = float(ls.analyze(np.array([s])).k1[0])
    omega_b = math.sqrt(k1 * ls.energy_scale / (ls.length_scale**2 * c0.setup.m))
    cfg = _config(geo, s, barrier, r / omega_b)
    setup = cfg.setup
    K = float(cfg.grid().K[0])
    beta = ls.energy_scale / float(setup.kT_eff(K))
    eps = setup.tau_L / setup.time_scale
    return cfg, K, beta, eps


def baoab_cost(cfg, K, s, target, seed=5):
    opts = parse_langevin({"model": "underdamped", "target_rel_error": target, "store_waiting_times": False})
    c0 = time.process_time()
    out = ensemble.run_langevin_row(cfg.setup, opts, seed, 0, s, K)
    cpu = time.process_time() - c0
    per_step = cpu / out["n_steps"]
    steps_per_traj = out["n_steps"] / out["n_trajectories"]
    return dict(cpu=cpu, per_step=per_step, steps_per_traj=steps_per_traj, rate=out["rate"],
                rate_stderr=out["rate_stderr"], dt=out["dt"])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="all three geometries, 1-40 kT, r = 0.01-100")
    ap.add_argument("--ref", action="store_true", help="measure the error against a finer solve")
    ap.add_argument("--ref-res", type=float, default=1.5)
    ap.add_argument("--baoab", action="store_true", help="time brute-force BAOAB (4 kT runs)")
    ap.add_argument("--baoab-target", type=float, default=0.05)
    ap.add_argument("--json", default="bench_underdamped.json")
    ap.add_argument("--geometries", help="comma-separated subset, e.g. flat,cone")
    ap.add_argument("--barriers", help="comma-separated barriers in kT")
    ap.add_argument("--ratios", help="comma-separated omega_b tau_L")
    args = ap.parse_args(argv)
    if args.full:
        geos, barriers, ratios = ("sphere", "flat", "cone"), (1.0, 5.0, 20.0, 40.0), (0.01, 0.1, 1.0, 10.0, 100.0)
    else:
        geos, barriers, ratios = ("sphere",), (5.0, 20.0), (0.01, 1.0, 100.0)
    if args.geometries:
        geos = tuple(args.geometries.split(","))
    if args.barriers:
        barriers = tuple(float(v) for v in args.barriers.split(","))
    if args.ratios:
        ratios = tuple(float(v) for v in args.ratios.split(","))
    s = 0.5
    rows = []
    baoab = {}
    for geo in geos:
        for r in ratios:
            if args.baoab:
                cfg, K, beta, eps = _point(geo, s, 4.0, r)
                b = baoab_cost(cfg, K, s, args.baoab_target)
                ex = underdamped_log_rates(cfg.setup.landscape, np.array([s]), beta, eps, 0.5,
                                           quasi_stationary=False)
                baoab[(geo, r)] = dict(b, log_mfpt_4kT=float(ex["log_mfpt"][0]))
            for barrier in barriers:
                cfg, K, beta, eps = _point(geo, s, barrier, r)
                ls = cfg.setup.landscape
                c0 = time.process_time()
                o = underdamped_log_rates(ls, np.array([s]), beta, eps, 0.5)
                cpu = time.process_time() - c0
                rec = dict(geometry=geo, reduced_load=s, barrier_kT=barrier, damping_ratio=r,
                           grid=list(grid_sizes(r)), log_mfpt_tau0=float(o["log_mfpt"][0]),
                           log_rate_qs_tau0=float(o["log_rate_qs"][0]), rate_error_estimate=float(o["rel_error"][0]),
                           cpu_s=cpu,
                           log_rate_turnover_tau0=float(turnover_log_rate(ls, np.array([s]), beta, eps)["log_rate"][0]))
                if args.ref:
                    c0 = time.process_time()
                    o2 = underdamped_log_rates(ls, np.array([s]), beta, eps, 0.5, resolution=args.ref_res,
                                               quasi_stationary=False)
                    rec.update(ref_resolution=args.ref_res, ref_cpu_s=time.process_time() - c0,
                               measured_error=abs(math.expm1(float(o["log_mfpt"][0] - o2["log_mfpt"][0]))),
                               ref_error_estimate=float(o2["rel_error"][0]))
                if (geo, r) in baoab:
                    b = baoab[(geo, r)]
                    # steps per trajectory scale with the MFPT (dt fixed by the landscape)
                    steps = b["steps_per_traj"] * math.exp(rec["log_mfpt_tau0"] - b["log_mfpt_4kT"])
                    rec.update(baoab_cpu_s_for_1e3=steps * 1e6 * b["per_step"],
                               baoab_measured_at_kT=4.0, baoab_extrapolated=barrier != 4.0)
                rows.append(rec)
                print(json.dumps(rec), flush=True)
    print()
    print("| geometry | barrier/kT | omega_b tau_L | grid (nx, nw) | rate error estimate | measured error | CPU s "
          "| BAOAB CPU s for 1e-3 | ln(rate_MM / rate_exact) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for rec in rows:
        meas = f"{rec['measured_error']:.1e}" if "measured_error" in rec else "-"
        bao = f"{rec['baoab_cpu_s_for_1e3']:.2g}" if "baoab_cpu_s_for_1e3" in rec else "-"
        mm = rec["log_rate_turnover_tau0"] + rec["log_mfpt_tau0"]
        print(f"| {rec['geometry']} | {rec['barrier_kT']:g} | {rec['damping_ratio']:g} | {tuple(rec['grid'])} "
              f"| {rec['rate_error_estimate']:.1e} | {meas} | {rec['cpu_s']:.1f} | {bao} | {mm:+.4f} |")
    with open(args.json, "w") as fh:
        json.dump({"benchmark": "underdamped", "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
