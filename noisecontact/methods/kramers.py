"""Methods `kramers` (eqs. 2/6, strong friction) and `kramers_moderate` (Kramers'
spatial-diffusion formula): adapters over `rates.kramers`."""
from __future__ import annotations

import numpy as np

from ..rates.common import contact_scales, rate_columns
from ..rates.kramers import STRONG_FRICTION_LIMIT, moderate_friction_log_rate, strong_friction_log_rate
from .base import COMMON_COLUMNS, Method, MethodResult


def _regime_warning(columns) -> list[str]:
    r = columns["damping_ratio"]
    if np.any(r > STRONG_FRICTION_LIMIT):
        return [f"kramers: eq. 2 (strong friction) used where omega_b*tau_L > {STRONG_FRICTION_LIMIT} "
                "(outside its validity; see the damping_ratio column; above 1 its prefactor exceeds "
                "the transition-state bound). Use kramers_moderate or langevin (underdamped) there."]
    return []


def run_kramers(config, rows) -> MethodResult:
    setup = config.setup
    du, beta, k1, k2, columns = contact_scales(setup, rows)
    log_rate = strong_friction_log_rate(setup, rows, du, beta, k2, columns["damping_ratio"])
    columns.update(rate_columns(log_rate))
    return MethodResult(columns, warnings=_regime_warning(columns))


def run_kramers_moderate(config, rows) -> MethodResult:
    setup = config.setup
    du, beta, k1, k2, columns = contact_scales(setup, rows)
    columns.update(rate_columns(moderate_friction_log_rate(setup, rows, du, beta, k2, columns["damping_ratio"])))
    return MethodResult(columns)


#: CPU-s per row, measured (process time of run_kramers on 65536-row batches: sphere 1.5e-6,
#: cone 1.7e-6, flat 2.5e-7; a whole 262144-row sphere sweep, storage included, 1.2e-6 per row,
#: as the 11.7 s of 10^7 rows in issue 15, which the old 1e-7 estimated at 1 CPU-s)
KRAMERS_ROW_COST = {"flat": 5e-7}
KRAMERS_ROW_COST_DEFAULT = 1.5e-6


def kramers_cost(config, rows):
    geometry = getattr(getattr(config.setup, "landscape", None), "geometry", "")
    return np.full(len(rows), KRAMERS_ROW_COST.get(geometry, KRAMERS_ROW_COST_DEFAULT))


KRAMERS = Method("kramers", run_kramers, dict(COMMON_COLUMNS), cost=kramers_cost, batch_size=1 << 16,
                 description="Kramers strong-friction rate, eqs. 2/6")
KRAMERS_MODERATE = Method("kramers_moderate", run_kramers_moderate, dict(COMMON_COLUMNS), cost=kramers_cost,
                          batch_size=1 << 16,
                          description="Kramers spatial-diffusion rate (moderate to strong friction)")
