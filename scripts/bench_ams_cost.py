#!/usr/bin/env python
"""Measured AMS cost against the a-priori estimate (`langevin.ams.expected_steps`).

    python scripts/bench_ams_cost.py [--estimate-only] [--raw] [--json FILE] [--seeds N]

At a handful of points per model and damping (sphere, P/Pc = 0.5, the paper's particle
m = 4.2 ug; tau_L sets omega_b tau_L of the underdamped model), runs `method: ams` at a
modest target and prints estimated steps, measured `n_steps` (mean over seeds), their ratio,
the replicas used and the measured steps per CPU-second.  --raw reports the uncorrected
estimate (`expected_steps(..., calibrated=False)`), --estimate-only skips the AMS runs.
The table in docs/rare-events.md ("Cost estimate: calibration") comes from this script:
measured steps from a --raw run (3 seeds for the first four points, 1 for the rest), the
calibrated estimates from --estimate-only.  ~10 CPU-min in all, most of it the
strong-friction underdamped point (2000 replicas).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from noisecontact.langevin.ams import expected_steps  # noqa: E402
from noisecontact.methods import get_method  # noqa: E402
from noisecontact.testing import Verbatim, build_config  # noqa: E402

#: (model, tau_L s, noise kind, value, target): omega_b tau_L at P/Pc = 0.5 is 1.13e4 tau_L / s
POINTS = [
    ("overdamped", 0.01, "barrier_over_kT", 10.0, 0.1),
    ("overdamped", 0.01, "barrier_over_kT", 20.0, 0.1),
    ("overdamped", 0.01, "barrier_over_kT", 35.0, 0.1),
    ("underdamped", 1e-4, "barrier_over_kT", 5.0, 0.1),
    ("underdamped", 1e-4, "barrier_over_kT", 15.0, 0.1),
    ("underdamped", 1e-4, "barrier_over_kT", 25.0, 0.1),
    ("underdamped", 1e-3, "barrier_over_kT", 8.0, 0.1),
    ("underdamped", 1e-3, "barrier_over_kT", 20.0, 0.1),
    ("underdamped", 0.01, "barrier_over_kT", 8.0, 0.1),
    ("underdamped", 0.01, "barrier_over_kT", 20.0, 0.1),
    ("contact", 0.01, "kT_c", 10.0, 0.15),
    ("contact", 0.01, "kT_c", 20.0, 0.15),
    ("underdamped", 3e-4, "barrier_over_kT", 15.0, 0.1),
    ("underdamped", 1e-5, "barrier_over_kT", 10.0, 0.1),
]


def contact_K(bkt_c: float, load: float = 0.5, friction_length: float = 1.2e-8) -> float:
    """K giving the contact model (eq. A4) a barrier of bkt_c of its own kT_c = m K c_f / (2 a0)."""
    cfg = build_config("sphere", load=[load], noise={"barrier_over_kT": [5.0]}, method=["kramers"])
    ls = cfg.setup.landscape
    du = float(ls.reduced_barrier(np.array([load]))[0])
    return 2.0 * ls.length_scale * ls.energy_scale * du / (cfg.setup.m * friction_length * bkt_c)


def point_config(model, tau_L, kind, value, target, seed=1):
    noise = {"K": [contact_K(value)]} if kind == "kT_c" else {kind: [value]}
    return build_config("sphere", name="ams-cost", particle={"tau_L": tau_L}, load=[0.5], noise=noise,
                        method=Verbatim("[ams]"), absorb_at=0.5, seed=seed,
                        langevin=Verbatim(f"{{model: {model}, target_rel_error: {target}}}"), ams=Verbatim("{}"))


def estimate(cfg, calibrated=True) -> tuple[float, float]:
    """(estimated steps, omega_b tau_L) of the config's one row."""
    rows = cfg.grid()
    lo, ao = cfg.section("langevin"), cfg.section("ams")
    t = ao.target_rel_error if ao.target_rel_error is not None else lo.target_rel_error
    est = expected_steps(cfg.setup, lo, ao, float(rows.reduced_load[0]), float(rows.K[0]), t,
                         calibrated=calibrated)
    dr = float(get_method("kramers").run(cfg, rows).columns["damping_ratio"][0])
    return est, dr


#: (model, tau_L s, noise kind, value, target): near auto's brute-force / AMS crossover
AUTO_POINTS = [
    ("underdamped", 1e-4, "barrier_over_kT", 8.0, 0.1),
    ("underdamped", 1e-3, "barrier_over_kT", 10.0, 0.1),
    ("underdamped", 0.01, "barrier_over_kT", 10.0, 0.1),
    ("contact", 0.01, "kT_c", 12.0, 0.1),
]


