"""Kramers' rates.

`kramers` is the strong-friction formula of the paper, eqs. (2)/(6):

    nu = (tau_L / 2 pi) omega_1 omega_2 exp(-Delta U / kT_eff),  m omega_i^2 = |U''(a_i)| (eq. 5)

`kramers_moderate` is Kramers' spatial-diffusion formula valid from moderate to strong
friction, nu = kappa * nu_TST with kappa = (sqrt(1/4 + r^2) - 1/2) / r, r = omega_b tau_L
(it tends to eq. 2 as r -> 0 and to transition-state theory as r -> inf; it does not
describe the energy-diffusion regime of very weak friction).

For the flat punch the well is the wall a = a_p, not a parabola: its partition function
is kT/|U'(a_p)| instead of sqrt(2 pi kT / U''(a_2)) (Laplace's method at a boundary),
so the strong-friction rate is |U'(a_p)| / gamma * sqrt(U''(a1) / (2 pi kT)) e^{-dU/kT}.
"""
from __future__ import annotations

import math

import numpy as np

from ..methods import COMMON_COLUMNS, Method, MethodResult
from .common import contact_scales, rate_columns

#: beyond this omega_b tau_L, eq. 2 errs by more than ~8% against Kramers' full formula
STRONG_FRICTION_LIMIT = 0.3


def _log_tst(setup, rows, du, beta, k2):
    """log of the transition-state rate nu_TST = sqrt(kT/(2 pi m)) / Z_well * e^{-dU/kT}."""
    ls = setup.landscape
    kT = setup.kT_eff(rows.K)
    if math.isfinite(ls.x_wall):
        F2 = ls.wall_force(rows.reduced_load) * ls.energy_scale / ls.length_scale
        log_z = np.log(kT / F2)
    else:
        k2_si = k2 * ls.energy_scale / ls.length_scale**2
        log_z = 0.5 * np.log(2 * math.pi * kT / k2_si)
    return 0.5 * np.log(kT / (2 * math.pi * setup.m)) - log_z - beta * du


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
    r = columns["damping_ratio"]
    # strong-friction rate = (omega_b tau_L) * nu_TST
    log_rate = np.log(r) + _log_tst(setup, rows, du, beta, k2)
    columns.update(rate_columns(log_rate))
    return MethodResult(columns, warnings=_regime_warning(columns))


def run_kramers_moderate(config, rows) -> MethodResult:
    setup = config.setup
    du, beta, k1, k2, columns = contact_scales(setup, rows)
    r = columns["damping_ratio"]
    kappa = r / (np.sqrt(0.25 + r * r) + 0.5)  # = sqrt(1/4 + r^2) - 1/2 over r, cancellation-free
    columns.update(rate_columns(np.log(kappa) + _log_tst(setup, rows, du, beta, k2)))
    return MethodResult(columns)


def _cost(config, rows):
    return np.full(len(rows), 1e-7)


KRAMERS = (Method("kramers", run_kramers, dict(COMMON_COLUMNS), cost=_cost, batch_size=1 << 16,
                description="Kramers strong-friction rate, eqs. 2/6"))
KRAMERS_MODERATE = (Method("kramers_moderate", run_kramers_moderate, dict(COMMON_COLUMNS), cost=_cost,
                batch_size=1 << 16,
                description="Kramers spatial-diffusion rate (moderate to strong friction)"))
