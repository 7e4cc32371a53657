"""Benchmark: the four brute-force Langevin engines against plain baselines, in one run.

Problem: the paper's JKR sphere (R, E*, W, m), P/Pc = 0.5, absorbing at 0.5 a1, start at a2,
barrier 4 kT in each model's own temperature (kT_eff for overdamped and underdamped; kT_c
for the contact models, whose temperature is kT_eff c_f / (a0 tau_L)); underdamped at the
paper's tau_L = 0.01 s (omega_b tau_L = 113).

    ours      noisecontact.langevin at dt: auto (the row of `method: langevin`, target 1%)
    baseline  a numba loop per walker calling np.random.normal for the same step at the same
              dt with the same absorbing rule (Heun + Brownian-bridge kill for the
              overdamped models, guarded BAOAB for underdamped, the geodesic BAOAB with
              math.exp for contact), one trajectory at a time
    numpy EM  (overdamped only) vectorised Euler-Maruyama over all walkers at once

Reported per model: trajectory-steps per CPU second (single thread), ours / baseline from
the same run, ours / the overdamped engine, wall time to a 1% relative standard error
(ours measured, 1e4 events; baselines extrapolated from their per-trajectory cost), the
rate's deviation from the exact one (mfpt, mfpt_contact, mfpt_underdamped; none exists for
the inertial contact model) with its standard error.  Engine and baseline runs alternate
(A B A B ...) so that both see the same machine load; the throughput columns are the mean
over rounds, the ratios the mean of each round's ratio.

Usage: python scripts/bench_langevin.py [--quick] [--rounds N] [--json PATH]
(--quick: 1 round and fewer baseline trajectories, about a minute on an idle machine)
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time

import numba as nb
import numpy as np

from _benchjson import BenchRecord, Table, add_json_option
from noisecontact.langevin import ensemble, models
from noisecontact.methods import get_method
from noisecontact.testing import Verbatim, build_config

QMAX = 23.0
MODELS = ("overdamped", "contact_overdamped", "underdamped", "contact")
EXACT = {"overdamped": "mfpt", "contact_overdamped": "mfpt_contact", "underdamped": "mfpt_underdamped"}
BARRIER = 4.0  # kT of the model's own temperature


def bench_config(model: str, barrier_over_kT: float):
    return build_config("sphere", particle={"tau_L": 0.01}, load=[0.5], noise={"barrier_over_kT": [barrier_over_kT]},
                        method=["langevin"] + ([EXACT[model]] if model in EXACT else []), absorb_at=0.5,
                        langevin=Verbatim("{store_waiting_times: false, target_rel_error: 0.01, model: %s}" % model),
                        seed=2026)


def model_row(model: str):
    """(cfg, opts, s, K, problem, dt): barrier BARRIER in the model's own kT."""
    b = BARRIER
    for _ in range(2):  # the contact models: rescale barrier_over_kT (kT_eff) to BARRIER kT_c
        cfg = bench_config(model, b)
        opts = cfg.section("langevin")
        rows = cfg.grid()
        s, K = float(rows.reduced_load[0]), float(rows.K[0])
        prob = models.build_problem(cfg.setup, opts, s, K)
        if abs(prob.beta / BARRIER - 1) < 1e-9:
            break
        b = b * BARRIER / prob.beta
    return cfg, opts, s, K, prob, models.choose_dt(prob, opts)


# ---- baselines: one walker at a time, np.random.normal per step ----------------------


@nb.njit(inline="always")
def _du(x, c):
    ix2 = 1.0 / (x * x)
    return 5 * c[0] * x**4 + 3 * c[1] * x * x + 2 * c[2] * x + c[3] - c[4] * ix2


@nb.njit(inline="always")
def _d2u(x, c):
    return 20 * c[0] * x**3 + 6 * c[1] * x + 2 * c[2] + 2 * c[4] / (x * x * x)


