"""The collapse fit as a problem: data, weights, free parameters and their coordinates.

`prepare_problem` validates a rate table against a `ModelSpec` and returns a
`CollapseProblem`: the points (loads as magnitudes, 1/K, ln rate, possibly divided by
the load), their weights, which shape parameters are free, and the scales of the
bounded internal coordinates the least-squares solver works in (docs/physics.md,
"Collapse fits"):

  n; ln(Pc/max|P| - 1) (so Pc > max|P|); ln B; sigma1 / median(1/K); ln nu0.

`pack` / `unpack` convert between physical values and those coordinates;
`model_values` and `phys_jacobian` give the model and the Jacobian of the weighted
residuals in physical parameters.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from .data import RateTable
from .models import ModelSpec, jacobian, predict

#: the shape parameters of the law, in the order of the free ones
SHAPE = ("n", "sigma1", "Pc", "B")
N_BOUNDS = (0.05, 20.0)
PC_LOG_BOUNDS = (math.log(1e-9), math.log(1e4))  # ln(Pc/max|P| - 1)


@dataclass
class CollapseProblem:
    """The points of one collapse fit, their weights and what is free (see `prepare_problem`)."""

    table: RateTable
    spec: ModelSpec
    P: np.ndarray
    inv_K: np.ndarray
    y: np.ndarray
    sigma: np.ndarray
    weighted: bool
    group: np.ndarray
    loads: np.ndarray
    P_ref: float
    fixed: dict  # effective fixed values (physical, Pc as magnitude)
    free: list  # free shape parameters, in SHAPE order
    Pmax: float
    S: float  # sigma1 scale (median 1/K)

    @property
    def per_load(self) -> bool:
        return self.spec.prefactor == "per-load"

    @property
    def n_groups(self) -> int:
        return int(self.loads.size)

    @property
    def L_free(self) -> bool:
        return self.per_load or "ln_nu0" not in self.fixed

    @property
    def n_L(self) -> int:
        return (self.n_groups if self.per_load else 1) if self.L_free else 0

    @property
    def k(self) -> int:
        return len(self.free) + self.n_L

    @property
    def names(self) -> list:
        if self.per_load:
            return list(self.free) + [f"ln_nu0[{i}]" for i in range(self.n_groups)]
        return list(self.free) + (["ln_nu0"] if self.L_free else [])

    def with_y(self, y) -> "CollapseProblem":
        return replace(self, y=y)

    def with_fixed(self, extra: dict) -> "CollapseProblem":
        fixed = dict(self.fixed)
        fixed.update(extra)
        return replace(self, fixed=fixed, free=[p for p in self.free if p not in extra])


def prepare_problem(table: RateTable, spec: ModelSpec) -> CollapseProblem:
    """Validate the table against the model and set up scales."""
    fixed = spec.effective_fixed
    P, inv_K, y = table.load, table.inv_K, table.log_rate.astype(float)
    N = len(table)
    loads, group = table.groups()
    Pmax = float(np.max(P))
    if "Pc" in fixed:
        if not fixed["Pc"] > Pmax:
            raise InputError(f"Pc = {fixed['Pc']:.6g} N (magnitude) must exceed the largest load |{table.load_name}| = "
                             f"{Pmax:.6g} N: every load must be below the critical one")
    elif Pmax <= 0:
        raise InputError("all loads are zero: Pc cannot be fitted (give --fix Pc=VALUE)")
    if spec.divide_by_load:
        if np.any(P <= 0):
            i = int(np.flatnonzero(P <= 0)[0])
            raise InputError(f"--divide-by-load: point {i} has zero load (cannot divide by it)")
        P_ref = fixed.get("Pc", Pmax)
        y = y - np.log(P / P_ref)
    else:
        P_ref = 1.0
    weighted = table.log_stderr is not None
    sigma = np.asarray(table.log_stderr, dtype=float) if weighted else np.ones(N)
    free = [p for p in SHAPE if p not in fixed]
    prob = CollapseProblem(table, spec, P, inv_K, y, sigma, weighted, group, loads, float(P_ref), fixed, free,
                   Pmax, float(np.median(inv_K)))
    if N <= prob.k:
        raise InputError(f"{N} data points are too few for {prob.k} free parameters ({', '.join(prob.names)}); "
                         "the fit needs more points than parameters")
    n_inv = np.unique(np.round(inv_K / inv_K.max(), 12)).size
    if n_inv < 2 and ("B" in free or "sigma1" in free):
        raise InputError("all points share one noise strength: B and sigma1 cannot be separated from the prefactor")
    if prob.per_load:
        for g in range(prob.n_groups):
            xs = np.unique(np.round(inv_K[group == g] / inv_K.max(), 12))
            if xs.size < 2:
                raise InputError(f"load {loads[g]:.6g} N has a single noise value: a per-load prefactor fits it "
                                 "exactly; use --prefactor shared or add noise values")
    need_loads = sum(p in free for p in ("n", "Pc", "B"))  # what the loads' slopes must determine
    if ("n" in free or "Pc" in free) and prob.n_groups < max(need_loads, 2):
        raise InputError(f"{prob.n_groups} distinct load(s) cannot determine {', '.join(p for p in ('n', 'Pc', 'B') if p in free)}; "
                         f"need at least {max(need_loads, 2)} loads (or fix parameters with --fix)")
    return prob



# ----------------------------------------------------------------------------------
# coordinates

def pack(prob: CollapseProblem, phys: dict, L) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """Physical values -> internal z with bounds and the scales used."""
    sc = {"B": phys["B"]}
    z, lo, hi = [], [], []
    for p in prob.free:
        if p == "n":
            z.append(phys["n"]), lo.append(N_BOUNDS[0]), hi.append(N_BOUNDS[1])
        elif p == "Pc":
            z.append(math.log(phys["Pc"] / prob.Pmax - 1.0)), lo.append(PC_LOG_BOUNDS[0]), hi.append(PC_LOG_BOUNDS[1])
        elif p == "B":
            z.append(0.0), lo.append(-60.0), hi.append(60.0)
        elif p == "sigma1":
            z.append(phys["sigma1"] / prob.S)
            lo.append(-float(np.min(prob.inv_K)) / prob.S * (1 - 1e-9)), hi.append(1e6)
    L = np.atleast_1d(np.asarray(L, dtype=float))
    sc["L"] = L.copy()
    for _ in range(prob.n_L):
        z.append(0.0), lo.append(-np.inf), hi.append(np.inf)
    z, lo, hi = np.array(z, dtype=float), np.array(lo), np.array(hi)
    for i in range(z.size):  # strictly inside the bounds (least_squares requires it)
        if np.isfinite(lo[i]):
            z[i] = max(z[i], lo[i] + 1e-12 * max(1.0, abs(lo[i])))
        if np.isfinite(hi[i]):
            z[i] = min(z[i], hi[i] - 1e-12 * max(1.0, abs(hi[i])))
    return z, lo, hi, sc


def unpack(prob: CollapseProblem, z, sc) -> tuple[dict, np.ndarray, np.ndarray]:
    """z -> (physical shape parameters, prefactor(s), d phys / d z for the shape ones)."""
    phys = {p: prob.fixed[p] for p in SHAPE if p in prob.fixed}
    d = []
    for i, p in enumerate(prob.free):
        if p == "n":
            phys["n"] = z[i]
            d.append(1.0)
        elif p == "Pc":
            e = math.exp(z[i])
            phys["Pc"] = prob.Pmax * (1.0 + e)
            d.append(prob.Pmax * e)
        elif p == "B":
            phys["B"] = sc["B"] * math.exp(z[i])
            d.append(phys["B"])
        elif p == "sigma1":
            phys["sigma1"] = z[i] * prob.S
            d.append(prob.S)
    m = len(prob.free)
    if prob.L_free:
        L = sc["L"] + z[m:]
    else:
        L = np.atleast_1d(prob.fixed["ln_nu0"]).astype(float)
    return phys, L, np.array(d)


def prefactor_values(prob: CollapseProblem, L):
    """The prefactor as `predict` takes it: the per-load array, or the shared scalar."""
    return L if prob.per_load else float(L[0])


def model_values(prob: CollapseProblem, phys: dict, L) -> np.ndarray:
    """Model ln rate (divided by the load if the spec says so) at every point."""
    return predict(prob.P, prob.inv_K, prob.group, phys["n"], phys["sigma1"], phys["Pc"], phys["B"],
                   prefactor_values(prob, np.atleast_1d(L)))


def phys_jacobian(prob: CollapseProblem, phys: dict) -> np.ndarray:
    """d(weighted residual)/d(physical free parameters), columns in prob.names order."""
    cols, Lj = jacobian(prob.P, prob.inv_K, prob.group, prob.n_groups, phys["n"], phys["sigma1"],
                        phys["Pc"], phys["B"], prob.per_load)
    J = [cols[p] for p in prob.free]
    if prob.L_free:
        J.extend(Lj.T)
    return -np.array(J).T / prob.sigma[:, None]


def free_values(prob: CollapseProblem, phys: dict, L) -> np.ndarray:
    """The free parameters' physical values as one vector, in prob.names order."""
    v = [phys[p] for p in prob.free]
    if prob.L_free:
        v.extend(np.atleast_1d(L))
    return np.array(v, dtype=float)
