"""`method: auto`: per grid row, the cheapest method that meets the target error.

The model is `langevin.model`; the target is `langevin.target_rel_error` (the `ams:`
section may override it for AMS).  For each row:

1. the exact quadrature when the model has one (`LangevinModel.exact_method`: `mfpt` for
   `overdamped`, `mfpt_contact` for `contact_overdamped`; zero statistical error, ~1e-10
   quadrature error, microseconds);
2. for `underdamped`, the exact phase-space solver (`mfpt_underdamped`, EXACT_SOLVERS)
   wherever its own error estimate (`rate_error_estimate`) meets the target: it is tried
   first on every row and kept when the estimate is at most `langevin.target_rel_error`,
   whatever the stochastic alternatives would cost.  Why always, not only when cheaper:
   its answer is deterministic (no seed dependence), its cost is bounded (~3-23 CPU-s per
   row at any barrier, where AMS grows with the barrier and brute force exponentially),
   and where a stochastic method is cheaper (low barriers, loose targets) both are cheap
   in absolute terms.  Rows whose estimate exceeds the target fall back to step 3 (and a
   warning says how many); the decision reads only the solver's estimate, so it follows
   the solver's accuracy as that improves;
3. otherwise brute-force `langevin` or `ams`, whichever has the smaller estimated CPU time
   for the target: brute force needs ~1/target^2 trajectories of T_pred/dt steps each
   (T_pred: the engine's predicted mean waiting time, for `underdamped` the turnover
   rate's; `langevin_cost`; its lane-parallel kernel runs ~2e8 steps/CPU-s), AMS ~
   polynomial in the barrier (`langevin.ams.expected_cpu_s`: calibrated steps at the
   model's measured AMS speed, 0.75-3e7 steps/CPU-s; docs/rare-events.md).
   Brute force is excluded when its estimate exceeds `langevin.max_steps` (it would stop
   before the target).

Each row is computed by the chosen method's own `run` on that row alone, so its numbers
are bit-identical to a sweep naming that method (same seeds: streams are derived from
the row index).  The bytes column `served_by` records the method of each row, and
`est_cpu_s` the cost estimate the choice was made on; `sweep --dry-run` prints the
choice and the estimated cost (`auto_dry_run_lines`).  Rows served by an exact method have
a measured `wall_time` (the method's wall time over its rows, per row), `n_steps` 0 and,
for the quadratures, stderr 0; for `mfpt_underdamped` the error columns carry the solver's
deterministic error estimate e (rate_stderr = e rate, log_rate_stderr = e, interval
[rate/(1+e), rate (1+e)]): not a standard error, an estimate of the discretisation error
(checked against finer solves to bound it).  The wall time of a row that fell back
includes the rejected exact solve.  Waiting-time tables of the rows served by `langevin`
are not stored by `auto` (run `method: langevin` for them).
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..langevin.models import MODELS, build_problem, choose_dt
from .ams import AMS, ams_cost
from .base import COMMON_COLUMNS, Method, MethodResult
from .langevin import LANGEVIN, langevin_cost


def _serving_methods() -> dict[str, Method]:
    """The methods auto hands rows to, by name (imported directly, not through the
    methods table, which lists auto itself)."""
    from .mfpt import MFPT
    from .mfpt_contact import MFPT_CONTACT

    from .underdamped import MFPT_UNDERDAMPED

    return {m.name: m for m in (MFPT, MFPT_CONTACT, MFPT_UNDERDAMPED, LANGEVIN, AMS)}


#: models with an exact solver that states its own accuracy (column rate_error_estimate):
#: auto serves a row with it where that estimate meets the target (the docstring, step 2)
EXACT_SOLVERS = {"underdamped": "mfpt_underdamped"}


AUTO_EXTRA_COLUMNS = {
    "served_by": "",
    "est_cpu_s": "s",
    "log_rate_stderr": "1",
    "rate_ci_low": "1/s",
    "rate_ci_high": "1/s",
    "n_steps": "1",
    "wall_time": "s",
}
AUTO_COLUMNS = {**COMMON_COLUMNS, **AUTO_EXTRA_COLUMNS}


def stochastic_choice(config, rows) -> tuple[np.ndarray, np.ndarray]:
    """(langevin or ams per row, estimated CPU-s per row): the cheaper for the target."""
    lopts = config.section("langevin")
    n = len(rows)
    bf = np.asarray(langevin_cost(config, rows), dtype=float)
    am = np.asarray(ams_cost(config, rows), dtype=float)
    over = np.zeros(n, dtype=bool)
    for j, (s, K) in enumerate(zip(rows.reduced_load, rows.K)):
        try:
            p = build_problem(config.setup, lopts, float(s), float(K))
            steps = p.T_pred / choose_dt(p, lopts) / lopts.target_rel_error**2
            over[j] = steps > lopts.max_steps
        except Exception:  # noqa: BLE001 - fall back to the cost estimates alone
            pass
    use_bf = (bf <= am) & ~over
    names = np.where(use_bf, "langevin", "ams").astype(object)
    return names, np.where(use_bf, bf, am)


def choose_methods(config, rows) -> tuple[np.ndarray, np.ndarray]:
    """(method name per row (object array of str), estimated CPU-s per row): the a-priori
    choice.  For a model in EXACT_SOLVERS every row is first offered to the exact solver
    (`run_auto` keeps it where its error estimate meets the target, else serves the row by
    `stochastic_choice`)."""
    lopts = config.section("langevin")
    n = len(rows)
    exact = MODELS[lopts.model].exact_method or EXACT_SOLVERS.get(lopts.model)
    if exact is not None:
        m = _serving_methods()[exact]
        cost = np.broadcast_to(np.asarray(m.cost(config, rows) if m.cost else 1e-4, dtype=float), (n,))
        return np.full(n, exact, dtype=object), np.array(cost, dtype=float)
    return stochastic_choice(config, rows)


def run_auto(config, rows) -> MethodResult:
    names, est = choose_methods(config, rows)
    names, est = names.copy(), est.copy()
    serving = _serving_methods()
    n = len(rows)
    target = config.section("langevin").target_rel_error
    out: dict[str, np.ndarray] = {}
    warnings: list[str] = []
    attempt_wall = np.zeros(n)  # wall time of rejected exact solves (added to the fallback's)

    def put(name, sel, values, dtype=float):
        if name not in out:
            out[name] = (np.zeros(n, dtype=dtype) if dtype is not float else np.full(n, np.nan))
        out[name][sel] = values

    def put_exact(sel, c, wall, err=None):
        for col in COMMON_COLUMNS:
            put(col, sel, c[col])
        e = np.zeros(len(sel)) if err is None else err
        put("rate_stderr", sel, c["rate"] * e)
        put("log_rate_stderr", sel, e)
        put("rate_ci_low", sel, c["rate"] / (1.0 + e))
        put("rate_ci_high", sel, c["rate"] * (1.0 + e))
        put("n_steps", sel, 0, np.int64)
        put("wall_time", sel, wall)

    # exact solvers with an error estimate: row by row, kept where the estimate meets the target
    for mname in sorted(set(names) & set(EXACT_SOLVERS.values())):
        idx = np.flatnonzero(names == mname)
        rejected = []
        for j in idx:
            t0 = time.perf_counter()
            try:
                res = serving[mname].run(config, rows.take([j]))
                c = res.columns
                e = float(c["rate_error_estimate"][0]) if math.isfinite(float(c["log_rate"][0])) else math.nan
            except FloatingPointError:  # the solver's own "raise the resolution" failure
                res, e = None, math.nan
            wall = time.perf_counter() - t0
            if math.isfinite(e) and e <= target:
                put_exact(np.array([j]), c, wall, np.array([e]))
                # the solver's note on its own 1e-3 aim is moot here (auto's contract is the
                # target); its other warnings (e.g. the validated damping range) pass through
                warnings += [f"auto/{w}" for w in res.warnings if "estimated relative error above" not in w]
            else:
                attempt_wall[j] = wall
                rejected.append(j)
        if rejected:
            rj = np.array(rejected)
            fb, fb_est = stochastic_choice(config, rows.take(rj))
            names[rj], est[rj] = fb, fb_est
            # row-independent texts (the runner deduplicates warnings across work units)
            warnings += [f"auto: rows where the {mname} error estimate exceeds langevin.target_rel_error "
                         f"{target:g} (or the solve failed) are served by {m} (see served_by)"
                         for m in sorted(set(fb))]

    for mname in sorted(set(names) - set(EXACT_SOLVERS.values())):
        sel = np.flatnonzero(names == mname)
        t0 = time.perf_counter()
        res = serving[mname].run(config, rows.take(sel))
        wall = time.perf_counter() - t0
        c = res.columns
        if not serving[mname].stochastic:  # an exact quadrature: its wall time shared by its rows
            put_exact(sel, c, wall / sel.size)
        else:
            for col in COMMON_COLUMNS:
                put(col, sel, c[col])
            with np.errstate(divide="ignore", invalid="ignore"):
                lse = c["log_rate_stderr"] if "log_rate_stderr" in c else c["rate_stderr"] / c["rate"]
            put("log_rate_stderr", sel, lse)
            put("rate_ci_low", sel, c["rate_ci_low"])
            put("rate_ci_high", sel, c["rate_ci_high"])
            put("n_steps", sel, c["n_steps"], np.int64)
            put("wall_time", sel, c["wall_time"] + attempt_wall[sel])
        warnings += [f"auto/{w}" for w in res.warnings]
    out["served_by"] = np.array([s.encode() for s in names], dtype="S16")
    out["est_cpu_s"] = np.asarray(est, dtype=float)
    out.setdefault("n_steps", np.zeros(n, dtype=np.int64))
    return MethodResult(out, warnings=warnings)


def auto_cost(config, rows):
    return choose_methods(config, rows)[1]


def auto_dry_run_lines(config, rows) -> list[str]:
    """What `sweep --dry-run` prints under the auto method: the choice and its cost (for an
    exact solver with an error estimate, also the fallback where that estimate misses the
    target: which rows fall back is known only after the solve)."""
    names, est = choose_methods(config, rows)
    fb = None
    if set(names) & set(EXACT_SOLVERS.values()):
        fb = stochastic_choice(config, rows)
    lines = []
    for m in sorted(set(names)):
        sel = names == m
        lines.append(f"auto -> {m:<13} {int(sel.sum())} rows, est. {float(est[sel].sum()):.3g} CPU-s"
                     + (" (where its error estimate meets langevin.target_rel_error; else the fallback)"
                        if m in EXACT_SOLVERS.values() else ""))
    order = np.argsort(rows.index)
    show = order[:: max(1, math.ceil(order.size / 12))]
    for j in show:
        alt = f"; else {fb[0][j]} ({fb[1][j]:.3g} CPU-s)" if fb is not None and names[j] in EXACT_SOLVERS.values() else ""
        lines.append(f"  row {int(rows.index[j]):>5}  P/Pc {rows.reduced_load[j]:.4g}  K {rows.K[j]:.4g}"
                     f"  -> {names[j]} ({est[j]:.3g} CPU-s{alt})")
    return lines


AUTO = Method("auto", run_auto, AUTO_COLUMNS, stochastic=True, batch_size=1, cost=auto_cost,
              dry_run_lines=auto_dry_run_lines,
              sections=("langevin", "ams"),
              description="per row the exact solver where it meets langevin.target_rel_error "
                          "(quadrature; mfpt_underdamped by its error estimate), else the cheaper of "
                          "brute-force langevin / ams; column served_by")