@nb.njit(cache=True)
def base_overdamped(ycoord, c, q0, b, beta, dt, n, n_max, seed):
    """Heun + Brownian-bridge kill (in x, or in y = x^2/2 for contact_overdamped,
    Stratonovich); returns (times, censored, steps)."""
    np.random.seed(seed)
    out = np.empty(n)
    cens = np.zeros(n, dtype=np.uint8)
    sig = math.sqrt(2 * dt / beta)
    idd = beta / dt
    qmin = 0.5 * b
    steps = 0
    for i in range(n):
        q = q0
        k = 0
        while True:
            x = math.sqrt(2 * max(q, qmin)) if ycoord else max(q, qmin)
            f = -_du(x, c)
            z = np.random.normal()
            qp = q + f * dt + sig * z
            x2 = math.sqrt(2 * max(qp, qmin)) if ycoord else max(qp, qmin)
            qn = q + 0.5 * (f - _du(x2, c)) * dt + sig * z
            k += 1
            hit = qn <= b
            if not hit:
                qq = (q - b) * (qn - b) * idd
                if qq < QMAX:
                    hit = np.random.random() < math.exp(-qq)
            q = qn
            if hit or k >= n_max:
                break
        out[i] = (k - 0.5) * dt if hit else k * dt
        cens[i] = 0 if hit else 1
        steps += k
    return out, cens, steps


@nb.njit(inline="always")
def _ended(out, cens, i, k, dt, hit):
    """Trajectory i of an inertial baseline ended after k steps: absorbed (hit) or censored
    at n_max; records its time and flag, returns k (its steps)."""
    out[i] = k * dt
    cens[i] = 0 if hit else 1
    return k


@nb.njit(cache=True)
def base_underdamped(c, x0, b, beta, eps, dt, n, n_max, theta, seed):
    """Guarded BAOAB (the steps of steppers/underdamped.py), absorbed at x <= b."""
    np.random.seed(seed)
    out = np.empty(n)
    cens = np.zeros(n, dtype=np.uint8)
    hh = 0.5 * dt
    hk = hh / eps
    h2e = dt * dt / eps
    cfr = math.exp(-dt / eps)
    sv = math.sqrt((1 - cfr * cfr) / (beta * eps))
    vth = math.sqrt(1 / (beta * eps))
    xmin = 0.5 * b
    steps = 0
    for i in range(n):
        x = x0
        v = vth * np.random.normal()
        k = 0
        xc = max(x, xmin)
        f, kk = -_du(xc, c), _d2u(xc, c)
        while True:
            v += hk * f / (1 + max(0.0, h2e * kk - theta))
            x += hh * v
            v = cfr * v + sv * np.random.normal()
            x += hh * v
            xc = max(x, xmin)
            f, kk = -_du(xc, c), _d2u(xc, c)
            v += hk * f / (1 + max(0.0, h2e * kk - theta))
            k += 1
            if x <= b or k >= n_max:
                break
        steps += _ended(out, cens, i, k, dt, x <= b)
    return out, cens, steps


@nb.njit(inline="always")
def _mu(x, e, eps):
    d = _du(x, e)
    return eps * d * d


@nb.njit(cache=True)
def base_contact(c, e, x0, b, beta, eps, dt, n, n_max, theta, seed):
    """The geodesic BAOAB of eq. A4 (steppers/contact.py) written plainly: math.exp in the
    O step, square roots of mu, guarded kicks; absorbed at x <= b."""
    np.random.seed(seed)
    out = np.empty(n)
    cens = np.zeros(n, dtype=np.uint8)
    hh = 0.5 * dt
    xmin = 0.5 * b
    steps = 0
    mu0 = _mu(max(x0, xmin), e, eps)
    pth = math.sqrt(mu0 / (beta * x0))
    for i in range(n):
        x = x0
        p = pth * np.random.normal()
        k = 0
        while True:
            xc = max(x, xmin)
            mu = _mu(xc, e, eps)
            p -= hh * _du(xc, c) / (1 + max(0.0, dt * dt * _d2u(xc, c) / mu - theta))
            for half in range(2):
                sg = p / math.sqrt(mu)
                xm = x + 0.5 * hh * sg / math.sqrt(mu)
                x = x + hh * sg / math.sqrt(_mu(max(xm, xmin), e, eps))
                xc = max(x, xmin)
                mu = _mu(xc, e, eps)
                p = sg * math.sqrt(mu)
                if half == 0:
                    cf = math.exp(-dt * xc / mu)
                    p = cf * p + math.sqrt((1 - cf * cf) * mu / (beta * xc)) * np.random.normal()
            p -= hh * _du(xc, c) / (1 + max(0.0, dt * dt * _d2u(xc, c) / mu - theta))
            k += 1
            if x <= b or k >= n_max:
                break
        steps += _ended(out, cens, i, k, dt, x <= b)
    return out, cens, steps


