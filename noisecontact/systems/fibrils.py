"""`system: fibrils`: sequential rupture of N fibrils under equal load sharing (eqs. 13-15).

Config: the single-contact keys (`contact` of any geometry, `particle`, `absorb_at`,
`sweep`) describe one fibril; `sweep.load` is the load per fibril while all are attached
(`reduced` = P/Pc of one fibril, so phi runs from P/Pc to 1), and

    fibrils:
      single_rate: kramers | mfpt | paper_eq14   (required; recorded in the results)
      count: N                                    (fibril_bundle; default 100)
      samples: 2000           first batch of bundle realisations per row
      target_rel_error: 0.01  relative stderr of the sampled mean rupture time
      max_samples: 200000
      store_times: true       keep the sampled rupture times (/waiting_times/fibril_bundle/<row>)

Methods: `fibrils_meanfield` (eq. 15 quadrature) and `fibril_bundle` (exact event-driven
sampling, see rates/fibrils.py).  Both give rate = 1 / T and mean_rupture_time.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .. import streams
from ..errors import ConfigError
from ..readers import check_keys, join, read_bool, read_choice, read_float, read_int
from .contact import CONTACT_KEYS, ContactSetup, parse_contact_system
from ..methods import COMMON_COLUMNS, Method, MethodResult, TaskRows
from ..rates.common import contact_scales, rate_columns
from ..rates.fibrils import (SINGLE_RATES, bundle_log_rates, endpoint_exponent, exact_moments,
                             meanfield_log_time, sample_rupture_times, single_log_rate)

MAX_COUNT = 10_000_000


#: top-level config keys this system owns
FIBRILS_KEYS = CONTACT_KEYS | {"fibrils"}


@dataclass(frozen=True)
class FibrilOptions:
    single_rate: str
    count: int = 100
    samples: int = 2000
    target_rel_error: float = 0.01
    max_samples: int = 200_000
    store_times: bool = True


@dataclass(frozen=True)
class FibrilSetup:
    """One fibril's contact setup plus the bundle options."""

    contact: ContactSetup
    fibrils: FibrilOptions

    system = "fibrils"

    # the single-contact interface, delegated (rates code takes either)
    @property
    def landscape(self):
        return self.contact.landscape

    @property
    def m(self):
        return self.contact.m

    @property
    def tau_L(self):
        return self.contact.tau_L

    @property
    def absorb_at(self):
        return self.contact.absorb_at

    @property
    def friction(self):
        return self.contact.friction

    @property
    def time_scale(self):
        return self.contact.time_scale

    def kT_eff(self, K):
        return self.contact.kT_eff(K)

    def grid(self) -> TaskRows:
        return self.contact.grid()

    def describe(self) -> dict:
        out = self.contact.describe()
        out.update(single_rate=self.fibrils.single_rate, count=self.fibrils.count,
                   load_per="fibril (all attached)",
                   nu0=self.landscape.W * self.tau_L / self.m)
        return out


def parse_fibrils(raw: Mapping, methods) -> FibrilSetup:
    contact = parse_contact_system(raw, methods)
    f = raw.get("fibrils")
    if f is None:
        raise ConfigError("fibrils", "required section is missing (single_rate, count)")
    check_keys(f, "fibrils", {"single_rate", "count", "samples", "target_rel_error", "max_samples",
                              "store_times"}, required=("single_rate",))
    d = FibrilOptions("kramers")
    opts = FibrilOptions(
        single_rate=read_choice(f["single_rate"], "fibrils.single_rate", SINGLE_RATES),
        count=read_int(f.get("count", d.count), "fibrils.count", low=1, high=MAX_COUNT),
        samples=read_int(f.get("samples", d.samples), "fibrils.samples", low=10, high=10_000_000),
        target_rel_error=read_float(f.get("target_rel_error", d.target_rel_error),
                                    "fibrils.target_rel_error", low=1e-4, high=1, low_open=False),
        max_samples=read_int(f.get("max_samples", d.max_samples), "fibrils.max_samples", low=10,
                             high=100_000_000),
        store_times=read_bool(f.get("store_times", d.store_times), "fibrils.store_times"),
    )
    if opts.max_samples < opts.samples:
        raise ConfigError("fibrils.max_samples", f"{opts.max_samples} is below fibrils.samples = {opts.samples}")
    setup = FibrilSetup(contact, opts)
    if "fibrils_meanfield" in methods:
        alpha = endpoint_exponent(setup, opts.single_rate)
        if alpha >= 0.95:
            raise ConfigError("fibrils.single_rate",
                              f"'{opts.single_rate}' vanishes like (1 - P/Pc)^{alpha:.2f} at Pc for the "
                              f"{contact.landscape.geometry} geometry, so eq. 15 diverges at phi = P/Pc; "
                              "use mfpt or paper_eq14 with fibrils_meanfield")
    return setup





# ----------------------------------------------------------------------------------

FIBRIL_COLUMNS = dict(COMMON_COLUMNS)
FIBRIL_COLUMNS.update({
    "mean_rupture_time": "s",
    "log_mean_rupture_time": "ln(s)",
    "single_rate": "1/s",
    "log_single_rate": "ln(1/s)",
})


def _base_columns(setup: FibrilSetup, rows: TaskRows) -> dict:
    _du, _beta, _k1, _k2, cols = contact_scales(setup, rows)
    lr = single_log_rate(setup, rows.reduced_load, rows.K, setup.fibrils.single_rate)
    with np.errstate(under="ignore", over="ignore"):
        cols.update(single_rate=np.exp(lr), log_single_rate=lr)
    return cols


def run_meanfield(config, rows) -> MethodResult:
    st: FibrilSetup = config.setup
    cols = _base_columns(st, rows)
    log_T = meanfield_log_time(st, rows.reduced_load, rows.K, st.fibrils.single_rate)
    cols.update(rate_columns(-log_T))
    with np.errstate(over="ignore"):
        cols.update(mean_rupture_time=np.exp(log_T), log_mean_rupture_time=log_T)
    return MethodResult(cols)


FIBRILS_MEANFIELD = (Method("fibrils_meanfield", run_meanfield, FIBRIL_COLUMNS, systems=("fibrils",),
                batch_size=256, cost=lambda c, r: np.full(len(r), 5e-3),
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


def run_bundle(config, rows) -> MethodResult:
    st: FibrilSetup = config.setup
    o = st.fibrils
    N = o.count
    cols = _base_columns(st, rows)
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


def _bundle_cost(config, rows):
    st: FibrilSetup = config.setup
    per_level = {"kramers": 2e-6, "mfpt": 3e-4, "paper_eq14": 1e-6}[st.fibrils.single_rate]
    levels = np.maximum(st.fibrils.count * (1 - np.asarray(rows.reduced_load)), 1)
    cv2 = 1.0 / np.maximum(levels, 1.0)
    samples = np.clip(cv2 / st.fibrils.target_rel_error**2, st.fibrils.samples, st.fibrils.max_samples)
    return levels * (per_level + samples * 1e-8) + 5e-3


FIBRIL_BUNDLE = (Method("fibril_bundle", run_bundle, BUNDLE_COLUMNS, systems=("fibrils",), stochastic=True,
                batch_size=1, cost=_bundle_cost,
                description="N fibrils, equal load sharing: exact event-driven sampling of the total "
                            "rupture time (death chain with avalanche), rate = 1/mean"))
