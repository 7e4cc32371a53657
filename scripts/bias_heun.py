"""Time-step bias of the overdamped engines (Heun + Brownian bridge), deterministic.

The discrete chain the kernel runs (steppers/overdamped.py: the stochastic Heun step, the
bridge kill exp(-beta (q_n - b)(q_{n+1} - b) / dt), absorption at q <= b, crossing dated
at mid-step) has a one-step transition density that is known in closed form up to one
Newton solve: q' = G_q(xi) = q + (dt/2)(f(q) + f(q + f(q) dt + sigma xi)) + sigma xi,
sigma = sqrt(2 dt / beta), so p(q'|q) = phi(xi) / G_q'(xi).  Its mean first-passage time
from the start q0 solves T = dt + P T (P the one-step kernel restricted to survival), an
integral equation we discretise by Nystrom on a uniform grid (spacing sigma / --per-sigma;
the trapezoid rule on the smooth kernel converges geometrically) and solve by state
reduction (Grassmann-Taksar-Heyman elimination: only sums of positive terms, so the MFPT
keeps full relative accuracy at 40 kT, where T ~ e^40 steps and a plain solve of
(I - P) T = dt loses every digit).  Its rate against the exact continuous-time `mfpt`
(rates/mfpt.py, the quadrature the engine's rate is checked against) is the engine's
time-step bias, with no statistical error.

The closed-form law it is compared with (docs/langevin.md "Time step of the overdamped
models", derived by scripts/derive_heun_bias.py): the Heun chain's invariant density is
rho (1 + h^2 g + O(h^3)), in units beta = 1 (W = beta V in the kernel coordinate, time step
h = dt / beta), with
    g = -(1/12) int W' W''^2 dq - (1/12) W'^2 W'' + (1/12) W''^2 + (1/6) W' W''' - (1/12) W''''.
W' = 0 at the well and at the barrier top, so the local terms leave O((k dt)^2) constants
there, and the part that grows with the barrier is
    ln(rate_h / rate) ~ -(beta dt^2 / 12) int_{u2}^{u1} u''^2 du = -(B / 12) (k dt)^2 <(u'' / k)^2>_u
(`models.heun_barrier_bias`), B = barrier / kT and <.>_u the mean over energy from the well
to the barrier top: a third of the harmonic-well extrapolation -(B/4)(k dt)^2 at most, and
~1/20 of it for the sphere (u'' vanishes at the inflection point, where most of the energy
is gained).

A second table checks the reference against the kernel itself: brute-force rows
(`ensemble.run_langevin_row`, the production kernel at an explicit dt) at coarse steps,
where the bias is large enough to resolve, with and without the bridge.

Usage: python scripts/bias_heun.py [--quick] [--no-brute] [--json PATH]
(--quick: the sphere at 10 and 40 kT, two steps, no brute force: ~2 CPU-s; the full run
~1 CPU-minute, most of it the brute-force rows.)
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from _benchjson import BenchRecord, Table, add_json_option  # noqa: E402
from noisecontact.langevin import models  # noqa: E402
from noisecontact.testing import Verbatim, build_config, heun_chain_log_mfpt  # noqa: E402


def problem(model: str, geometry: str, load: float, barrier: float):
    cfg = build_config(geometry, load=[load], noise={"barrier_over_kT": [barrier]}, method=["mfpt"],
                       absorb_at=0.5, langevin=Verbatim("{model: %s}" % model))
    if model == "contact_overdamped":
        probe = cfg.setup.landscape
        du = float(probe.reduced_barrier(np.array([load]))[0])
        K = 2.0 * probe.length_scale * probe.energy_scale * du / (cfg.setup.m * 1.2e-8 * barrier)
        cfg = build_config(geometry, load=[load], noise={"K": [K]}, method=["mfpt"], absorb_at=0.5,
                           langevin=Verbatim("{model: %s}" % model))
    rows = cfg.grid()
    return models.build_problem(cfg.setup, cfg.section("langevin"), float(rows.reduced_load[0]),
                                float(rows.K[0]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the sphere at 10 and 40 kT only")
    ap.add_argument("--per-sigma", type=float, default=6.0, help="grid nodes per step sigma")
    ap.add_argument("--no-brute", action="store_true", help="skip the brute-force check of the reference")
    add_json_option(ap, __file__)
    args = ap.parse_args(argv)
    record = BenchRecord(__file__, args, __doc__)
    cases = [("overdamped", "sphere", 0.5, bkt) for bkt in ((10, 40) if args.quick else (5, 10, 20, 40))]
    if not args.quick:
        cases += [("overdamped", "cone", 0.5, 40), ("overdamped", "sphere", 0.8, 40),
                  ("contact_overdamped", "sphere", 0.5, 10), ("contact_overdamped", "sphere", 0.5, 40),
                  ("contact_overdamped", "sphere", 0.5, 160)]
    kdts = (0.1, 0.05) if args.quick else (0.2, 0.1, 0.05, 0.025)
    # the coarse step quoted in docs/langevin.md's list of engine facts (Heun at k dt 0.4)
    coarse = {} if args.quick else {("overdamped", "sphere", 0.5, 5): (0.4,), ("overdamped", "sphere", 0.5, 40): (0.4,)}
    table = Table("Heun + bridge: ln(rate_h / rate) of the discrete chain (Nystrom, exact) against dt",
                  ["model", "geometry", "P/Pc", "barrier/kT", "k dt", "nodes", "ln rate_h/rate",
                   "law -(B/12)<(k dt u''/k)^2>", "harmonic -(B/4)(k dt)^2", "CPU s"],
                  ["s", "s", ".2g", ".3g", ".4g", "d", "+.5f", "+.5f", "+.5f", ".1f"])
    from noisecontact.rates.contact_mfpt import contact_overdamped_log_mfpt
    from noisecontact.rates.mfpt import contact_log_mfpt
    for model, geom, load, bkt in cases:
        prob = problem(model, geom, load, bkt)
        cfg = build_config(geom, load=[load], noise={"barrier_over_kT": [bkt]}, method=["mfpt"], absorb_at=0.5)
        ls = cfg.setup.landscape
        s = np.array([load])
        if model == "overdamped":
            ln_exact = float(contact_log_mfpt(ls, s, np.array([prob.beta]), 0.5)[0])
        else:
            ln_exact = float(contact_overdamped_log_mfpt(ls, s, np.array([prob.beta]), 0.5)[0])
        for kdt in coarse.get((model, geom, load, bkt), ()) + kdts:
            c0 = time.process_time()
            ln_t, n = heun_chain_log_mfpt(prob, kdt / prob.k_scale, per_sigma=args.per_sigma)
            table.add(model, geom, load, bkt, kdt, n, ln_exact - ln_t, -models.heun_barrier_bias(prob) * kdt**2,
                      -(bkt / 4.0) * kdt**2, time.process_time() - c0)
            print(table.row_markdown(table.rows[-1]), flush=True)
    tables = [table]
    if not (args.quick or args.no_brute):
        tables.append(brute_table(args.per_sigma))
    print()
    for t in tables:
        print(t.markdown())
        print()
    record.write(args.json, tables, notes=[
        "k = k_scale, the curvature dt: auto reads (langevin/models.py); absorbing at 0.5 a1; "
        "reference: the exact continuous-time MFPT quadrature (mfpt / mfpt_contact).",
        "Nystrom grid: --per-sigma nodes per step sigma; converged to 1e-6 at 40 kT, to ~1e-4 at 5-10 kT "
        "(the grid error there falls as the spacing, from the absorbing end).",
        "brute force: std. err. 1/sqrt(events); the deviation is rate / mfpt - 1, the chain's the Nystrom "
        "prediction exp(ln T - ln T_h) - 1."])


def brute_table(per_sigma: float) -> Table:
    """The Nystrom chain against the production kernel at coarse steps (sphere, P/Pc 0.5)."""
    import dataclasses

    from noisecontact.langevin import ensemble

    t = Table("Nystrom chain against the production kernel (brute force), sphere P/Pc = 0.5, absorb at 0.5 a1",
              ["barrier/kT", "k dt", "bridge", "trajectories", "events", "brute rate/exact - 1", "std. err.",
               "chain (Nystrom) - 1", "z", "CPU s"],
              [".3g", ".3g", "s", "d", "d", "+.3%", ".3%", "+.3%", "+.2f", ".1f"])
    from noisecontact.rates.mfpt import contact_log_mfpt
    for bkt, kdt, bridge, target in ((3.0, 0.8, False, 0.003), (3.0, 0.8, True, 0.0015), (5.0, 0.4, True, 0.002)):
        cfg = build_config("sphere", load=[0.5], noise={"barrier_over_kT": [bkt]}, method=["mfpt", "langevin"],
                           absorb_at=0.5, langevin=Verbatim("{store_waiting_times: false}"), seed=11)
        rows = cfg.grid()
        s, K = float(rows.reduced_load[0]), float(rows.K[0])
        opts = cfg.section("langevin")
        prob = models.build_problem(cfg.setup, opts, s, K)
        o = dataclasses.replace(opts, dt=kdt / prob.k_scale * prob.time_unit, crossing_correction=bridge,
                                target_rel_error=target, max_trajectories=10**8, max_steps=1e12)
        c0 = time.process_time()
        r = ensemble.run_langevin_row(cfg.setup, o, cfg.seed, 0, s, K)
        cpu = time.process_time() - c0
        ln_exact = float(contact_log_mfpt(cfg.setup.landscape, np.array([s]), np.array([prob.beta]), 0.5)[0])
        exact_rate = math.exp(-ln_exact) / prob.time_unit
        ln_h, _ = heun_chain_log_mfpt(prob, kdt / prob.k_scale, per_sigma=per_sigma, bridge=bridge)
        dev, se = r["rate"] / exact_rate - 1, 1 / math.sqrt(r["n_events"])
        pred = math.exp(ln_exact - ln_h) - 1
        t.add(bkt, kdt, "yes" if bridge else "no", r["n_trajectories"], r["n_events"], dev, se, pred,
              (dev - pred) / se, cpu)
        print(t.row_markdown(t.rows[-1]), flush=True)
    return t


if __name__ == "__main__":
    main()