def run_baseline(model, prob, dt, n, n_max, seed):
    th = models.THETA
    if model in ("overdamped", "contact_overdamped"):
        return base_overdamped(model == "contact_overdamped", prob.c, prob.q0, prob.b, prob.beta, dt, n, n_max, seed)
    if model == "underdamped":
        return base_underdamped(prob.c, prob.q0, prob.b, prob.beta, prob.eps, dt, n, n_max, th, seed)
    return base_contact(prob.c, prob.e, prob.q0, prob.b, prob.beta, prob.eps, dt, n, n_max, th, seed)


def numpy_em(c, x0, b, beta, dt, n, seed):
    """Vectorised Euler-Maruyama over all n walkers at once (in-place, absorbed walkers
    compacted away); returns (passage times, trajectory-steps)."""
    rng = np.random.default_rng(seed)
    x = np.full(n, x0)
    t_idx = np.arange(n)
    out = np.empty(n)
    sig = math.sqrt(2 * dt / beta)
    a5, a3, a2, a1, am = 5 * c[0] * dt, 3 * c[1] * dt, 2 * c[2] * dt, c[3] * dt, c[4] * dt
    k, steps = 0, 0
    z = np.empty(n)
    while x.size:
        k += 1
        m = x.size
        steps += m
        zz = z[:m]
        rng.standard_normal(out=zz)
        x2 = x * x
        x -= ((a5 * x2 + a3) * x2 + a2 * x + a1) - am / x2
        x += sig * zz
        hit = x <= b
        if hit.any():
            out[t_idx[hit]] = k * dt
            keep = ~hit
            x, t_idx = x[keep], t_idx[keep]
    return out, steps


def step_size(prob, dt):
    """The dimensionless step dt: auto sets: dt k for the overdamped and contact models,
    omega dt (omega = sqrt(k / eps)) for underdamped."""
    if prob.model.name == "underdamped":
        return dt * math.sqrt(prob.k_scale / prob.eps)
    return dt * prob.k_scale


