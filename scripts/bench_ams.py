"""Benchmark: the AMS kernel (replicas in lanes) against the brute-force engine, per model.

For overdamped, contact_overdamped, underdamped (the paper's particle m = 4.2 ug,
tau_L = 10 ms: omega_b tau_L ~ 100) and contact (eq. A4 with inertia, c_f = 12 ns m), on
the paper's sphere at P/Pc = 0.5, absorbing at 0.5 a1, dt: auto:

* brute force (`method: langevin` engine) on a low barrier: M trajectory-steps per
  CPU-second, the baseline of the same run;
* AMS (`method: ams`, defaults) at 20 kT of the model's own temperature (kT_eff, or kT_c
  for the contact models) to a 5% relative error, one process: M steps per CPU-second,
  its ratio to the brute-force engine, the wall and CPU time, and the deviation from the
  exact rate in units of the reported error (mfpt, mfpt_contact's overdamped quadrature,
  mfpt_underdamped; the inertial contact model has none);
* both timed in interleaved rounds (brute force, AMS, brute force, AMS, ..., one more
  brute force; `--rounds`, AMS on seeds 11, 12, ...): the speeds are the medians over
  the rounds, the ratio the median of each AMS round against the mean of the brute-force
  rounds either side, each with its spread (max / min over the rounds); steps, replicas,
  wall, error and deviation are those of the first AMS round (seed 11);
* the hard point: 25 kT_eff on the underdamped model, 5%, the replicas spread over a
  process pool of every core (`sweep` with one row does this): wall, CPU-s of all
  processes, and the load average.

Usage: python scripts/bench_ams.py [--quick] [--rounds R] [--json PATH]
(--quick: the hard point over the pool only, not also on one worker, and 3 rounds (else
5); ~3-4 min on an idle 2-core machine.)
"""
from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _benchjson import BenchRecord, Table, add_json_option  # noqa: E402
from noisecontact import rowstate  # noqa: E402
from noisecontact.langevin import ams, ensemble  # noqa: E402
from noisecontact.methods import get_method  # noqa: E402
from noisecontact.rates.contact_mfpt import contact_overdamped_log_mfpt, contact_overdamped_scales  # noqa: E402
from noisecontact.rates.mfpt import contact_log_mfpt  # noqa: E402
from noisecontact.sweep.executors import ProcessPool, default_workers  # noqa: E402
from noisecontact.testing import build_config  # noqa: E402

FRICTION = 1.2e-8  # c_f, s m
MODELS = ("overdamped", "contact_overdamped", "underdamped", "contact")
#: brute-force baseline rows: (barrier in the model's own kT, target)
BF_ROW = {"overdamped": (4.0, 0.03), "contact_overdamped": (4.0, 0.03), "underdamped": (4.0, 0.05),
          "contact": (4.0, 0.05)}


def contact_K(bkt_c: float, load: float = 0.5) -> float:
    """K giving the contact models a barrier of bkt_c of their own kT_c = m K c_f / (2 a0)."""
    cfg = build_config("sphere", load=[load], noise={"barrier_over_kT": [5.0]}, method=["kramers"])
    ls = cfg.setup.landscape
    du = float(ls.reduced_barrier(np.array([load]))[0])
    return 2.0 * ls.length_scale * ls.energy_scale * du / (cfg.setup.m * FRICTION * bkt_c)


def config(model: str, bkt: float, target: float, method: str = "ams", seed: int = 11):
    lang = {"model": model, "target_rel_error": target, "store_waiting_times": False}
    if model.startswith("contact"):
        lang["friction_length"] = FRICTION
        noise = {"K": [contact_K(bkt)]}
    else:
        noise = {"barrier_over_kT": [bkt]}
    return build_config("sphere", name="bench-ams", load=[0.5], noise=noise, method=[method], absorb_at=0.5,
                        seed=seed, langevin=lang)


def exact_log_rate(model: str, cfg) -> float:
    rows = cfg.grid()
    setup, lo = cfg.setup, cfg.section("langevin")
    if model == "overdamped":
        beta = setup.landscape.energy_scale / setup.kT_eff(rows.K)
        return float(-(contact_log_mfpt(setup.landscape, rows.reduced_load, beta, setup.absorb_at)[0]
                       + math.log(setup.time_scale)))
    if model == "contact_overdamped":
        beta_c, tau_c = contact_overdamped_scales(setup, lo, rows.K)
        return float(-(contact_overdamped_log_mfpt(setup.landscape, rows.reduced_load, beta_c, setup.absorb_at)[0]
                       + math.log(tau_c)))
    if model == "underdamped":
        return float(np.log(get_method("mfpt_underdamped").run(cfg, rows).columns["rate"][0]))
    return math.nan


