"""Helpers for the collapse tests: the known law and synthetic tables."""
from __future__ import annotations

import numpy as np

from noisecontact.collapse.data import RateTable

PC = 1.0e-5  # N (magnitude)
TRUE = {"n": 1.5, "B": 5.0, "ln_nu0": 3.0, "sigma1": 2.0, "Pc": PC}
LOADS = np.array([0.2, 0.35, 0.5, 0.65, 0.8]) * PC
INV_K = np.linspace(1.0, 10.0, 8)


def law(model, P, inv_K, p=TRUE):
    sig = p["sigma1"] if model == "shifted" else 0.0
    return p["ln_nu0"] - p["B"] * (sig + inv_K) * (1.0 - P / p["Pc"]) ** p["n"]


def design(loads=LOADS, inv_K=INV_K):
    P, X = np.meshgrid(loads, inv_K, indexing="ij")
    return P.ravel(), X.ravel()


def synthetic(model, noise=0.0, rng=None, weighted=True, p=TRUE):
    """A table from the known law with Gaussian noise of ln rate (sd `noise`)."""
    P, X = design()
    y = law(model, P, X, p)
    if noise:
        y = y + noise * rng.standard_normal(y.size)
    se = np.full(y.size, noise) if (weighted and noise) else None
    return RateTable(load=P, inv_K=X, log_rate=y, log_stderr=se, source="synthetic", kind="csv",
                     load_sign=-1.0)


