"""Methods of `system: fibrils` (eqs. 13-15): `fibrils_meanfield` (eq. 15 quadrature) and
`fibril_bundle` (exact event-driven sampling of N fibrils).  The physics is
rates/fibrils.py, the setup systems/fibrils.py.  Both give rate = 1 / T and
mean_rupture_time.
"""
from __future__ import annotations

import math

import numpy as np

from .. import streams
from ..rates.common import contact_scales, rate_columns
from ..rates.fibrils import (bundle_log_rates, exact_moments, meanfield_log_time, sample_rupture_times,
                             single_log_rate)
from ..rows import TaskRows
from ..systems.fibrils import FibrilSetup
from .base import COMMON_COLUMNS, Method, MethodResult

FIBRIL_COLUMNS = dict(COMMON_COLUMNS)
FIBRIL_COLUMNS.update({
    "mean_rupture_time": "s",
    "log_mean_rupture_time": "ln(s)",
    "single_rate": "1/s",
    "log_single_rate": "ln(1/s)",
})


def fibril_columns(setup: FibrilSetup, rows: TaskRows) -> dict:
    _du, _beta, _k1, _k2, cols = contact_scales(setup, rows)
    lr = single_log_rate(setup, rows.reduced_load, rows.K, setup.fibrils.single_rate)
    with np.errstate(under="ignore", over="ignore"):
        cols.update(single_rate=np.exp(lr), log_single_rate=lr)
    return cols


def run_fibrils_meanfield(config, rows) -> MethodResult:
    st: FibrilSetup = config.setup
    cols = fibril_columns(st, rows)
    log_T = meanfield_log_time(st, rows.reduced_load, rows.K, st.fibrils.single_rate)
    cols.update(rate_columns(-log_T))
    with np.errstate(over="ignore"):
        cols.update(mean_rupture_time=np.exp(log_T), log_mean_rupture_time=log_T)
    return MethodResult(cols)


def fibrils_meanfield_cost(config, rows):
    return np.full(len(rows), 5e-3)


FIBRILS_MEANFIELD = (Method("fibrils_meanfield", run_fibrils_meanfield, FIBRIL_COLUMNS, systems=("fibrils",),
                batch_size=256, cost=fibrils_meanfield_cost,
                description="mean-field rupture time of the fibril bundle, eq. 15 (quadrature), "
                            "rate = 1/T"))


BUNDLE_COLUMNS = dict(FIBRIL_COLUMNS)
BUNDLE_COLUMNS.update({
    "rupture_time_stderr": "s",
    "rupture_time_cv": "1",
    "exact_mean_rupture_time": "s",
    "exact_rupture_time_cv": "1",
    "meanfield_rupture_time": "s",
    "n_samples": "1",
    "count": "1",
    "avalanche_size": "1",
    "converged": "1",
})

_TAG = streams.FIBRIL_BUNDLE
WAITING_DTYPE = np.dtype([("time", "<f8"), ("censored", "?")])


def run_fibril_bundle(config, rows) -> MethodResult:
    st: FibrilSetup = config.setup
    o = st.fibrils
    N = o.count
    cols = fibril_columns(st, rows)
    n = len(rows)
    keys = ("mean", "stderr", "cv", "exact_mean", "exact_cv", "n", "k_a", "conv")
    acc = {k: np.zeros(n) for k in keys}
    log_mean = np.zeros(n)
    ragged = []
    warnings = []
    for j in range(n):
        s0, K = float(rows.reduced_load[j]), float(rows.K[j])
        k, log_lam, k_a = bundle_log_rates(st, s0, K, N, o.single_rate)
        lm, lv = exact_moments(log_lam)
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([_TAG, int(rows.index[j]),
                                                                         int(config.seed)])))
        parts, M = [], 0.0
        count = o.samples
        total = 0
        while True:
            t, M = sample_rupture_times(log_lam, count, rng)
            parts.append(t)
            total += count
            allt = np.concatenate(parts)
            mean = float(np.mean(allt))
            sd = float(np.std(allt, ddof=1))
            rel = sd / math.sqrt(total) / mean if mean > 0 else 0.0
            if rel <= o.target_rel_error or total >= o.max_samples:
                break
            need = int(math.ceil(total * ((rel / o.target_rel_error) ** 2 * 1.1 - 1.0)))
            count = int(min(max(need, o.samples), o.max_samples - total))
        scale = math.exp(M) if M < 700 else math.inf
        acc["mean"][j] = mean * scale
        acc["stderr"][j] = sd / math.sqrt(total) * scale
        acc["cv"][j] = sd / mean if mean > 0 else 0.0
        acc["exact_mean"][j] = math.exp(lm) if lm < 700 else math.inf
        acc["exact_cv"][j] = math.exp(0.5 * lv - lm) if np.isfinite(lm) else 0.0
        acc["n"][j] = total
        acc["k_a"][j] = k_a
        acc["conv"][j] = rel <= o.target_rel_error
        log_mean[j] = (math.log(mean) + M) if mean > 0 else -np.inf
        if o.store_times:
            rec = np.zeros(total, dtype=WAITING_DTYPE)
            rec["time"] = allt * scale
            ragged.append(rec)
        else:
            ragged.append(None)
        if not acc["conv"][j]:
            warnings.append("fibril_bundle: max_samples reached before target_rel_error at some rows")
    log_T_mf = meanfield_log_time(st, rows.reduced_load, rows.K, o.single_rate)
    rel_err = np.where(acc["mean"] > 0, acc["stderr"] / np.where(acc["mean"] > 0, acc["mean"], 1), 0)
    rc = rate_columns(-log_mean)
    rc["rate_stderr"] = rc["rate"] * rel_err  # delta method: sd(1/T) = sd(T) / T^2
    cols.update(rc)
    with np.errstate(over="ignore"):
        cols.update({
            "mean_rupture_time": acc["mean"], "log_mean_rupture_time": log_mean,
            "rupture_time_stderr": acc["stderr"], "rupture_time_cv": acc["cv"],
            "exact_mean_rupture_time": acc["exact_mean"], "exact_rupture_time_cv": acc["exact_cv"],
            "meanfield_rupture_time": np.exp(log_T_mf), "n_samples": acc["n"].astype(np.int64),
            "count": np.full(n, N, dtype=np.int64), "avalanche_size": acc["k_a"].astype(np.int64),
            "converged": acc["conv"].astype(np.uint8),
        })
    return MethodResult(cols, ragged={"waiting_times": ragged}, warnings=warnings)


def fibril_bundle_cost(config, rows):
    st: FibrilSetup = config.setup
    per_level = {"kramers": 2e-6, "mfpt": 3e-4, "paper_eq14": 1e-6}[st.fibrils.single_rate]
    levels = np.maximum(st.fibrils.count * (1 - np.asarray(rows.reduced_load)), 1)
    cv2 = 1.0 / np.maximum(levels, 1.0)
    samples = np.clip(cv2 / st.fibrils.target_rel_error**2, st.fibrils.samples, st.fibrils.max_samples)
    return levels * (per_level + samples * 1e-8) + 5e-3


FIBRIL_BUNDLE = (Method("fibril_bundle", run_fibril_bundle, BUNDLE_COLUMNS, systems=("fibrils",), stochastic=True,
                batch_size=1, cost=fibril_bundle_cost,
                description="N fibrils, equal load sharing: exact event-driven sampling of the total "
                            "rupture time (death chain with avalanche), rate = 1/mean"))
