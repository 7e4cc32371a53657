"""Accuracy benchmark: run time against error over a (dt x sample size) grid, with and
without the Brownian-bridge crossing correction, against the exact MFPT.

Overdamped JKR sphere at P/Pc = 0.5, barrier 4 kT, absorbing at absorb_at * a1 for
absorb_at = 1 (the barrier top: discrete monitoring matters most) and 0.5 (the default).
dt is given as dt * k (k the fastest local rate: dt auto uses 0.05 for Heun).  A second
table checks the bias at the auto dt and at 2x it for all three geometries.

Prints markdown tables; writes a plot (time vs |error|) to --plot (default
out/bench_accuracy.png, ignored by git) and the tables as JSON to --json (default
docs/benchmarks/bench_accuracy.json).  Usage: python scripts/bench_accuracy.py [--full] [--json PATH]
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time


from _benchjson import BenchRecord, Table, add_json_option
from noisecontact.langevin import ensemble, models
from noisecontact.methods import get_method
from noisecontact.testing import build_config

GEOS = ("sphere", "flat", "cone")


def _config(geo, absorb_at, bkt=4.0, s=0.5):
    return build_config(geo, load=[s], noise={"barrier_over_kT": [bkt]}, method=["mfpt", "langevin"],
                        absorb_at=absorb_at, langevin={"store_waiting_times": False}, seed=11)


def measure(cfg, kdt, n, correct, scheme, seed):
    rows = cfg.grid()
    s, K = float(rows.reduced_load[0]), float(rows.K[0])
    opts = cfg.section("langevin")
    prob = models.build_problem(cfg.setup, opts, s, K)
    opts = dataclasses.replace(opts, dt=kdt / prob.k_scale * prob.time_unit, crossing_correction=correct,
                               scheme=scheme, target_rel_error=1e-4, max_trajectories=n)
    exact = get_method("mfpt").run(cfg, rows).columns["rate"][0]
    c0 = time.process_time()
    r = ensemble.run_langevin_row(cfg.setup, opts, seed, 0, s, K)
    cpu = time.process_time() - c0
    return r["rate"] / exact - 1, 1 / math.sqrt(r["n_events"]), cpu, r["n_steps"]


def _without_plot(argv):
    """argv less its --plot option (`--plot PATH` or `--plot=PATH`)."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a == "--plot":
            skip = True
        elif not a.startswith("--plot="):
            out.append(a)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true",
                    help="add 1e5-trajectory runs and 3e4 per geometry (about 2.5 CPU minutes; "
                         "the default grid takes ~40 CPU seconds)")
    ap.add_argument("--plot", default="out/bench_accuracy.png")
    add_json_option(ap, __file__)
    args = ap.parse_args(argv)
    record = BenchRecord(__file__, argparse.Namespace(**{k: v for k, v in vars(args).items() if k != "plot"}),
                         __doc__)
    record.argv = _without_plot(record.argv)  # the plot is an output, like --json: its path is not recorded
    kdts = (0.05, 0.1, 0.2, 0.4)
    sizes = (1000, 10000, 100000) if args.full else (1000, 10000)
    # warm-up: compile or load the cached kernels
    measure(_config("sphere", 0.5), 0.4, 64, True, "heun", 0)
    measure(_config("sphere", 0.5), 0.4, 64, True, "euler", 0)

    records = []
    t_err = Table("Time vs error: overdamped sphere, P/Pc = 0.5, 4 kT",
                  ["absorb_at", "scheme", "crossing corr.", "dt k", "trajectories", "CPU s", "rate - exact",
                   "std. err."],
                  ["g", "", "", "g", "d", ".3f", "+.2%", ".2%"])
    print("## " + t_err.title + "\n")
    print(t_err.header())
    for absorb in (1.0, 0.5):
        cfg = _config("sphere", absorb)
        for scheme in ("heun", "euler"):
            for correct in (True, False):
                for kdt in kdts:
                    for n in sizes:
                        if (scheme == "euler" or not correct) and n > 10000:
                            continue  # their bias is visible at 1e4 already
                        dev, se, cpu, _ = measure(cfg, kdt, n, correct, scheme, seed=n + int(kdt * 1000))
                        records.append((absorb, scheme, correct, kdt, n, cpu, dev, se))
                        t_err.add(absorb, scheme, "yes" if correct else "no", kdt, n, cpu, dev, se)
                        print(t_err.row_markdown(t_err.rows[-1]), flush=True)

    t_geo = Table("Bias at dt auto (dt k = 0.05) and 2x, Heun + crossing correction, all geometries",
                  ["geometry", "P/Pc", "barrier/kT", "dt k", "trajectories", "rate - exact", "std. err."],
                  ["", "g", "g", "g", "d", "+.2%", ".2%"])
    print("\n## " + t_geo.title + "\n")
    print(t_geo.header())
    n = 30000 if args.full else 4000
    for geo in GEOS:
        for s, bkt in ((0.3, 3.0), (0.8, 6.0)):
            cfg = _config(geo, 0.5, bkt=bkt, s=s)
            for kdt in (0.05, 0.1):
                dev, se, _cpu, _ = measure(cfg, kdt, n, True, "heun", seed=7)
                t_geo.add(geo, s, bkt, kdt, n, dev, se)
                print(t_geo.row_markdown(t_geo.rows[-1]), flush=True)
    record.write(args.json, [t_err, t_geo], notes=[
        "dt is given as dt * k, k the fastest local rate; dt auto uses dt k = 0.05 for Heun.",
        "std. err. = 1/sqrt(n_events), the relative standard error of the rate."])

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
        for ax, absorb in zip(axes, (1.0, 0.5)):
            for scheme, correct, mk in (("heun", True, "o-"), ("heun", False, "o--"),
                                        ("euler", True, "s-"), ("euler", False, "s--")):
                for kdt, color in zip(kdts, ("C0", "C1", "C2", "C3")):
                    pts = [(r[5], abs(r[6])) for r in records
                           if r[0] == absorb and r[1] == scheme and r[2] == correct and r[3] == kdt]
                    if pts:
                        t, e = zip(*pts)
                        ax.loglog(t, e, mk, color=color, alpha=0.8,
                                  label=f"{scheme} {'corr' if correct else 'plain'} dt k={kdt}")
            ax.set_title(f"absorb_at = {absorb}")
            ax.set_xlabel("CPU seconds")
        axes[0].set_ylabel("|rate / exact - 1|")
        axes[1].legend(fontsize=6, ncol=2)
        fig.tight_layout()
        os.makedirs(os.path.dirname(args.plot) or ".", exist_ok=True)
        fig.savefig(args.plot, dpi=110)
        print(f"\nplot written to {args.plot}")
    except Exception as exc:  # noqa: BLE001 - the tables are the result; a plot is a bonus
        print(f"\n(no plot: {exc})")


if __name__ == "__main__":
    main()
