"""Benchmark: the ramp kernels (`protocol: ramp`, langevin/steppers/ramp.py) against the clamp
kernels of the same models and a plain per-walker ramp loop, in one run; and the wall time of
configs/ramp_sphere.yaml.

Problem: the paper's JKR sphere pulled from P/Pc = 0.5 at the loading rate that takes the load
to Pc in 200 000 steps of the model's dt, barrier 4 kT of the model's own temperature at the
start load (particle.tau_L = c_f / a0 for the A4 models, so kT_eff = kT_c), absorbing at
0.5 a1(P); underdamped at the paper's tau_L = 0.01 s (weak friction, omega_b tau_L ~ 100).
Every model runs at the ramp row's own dt.

    ramp      the ramp kernel of the model (steppers/ramp.py, one call for the batch)
    clamp     the clamp kernel of the same model at the start load (the `langevin` engine's
              batch runner), the same dt: what the moving load costs
    plain     a numba loop, one walker at a time, np.random.normal per step, the same step
              functions and load update (overdamped.guarded_step, underdamped.step,
              ramp.contact_step), the absorbing point by the same table, no Brownian
              bridge: what the lanes gain

Reported per model: trajectory-steps per CPU second (single thread) of each, and the
ratios ramp / clamp and ramp / plain from the same run. Runs alternate (ramp, clamp, plain,
ramp, ...) over the rounds so that all see the same machine load; the speeds are the mean
over rounds, the ratios the mean of each round's ratio.  Then configs/ramp_sphere.yaml as a
sweep in this process (serial, the numba caches warm after the first part): wall and CPU
seconds.

Usage: python scripts/bench_ramp.py [--quick] [--rounds N] [--json PATH]
(--quick: 1 round, fewer pulls; about 1.5 min on an idle machine with warm caches)
"""
from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

import numba as nb
import numpy as np

from _benchjson import ROOT, BenchRecord, Table, add_json_option
from noisecontact.config import parse_config
from noisecontact.langevin import models, rng
from noisecontact.langevin.ramp import ramp_problem
from noisecontact.langevin.steppers import ramp as rk
from noisecontact.langevin.steppers.overdamped import guarded_step
from noisecontact.langevin.steppers.underdamped import step as underdamped_step
from noisecontact.testing import ramp_yaml

MODELS = ("overdamped", "contact_overdamped", "underdamped", "contact")
A0 = 1.9596e-5  # the paper's sphere's a2(0), m
C_F = 12e-9  # the paper's friction length, s m
S0, RATE, BARRIER = 0.5, 1e-3, 4.0
#: steps of the model's dt that take the load from S0 to Pc (sets each model's loading rate)
RAMP_STEPS = 200_000


def bench_config(model: str, n_pulls: int, rate: float):
    a4 = model.startswith("contact")
    particle = {"tau_L": C_F / A0} if a4 else {"tau_L": 0.01}
    return parse_config(ramp_yaml(rates=[rate], noise={"barrier_over_kT": [BARRIER]}, start={"reduced": S0},
                                  particle=particle, method=["langevin"], seed=2026,
                                  langevin={"model": model, "target_rel_error": 1.0 / math.sqrt(n_pulls)}))


# ---- plain baselines: one walker at a time ------------------------------------------


@nb.njit(cache=True)
def _plain_overdamped(model, abc, q0, s0, vs, btab, beta, dt, n_max, n, theta, seed):
    np.random.seed(seed)
    sig = math.sqrt(2.0 * dt / beta)
    inv_ds = (btab.size - 1) / (1.0 - s0)
    t = rk._flat(abc)
    steps = 0
    for _i in range(n):
        q = q0
        for k in range(n_max):
            c5, c3, c2, c1, cm, b = rk._load_point(t, btab, s0, vs, dt, inv_ds, k)
            q = guarded_step(model, 1, q, np.random.normal(), c5, c3, c2, c1, cm, 0.0, 0.5 * b, dt, sig, theta)
            steps += 1
            if q <= b:
                break
    return steps


@nb.njit(cache=True)
def _plain_underdamped(abc, x0, s0, vs, btab, beta, eps, dt, n_max, n, theta, seed):
    np.random.seed(seed)
    hh = 0.5 * dt
    hk = hh / eps
    h2e = dt * dt / eps
    cfr = math.exp(-dt / eps)
    sv = math.sqrt(max(0.0, 1.0 - cfr * cfr) / (beta * eps))
    v_th = math.sqrt(1.0 / (beta * eps))
    inv_ds = (btab.size - 1) / (1.0 - s0)
    t = rk._flat(abc)
    steps = 0
    for _i in range(n):
        x = x0
        v = v_th * np.random.normal()
        for k in range(n_max):
            c5, c3, c2, c1, cm, b = rk._load_point(t, btab, s0, vs, dt, inv_ds, k)
            x, v = underdamped_step(x, v, np.random.normal(), c5, c3, c2, c1, cm, 0.5 * b, hk, h2e, theta, hh, cfr,
                                    sv, math.inf)
            steps += 1
            if x <= b:
                break
    return steps


