"""Bias of AMS's two-stage replica design under the ideal AMS law (docs/rare-events.md,
"5 to 40 kT_eff for every model", the od40 paragraph).

The driver (langevin/ams/driver.py) runs a pilot of min_replicas, stops if the reported
error max(jackknife, ideal floor) is at the target, and otherwise extends to
1.1 R (se / target)^2 replicas (at least R + 2; at most 3 extensions).  Deciding from the
pilot's own spread correlates the stop with the pilot's mean: a pilot without a large
weight has a small spread and a low mean, and stops.  Here the replica estimates follow the
ideal AMS law (score = committor, continuous levels): p_hat / p = (1 - 1/N)^K / p with
K ~ Poisson(-N ln p) (statistics.ideal_se), so the script isolates the design from the
kernel.  It prints the mean of ln(p_bar / p) for the design and for a fixed replica count
equal to the design's mean count (the log-of-estimate offset -se^2/2 alone), and the mean
by stopping stage, to read against the calibration runs' own split.

Usage: python scripts/two_stage_bias.py [--runs 40000] [--N 200] [--minus-log-p 30]
(the defaults are od40's: 200 particles, p ~ e^-30 per replica; ~1 CPU-minute).
"""
from __future__ import annotations

import argparse
import math

import numpy as np


def jackknife_se_log_mean(x: np.ndarray) -> float:
    n = x.size
    loo = np.log((x.sum() - x) / (n - 1))
    return float(math.sqrt((n - 1) / n * np.sum((loo - loo.mean()) ** 2)))


def design_run(rng, lam, log_q, target, n0, floor_per_replica, fixed=None):
    """One run of the design (or of `fixed` replicas): the replicas' p_hat / p and their count."""
    log_p = lam * math.expm1(log_q)  # ln E[p_hat]: E[(1 - 1/N)^K] = exp(lam ((1 - 1/N) - 1))

    def draw(n):  # p_hat / p of n replicas
        return np.exp(rng.poisson(lam, n) * log_q - log_p)
    n = fixed if fixed is not None else n0
    x = draw(n)
    stages = 0
    while fixed is None:
        se = max(jackknife_se_log_mean(x), floor_per_replica / math.sqrt(x.size))
        if se <= target or stages >= 3:
            break
        stages += 1
        goal = max(x.size + 2, math.ceil(x.size * (se / target) ** 2 * 1.1))
        x = np.concatenate([x, draw(goal - x.size)])
    return x, x.size


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40000)
    ap.add_argument("--N", type=int, default=200, help="particles per replica")
    ap.add_argument("--minus-log-p", type=float, default=30.0, help="-ln p of one replica's event")
    ap.add_argument("--min-replicas", type=int, default=20)
    ap.add_argument("--targets", default="0.10,0.05,0.02")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    lam = a.N * a.minus_log_p            # K ~ Poisson(N ln 1/p)
    log_q = math.log1p(-1.0 / a.N)       # ln(1 - 1/N)
    floor = math.sqrt(math.expm1(a.minus_log_p / a.N))  # statistics.ideal_se per replica
    print(f"ideal AMS law: N = {a.N}, -ln p = {a.minus_log_p}, per-replica relative sd {floor:.3f}, "
          f"pilot {a.min_replicas}, {a.runs} runs per row")
    print("| target | design: mean ln(p_bar/p) | fixed count | fixed: mean ln(p_bar/p) | design beyond fixed "
          "| runs stopping at the pilot | their mean | the others' mean |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for target in (float(t) for t in a.targets.split(",")):
        d, n = [], []
        for _ in range(a.runs):
            x, m = design_run(rng, lam, log_q, target, a.min_replicas, floor)
            d.append(math.log(x.mean()))
            n.append(m)
        d, n = np.array(d), np.array(n)
        nf = int(round(n.mean()))
        f = np.array([math.log(design_run(rng, lam, log_q, target, a.min_replicas, floor, fixed=nf)[0].mean())
                      for _ in range(a.runs)])
        sd = lambda v: v.std(ddof=1) / math.sqrt(v.size)
        pilot = n <= a.min_replicas
        at = f"{d[pilot].mean():+.4f}" if pilot.any() else "-"
        rest = f"{d[~pilot].mean():+.4f}" if (~pilot).any() else "-"
        print(f"| {target:g} | {d.mean():+.4f} +- {sd(d):.4f} | {nf} | {f.mean():+.4f} +- {sd(f):.4f} | "
              f"{d.mean() - f.mean():+.4f} | {pilot.mean():.2f} | {at} | {rest} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
