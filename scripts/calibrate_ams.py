"""Calibration of AMS error bars: many independent runs against a reference rate.

For each case, M runs (seeds 0..M-1, one grid row) of `method: ams` are compared with the
exact MFPT quadrature of the same model (overdamped sphere: `mfpt`;
`contact_overdamped`: `mfpt_contact`) or, for `underdamped` and the inertial `contact`
model (no quadrature), with a
brute-force ensemble on the same stepper and dt at 0.3-1% error, 5-30x below the runs' own.
A calibrated error bar means:

* the reported `ci_level` interval covers the reference value
  in ~ci_level of the runs (the binomial 99% band is printed beside it);
* t = (estimate - exact) / se follows the interval's reference law (Student t with
  replicas - 1 dof where the jackknife set the error, normal where the idealised floor
  `ams.ideal_se` did), so its probability-integral transform u is uniform
  (Kolmogorov-Smirnov p-value); rms t is sqrt(df / (df - 2)) > 1 for a *correct*
  jackknife se (1.13 at 10 replicas), 1 for a floored one;
* mean t ~ 0 (no bias beyond the time-step bias, which is printed in units of se);
* reference-free: the spread of the estimates over runs equals the rms reported se
  (the ratio is printed; a reference's own error shifts t but not this ratio).

Usage: python scripts/calibrate_ams.py [--runs M] [--workers 2] [--quick] [--only 0,4] [--raw out.npz]
(all eight cases: ~20 min on 2 cores; --quick: 10 s)
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from noisecontact.langevin import ams, ensemble  # noqa: E402
from noisecontact.rates.contact_mfpt import contact_overdamped_log_mfpt, contact_overdamped_scales  # noqa: E402
from noisecontact.rates.mfpt import contact_log_mfpt  # noqa: E402
from noisecontact.testing import Verbatim, build_config  # noqa: E402



def calibration_config(load, noise, value, model, target, aextra):
    """The sphere at one load and noise value (`noise` its sweep.noise kind), AMS with
    `aextra` (YAML text inside the ams: braces)."""
    return build_config(name="calibrate-ams", load=[load], noise={noise: [value]}, method=["ams"], absorb_at=0.5,
                        langevin={"model": model, "target_rel_error": target, "ci_level": 0.95},
                        ams=Verbatim("{" + aextra + "}"))


def make(case):
    model, bkt, target, aextra = case
    if model in ("contact_overdamped", "contact"):
        # K giving the eq. A4 model a barrier of bkt of its own kT_c
        probe = calibration_config(load=0.5, noise="barrier_over_kT", value=5.0, model="overdamped",
                                   target=target, aextra="")
        ls = probe.setup.landscape
        du = float(ls.reduced_barrier(np.array([0.5]))[0])
        K = 2.0 * ls.length_scale * ls.energy_scale * du / (probe.setup.m * 1.2e-8 * bkt)
        return calibration_config(load=0.5, noise="K", value=K, model=model, target=target, aextra=aextra)
    return calibration_config(load=0.5, noise="barrier_over_kT", value=bkt, model=model, target=target,
                              aextra=aextra)


#: brute-force reference precision for the models without a quadrature
#: (model, barrier): relative error; 0.3% where the brute-force kernel makes it cheap
#: (contact at 5 kT_c: ~2 min), 1% elsewhere
REF_TARGET = {("underdamped", 5.0): 0.01, ("underdamped", 8.0): 0.01, ("contact", 5.0): 0.003,
              ("contact", 8.0): 0.01}


def exact(cfg, bkt=None):
    """(reference ln rate, its standard error): the exact quadrature (error ~1e-10) for the
    overdamped models; for `underdamped` and `contact` a brute-force ensemble on the same
    stepper and dt (censored MLE, target REF_TARGET[(model, bkt)], its own seed stream)."""
    rows = cfg.grid()
    setup = cfg.setup
    lopts = cfg.section("langevin")
    if lopts.model in ("underdamped", "contact"):
        from dataclasses import replace

        ref = replace(lopts, target_rel_error=REF_TARGET[(lopts.model, bkt)], max_steps=1e12)
        b = ensemble.run_langevin_row(setup, ref, 7, 0, float(rows.reduced_load[0]), float(rows.K[0]))
        return math.log(b["rate"]), b["rate_stderr"] / b["rate"]
    return _exact(cfg, rows, setup, lopts), 0.0


def _exact(cfg, rows, setup, lopts):
    if lopts.model == "contact_overdamped":
        beta_c, tau_c = contact_overdamped_scales(setup, lopts, rows.K)
        return -(contact_overdamped_log_mfpt(setup.landscape, rows.reduced_load, beta_c, setup.absorb_at)[0]
                 + math.log(tau_c))
    beta = setup.landscape.energy_scale / setup.kT_eff(rows.K)
    return -(contact_log_mfpt(setup.landscape, rows.reduced_load, beta, setup.absorb_at)[0]
             + math.log(setup.time_scale))


def one(args):
    case, seed = args
    cfg = make(case)
    rows = cfg.grid()
    r = ams.run_ams_row(cfg.setup, cfg.section("langevin"), cfg.section("ams"), seed, 0,
                    float(rows.reduced_load[0]), float(rows.K[0]))
    return (r["log_rate"], r["log_rate_stderr"], r["n_replicas"], r["log_rate_ci_low"], r["log_rate_ci_high"],
            r["n_steps"], r["wall_time"], r["log_rate_stderr_jackknife"])


def summarise(case, res, ex, level=0.95):
    lr, se, R, lo, hi, steps, wall, se_jk = (np.array(c, dtype=float) for c in zip(*res))
    t_jk = (lr - ex) / se_jk
    t = (lr - ex) / se
    # the interval's own reference law: normal where the idealised floor set the error,
    # Student t (replicas - 1 dof) where the jackknife did (see ams.run_ams_row)
    u = np.where(se > se_jk, stats.norm.cdf(t), stats.t.cdf(t, R - 1))
    cover = np.mean((lo <= ex) & (ex <= hi))
    M = len(lr)
    band = stats.binom.interval(0.99, M, level)
    ks = stats.kstest(u, "uniform").pvalue
    return dict(model=case[0], bkt=case[1], target=case[2], runs=M, replicas=float(np.mean(R)),
                mean_t=float(np.mean(t)), rms_t=float(np.sqrt(np.mean(t**2))),
                rms_t_expected=float(np.sqrt(np.mean(np.where(se > se_jk, 1.0, (R - 1) / np.maximum(R - 3, 0.5))))),
                cover=float(cover), band=(band[0] / M, band[1] / M), ks_p=float(ks),
                spread_ratio=float(np.std(lr, ddof=1) / np.sqrt(np.mean(se**2))),
                max_abs_t=float(np.max(np.abs(t))), floor_binds=float(np.mean(se > se_jk)),
                rms_t_jk=float(np.sqrt(np.mean(t_jk**2))), max_abs_t_jk=float(np.max(np.abs(t_jk))), steps=float(np.mean(steps)), wall=float(np.mean(wall)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=None,
                    help="runs per case (default: 400 against a quadrature, 200 against brute force)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="40 runs of the two cheapest cases")
    ap.add_argument("--only", help="comma-separated case indices (0-based) to run")
    ap.add_argument("--raw", help="also save every run's numbers to this .npz file")
    a = ap.parse_args(argv)
    cases = [("overdamped", 8.0, 0.15, "particles: 50, flux_cycles: 100"),
             ("overdamped", 15.0, 0.10, ""),
             ("overdamped", 25.0, 0.10, ""),
             ("contact_overdamped", 15.0, 0.10, ""),
             ("underdamped", 5.0, 0.10, "particles: 100, flux_cycles: 200"),
             ("underdamped", 8.0, 0.10, "particles: 100, flux_cycles: 200"),
             ("contact", 5.0, 0.10, ""),
             ("contact", 8.0, 0.10, "")]
    runs = a.runs
    if a.quick:
        cases, runs = cases[:2], 40
    if a.only:
        cases = [cases[int(i)] for i in a.only.split(",")]
    print(f"AMS calibration: {runs or '400 / 200'} independent runs per case against the exact quadrature "
          f"(overdamped models) or a precise brute-force ensemble (underdamped), 95% intervals\n")
    hdr = ("| model | dU/kT | target | mean replicas | mean t | rms t | rms t if calibrated | "
           "reference se | sd(estimates) / rms(se) | 95% CI coverage | 99% binomial band | KS p (PIT) | max abs t | floor binds | "
           "rms t, max abs t (jackknife alone) | steps/run | wall/run (s) |")
    print(hdr)
    print("|" + "---|" * (hdr.count("|") - 1))
    t0 = time.perf_counter()
    raw = {}
    with ProcessPoolExecutor(a.workers) as pool:
        for case in cases:
            ex, ex_se = exact(make(case), case[1])
            m = runs or (200 if case[0] in ("underdamped", "contact") else 400)
            res = list(pool.map(one, [(case, s) for s in range(m)]))
            s = summarise(case, res, ex)
            raw[f"{case[0]}_{case[1]:g}"] = np.array([[*r, ex, ex_se] for r in res], dtype=float)
            print(f"| {s['model']} | {s['bkt']:g} | {s['target']:g} | {s['replicas']:.1f} | {s['mean_t']:+.3f} | "
                  f"{s['rms_t']:.3f} | {s['rms_t_expected']:.3f} | {ex_se:.3g} | {s['spread_ratio']:.3f} | {s['cover']:.3f} | "
                  f"{s['band'][0]:.3f}-{s['band'][1]:.3f} | {s['ks_p']:.3f} | {s['max_abs_t']:.2f} | "
                  f"{s['floor_binds']:.2f} | {s['rms_t_jk']:.3f}, {s['max_abs_t_jk']:.2f} | "
                  f"{s['steps']:.3g} | {s['wall']:.2f} |", flush=True)
    print(f"\ntotal wall {time.perf_counter() - t0:.0f} s")
    if a.raw:  # columns: log_rate, se, replicas, ci_low, ci_high, steps, wall, se_jackknife, reference, reference se
        np.savez(a.raw, **raw)


if __name__ == "__main__":
    main()