def timed(fn, *a):
    w0, c0 = time.perf_counter(), time.process_time()
    r = fn(*a)
    return r, time.perf_counter() - w0, time.process_time() - c0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 round, fewer baseline trajectories (~1 min)")
    ap.add_argument("--rounds", type=int, default=None, help="A/B rounds (default 3, --quick 1)")
    ap.add_argument("--baseline-steps", type=float, default=None,
                    help="trajectory-steps per baseline run (default 1e8, --quick 2.5e7)")
    add_json_option(ap, __file__)
    args = ap.parse_args(argv)
    record = BenchRecord(__file__, args, __doc__)
    rounds = args.rounds or (1 if args.quick else 3)
    base_steps = args.baseline_steps or (2.5e7 if args.quick else 1e8)

    rows, facts = [], {}
    for model in MODELS:
        cfg, opts, s, K, prob, dt = model_row(model)
        exact = None
        if model in EXACT:
            exact = float(get_method(EXACT[model]).run(cfg, cfg.grid()).columns["rate"][0])
        n_max = int(min(50 * prob.T_pred / dt, 2**40))
        # warm-up (compiles or loads cached kernels)
        ensemble.run_langevin_row(cfg.setup, dataclasses.replace(opts, target_rel_error=0.3), 1, 0, s, K)
        run_baseline(model, prob, dt, 2, n_max, 1)
        per_traj = None
        ours, base, ratio = [], [], []
        for rnd in range(rounds):
            r, wall, cpu = timed(ensemble.run_langevin_row, cfg.setup, opts, cfg.seed, 0, s, K)
            ours.append((r["n_steps"] / cpu, wall, r))
            per_traj = r["n_steps"] / r["n_trajectories"]
            n_b = int(max(50, min(1e5, base_steps / per_traj)))
            (t, cens, steps), bwall, bcpu = timed(run_baseline, model, prob, dt, n_b, n_max, 7 + rnd)
            base.append((steps / bcpu, bwall, t, cens))
            ratio.append(ours[-1][0] / base[-1][0])
        r = ours[-1][2]
        sps = statistics.mean(o[0] for o in ours)
        wall = statistics.mean(o[1] for o in ours)
        dev = (r["rate"] / exact - 1) if exact else None
        se = 1 / math.sqrt(r["n_events"])
        bsps = statistics.mean(b[0] for b in base)
        _, bwall, t, cens = base[-1]
        nev = int((cens == 0).sum())
        brate = nev / (t.sum() * prob.time_unit)
        bwall_1 = bwall / nev * 1e4 if nev else None
        rows.append(dict(model=model, sps=sps, bsps=bsps, ratio=statistics.mean(ratio), wall=wall, dev=dev, se=se,
                         bdev=(brate / exact - 1) if exact else None, bse=1 / math.sqrt(max(nev, 1)), bwall=bwall_1,
                         nb=len(t), k_dt=step_size(prob, dt), dt_s=r["dt"], exact=exact, n_events=r["n_events"]))
        facts[model] = {"dt_s": r["dt"], "k_dt": r["k_dt"], "step": step_size(prob, dt), "beta": prob.beta, "exact_rate_per_s": exact,
                        "steps_per_trajectory": per_traj, "eps": prob.eps,
                        "ours_steps_per_cpu_s": [o[0] for o in ours], "baseline_steps_per_cpu_s": [b[0] for b in base]}
        print(f"{model}: ours {sps / 1e6:.0f} M steps/CPU-s, baseline {bsps / 1e6:.1f}, x{rows[-1]['ratio']:.1f}",
              flush=True)
    od = rows[0]["sps"]
    table = Table("Brute-force engines against a numba + np.random.normal loop of the same step "
                  "(sphere, P/Pc = 0.5, 4 kT of each model, single thread)",
                  ["model", "engine", "M steps / CPU s", "ours / baseline (x)", "vs overdamped engine (x)",
                   "wall to 1% (s)", "rate - exact", "std. err.", "exact method", "dt k (omega dt)"],
                  ["", "", ".1f", ".1f", ".2f", ".2f", "+.2%", ".2%", "", ".3g"], align=list("llrrrrrrlr"))
    for w in rows:
        table.add(w["model"], "ours", w["sps"] / 1e6, w["ratio"], w["sps"] / od, w["wall"], w["dev"], w["se"],
                  EXACT.get(w["model"], "-"), w["k_dt"])
        table.add(w["model"], f"numba + np.random.normal ({w['nb']} traj.)", w["bsps"] / 1e6, 1.0, w["bsps"] / od,
                  f"{w['bwall']:.1f} (extrap.)" if w["bwall"] else None, w["bdev"], w["bse"],
                  EXACT.get(w["model"], "-"), w["k_dt"])
    # the overdamped engine against a plain vectorised NumPy loop as well
    prob_od, dt_od = model_row("overdamped")[4:]
    n_np = 1000 if args.quick else 4000
    (t, steps), nwall, ncpu = timed(numpy_em, prob_od.c, prob_od.q0, prob_od.b, prob_od.beta, dt_od, n_np, 1)
    T_exact = 1.0 / (rows[0]["exact"] * prob_od.time_unit)
    table.add("overdamped", f"numpy EM, vectorised ({n_np} traj.)", steps / ncpu / 1e6, od / (steps / ncpu), steps / ncpu / od,
              f"{nwall / n_np * 1e4:.1f} (extrap.)", T_exact / t.mean() - 1, 1 / math.sqrt(n_np), "mfpt", rows[0]["k_dt"])
    print()
    print(table.markdown())
    notes = [
        "Throughput is trajectory-steps per CPU second of one thread; the engine column is the row of "
        "`method: langevin` (dt auto, batches of 4096 on 256 lanes) including its bookkeeping.",
        "Baselines run at the engine's dt with the same absorbing rule; 'wall to 1%' for them is their wall "
        "time per event times 1e4 events. numpy EM is Euler without a crossing correction, so its deviation "
        "includes the monitoring bias.",
        "dt k: the step times the fastest local rate (dt: auto's k dt); for underdamped omega dt, omega = "
        "sqrt(k / eps) the fastest local angular frequency.",
        "The contact models run at 4 kT_c (barrier_over_kT = 4 kT_c expressed in kT_eff); the inertial contact "
        "model has no exact solver (its overdamped limit is mfpt_contact).",
        "Same seeds in every run: the rate columns repeat exactly between runs; only the timings move.",
    ]
    record.write(args.json, [table], facts={"rounds": rounds, "models": facts}, notes=notes)


if __name__ == "__main__":
    main()
