"""Method `mfpt_contact`: rate = 1 / exact MFPT of the overdamped contact model (eq. A4
without inertia; `rates.contact_mfpt`)."""
from __future__ import annotations

import math

import numpy as np

from ..rates.common import contact_scales, rate_columns
from ..rates.contact_mfpt import contact_overdamped_log_mfpt, contact_overdamped_scales
from .base import COMMON_COLUMNS, Method, MethodResult


def run_mfpt_contact(config, rows) -> MethodResult:
    setup = config.setup
    opts = config.section("langevin")
    _du, _beta, _k1, _k2, columns = contact_scales(setup, rows)
    beta_c, tau_c = contact_overdamped_scales(setup, opts, rows.K)
    log_T = contact_overdamped_log_mfpt(setup.landscape, rows.reduced_load, beta_c, setup.absorb_at,
                                        ito=opts.interpretation == "ito")
    columns.update(rate_columns(-(log_T + math.log(tau_c))))
    return MethodResult(columns)


#: CPU-s per row, measured (process time, 2048-row batches, sphere/cone/flat 3.9e-4 / 3.0e-4 /
#: 3.4e-4, barrier/kT 2..40)
MFPT_CONTACT_ROW_COST = 4e-4


def mfpt_contact_cost(config, rows):
    return np.full(len(rows), MFPT_CONTACT_ROW_COST)


MFPT_CONTACT = Method("mfpt_contact", run_mfpt_contact, dict(COMMON_COLUMNS), cost=mfpt_contact_cost,
                      batch_size=2048, sections=("langevin",),
                      description="exact MFPT of the overdamped contact model (eq. A4, friction ~ a, "
                                  "Stratonovich; langevin.friction_length, langevin.interpretation)")