@nb.njit(cache=True)
def _plain_contact(abc, x0, s0, vs, btab, beta, eps, dt, n_max, n, theta, seed):
    np.random.seed(seed)
    hh = 0.5 * dt
    se = math.sqrt(eps)
    sev = se * vs
    inv_ds = (btab.size - 1) / (1.0 - s0)
    t = rk._flat(abc)
    g5, g3, g2, g1, gm = 2.0 * t[10], 2.0 * t[11], 2.0 * t[12], 2.0 * t[13], 2.0 * t[14]
    steps = 0
    for _i in range(n):
        x = x0
        w = sev * (((g5 * x0 * x0 + g3) * x0 + g2) * x0 * x0 + g1 * x0 + gm / x0) + np.random.normal() / math.sqrt(
            beta * x0)
        for k in range(n_max):
            sm = s0 + vs * (k + 0.5) * dt
            c5, c3, c2, c1, cm = rk._coeffs(t, sm)
            e5, e3, e2, e1, em = rk._ecoeffs(t, sm)
            b = rk._absorb_at(btab, s0, vs, dt, inv_ds, k)
            x, w, _a = rk.contact_step(True, x, w, np.random.normal(), c5, c3, c2, c1, cm, e5, e3, e2, e1, em, g5, g3,
                                       g2, g1, gm, sev, se, 1.0 / se, 0.5 * b, hh, dt, theta, beta, math.inf)
            steps += 1
            if x <= b:
                break
    return steps


def run_plain(model, rp, p, n):
    args = (rp["abc"], rp["q0"], S0, rp["vs"], rp["btab"])
    if model in ("overdamped", "contact_overdamped"):
        return _plain_overdamped(int(p.model.coordinate), *args, p.beta, rp["dt"], rp["n_max"], n, models.THETA, 7)
    if model == "underdamped":
        return _plain_underdamped(*args, p.beta, p.eps, rp["dt"], rp["n_max"], n, models.THETA, 7)
    return _plain_contact(*args, p.beta, p.eps, rp["dt"], rp["n_max"], n, models.THETA, 7)


# ---- the three runs of one model -----------------------------------------------------


def ramp_kernel(model, rp, p, opts, state, n):
    """One batch of n pulls through the ramp kernel of `model` in one call: trajectory-steps."""
    ot, os_, oc = np.empty(n), np.empty(n), np.empty(n, dtype=np.uint8)
    lanes = rk.new_lanes({"underdamped": "underdamped", "contact": "contact"}.get(model, "overdamped"),
                         state.shape[1])
    args = (rp["q0"], S0, rp["vs"], rp["btab"])
    if model == "contact":
        return rk.contact_chunk(state, rp["abc"], *args, p.qw, p.beta, p.eps, rp["dt"], rp["n_max"], rp["n_max"],
                                models.THETA, ot, os_, oc, *lanes, rk.UNBOUNDED)
    if model == "underdamped":
        return rk.underdamped_chunk(state, rp["abc"], *args, p.qw, p.beta, p.eps, rp["dt"], rp["n_max"],
                                    rp["n_max"], models.THETA, ot, os_, oc, *lanes, rk.UNBOUNDED)
    return rk.overdamped_chunk(int(p.model.coordinate), 1, state, rp["abc"], p.calculus.kernel_flag, *args, p.qw,
                               p.beta, rp["dt"], rp["n_max"], rp["n_max"], opts.crossing_correction, models.THETA, ot,
                               os_, oc, *lanes, rk.UNBOUNDED)


def problem(model: str, n_pulls: int):
    """(cfg, opts, K, rp): the model's ramp row, its loading rate set so that the ramp to Pc
    takes RAMP_STEPS steps of its dt (dt does not depend on the rate)."""
    cfg = bench_config(model, n_pulls, RATE)
    opts = cfg.section("langevin")
    g = cfg.grid()
    K = float(g.K[0])
    dt = ramp_problem(cfg.setup, opts, S0, K, float(g.loading_rate[0]))["dt"]
    cfg = bench_config(model, n_pulls, (1.0 - S0) / (RAMP_STEPS * dt))
    g = cfg.grid()
    return cfg, opts, K, ramp_problem(cfg.setup, opts, S0, K, float(g.loading_rate[0]))


