"""`method: ams`: rare-event rates by adaptive multilevel splitting on the Langevin
steppers (the engine is `langevin/ams/`), one grid row per work unit."""
from __future__ import annotations

import math

import numpy as np

from ..langevin.ams import expected_cpu_s, run_ams_row
from ..rates.common import contact_scales, rate_columns
from .base import COMMON_COLUMNS, Method, MethodResult, stack_row_values

AMS_EXTRA_COLUMNS = {
    "log_rate_stderr": "1",
    "log_rate_stderr_jackknife": "1",
    "rate_ci_low": "1/s",
    "rate_ci_high": "1/s",
    "log_p_reach": "1",
    "cycle_time": "s",
    "n_replicas": "1",
    "n_particles": "1",
    "n_levels": "1",
    "n_steps": "1",
    "dt": "s",
    "k_dt": "1",
    "z_region": "1",
    "z_interface": "1",
    "bias_bound": "1",
    "wall_time": "s",
    "stop_reason": "",
}
AMS_COLUMNS = {**COMMON_COLUMNS, **AMS_EXTRA_COLUMNS}
_INT = ("n_replicas", "n_particles", "n_steps")


def ams_result_columns(config, rows, per_row: list[dict]) -> tuple[dict, list[str]]:
    """MethodResult columns (and warnings) from per-row `run_ams_row` dicts."""
    _du, _beta, _k1, _k2, columns = contact_scales(config.setup, rows)
    log_rate = np.array([r["log_rate"] for r in per_row], dtype=float)
    se = np.array([r["log_rate_stderr"] for r in per_row], dtype=float)
    cols = rate_columns(log_rate)
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        cols["rate_stderr"] = cols["rate"] * se
        columns["rate_ci_low"] = np.exp(np.array([r["log_rate_ci_low"] for r in per_row], dtype=float))
        columns["rate_ci_high"] = np.exp(np.array([r["log_rate_ci_high"] for r in per_row], dtype=float))
    columns.update(cols)
    names = [n for n in AMS_EXTRA_COLUMNS if n not in ("rate_ci_low", "rate_ci_high")]
    columns.update(stack_row_values(per_row, names, ints=_INT, strings=("stop_reason",)))
    warnings = []
    for i, r in zip(rows.index, per_row):
        if not math.isfinite(r["log_rate"]):
            warnings.append(f"ams: row {i}: no estimate (stop_reason {r['stop_reason']}); rate is NaN")
        elif r["stop_reason"] != "target":
            warnings.append(f"ams: row {i}: stopped by {r['stop_reason']} at relative stderr "
                            f"{r['log_rate_stderr']:.3g} (target not reached)")
    return columns, warnings


def run_ams(config, rows) -> MethodResult:
    lopts = config.section("langevin")
    aopts = config.section("ams")
    per_row = [run_ams_row(config.setup, lopts, aopts, config.seed, int(i), float(s), float(K))
               for i, s, K in zip(rows.index, rows.reduced_load, rows.K)]
    columns, warnings = ams_result_columns(config, rows, per_row)
    return MethodResult(columns, warnings=warnings)


def ams_cost(config, rows):
    """Estimated CPU seconds per row (`langevin.ams.expected_cpu_s`: the expected steps at
    the model's measured AMS speed)."""
    lopts = config.section("langevin")
    aopts = config.section("ams")
    target = aopts.target_rel_error if aopts.target_rel_error is not None else lopts.target_rel_error
    out = np.empty(len(rows))
    for j, (s, K) in enumerate(zip(rows.reduced_load, rows.K)):
        try:
            out[j] = expected_cpu_s(config.setup, lopts, aopts, float(s), float(K), target)
        except Exception:  # noqa: BLE001 - a cost estimate must never fail a dry run
            out[j] = 1.0
    return out


AMS = Method("ams", run_ams, AMS_COLUMNS, stochastic=True, batch_size=1, cost=ams_cost,
             sections=("langevin", "ams"),
             description="rare-event rate by adaptive multilevel splitting on the Langevin "
                         "steppers (flux x AMS probability), stderr from replicas")
