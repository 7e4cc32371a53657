"""`method: auto`: per grid row, the cheapest method that meets the target error.

The model is `langevin.model`; the target is `langevin.target_rel_error` (the `ams:`
section may override it for AMS).  For each row:

1. the exact quadrature when the model has one (`LangevinModel.exact_method`: `mfpt` for
   `overdamped`, `mfpt_contact` for `contact_overdamped`; zero statistical error, ~1e-10
   quadrature error, microseconds);
2. otherwise brute-force `langevin` or `ams`, whichever has the smaller estimated CPU time
   for the target: brute force needs ~1/target^2 trajectories of T_pred/dt steps each
   (T_pred: the engine's predicted mean waiting time; its lane-parallel kernel runs
   ~2e8 steps/CPU-s), AMS ~ polynomial in the barrier (`langevin.ams.expected_steps`, scalar
   kernel, ~1e7 steps/CPU-s).  Brute force is excluded when its estimate exceeds
   `langevin.max_steps` (it would stop before the target).

Each row is computed by the chosen method's own `run` on that row alone, so its numbers
are bit-identical to a sweep naming that method (same seeds: streams are derived from
the row index).  The bytes column `served_by` records the method of each row, and
`est_cpu_s` the cost estimate the choice was made on; `sweep --dry-run` prints the
choice and the estimated cost (`auto_dry_run_lines`).  Waiting-time tables of the rows
served by `langevin` are not stored by `auto` (run `method: langevin` for them).
"""
from __future__ import annotations

import math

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

    return {m.name: m for m in (MFPT, MFPT_CONTACT, LANGEVIN, AMS)}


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


def choose_methods(config, rows) -> tuple[np.ndarray, np.ndarray]:
    """(method name per row (object array of str), estimated CPU-s per row)."""
    lopts = config.section("langevin")
    n = len(rows)
    exact = MODELS[lopts.model].exact_method
    if exact is not None:
        m = _serving_methods()[exact]
        cost = np.broadcast_to(np.asarray(m.cost(config, rows) if m.cost else 1e-4, dtype=float), (n,))
        return np.full(n, exact, dtype=object), np.array(cost, dtype=float)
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


def run_auto(config, rows) -> MethodResult:
    names, est = choose_methods(config, rows)
    serving = _serving_methods()
    n = len(rows)
    out: dict[str, np.ndarray] = {}
    warnings: list[str] = []

    def put(name, sel, values, dtype=float):
        if name not in out:
            out[name] = (np.zeros(n, dtype=dtype) if dtype is not float else np.full(n, np.nan))
        out[name][sel] = values

    for mname in sorted(set(names)):
        sel = np.flatnonzero(names == mname)
        res = serving[mname].run(config, rows.take(sel))
        c = res.columns
        for col in COMMON_COLUMNS:
            put(col, sel, c[col])
        if not serving[mname].stochastic:  # an exact quadrature
            put("rate_stderr", sel, 0.0)
            put("log_rate_stderr", sel, 0.0)
            put("rate_ci_low", sel, c["rate"])
            put("rate_ci_high", sel, c["rate"])
            put("n_steps", sel, 0, np.int64)
            put("wall_time", sel, np.nan)
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                lse = c["log_rate_stderr"] if "log_rate_stderr" in c else c["rate_stderr"] / c["rate"]
            put("log_rate_stderr", sel, lse)
            put("rate_ci_low", sel, c["rate_ci_low"])
            put("rate_ci_high", sel, c["rate_ci_high"])
            put("n_steps", sel, c["n_steps"], np.int64)
            put("wall_time", sel, c["wall_time"])
        warnings += [f"auto/{w}" for w in res.warnings]
    out["served_by"] = np.array([s.encode() for s in names], dtype="S16")
    out["est_cpu_s"] = np.asarray(est, dtype=float)
    out.setdefault("n_steps", np.zeros(n, dtype=np.int64))
    return MethodResult(out, warnings=warnings)


def auto_cost(config, rows):
    return choose_methods(config, rows)[1]


def auto_dry_run_lines(config, rows) -> list[str]:
    """What `sweep --dry-run` prints under the auto method: the choice and its cost."""
    names, est = choose_methods(config, rows)
    lines = []
    for m in sorted(set(names)):
        sel = names == m
        lines.append(f"auto -> {m:<13} {int(sel.sum())} rows, est. {float(est[sel].sum()):.3g} CPU-s")
    order = np.argsort(rows.index)
    show = order[:: max(1, math.ceil(order.size / 12))]
    for j in show:
        lines.append(f"  row {int(rows.index[j]):>5}  P/Pc {rows.reduced_load[j]:.4g}  K {rows.K[j]:.4g}"
                     f"  -> {names[j]} ({est[j]:.3g} CPU-s)")
    return lines


AUTO = Method("auto", run_auto, AUTO_COLUMNS, stochastic=True, batch_size=1, cost=auto_cost,
              dry_run_lines=auto_dry_run_lines,
              sections=("langevin", "ams"),
              description="per row the cheapest of exact quadrature / brute-force langevin / "
                          "ams meeting langevin.target_rel_error; column served_by")
