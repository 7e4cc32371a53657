"""`method: langevin`: Langevin first-passage ensembles (the engine is `langevin/`), one
grid row per work unit; `langevin.rare_events: ams` hands the rows to `method: ams`."""
from __future__ import annotations

import math

import numpy as np

from ..langevin.ensemble import run_langevin_row
from ..langevin.models import build_problem, choose_dt
from ..rates.common import contact_scales, rate_columns
from ..rates.turnover import contact_turnover_rates
from .ams import AMS_COLUMNS, ams_cost, run_ams
from .base import COMMON_COLUMNS, Method, MethodResult, stack_row_values
from .ramp import RAMP_LANGEVIN_COLUMNS

LANGEVIN_EXTRA_COLUMNS = {
    "n_events": "1",
    "n_censored": "1",
    "n_trajectories": "1",
    "total_time": "s",
    "mean_waiting_time": "s",
    "cv_waiting_time": "1",
    "rate_ci_low": "1/s",
    "rate_ci_high": "1/s",
    "exp_test_z": "1",
    "exp_test_pvalue": "1",
    "dt": "s",
    "k_dt": "1",
    "t_max": "s",
    "n_steps": "1",
    "wall_time": "s",
    "bias_bound": "1",
    "stop_reason": "",
}
# with `rare_events: ams` the langevin group holds the AMS columns instead (units from there)
LANGEVIN_COLUMNS = {**COMMON_COLUMNS, **LANGEVIN_EXTRA_COLUMNS, **AMS_COLUMNS}
# with protocol: ramp the group holds the ramp columns (methods/ramp.py, docs/ramps.md)
LANGEVIN_COLUMNS.update({k: v for k, v in RAMP_LANGEVIN_COLUMNS.items() if k not in LANGEVIN_COLUMNS})
_INT = ("n_events", "n_censored", "n_trajectories", "n_steps")


def run_langevin(config, rows) -> MethodResult:
    setup = config.setup
    if setup.protocol == "ramp":  # one rupture load per pull (methods/ramp.py, docs/ramps.md)
        from .ramp import run_ramp_langevin
        return run_ramp_langevin(config, rows)
    opts = config.section("langevin")
    if opts.rare_events == "ams":  # rare-event splitting on the same steppers
        return run_ams(config, rows)
    _du, _beta, _k1, _k2, columns = contact_scales(setup, rows)
    per_row = [run_langevin_row(setup, opts, config.seed, int(i), float(s), float(K))
               for i, s, K in zip(rows.index, rows.reduced_load, rows.K)]
    rate = np.array([r["rate"] for r in per_row])
    with np.errstate(divide="ignore", invalid="ignore"):
        log_rate = np.where(rate > 0, np.log(np.where(rate > 0, rate, 1.0)), np.nan)
    columns.update(rate_columns(log_rate, [r["rate_stderr"] for r in per_row]))
    columns["rate"] = rate
    columns.update(stack_row_values(per_row, LANGEVIN_EXTRA_COLUMNS, ints=_INT, strings=("stop_reason",)))
    warnings = []
    for i, r in zip(rows.index, per_row):
        if r["n_events"] == 0:
            warnings.append(f"langevin: row {i}: no rupture within t_max = {r['t_max']:.3g} s in "
                            f"{r['n_trajectories']} trajectories; rate is NaN, rate_ci_high an upper bound")
        elif r["stop_reason"] != "target":
            warnings.append(f"langevin: row {i}: stopped by {r['stop_reason']} before the target error "
                            f"(relative stderr {1 / math.sqrt(r['n_events']):.3g})")
        if r["n_censored"] > 0:
            warnings.append(f"langevin: row {i}: {r['n_censored']} of {r['n_trajectories']} trajectories "
                            "censored at t_max (kept in the censored-MLE rate)")
        w = _censoring_warning(i, r, opts)
        if w:
            warnings.append(w)
        if r["exp_test_pvalue"] == r["exp_test_pvalue"] and r["exp_test_pvalue"] < 1e-3:
            warnings.append(f"langevin: row {i}: waiting times are not exponential (score test z = "
                            f"{r['exp_test_z']:.2f}); the barrier may be too low for a rate")
    ragged = {}
    if opts.store_waiting_times:
        ragged["waiting_times"] = [r["waiting_times"] for r in per_row]
    return MethodResult(columns, ragged=ragged, warnings=warnings)


