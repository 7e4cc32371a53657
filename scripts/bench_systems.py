#!/usr/bin/env python
"""Speed of the rolling and fibril methods, each against a plain NumPy baseline run here.

    python scripts/bench_systems.py [--quick] [--json PATH]

1. drift_exact points per second (U_b/kT = 20, F/Fc = 0.5 and a spread of points),
   baseline: the direct double integral on a 1000 x 1000 grid (trapezoid x Gauss), which
   is ~1e-6 accurate at these parameters.
2. fibril_bundle realisations per second at N = 100 and 10^4 (kramers rates, s0 = 0.5),
   baseline: a Python event loop (one exponential per rupture, numpy scalar draws).
3. rolling_langevin walker-steps per CPU-second (numba BAOAB kernel over 256 walker
   lanes with the team's ziggurat generator, one core),
   baseline: the same BAOAB vectorised over walkers in NumPy.
Total runtime ~30-60 s.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from _benchjson import BenchRecord, Table, add_json_option  # noqa: E402
from noisecontact.config import parse_config  # noqa: E402
from noisecontact.rates.drift import log_J  # noqa: E402
from noisecontact.rates.fibrils import bundle_log_rates, sample_rupture_times  # noqa: E402
from noisecontact.systems.rolling_kernel import advance, lane_states  # noqa: E402
from noisecontact.testing import direct_log_J, fibrils_yaml  # noqa: E402


def cpu(fn, min_time=0.5):
    """CPU seconds per call (repeats until min_time of CPU time)."""
    fn()
    n, t0 = 0, time.process_time()
    while True:
        fn()
        n += 1
        el = time.process_time() - t0
        if el >= min_time:
            return el / n


def bench_drift(quick):
    rows = []
    table = Table("drift_exact: points per CPU-second",
                  ["point", "ours", "baseline: direct double integral", "ratio", "accuracy"],
                  ["", ".1f", ".1f", ".1f", ""])
    n = 200 if quick else 1000
    for label, b, s in (("U_b/kT=20, F/Fc=0.5", 20.0, 0.5), ("U_b/kT=200, F/Fc=0.9", 200.0, 0.9),
                        ("U_b/kT=4e4, F/Fc=0.99 (40 kT)", 4e4, 0.99)):
        m = n if b < 1e3 else 5
        bb, ff = np.full(m, b), np.full(m, np.pi * b * s)
        t = cpu(lambda: log_J(bb, ff)) / m
        if b < 1e3:
            tb = cpu(lambda: direct_log_J(b, np.pi * b * s, nx=1000, ny=50))
            err = abs(log_J(b, np.pi * b * s)[0] - direct_log_J(b, np.pi * b * s))
            base = f"{1 / tb:10.1f}  {tb / t:8.1f}x   |ours - fine direct| = {err:.1e}"
            table.add(label, 1 / t, 1 / tb, tb / t, f"|ours - fine direct| = {err:.1e}")
        else:
            base = "       -         -    (direct grid infeasible: peaks of width ~1e-3)"
            table.add(label, 1 / t, None, None, "direct grid infeasible: peaks of width ~1e-3")
        rows.append(f"  {label:32s} {1 / t:10.1f}  {base}")
    print("drift_exact (points per CPU-second)      ours   baseline    ratio")
    print("\n".join(rows))
    return table


def bench_bundle(quick):
    cfg = parse_config(fibrils_yaml(load=[0.5], noise={"barrier_over_kT": [10.0]}, method=["fibril_bundle"]))
    st = cfg.setup
    K = float(cfg.grid().K[0])
    print("fibril_bundle (realisations per CPU-second)   ours     baseline    ratio   (rates setup, s)")
    table = Table("fibril_bundle: realisations per CPU-second (kramers rates, s0 = 0.5, 10 kT)",
                  ["N", "ours", "baseline: Python event loop", "ratio", "rates setup (s)"],
                  ["d", ".1f", ".1f", ".1f", ".3f"])
    for N in (100, 10_000):
        t0 = time.process_time()
        _k, ll, _ka = bundle_log_rates(st, 0.5, K, N, "kramers")
        t_setup = time.process_time() - t0
        n = 20000 if N == 100 else (200 if quick else 2000)
        rng = np.random.default_rng(1)
        t = cpu(lambda: sample_rupture_times(ll, n, rng)) / n
        lam = np.exp(ll)

        def loop():
            r = np.random.default_rng(2)
            for _ in range(20):
                T = 0.0
                for L in lam:  # event loop: one exponential per rupture
                    T += r.exponential() / L

        tb = cpu(loop, 0.5) / 20
        print(f"  N = {N:<6d}                        {1 / t:12.1f} {1 / tb:12.1f}  {tb / t:7.1f}x   ({t_setup:.3f})")
        table.add(N, 1 / t, 1 / tb, tb / t, t_setup)
    return table


def bench_langevin(quick):
    W = 256
    steps = 20000 if quick else 100000
    st = lane_states(W, 0, 1, 7)
    x = np.zeros(W)
    v = np.zeros(W)
    mu, eps, s, T = 1.4, 0.01, 0.5, 0.003
    h = 0.05
    advance(x, v, st, 10, h, mu, eps, s, T)  # compile
    t = cpu(lambda: advance(x, v, st, steps, h, mu, eps, s, T), 1.0)
    ours = W * steps / t

    rng = np.random.default_rng(3)
    xb, vb = np.zeros(W), np.zeros(W)
    c = math.exp(-h / mu)
    sig = math.sqrt(T / mu * (1 - c * c))
    kick = 0.5 * h * math.pi * eps / mu
    nb = 2000

    def numpy_baoab():
        nonlocal xb, vb
        a = kick * (s - np.cos(2 * np.pi * xb))
        for _ in range(nb):
            vb = vb + a
            xb = xb + 0.5 * h * vb
            vb = c * vb + sig * rng.standard_normal(W)
            xb = xb + 0.5 * h * vb
            a = kick * (s - np.cos(2 * np.pi * xb))
            vb = vb + a

    tb = cpu(numpy_baoab, 1.0)
    base = W * nb / tb
    print("rolling_langevin (walker-steps per CPU-second, one core)")
    print(f"  numba BAOAB kernel (lanes) {ours:12.3g}   NumPy BAOAB (256 walkers) {base:10.3g}   ratio {ours / base:6.1f}x")
    table = Table("rolling_langevin: walker-steps per CPU-second, one core",
                  ["ours: numba BAOAB kernel (256 lanes)", "baseline: NumPy BAOAB (256 walkers)", "ratio"],
                  [".3g", ".3g", ".1f"])
    table.add(ours, base, ours / base)
    return table


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    add_json_option(ap, __file__)
    a = ap.parse_args(argv)
    record = BenchRecord(__file__, a, __doc__)
    t0 = time.perf_counter()
    tables = [bench_drift(a.quick)]
    print()
    tables.append(bench_bundle(a.quick))
    print()
    tables.append(bench_langevin(a.quick))
    print(f"\n(total {time.perf_counter() - t0:.1f} s wall)")
    record.write(a.json, tables)


if __name__ == "__main__":
    main()