def measure(model: str, n_ramp: int, n_clamp: int, n_plain: int) -> dict:
    cfg, opts, K, rp = problem(model, n_ramp)
    p = rp["problem"]
    out = {}
    state = rng.seed_lanes(np.random.SeedSequence([4, 2026]), min(opts.lanes, n_ramp))
    c0 = time.process_time()
    steps = ramp_kernel(model, rp, p, opts, state, n_ramp)
    out["ramp"] = (int(steps), time.process_time() - c0)
    clamp = models.build_problem(cfg.setup, opts, S0, K)
    kern = clamp.model.runner(clamp, opts)
    state = rng.seed_lanes(np.random.SeedSequence([5, 2026]), min(opts.lanes, n_clamp))
    t, cen = np.empty(n_clamp), np.empty(n_clamp, dtype=np.uint8)
    c0 = time.process_time()
    steps = kern(state, rp["dt"], 10**9, n_clamp, t, cen)
    out["clamp"] = (int(steps), time.process_time() - c0)
    c0 = time.process_time()
    steps = run_plain(model, rp, p, n_plain)
    out["plain"] = (int(steps), time.process_time() - c0)
    out["facts"] = dict(dt=rp["dt"], n_max=rp["n_max"], v_tau=rp["vs"], eps=p.eps, beta=p.beta)
    return out


def warm_up():
    """Compile every kernel once (tiny runs) so that no timing below includes a compile."""
    for model in MODELS:
        cfg, opts, K, rp = problem(model, 4)
        state = rng.seed_lanes(np.random.SeedSequence(1), 4)
        ramp_kernel(model, rp, rp["problem"], opts, state, 4)
        clamp = models.build_problem(cfg.setup, opts, S0, K)
        state = rng.seed_lanes(np.random.SeedSequence(1), 2)
        clamp.model.runner(clamp, opts)(state, rp["dt"], 10**9, 2, np.empty(2), np.empty(2, dtype=np.uint8))
        run_plain(model, rp, rp["problem"], 1)


def ramp_sphere_sweep() -> dict:
    from noisecontact.sweep.executors import SerialPool
    from noisecontact.sweep.run import run_sweep

    text = (ROOT / "configs" / "ramp_sphere.yaml").read_text(encoding="utf-8")
    with tempfile.TemporaryDirectory() as tmp:
        w0, c0 = time.perf_counter(), time.process_time()
        run_sweep(parse_config(text), Path(tmp) / "ramp_sphere.h5", pool=SerialPool(), quiet=True,
                  handle_signals=False)
        return {"wall_s": time.perf_counter() - w0, "cpu_s": time.process_time() - c0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 round, fewer pulls (~1.5 min)")
    ap.add_argument("--rounds", type=int, default=None)
    ap.add_argument("--no-config", action="store_true", help="skip the ramp_sphere.yaml sweep")
    add_json_option(ap, __file__)
    a = ap.parse_args(argv)
    rec = BenchRecord(__file__, a, __doc__)
    rounds = a.rounds or (1 if a.quick else 3)
    n_ramp, n_clamp, n_plain = (64, 64, 8) if a.quick else (256, 256, 32)
    t0 = time.perf_counter()
    warm_up()
    print(f"(compile / warm-up: {time.perf_counter() - t0:.1f} s)")
    res = {m: [] for m in MODELS}
    facts = {}
    for _ in range(rounds):
        for m in MODELS:
            r = measure(m, n_ramp, n_clamp, n_plain)
            facts[m] = r.pop("facts")
            res[m].append(r)
    table = Table("Ramp kernels: M trajectory-steps per CPU-s (single thread), the same run",
                  ["model", "ramp", "clamp", "plain", "ramp / clamp", "ramp / plain", "dt (model units)"],
                  ["", ".3g", ".3g", ".3g", ".2f", ".1f", ".3g"])
    for m in MODELS:
        speed = {k: [s / c / 1e6 for s, c in (r[k] for r in res[m])] for k in ("ramp", "clamp", "plain")}
        table.add(m, statistics.mean(speed["ramp"]), statistics.mean(speed["clamp"]), statistics.mean(speed["plain"]),
                  statistics.mean(a_ / b_ for a_, b_ in zip(speed["ramp"], speed["clamp"])),
                  statistics.mean(a_ / b_ for a_, b_ in zip(speed["ramp"], speed["plain"])), facts[m]["dt"])
    print(table.markdown())
    tables = [table]
    if not a.no_config:
        cs = ramp_sphere_sweep()
        t2 = Table("configs/ramp_sphere.yaml (10 rows: ramp_exact + langevin, 400 overdamped pulls each), serial",
                   ["wall s", "CPU s"], [".1f", ".1f"])
        t2.add(cs["wall_s"], cs["cpu_s"])
        print()
        print(t2.markdown())
        tables.append(t2)
    rec.write(a.json, tables, facts={"rounds": rounds, "pulls": [n_ramp, n_clamp, n_plain], "models": facts})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
