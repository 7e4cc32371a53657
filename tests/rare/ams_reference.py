"""A scalar reference of one AMS replica in plain Python: the flux run and the AMS run
of the single-walker kernel the lane kernel replaced (one walker, one step at a time),
on the compiled step (`kernels.one_step`), score and level step.  Slow (~1 us per step):
for small replicas in tests only.  Returns the dict `driver.run_replica` returns."""
import math

import numpy as np

from noisecontact.langevin import rng
from noisecontact.langevin.ams import kernels as kn
from noisecontact.langevin.ams.levels import select_level


def flux_run(fam, step, p, q0, zA, z1, n_cycles, max_steps, st):
    b = p.b
    den = q0 - b

    def start_v():
        return p.vth * rng.normal(st, 0) if fam >= 1 else 0.0

    q, v = q0, start_v()
    in_a, phase, t, cyc0, steps = True, 0, 0, 0, 0
    n_ent = n_fail = fail_steps = n_succ = succ_steps = t0_steps = n_t0 = 0
    ent_q, ent_v = [], []
    while n_ent < n_cycles and steps < max_steps:
        q, v, hit = kn.one_step(fam, step, q, v, st, p)
        steps += 1
        t += 1
        if hit:
            if phase == 1:
                n_succ += 1
                succ_steps += t - cyc0
            q, v = q0, start_v()
            in_a, phase, t = True, 0, 0
            continue
        sc = kn.score(q, v, p, q0, den)
        if sc <= zA:
            in_a = True
        elif in_a and sc >= z1:
            if phase == 0:
                t0_steps += t
                n_t0 += 1
                phase = 1
            else:
                n_fail += 1
                fail_steps += t - cyc0
            cyc0 = t
            ent_q.append(q)
            ent_v.append(v)
            n_ent += 1
            in_a = False
    return dict(n_fail=n_fail, fail_steps=fail_steps, n_succ=n_succ, succ_steps=succ_steps, t0_steps=t0_steps,
                n_t0=n_t0, flux_steps=steps, n_entries=n_ent), ent_q, ent_v


def ams_run(fam, step, p, q0, zA, N, k, ent_q, ent_v, max_steps, st):
    b = p.b
    den = q0 - b
    n_ent = len(ent_q)
    recs = [None] * N  # per particle: list of (q, v, score, age)
    mx = np.zeros(N)
    steps = 0

    def simulate(i):
        nonlocal steps
        q, v, m, a = recs[i][-1]
        while True:
            q, v, hit = kn.one_step(fam, step, q, v, st, p)
            a += 1
            steps += 1
            if hit:
                recs[i].append((q, v, 1.0, a))
                mx[i] = 1.0
                return 0
            sc = kn.score(q, v, p, q0, den)
            if sc > m:
                sc = min(sc, 1.0)
                m = sc
                recs[i].append((q, v, sc, a))
                if sc >= 1.0:
                    mx[i] = 1.0
                    return 0
            elif sc <= zA:
                mx[i] = m
                return 0
            if steps >= max_steps:
                mx[i] = m
                return 2

    for i in range(N):
        e = min(int(rng.next_double(st, 0) * n_ent), n_ent - 1)
        recs[i] = [(ent_q[e], ent_v[e], kn.score(ent_q[e], ent_v[e], p, q0, den), 0)]
        if simulate(i):
            return dict(log_w=0.0, n_abs=0, iters=0, steps=steps, age=0.0, code=2)
    log_w, iters = 0.0, 0
    srt = np.empty(N)
    surv = np.empty(N, dtype=np.int64)
    while True:
        Z, ns = select_level(mx, k, srt, surv)
        if Z >= 1.0:
            break
        if ns == 0:
            log_w = -math.inf
            break
        log_w += math.log1p(-(N - ns) / N)
        iters += 1
        for i in range(N):
            if mx[i] > Z:
                continue
            s = surv[min(int(rng.next_double(st, 0) * ns), ns - 1)]
            j = 0
            while recs[s][j][2] <= Z:
                j += 1
            recs[i] = list(recs[s][:j + 1])
            if recs[s][j][2] >= 1.0:
                mx[i] = 1.0
                continue
            if simulate(i):
                return dict(log_w=log_w, n_abs=0, iters=iters, steps=steps, age=0.0, code=2)
    ab = [i for i in range(N) if mx[i] >= 1.0]
    age = sum(recs[i][-1][3] for i in ab) / len(ab) if ab else 0.0
    return dict(log_w=log_w, n_abs=len(ab), iters=iters, steps=steps, age=age, code=0)


def run_replica(row, aopts, max_steps, ss, N, nc):
    """The reference of `driver.run_replica(row, aopts, max_steps, ss, N, nc)`."""
    st = rng.seed_lanes(ss, 1)
    fam, step, p, q0 = row.fam, row.step, row.params, row.problem.q0
    fo, ent_q, ent_v = flux_run(fam, step, p, q0, row.zA, row.z1, nc, max_steps, st)
    ao = ams_run(fam, step, p, q0, row.zA, N, aopts.kill, ent_q, ent_v, max(max_steps - fo["flux_steps"], 1.0), st)
    log_p = ao["log_w"] + (math.log(ao["n_abs"] / N) if ao["n_abs"] > 0 else -math.inf)
    return dict(n_fail=float(fo["n_fail"]), fail_steps=float(fo["fail_steps"]), n_succ=float(fo["n_succ"]),
                succ_steps=float(fo["succ_steps"]), t0_steps=float(fo["t0_steps"]), n_t0=float(fo["n_t0"]),
                flux_steps=float(fo["flux_steps"]), n_entries=fo["n_entries"], log_p=log_p,
                levels=float(ao["iters"]), ams_steps=float(ao["steps"]), react_steps=float(ao["age"]),
                code=ao["code"], truncated=fo["n_entries"] < nc)