def _censoring_warning(i, r, opts) -> str:
    """A warning when censoring at t_max biases the rate by a noticeable part of its error
    bar (ensemble.censoring_bias: the lag t_rel Ein(barrier/kT) of the start at the well
    bottom over t_max), with the t_max that would make the bias small; '' otherwise."""
    c = r.get("_censoring")
    if not c or r["n_events"] == 0 or not r["n_censored"] or c["bias"] != c["bias"]:
        return ""
    rel_se = 1.0 / math.sqrt(r["n_events"])
    bias = -c["bias"]
    if not (bias > max(rel_se / 3.0, 1e-3)):
        return ""
    want = opts.target_rel_error / 3.0
    need = c["lag"] / want
    return (f"langevin: row {i}: {100.0 * r['n_censored'] / r['n_trajectories']:.0f}% of trajectories censored at "
            f"t_max = {r['t_max']:.3g} s = {r['t_max'] / c['t_rel']:.3g} in-well relaxation times "
            f"(t_rel = {c['t_rel']:.3g} s): the censored-MLE rate is biased low by ~{min(bias, 1.0):.2g} "
            f"(relative stderr {rel_se:.2g}); for a bias below {want:.2g} give t_max >= {need:.3g} s "
            f"(t_max is at most max_steps / lanes steps of dt; docs/langevin.md)")


#: measured brute-force steps of the inertial `contact` model / the estimate from its T_pred
#: (3x the contact_overdamped MFPT): 1.6-1.8 at 6 kT_c, 1.8-1.9 at 9, 2.4 at 12 (sphere,
#: P/Pc = 0.5, target 0.1; docs/rare-events.md, "Cost estimate: auto's choice measured")
CONTACT_T_PRED_FACTOR = 2.0


def langevin_cost(config, rows):
    """Rough CPU seconds per row: steps to the target at the measured kernel speeds
    (`LangevinModel.steps_per_cpu_s`).  The waiting time is the engine's T_pred, except
    for `underdamped`, where it is 1 / the Mel'nikov-Meshkov turnover rate
    (`kramers_turnover`): measured steps are 1.11-1.24x that at omega_b tau_L = 1.1-113,
    against 0.29-0.97x T_pred, whose (1 + 0.1 omega_b tau_L) padding of the moderate-friction
    time overshoots at weak friction; and for `contact` T_pred x CONTACT_T_PRED_FACTOR
    (docs/rare-events.md, "Cost estimate: auto's choice measured")."""
    if config.setup.protocol == "ramp":
        from .ramp import ramp_langevin_cost
        return ramp_langevin_cost(config, rows)
    opts = config.section("langevin")
    if opts.rare_events == "ams":
        return ams_cost(config, rows)
    out = np.empty(len(rows))
    for j, (s, K) in enumerate(zip(rows.reduced_load, rows.K)):
        try:
            p = build_problem(config.setup, opts, float(s), float(K))
            n = min(opts.max_trajectories, 1.0 / opts.target_rel_error**2)
            T = p.T_pred
            if opts.model == "underdamped":
                T = math.exp(-float(contact_turnover_rates(config.setup, rows.take([j]))["log_rate"][0])) / p.time_unit
            elif opts.model == "contact":
                T *= CONTACT_T_PRED_FACTOR
            steps = min(n * T / choose_dt(p, opts), opts.max_steps)
            out[j] = steps / p.model.steps_per_cpu_s
        except Exception:  # noqa: BLE001 - a cost estimate must never fail a dry run
            out[j] = 1.0
    return out


LANGEVIN = Method("langevin", run_langevin, LANGEVIN_COLUMNS, stochastic=True, batch_size=1, cost=langevin_cost,
                  sections=("langevin",), protocols=("clamp", "ramp"),
                  description="Langevin first-passage ensembles (overdamped, underdamped BAOAB, "
                              "contact A4, contact_overdamped), censored-MLE rate with exact CI")
