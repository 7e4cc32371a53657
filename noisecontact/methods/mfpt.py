"""Method `mfpt`: rate = 1 / exact mean first-passage time of the overdamped a-coordinate
diffusion (`rates.mfpt.contact_log_mfpt`)."""
from __future__ import annotations

import math

import numpy as np

from ..rates.common import contact_scales, rate_columns
from ..rates.mfpt import contact_log_mfpt
from .base import COMMON_COLUMNS, Method, MethodResult


def run_mfpt(config, rows) -> MethodResult:
    setup = config.setup
    du, beta, _k1, _k2, columns = contact_scales(setup, rows)
    log_T = contact_log_mfpt(setup.landscape, rows.reduced_load, beta, setup.absorb_at)
    columns.update(rate_columns(-(log_T + math.log(setup.time_scale))))
    return MethodResult(columns)


#: CPU-s per row, measured (process time, 2048-row batches, sphere/cone/flat 6.1e-4 / 6.2e-4 /
#: 6.7e-4, barrier/kT 2..40; it was 2e-4, a third of that)
MFPT_ROW_COST = 6.5e-4


def mfpt_cost(config, rows):
    return np.full(len(rows), MFPT_ROW_COST)


MFPT = Method("mfpt", run_mfpt, dict(COMMON_COLUMNS), cost=mfpt_cost, batch_size=2048,
              description="exact mean first-passage time of the overdamped a-coordinate "
                          "diffusion (quadrature), rate = 1/MFPT")
