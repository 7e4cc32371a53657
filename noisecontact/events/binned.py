"""Rates from binned events: the estimator a fit of events is compared with.

Ramp: the Dudko-Hummer-Szabo transformation: per condition, the rupture loads are
histogrammed (equal-count bins) and the rate at a bin is k = r * (ruptures in the bin) /
(integral over the bin of the number of walkers still holding) - the number of walkers
surviving to each load is counted exactly, so the bin's exposure is a sum over walkers.
Clamp: per condition, D/T (ruptures over total time).  Each rate comes with the
standard error of its logarithm, 1/sqrt(ruptures).
"""
from __future__ import annotations

import numpy as np


def binned_rates(data, per_bin: int = 25, bins: int | None = None) -> dict:
    """{'condition', 'load', 'w', 'log_rate', 'log_stderr'} arrays, one row per bin: equal-count
    bins of `per_bin` ruptures, or `bins` equal-width bins per condition (the usual histogram)."""
    uniq, inv = data.conditions()
    out = {k: [] for k in ("condition", "load", "w", "log_rate", "log_stderr")}
    for j in range(uniq.shape[0]):
        sel = inv == j
        if data.kind == "clamp":
            D = float(np.count_nonzero(~data.censored[sel]))
            T = float(data.t[sel].sum())
            if D > 0:
                for k, v in zip(out, (j, uniq[j, 0], uniq[j, 1], np.log(D / T), 1 / np.sqrt(D))):
                    out[k].append(v)
            continue
        r, P0, w = uniq[j]
        F_all = data.load[sel]  # walkers at Pc hold up to Pc (their recorded load)
        F = np.sort(data.load[sel & data.ruptured])
        if not F.size:
            continue
        if bins is not None:
            edges = np.linspace(F[0], F[-1], bins + 1)
        else:
            edges = np.quantile(F, np.linspace(0, 1, max(F.size // per_bin, 1) + 1))
        for a, b in zip(edges[:-1], edges[1:]):
            if b <= a:
                continue
            cnt = np.count_nonzero((F >= a) & (F < b)) if b < edges[-1] else np.count_nonzero((F >= a) & (F <= b))
            exposure = np.clip(np.minimum(F_all, b) - a, 0, None).sum()  # walker-load in the bin (N)
            if cnt > 0 and exposure > 0:
                for k, v in zip(out, (j, 0.5 * (a + b), w, np.log(r * cnt / exposure), 1 / np.sqrt(cnt))):
                    out[k].append(v)
    return {k: np.asarray(v, dtype=float if k != "condition" else int) for k, v in out.items()}
