"""Log-likelihoods of event data under a rate law (docs/events.md, "Likelihoods").

Clamp (lifetimes t_i at load P_i, some right-censored): each event contributes
ln k(P_i) if it ruptured and -k(P_i) t_i in every case (exponential lifetimes; a censored
lifetime only says the contact survived t_i).  Only the counts D_j and the total times
T_j per (load, noise) condition enter, so the fit costs nothing per event.

Ramp (rupture loads F_i pulled at rate r_i from P0_i): p(F) = k(F)/r exp(-int_{P0}^{F} k/r dP)
(the adiabatic limit, issue 14); a walker that survived to Pc (at_Pc) contributes its
survival exp(-int_{P0}^{Pc} k/r dP), the atom.  The integral is closed-form
(models.log_hazard_integral) and used in log space.

The prefactor ln k0 enters both as a shift of ln k, so for any other parameters its best
value is analytic: ln k0* = ln(N / E), N the observed ruptures and E the exposure the law
gives at ln k0 = 0.  `profiled_nll` returns that minimum over ln k0, which the fits use.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .data import EventData
from .models import log_hazard_integral, log_rate


@dataclass(frozen=True)
class Prepared:
    """The data reduced to what the likelihood needs."""

    kind: str
    n_ruptures: int
    P_max: float  # Pc must exceed it
    # clamp: per condition
    load: np.ndarray
    w: np.ndarray
    D: np.ndarray | None = None
    log_T: np.ndarray | None = None
    # ramp: per event
    start: np.ndarray | None = None
    log_r: np.ndarray | None = None
    rupt: np.ndarray | None = None
    atom: np.ndarray | None = None
    w_min: float = 1.0


def prepare(data: EventData) -> Prepared:
    if data.kind == "clamp":
        uniq, inv = data.conditions()
        D = np.bincount(inv, weights=(~data.censored).astype(float), minlength=uniq.shape[0])
        T = np.bincount(inv, weights=data.t, minlength=uniq.shape[0])
        with np.errstate(divide="ignore"):
            log_T = np.log(T)
        return Prepared("clamp", int(D.sum()), float(uniq[:, 0].max()), uniq[:, 0].copy(), uniq[:, 1].copy(),
                        D=D, log_T=log_T, w_min=float(uniq[:, 1].min()))
    rupt = data.ruptured  # a censored pull (stopped intact at its load) contributes its survival only
    cens = data.censored if data.censored is not None else np.zeros(rupt.size, dtype=bool)
    P_max = float(max(np.max(data.load[rupt | cens]) if (rupt | cens).any() else 0.0, np.max(data.start)))
    return Prepared("ramp", int(rupt.sum()), P_max, data.load, data.w, start=data.start,
                    log_r=np.log(data.rate), rupt=rupt, atom=data.at_Pc,
                    w_min=float(data.w.min()))


def _parts(prep: Prepared, p: dict, c: float):
    """(sum of ln k - ln k0 over ruptures [minus ln r for ramps], ln exposure at ln k0 = 0)."""
    q = dict(p, ln_k0=0.0)
    if prep.kind == "clamp":  # lean: u > 0 is guaranteed by valid(), a few conditions only
        lu = np.log(1.0 - prep.load / p["Pc"])
        n, G, sh = p["n"], p["delta_G_over_kT"], p["s"]
        g = c * (n - 1.0) * lu + G * ((sh + 1.0) - (sh + prep.w) * np.exp(n * lu))
        s = float(prep.D @ g)
        x = g + prep.log_T
        m = float(x.max())
        return s, m + math.log(float(np.exp(x - m).sum()))
    g = log_rate(prep.load[prep.rupt], prep.w[prep.rupt], q, c)
    s = float(np.sum(g - prep.log_r[prep.rupt]))
    lI = log_hazard_integral(prep.start, prep.load, prep.w, q, c, atom=prep.atom)
    x = lI - prep.log_r
    m = float(np.max(x))
    if not np.isfinite(m):
        return s, m
    lE = m + math.log(float(np.exp(x - m).sum()))
    return s, lE


def valid(prep: Prepared, p: dict) -> bool:
    ok = (p["Pc"] > prep.P_max and p["n"] > 0 and p["delta_G_over_kT"] > 0
          and np.isfinite(p["s"]) and p["s"] + prep.w_min > 0)
    return bool(ok)


def profiled_nll(prep: Prepared, p: dict, c: float) -> tuple[float, float]:
    """(min over ln k0 of -ln L, the ln k0 that attains it); (inf, nan) outside the law's domain."""
    if not valid(prep, p):
        return np.inf, np.nan
    s, lE = _parts(prep, p, c)
    N = prep.n_ruptures
    if not (np.isfinite(s) and np.isfinite(lE)):
        return np.inf, np.nan
    L = np.log(N) - lE
    return float(-(N * L + s) + N), float(L)


def nll(prep: Prepared, p: dict, c: float) -> float:
    """-ln L at every parameter given (ln k0 included); inf outside the law's domain."""
    if not valid(prep, p):
        return np.inf
    s, lE = _parts(prep, p, c)
    N = prep.n_ruptures
    with np.errstate(over="ignore"):
        v = -(N * p["ln_k0"] + s) + np.exp(p["ln_k0"] + lE)
    return float(v) if np.isfinite(v) else np.inf