def timed(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    ch0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = fn()
    ch1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    children = (ch1.ru_utime + ch1.ru_stime) - (ch0.ru_utime + ch0.ru_stime)
    return out, time.process_time() - c0, time.perf_counter() - w0, children


def run_ams(cfg, control=None):
    rows = cfg.grid()
    return ams.run_ams_row(cfg.setup, cfg.section("langevin"), cfg.section("ams"), cfg.seed, 0,
                           float(rows.reduced_load[0]), float(rows.K[0]), control=control)


def run_bf(cfg):
    rows = cfg.grid()
    return ensemble.run_langevin_row(cfg.setup, cfg.section("langevin"), cfg.seed, 0, float(rows.reduced_load[0]),
                                     float(rows.K[0]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the hard point over the pool only")
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--workers", type=int, default=None, help="pool of the hard point (default: every core)")
    ap.add_argument("--rounds", type=int, default=None, help="interleaved brute-force / AMS rounds "
                    "(default: 3 with --quick, else 5)")
    add_json_option(ap, __file__)
    a = ap.parse_args(argv)
    record = BenchRecord(__file__, a, __doc__)
    bk, target = 20.0, 0.05
    hard_bk, hard_target = 25.0, 0.05
    workers = a.workers or default_workers()
    rounds = a.rounds if a.rounds is not None else (3 if a.quick else 5)
    if rounds < 1:
        ap.error(f"--rounds: {rounds} is out of range; allowed >= 1")
    table = Table(f"AMS (replicas in lanes) against the brute-force engine, same run: sphere, P/Pc = 0.5, "
                  f"AMS at {bk:g} kT of the model's temperature to {target:.0%}",
                  ["model", "brute force M steps/CPU-s", "spread", "AMS M steps/CPU-s", "spread",
                   "AMS / brute force", "spread", "AMS steps", "replicas", "AMS wall (s)", "AMS CPU (s)", "AMS error",
                   "(AMS - exact) / se"],
                  ["", ".1f", ".2f", ".1f", ".2f", ".2f", ".2f", ".3g", "d", ".1f", ".1f", ".3f", "+.2f"],
                  align=list("lrrrrrrrrrrrr"),
                  notes=[f"medians over {rounds} interleaved rounds (brute force, AMS, ..., brute force); spread: "
                         "max / min over the rounds; the ratio is each AMS round against the mean of the "
                         "brute-force rounds either side; steps ... deviation: the first AMS round (seed 11)"])
    facts = {}
    for model in a.models.split(","):
        # warm-up (compile or load the cached kernels) outside the timings
        run_ams(config(model, 4.0, 0.5))
        bb, bt = BF_ROW[model]
        run_bf(config(model, bb, 0.3, "langevin"))
        bf_cfg = config(model, bb, bt, "langevin")

        def brute():
            b, bcpu, _bw, _ = timed(lambda: run_bf(bf_cfg))
            return b["n_steps"] / bcpu

        bfs, sps, first = [brute()], [], None
        for i in range(rounds):
            cfg = config(model, bk, target, seed=11 + i)
            r, cpu, wall, _ = timed(lambda: run_ams(cfg))
            sps.append(r["n_steps"] / cpu)
            bfs.append(brute())
            if first is None:
                first = (cfg, r, cpu, wall)
        cfg, r, cpu, wall = first
        ratios = [s / (0.5 * (bfs[i] + bfs[i + 1])) for i, s in enumerate(sps)]
        ex = exact_log_rate(model, cfg)
        dev = (r["log_rate"] - ex) / r["log_rate_stderr"] if math.isfinite(ex) else math.nan
        bf, ams_sps, ratio = float(np.median(bfs)), float(np.median(sps)), float(np.median(ratios))
        table.add(model, bf / 1e6, max(bfs) / min(bfs), ams_sps / 1e6, max(sps) / min(sps), ratio,
                  max(ratios) / min(ratios), r["n_steps"], int(r["n_replicas"]), wall, cpu, r["log_rate_stderr"], dev)
        facts[model] = dict(bf_steps_per_cpu_s=bf, ams_steps_per_cpu_s=ams_sps, ratio=ratio, ams_wall_s=wall,
                            ams_cpu_s=cpu, deviation_se=dev, rounds=rounds, bf_rounds=bfs, ams_rounds=sps,
                            ratio_rounds=ratios)
        print(table.markdown().splitlines()[-1], f"load {os.getloadavg()[0]:.1f}", flush=True)
    print(table.markdown())
    tables = [table]
    if "underdamped" in a.models.split(","):
        hard = Table(f"One hard point over a pool of {workers} workers: underdamped, paper's particle, "
                     f"{hard_bk:g} kT_eff, target {hard_target:.0%}",
                     ["workers", "replicas", "steps", "wall (s)", "CPU-s (all processes)", "error",
                      "(AMS - exact) / se", "load (1 min) before / after"],
                     ["d", "d", ".3g", ".1f", ".1f", ".3f", "+.2f", ""])
        cfg = config("underdamped", hard_bk, hard_target)
        ex = exact_log_rate("underdamped", cfg)
        for w in ([workers] if a.quick else sorted({1, workers})):
            l0 = os.getloadavg()[0]
            ctl = rowstate.RowControl()
            pool = ProcessPool(w) if w > 1 else None
            ctl.pool = pool

            def go():
                try:
                    return run_ams(cfg, control=ctl)
                finally:
                    if pool is not None:
                        pool.close()
                        pool.join()

            r, cpu, wall, ch = timed(go)
            hard.add(w, int(r["n_replicas"]), r["n_steps"], wall, cpu + ch, r["log_rate_stderr"],
                     (r["log_rate"] - ex) / r["log_rate_stderr"], f"{l0:.1f} / {os.getloadavg()[0]:.1f}")
            facts[f"hard_point_{w}_workers"] = dict(wall_s=wall, cpu_s=cpu + ch, replicas=int(r["n_replicas"]),
                                                    steps=r["n_steps"], stderr=r["log_rate_stderr"])
            print(hard.markdown().splitlines()[-1], flush=True)
        print(hard.markdown())
        tables.append(hard)
    record.write(a.json, tables, facts=facts,
                 notes=["Brute force: `method: langevin` at 4 kT (its steps per CPU-second do not depend on the "
                        "barrier); AMS: `method: ams` with its defaults.  CPU-s of the pool include its workers "
                        "(RUSAGE_CHILDREN).  On a loaded machine the wall times grow; the CPU-s and the ratios "
                        "measured in the same run are what to compare."])


if __name__ == "__main__":
    main()
