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

from ..rows import TaskRows
from .common import contact_scales

#: beyond this omega_b tau_L, eq. 2 errs by more than ~8% against Kramers' full formula
STRONG_FRICTION_LIMIT = 0.3


#: at Pc (a load that rounds to it: ramp_exact asks up to 1 - P/Pc = 2^-53) the curvatures
#: vanish, omega_1 omega_2 = 0 and so does eq. 2's prefactor: its log-rate is -inf there, by
#: the formula, not a floating-point accident (so divide-by-zero is not warned about)
_AT_PC = dict(divide="ignore")


def log_tst_rate(setup, rows, du, beta, k2):
    """log of the transition-state rate nu_TST = sqrt(kT/(2 pi m)) / Z_well * e^{-dU/kT}."""
    ls = setup.landscape
    kT = setup.kT_eff(rows.K)
    if math.isfinite(ls.x_wall):
        F2 = ls.wall_force(rows.reduced_load) * ls.energy_scale / ls.length_scale
        log_z = np.log(kT / F2)
    else:
        k2_si = k2 * ls.energy_scale / ls.length_scale**2
        with np.errstate(**_AT_PC):  # k2 = 0 at Pc: Z_well infinite, log-rate -inf
            log_z = 0.5 * np.log(2 * math.pi * kT / k2_si)
    return 0.5 * np.log(kT / (2 * math.pi * setup.m)) - log_z - beta * du


def strong_friction_log_rate(setup, rows, du, beta, k2, damping_ratio):
    """log of eq. 2/6: (omega_b tau_L) * nu_TST; du, beta, k2 and damping_ratio = omega_b
    tau_L as `rates.common.contact_scales` gives them (-inf at Pc, where omega_b = 0)."""
    with np.errstate(**_AT_PC):
        log_r = np.log(damping_ratio)
    return log_r + log_tst_rate(setup, rows, du, beta, k2)


def moderate_friction_log_rate(setup, rows, du, beta, k2, damping_ratio):
    """log of Kramers' spatial-diffusion rate kappa * nu_TST (see module doc; -inf at Pc)."""
    r = damping_ratio
    kappa = r / (np.sqrt(0.25 + r * r) + 0.5)  # = sqrt(1/4 + r^2) - 1/2 over r, cancellation-free
    with np.errstate(**_AT_PC):
        log_kappa = np.log(kappa)
    return log_kappa + log_tst_rate(setup, rows, du, beta, k2)


def kramers_log_rate(setup, s, K) -> np.ndarray:
    """log of eq. 2/6 (1/s) at reduced loads s and noise K (1-D arrays of one shape)."""
    ls = setup.landscape
    rows = TaskRows(np.arange(s.size), s * ls.critical_load, s, K)
    du, beta, _k1, k2, columns = contact_scales(setup, rows)
    return strong_friction_log_rate(setup, rows, du, beta, k2, columns["damping_ratio"])
