"""Quantities every contact method reports, computed one way for all of them."""
from __future__ import annotations

import numpy as np

from ..contact.base import Landscape


def contact_scales(setup, rows):
    """Dimensionless barrier, beta = U_b / kT_eff, and the SI columns shared by methods."""
    ls: Landscape = setup.landscape
    s = rows.reduced_load
    kT = setup.kT_eff(rows.K)
    beta = ls.energy_scale / kT
    an = ls.analyze(s)
    du, k1, k2 = an.barrier, an.k1, an.k2
    # omega_b tau_L: the barrier frequency in units of the friction rate 1/tau_L
    omega_b = np.sqrt(k1 * ls.energy_scale / (ls.length_scale**2 * setup.m))
    columns = {
        "P": np.asarray(rows.load, dtype=float),
        "K": np.asarray(rows.K, dtype=float),
        "reduced_load": np.asarray(s, dtype=float),
        "barrier": du * ls.energy_scale,
        "kT_eff": kT,
        "damping_ratio": omega_b * setup.tau_L,
    }
    return du, beta, k1, k2, columns


def rate_columns(log_rate: np.ndarray, stderr=None) -> dict:
    """rate and log_rate; rate may underflow to 0 but log_rate stays finite."""
    log_rate = np.asarray(log_rate, dtype=float)
    with np.errstate(under="ignore", over="ignore"):
        rate = np.exp(log_rate)
    out = {"rate": rate, "log_rate": log_rate}
    out["rate_stderr"] = np.full_like(log_rate, np.nan) if stderr is None else np.asarray(stderr, dtype=float)
    return out
