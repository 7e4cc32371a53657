"""Exact underdamped solver (`mfpt_underdamped`, rates/underdamped_mfpt.py): accuracy and CPU
time per point over geometry x omega_b tau_L x barrier, against a solve at twice the
resolution, beside brute-force BAOAB at the same accuracy and the turnover formulas.

For each point (P/Pc = 0.5): the solver at resolution 1 (its rate, its `rate_error_estimate`,
CPU seconds on one core, quasi-stationary eigenvalue included) and a solve at resolution 2
(2x the cells in every direction: nx, nw on the (x, w) grid below omega_b tau_L = 3; x-cells
and half the level growth on the energy grid above; both halve the growth where their estimate
asks for it, the 2x solve within twice the cell budget: `grid` names the finest growth used
at resolution 1).  "true error" is |rate / rate_2x - 1|;
"covered" says whether it lies within the resolution-1 estimate.  ln(MM / exact) and
ln(PGH / exact) are `kramers_turnover` with `turnover.theory` mm and pgh.
BAOAB (`langevin`, model underdamped, dt auto) is timed by a short run to --baoab-target at
4 kT where the table has it; the CPU time for a 1e-3 rate (1e6 events) is then steps per
trajectory x 1e6 x seconds per step, extrapolated to the other barriers with the exact MFPT
(steps per trajectory ~ MFPT / dt; marked "extrapolated").

Modes: --quick (4 points with the reference, BAOAB at one damping: ~3 min on an idle
core), default (sphere, 5 and 20 kT, omega_b tau_L 0.01, 1, 100), --full (3 geometries x
omega_b tau_L {0.01, 0.1, 1, 3, 10, 30, 100} x {1, 5, 20, 40} kT: ~1 CPU-hour).
Writes its JSON into docs/benchmarks/ (or --json), which scripts/make_benchmark_docs.py
renders into docs/benchmarks.md.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _benchjson import BenchRecord, Table, add_json_option  # noqa: E402

from noisecontact import parse_config  # noqa: E402
from noisecontact.langevin import ensemble  # noqa: E402
from noisecontact.langevin.options import parse_langevin  # noqa: E402
from noisecontact.rates.turnover import turnover_log_rate  # noqa: E402
from noisecontact.rates.underdamped_mfpt import (EGRID_ADAPT_CELLS, grid_sizes, underdamped_log_rates,  # noqa: E402
                                                 uses_energy_grid)

GEOS = {
    "sphere": "{geometry: sphere, E_star: 1.0e6, W: 0.04, R: 100.0e-6}",
    "flat": "{geometry: flat, E_star: 1.0e6, W: 0.04, punch_radius: 20.0e-6}",
    "cone": "{geometry: cone, E_star: 1.0e6, W: 0.04, beta_deg: 10}",
}
FULL_RATIOS = (0.01, 0.1, 1.0, 3.0, 10.0, 30.0, 100.0)
FULL_BARRIERS = (1.0, 5.0, 20.0, 40.0)
#: --quick: the points that failed or were closest to failing before (1 kT and the punch at weak
#: friction, 40 kT at omega_b tau_L = 3) and the BAOAB comparison point
QUICK_POINTS = (("sphere", 100.0, 1.0), ("flat", 100.0, 5.0), ("sphere", 3.0, 40.0), ("sphere", 10.0, 5.0))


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
    return dict(cpu=cpu, per_step=cpu / out["n_steps"], steps_per_traj=out["n_steps"] / out["n_trajectories"])


def measure(geo, r, barrier, s=0.5, ref=True):
    cfg, K, beta, eps = _point(geo, s, barrier, r)
    ls = cfg.setup.landscape
    c0 = time.process_time()
    o = underdamped_log_rates(ls, np.array([s]), beta, eps, 0.5)
    cpu = time.process_time() - c0
    rec = dict(geometry=geo, damping_ratio=r, barrier_kT=barrier,
               grid=(f"energy, g {o['growth'][0]:g}" if uses_energy_grid(o["damping_ratio"][0]) else "(x, w)"),
               growth=float(o["growth"][0]) if np.isfinite(o["growth"][0]) else None,
               cells=list(grid_sizes(r)), log_mfpt_tau0=float(o["log_mfpt"][0]), estimate=float(o["rel_error"][0]),
               qs_estimate=float(o["qs_rel_error"][0]), cpu_s=cpu,
               ln_lambda_T=float(o["log_rate_qs"][0] + o["log_mfpt"][0]))
    for th in ("mm", "pgh"):
        t = turnover_log_rate(ls, np.array([s]), beta, eps, th)
        rec[f"ln_{th}_over_exact"] = float(t["log_rate"][0] + o["log_mfpt"][0])
    if ref:
        c0 = time.process_time()
        o2 = underdamped_log_rates(ls, np.array([s]), beta, eps, 0.5, resolution=2.0, quasi_stationary=False,
                                   max_cells=2 * EGRID_ADAPT_CELLS)
        rec.update(ref_cpu_s=time.process_time() - c0, ref_estimate=float(o2["rel_error"][0]),
                   true_error=abs(math.expm1(float(o["log_mfpt"][0] - o2["log_mfpt"][0]))))
        rec["covered"] = rec["true_error"] <= rec["estimate"]
    return cfg, K, rec


def _table():
    return Table("mfpt_underdamped at P/Pc = 0.5: error estimate, true error against 2x resolution, CPU time",
                  ["geometry", "omega_b tau_L", "barrier / kT", "grid", "rate_error_estimate", "true error (vs 2x)",
                   "covered", "estimate at 2x", "CPU s", "CPU s at 2x", "ln(lambda T)", "ln(MM / exact)",
                   "ln(PGH / exact)", "BAOAB CPU s for 1e-3"],
                  ["", "g", "g", "", ".2g", ".2g", "", ".2g", ".3g", ".3g", "+.2g", "+.3f", "+.3f", ".2g"],
                  notes=["CPU s: process time of one point (all its solves, the quasi-stationary eigenvalue "
                         "included) on one core; on a loaded machine it overstates the quiet-machine time "
                         "by the contention (see the load average above).",
                         "BAOAB: timed at 4 kT to the --baoab-target error and scaled to 1e6 events with the "
                         "exact MFPT; extrapolated at the other barriers."])


def _add_row(table, rec):
    table.add(rec["geometry"], rec["damping_ratio"], rec["barrier_kT"], rec["grid"], rec["estimate"],
              rec.get("true_error"), {True: "yes", False: "NO"}.get(rec.get("covered"), "-"), rec.get("ref_estimate"),
              rec["cpu_s"], rec.get("ref_cpu_s"), rec["ln_lambda_T"], rec["ln_mm_over_exact"],
              rec["ln_pgh_over_exact"], rec.get("baoab_cpu_s_for_1e3"))


def _facts(rows):
    err = [r["true_error"] for r in rows if "true_error" in r]
    return dict(points=len(rows), max_true_error=max(err) if err else None,
                n_over_1e3=sum(e > 1e-3 for e in err), n_not_covered=sum(not r.get("covered", True) for r in rows),
                max_cpu_s=max(r["cpu_s"] for r in rows), median_cpu_s=float(np.median([r["cpu_s"] for r in rows])),
                rows=rows)


def merge(args, record):
    import json

    rows, notes = [], []
    for path in args.merge:
        rec = json.loads(Path(path).read_text(encoding="utf-8"))
        rows += rec["facts"]["rows"]
        cmd = re.sub(r"--json (\S+)", lambda m: "--json " + Path(m.group(1)).name, rec["command"])  # no outside paths
        notes.append(f"{Path(path).name}: `{cmd}`, {rec['date']}, load {rec['load']['start']} -> "
                     f"{rec['load']['end']}")
    order = {g: k for k, g in enumerate(GEOS)}
    rows.sort(key=lambda r: (order.get(r["geometry"], 9), r["damping_ratio"], r["barrier_kT"]))
    table = _table()
    for rec in rows:
        _add_row(table, rec)
    print(table.markdown())
    path = record.write(args.json, [table], facts=_facts(rows), notes=["merged from: " + "; ".join(notes)])
    if args.label:  # its own section in docs/benchmarks.md (sections are keyed by this name)
        rec = json.loads(path.read_text(encoding="utf-8"))
        rec["benchmark"] = args.label
        path.write_text(json.dumps(rec, indent=1) + "\n", encoding="utf-8")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="4 points, BAOAB at one damping (~3 min)")
    mode.add_argument("--full", action="store_true", help="3 geometries x 7 dampings x 4 barriers (~1 CPU-hour)")
    ap.add_argument("--no-ref", action="store_true", help="skip the solves at twice the resolution")
    ap.add_argument("--no-baoab", action="store_true", help="skip the brute-force timing")
    ap.add_argument("--baoab-target", type=float, default=0.05)
    ap.add_argument("--geometries", help="comma-separated subset, e.g. flat,cone")
    ap.add_argument("--barriers", help="comma-separated barriers in kT")
    ap.add_argument("--ratios", help="comma-separated omega_b tau_L")
    ap.add_argument("--points", help="explicit points geometry:omega_b_tau_L:barrier, comma-separated "
                                     "(e.g. to split --quick over processes: see --merge)")
    ap.add_argument("--merge", nargs="+", metavar="JSON", help="combine the rows of these JSON files "
                                                                "(runs of this script) into --json and exit")
    ap.add_argument("--label", help="with --merge: the section name in docs/benchmarks.md (e.g. "
                                    "bench_underdamped_full, so the full table stands beside the quick one)")
    add_json_option(ap, __file__)
    args = ap.parse_args(argv)
    record = BenchRecord(__file__, args, __doc__)
    if args.merge:
        return merge(args, record)
    if args.points:
        points = [(g, float(r), float(b)) for g, r, b in (p.split(":") for p in args.points.split(","))]
        baoab_at = {("sphere", 10.0)} if ("sphere", 10.0) in {(g, r) for g, r, _b in points} else set()
    elif args.quick:
        points = list(QUICK_POINTS)
        baoab_at = {("sphere", 10.0)}
    else:
        if args.full:
            geos, ratios, barriers = tuple(GEOS), FULL_RATIOS, FULL_BARRIERS
        else:
            geos, ratios, barriers = ("sphere",), (0.01, 1.0, 100.0), (5.0, 20.0)
        geos = tuple(args.geometries.split(",")) if args.geometries else geos
        ratios = tuple(float(v) for v in args.ratios.split(",")) if args.ratios else ratios
        barriers = tuple(float(v) for v in args.barriers.split(",")) if args.barriers else barriers
        points = [(g, r, b) for g in geos for r in ratios for b in barriers]
        baoab_at = {("sphere", r) for r in ratios if 0.1 <= r <= 100}
    if args.no_baoab:
        baoab_at = set()
    s = 0.5
    baoab = {}
    rows = []
    table = _table()
    for geo, r, barrier in points:
        if (geo, r) in baoab_at and (geo, r) not in baoab:
            cfg4, K4, _b, _e = _point(geo, s, 4.0, r)
            b = baoab_cost(cfg4, K4, s, args.baoab_target)
            _c, _k, rec4 = measure(geo, r, 4.0, s, ref=False)
            baoab[(geo, r)] = dict(b, log_mfpt_4kT=rec4["log_mfpt_tau0"])
        cfg, K, rec = measure(geo, r, barrier, s, ref=not args.no_ref)
        if (geo, r) in baoab:
            b = baoab[(geo, r)]
            steps = b["steps_per_traj"] * math.exp(rec["log_mfpt_tau0"] - b["log_mfpt_4kT"])
            rec.update(baoab_cpu_s_for_1e3=steps * 1e6 * b["per_step"], baoab_extrapolated=barrier != 4.0)
        rows.append(rec)
        _add_row(table, rec)
        print(table.row_markdown(table.rows[-1]), flush=True)
        record.write(args.json, [table], facts=_facts(rows))  # after every point: a long run can be read
    print()
    print(table.markdown())
    return 0


if __name__ == "__main__":
    sys.exit(main())