def auto_check(points, seeds: int, json_path: Path | None) -> int:
    """`--auto`: at each point, auto's two stochastic estimates (`langevin_cost`,
    `ams_cost`, CPU-s) against both methods run for real (CPU-s and steps, mean over
    seeds, in this process, so the ratio of the two speeds holds under load), and whether
    auto's choice (`stochastic_choice`) is the measured cheaper one."""
    from noisecontact.methods.ams import ams_cost
    from noisecontact.methods.auto import stochastic_choice
    from noisecontact.methods.langevin import langevin_cost

    out = []
    print(f"{'model':<12} {'wb tauL':>8} {'kT':>4} {'target':>6} | {'bf est':>7} {'bf meas':>7} {'ratio':>5} "
          f"{'bf M/s':>6} | {'ams est':>7} {'ams meas':>8} {'ratio':>5} {'ams M/s':>7} | auto  cheaper")
    for model, tau_L, kind, value, target in points:
        cfg = point_config(model, tau_L, kind, value, target)
        rows = cfg.grid()
        _, dr = estimate(cfg)
        est = dict(langevin=float(langevin_cost(cfg, rows)[0]), ams=float(ams_cost(cfg, rows)[0]))
        pick = str(stochastic_choice(cfg, rows)[0][0])
        rec = dict(model=model, tau_L=tau_L, damping_ratio=dr, kind=kind, value=value, target=target,
                   est_cpu_s=est, auto=pick)
        for m in ("langevin", "ams"):
            cpu, steps = [], []
            for seed in range(1, seeds + 1):
                c = point_config(model, tau_L, kind, value, target, seed=seed)
                t0 = time.process_time()
                cols = get_method(m).run(c, c.grid()).columns
                cpu.append(time.process_time() - t0)
                steps.append(float(cols["n_steps"][0]))
            rec[m] = dict(cpu_s=float(np.mean(cpu)), steps=float(np.mean(steps)), cpu_all=cpu, steps_all=steps,
                          steps_per_cpu_s=float(np.sum(steps) / np.sum(cpu)))
        cheaper = min(("langevin", "ams"), key=lambda m: rec[m]["cpu_s"])
        rec["cheaper"] = cheaper
        out.append(rec)
        if json_path:
            json_path.write_text(json.dumps(out, indent=1))
        bf, am = rec["langevin"], rec["ams"]
        print(f"{model:<12} {dr:8.3g} {value:4.0f} {target:6.2f} | {est['langevin']:7.3g} {bf['cpu_s']:7.3g} "
              f"{bf['cpu_s'] / est['langevin']:5.2f} {bf['steps_per_cpu_s'] / 1e6:6.0f} | {est['ams']:7.3g} "
              f"{am['cpu_s']:8.3g} {am['cpu_s'] / est['ams']:5.2f} {am['steps_per_cpu_s'] / 1e6:7.1f} | "
              f"{pick:<5} {cheaper}", flush=True)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--estimate-only", action="store_true")
    ap.add_argument("--raw", action="store_true", help="the uncorrected estimate")
    ap.add_argument("--seeds", type=int, default=2, help="seeds per point (steps averaged)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--points", type=str, default=None, help="comma-separated indices into POINTS (default: all)")
    ap.add_argument("--auto", action="store_true",
                    help="auto's brute-force / AMS choice against both methods measured (AUTO_POINTS)")
    args = ap.parse_args(argv)
    if args.auto:
        pts = AUTO_POINTS if args.points is None else [AUTO_POINTS[int(i)] for i in args.points.split(",")]
        return auto_check(pts, args.seeds, args.json)
    out = []
    print(f"{'model':<12} {'wb tauL':>8} {'kT':>5} {'target':>6} {'est steps':>10} {'meas steps':>10} "
          f"{'meas/est':>8} {'reps':>5} {'se':>6} {'Msteps/CPU-s':>12}")
    pts = POINTS if args.points is None else [POINTS[int(i)] for i in args.points.split(",")]
    for model, tau_L, kind, value, target in pts:
        cfg = point_config(model, tau_L, kind, value, target)
        est, dr = estimate(cfg, calibrated=not args.raw)
        rec = dict(model=model, tau_L=tau_L, damping_ratio=dr, kind=kind, value=value, target=target,
                   est_steps=est)
        if not args.estimate_only:
            steps, reps, se, cpu = [], [], [], 0.0
            for seed in range(1, args.seeds + 1):
                c = point_config(model, tau_L, kind, value, target, seed=seed)
                t0 = time.process_time()
                cols = get_method("ams").run(c, c.grid()).columns
                cpu += time.process_time() - t0
                steps.append(float(cols["n_steps"][0]))
                reps.append(int(cols["n_replicas"][0]))
                se.append(float(cols["log_rate_stderr"][0]))
            rec.update(meas_steps=float(np.mean(steps)), steps=steps, replicas=reps, se=se, cpu_s=cpu,
                       ratio=float(np.mean(steps)) / est, steps_per_cpu_s=float(np.sum(steps)) / cpu)
        out.append(rec)
        if args.json:
            args.json.write_text(json.dumps(out, indent=1))
        r = rec
        meas = f"{r['meas_steps']:10.3g} {r['ratio']:8.2f} {np.mean(r['replicas']):5.0f} {np.mean(r['se']):6.3f} " \
               f"{r['steps_per_cpu_s'] / 1e6:12.1f}" if "ratio" in r else ""
        print(f"{model:<12} {dr:8.3g} {value:5.0f} {target:6.2f} {est:10.3g} {meas}", flush=True)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    if "ratio" in out[0]:
        lr = np.log([r["ratio"] for r in out])
        print(f"meas/est: {math.exp(lr.min()):.2f} - {math.exp(lr.max()):.2f} (geometric mean {math.exp(lr.mean()):.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
