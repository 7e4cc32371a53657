"""Collapse fits: staged start, global weighted least squares, errors, profiles, ranking.

Procedure (NOTES.md, "Collapse fits"):

1. per-load Arrhenius lines ln nu = a_i - b_i / K (weighted straight lines);
2. for the shifted law a_i = ln nu0 - sigma1 b_i: the lines' common crossing point at
   1/K = -sigma1 gives sigma1 and ln nu0 (a straight-line fit of a_i against b_i);
3. b_i = B (1 - P_i/Pc)^n: a profile over Pc (if free) of the straight line
   ln b_i = ln B + n ln(1 - P_i/Pc) gives Pc, n and B;
4. a global weighted least-squares fit of all points (scipy.optimize.least_squares,
   trust-region reflective, analytic Jacobian) in bounded, well-scaled coordinates:
   n; ln(Pc/max|P| - 1) (so Pc > max|P|); ln B; sigma1 / median(1/K); ln nu0.

Errors: covariance (J^T J)^-1 times s^2, where s^2 = 1 when the rates carry standard
errors (weights 1/se^2 of ln rate, absolute) and s^2 = RSS/(N - k) otherwise (then the
error bars measure how well the law describes the data, which for deterministic
methods is model misfit, not noise).  Wald 95% intervals use Student's t (N - k dof)
or the normal quantile (absolute weights).  Bootstrap 95% intervals are percentile
intervals of refits to resampled data: Gaussian draws with the given standard errors
(weighted) or resampled, centred and dof-rescaled residuals (unweighted).  The reported
ci_low/ci_high are the bootstrap ones when resamples > 0, else Wald.

AIC/BIC: weighted, AIC = chi^2 + 2k and BIC = chi^2 + k ln N; unweighted (variance
estimated, counted as a parameter), AIC = N ln(RSS/N) + 2(k+1), BIC = N ln(RSS/N) +
(k+1) ln N.  Only fits of the same points with the same weights are comparable; the
division by the load moves each point by a known constant and keeps them comparable.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import optimize, stats

from ..errors import InputError
from .data import RateTable
from .models import UNITS, ModelSpec, abscissa, jacobian, predict

SHAPE = ("n", "sigma1", "Pc", "B")
N_BOUNDS = (0.05, 20.0)
PC_LOG_BOUNDS = (math.log(1e-9), math.log(1e4))  # ln(Pc/max|P| - 1)
TOL = 1e-13


# ----------------------------------------------------------------------------------
@dataclass
class Problem:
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

    def with_y(self, y) -> "Problem":
        return replace(self, y=y)

    def with_fixed(self, extra: dict) -> "Problem":
        fixed = dict(self.fixed)
        fixed.update(extra)
        return replace(self, fixed=fixed, free=[p for p in self.free if p not in extra])


def prepare(table: RateTable, spec: ModelSpec) -> Problem:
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
    prob = Problem(table, spec, P, inv_K, y, sigma, weighted, group, loads, float(P_ref), fixed, free,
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

def _pack(prob: Problem, phys: dict, L) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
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


def _unpack(prob: Problem, z, sc) -> tuple[dict, np.ndarray, np.ndarray]:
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


def _Lvec(prob, L):
    return L if prob.per_load else float(L[0])


def model_values(prob: Problem, phys: dict, L) -> np.ndarray:
    return predict(prob.P, prob.inv_K, prob.group, phys["n"], phys["sigma1"], phys["Pc"], phys["B"],
                   _Lvec(prob, np.atleast_1d(L)))


def phys_jacobian(prob: Problem, phys: dict) -> np.ndarray:
    """d(weighted residual)/d(physical free parameters), columns in prob.names order."""
    cols, Lj = jacobian(prob.P, prob.inv_K, prob.group, prob.n_groups, phys["n"], phys["sigma1"],
                        phys["Pc"], phys["B"], prob.per_load)
    J = [cols[p] for p in prob.free]
    if prob.L_free:
        J.extend(Lj.T)
    return -np.array(J).T / prob.sigma[:, None]


def _solve(prob: Problem, phys0: dict, L0) -> tuple[dict, np.ndarray, object]:
    z0, lo, hi, sc = _pack(prob, phys0, L0)

    def fun(z):
        phys, L, _ = _unpack(prob, z, sc)
        return (prob.y - model_values(prob, phys, L)) / prob.sigma

    def jac(z):
        phys, L, d = _unpack(prob, z, sc)
        J = phys_jacobian(prob, phys)
        m = len(prob.free)
        J[:, :m] *= d
        return J

    if z0.size == 0:
        phys, L, _ = _unpack(prob, z0, sc)
        return phys, L, None
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        res = optimize.least_squares(fun, z0, jac=jac, bounds=(lo, hi), method="trf", x_scale=1.0,
                                     ftol=TOL, xtol=TOL, gtol=TOL, max_nfev=500)
    phys, L, _ = _unpack(prob, res.x, sc)
    return phys, L, res


def _linear_B_L(prob: Problem, n, Pc, sigma1):
    """Best B (if free) and prefactor(s) for fixed shape (n, Pc, sigma1): linear LSQ."""
    X = abscissa(prob.P, prob.inv_K, n, Pc, sigma1)
    cols = []
    if "B" not in prob.fixed:
        cols.append(-X)
    if prob.per_load:
        G = np.zeros((prob.P.size, prob.n_groups))
        G[np.arange(prob.P.size), prob.group] = 1.0
        cols.extend(G.T)
    elif "ln_nu0" not in prob.fixed:
        cols.append(np.ones_like(X))
    yy = prob.y.copy()
    if "B" in prob.fixed:
        yy = yy + prob.fixed["B"] * X
    if "ln_nu0" in prob.fixed and not prob.per_load:
        yy = yy - prob.fixed["ln_nu0"]
    A = np.array(cols).T / prob.sigma[:, None]
    coef, *_ = np.linalg.lstsq(A, yy / prob.sigma, rcond=None)
    i = 0
    if "B" in prob.fixed:
        B = prob.fixed["B"]
    else:
        B, i = float(coef[0]), 1
    if prob.per_load:
        L = coef[i:]
    elif "ln_nu0" in prob.fixed:
        L = np.array([prob.fixed["ln_nu0"]])
    else:
        L = coef[i:i + 1]
    return B, np.atleast_1d(L)


# ----------------------------------------------------------------------------------
# staged start

def arrhenius_lines(prob: Problem) -> list[dict]:
    """Weighted straight line ln nu = a - b/K at each load (the first stage)."""
    out = []
    for g in range(prob.n_groups):
        m = prob.group == g
        x, y, w = prob.inv_K[m], prob.y[m], 1.0 / prob.sigma[m] ** 2
        line = {"load": float(prob.loads[g]), "n_points": int(m.sum()), "intercept": None, "slope": None,
                "intercept_stderr": None, "slope_stderr": None, "Sxx": 0.0}
        if np.unique(x).size >= 2:
            W = w.sum()
            xb, yb = (w * x).sum() / W, (w * y).sum() / W
            Sxx = (w * (x - xb) ** 2).sum()
            b = -(w * (x - xb) * (y - yb)).sum() / Sxx
            a = yb + b * xb
            r = y - (a - b * x)
            s2 = 1.0 if prob.weighted else ((w * r * r).sum() / (m.sum() - 2) if m.sum() > 2 else np.nan)
            line.update(intercept=float(a), slope=float(b), Sxx=float(Sxx),
                        slope_stderr=float(math.sqrt(s2 / Sxx)) if np.isfinite(s2) else None,
                        intercept_stderr=float(math.sqrt(s2 * (1 / W + xb * xb / Sxx))) if np.isfinite(s2) else None)
        out.append(line)
    return out


def staged_start(prob: Problem) -> dict:
    """Start values from the per-load lines, their crossing point and a profile over Pc."""
    lines = arrhenius_lines(prob)
    fx = prob.fixed
    good = [ln for ln in lines if ln["slope"] is not None]
    info = {"lines": lines}
    # crossing point -> sigma1
    sigma1 = fx.get("sigma1", None)
    if sigma1 is None:
        if len(good) >= 2:
            a = np.array([ln["intercept"] for ln in good])
            b = np.array([ln["slope"] for ln in good])
            if np.ptp(b) > 0:
                slope, c = np.polyfit(b, a, 1)
                sigma1 = -slope
                info["crossing_point"] = {"inv_K": float(slope), "ln_rate": float(c)}
        if sigma1 is None:
            sigma1 = 0.0
        sigma1 = float(np.clip(sigma1, -0.9 * prob.inv_K.min(), 1e6 * prob.S))
    # slopes -> n, Pc, B
    n = fx.get("n", None)
    Pc = fx.get("Pc", None)
    pos = [ln for ln in good if ln["slope"] > 0]
    candidates = []
    if len(pos) >= 2 and not (n is None and Pc is None and len(pos) < 3):
        Pl = np.array([ln["load"] for ln in pos])
        lb = np.log([ln["slope"] for ln in pos])
        wts = np.array([ln["slope"] ** 2 * ln["Sxx"] for ln in pos])
        wts = wts / wts.max()

        def line_fit(Pc_try):
            lphi = np.log(1.0 - Pl / Pc_try)
            if n is None and "B" not in fx:
                A = np.stack([np.ones_like(lphi), lphi], 1)
                coef = np.linalg.lstsq(A * np.sqrt(wts)[:, None], lb * np.sqrt(wts), rcond=None)[0]
                lB, nn = coef
            elif n is None:
                lB = math.log(fx["B"])
                nn = float(np.sum(wts * lphi * (lb - lB)) / max(np.sum(wts * lphi**2), 1e-300))
            else:
                nn = n
                lB = float(np.sum(wts * (lb - nn * lphi)) / wts.sum()) if "B" not in fx else math.log(fx["B"])
            rss = float(np.sum(wts * (lb - lB - nn * lphi) ** 2))
            return rss, float(np.clip(nn, N_BOUNDS[0] * 1.01, N_BOUNDS[1] * 0.99)), float(math.exp(lB))

        if Pc is None:
            grid = prob.Pmax * (1.0 + np.geomspace(1e-4, 1e2, 121))
            prof = np.array([line_fit(pc)[0] for pc in grid])
            order = np.argsort(prof)
            picks = [grid[i] for i in order[:1]]
            # also a few distinct local candidates along the (n, Pc) valley
            for i in order[1:]:
                zi = math.log(grid[i] / prob.Pmax - 1.0)
                if all(abs(zi - math.log(p / prob.Pmax - 1.0)) > 1.0 for p in picks):
                    picks.append(grid[i])
                if len(picks) >= 3:
                    break
            info["Pc_profile"] = {"Pc": grid.tolist(), "rss": prof.tolist()}
            for pc in picks:
                _, nn, B = line_fit(pc)
                candidates.append((nn, pc, B))
        else:
            _, nn, B = line_fit(Pc)
            candidates.append((nn, Pc, B))
    if not candidates:
        nn = n if n is not None else 1.5
        for pc in ([Pc] if Pc is not None else [prob.Pmax * f for f in (1.2, 1.5, 3.0)]):
            candidates.append((nn, pc, None))
    starts = []
    for nn, pc, B in candidates:
        B_lin, L = _linear_B_L(prob, nn, pc, sigma1)
        B = fx.get("B", B_lin if B_lin > 0 else (B if B else 1.0 / prob.S))
        if "B" not in fx and B_lin <= 0:
            B = B if B and B > 0 else 1.0 / prob.S
        starts.append(({"n": nn, "Pc": pc, "B": float(B), "sigma1": sigma1}, L))
    info["starts"] = [dict(s[0]) for s in starts]
    info["start"] = starts[0][0]
    return {"info": info, "starts": starts}


# ----------------------------------------------------------------------------------
@dataclass
class FitResult:
    spec: ModelSpec
    data: dict
    names: list
    values: dict  # physical, every parameter of SHAPE plus ln_nu0 (float or per-load array)
    stderr: dict
    cov: np.ndarray
    corr: np.ndarray
    wald: dict  # name -> (lo, hi)
    boot: dict  # name -> (lo, hi), empty without bootstrap
    n_boot: int
    n_boot_failed: int
    rss: float
    chi2: float
    rms: float
    n_points: int
    k: int
    aic: float
    bic: float
    weighted: bool
    s2: float
    loads: np.ndarray
    P_ref: float
    load_sign: float
    fixed: dict
    start: dict
    lines: list
    profiles: dict
    converged: bool
    message: str
    warnings: list = field(default_factory=list)
    derived: dict = field(default_factory=dict)
    residuals: np.ndarray | None = None
    seed: int = 0

    # --------------------------------------------------------------------------
    def interval(self, name):
        if name in self.boot:
            return self.boot[name]
        return self.wald.get(name, (None, None))

    def _param(self, name, value, se, lo, hi, fixed, sign=1.0):
        if sign < 0:
            value, lo, hi = -value, (None if hi is None else -hi), (None if lo is None else -lo)
        unit = UNITS[name.split("[")[0]]
        if name.startswith("ln_nu0"):
            unit = f"ln({self.data.get('rate_units', 'rate units')})"
        return {"value": _f(value), "stderr": _f(se), "ci_low": _f(lo), "ci_high": _f(hi), "fixed": bool(fixed),
                "unit": unit}

    def parameter_table(self) -> dict:
        out = {}
        for p in ("n", "sigma1", "Pc", "B"):
            fixed = p in self.fixed
            lo, hi = (None, None) if fixed else self.interval(p)
            out[p] = self._param(p, self.values[p], None if fixed else self.stderr.get(p), lo, hi, fixed,
                                 sign=self.load_sign if p == "Pc" else 1.0)
        if self.spec.prefactor == "shared":
            fixed = "ln_nu0" in self.fixed
            lo, hi = (None, None) if fixed else self.interval("ln_nu0")
            out["ln_nu0"] = self._param("ln_nu0", float(self.values["ln_nu0"]), None if fixed else
                                        self.stderr.get("ln_nu0"), lo, hi, fixed)
        else:
            out["ln_nu0"] = None
        return out

    def per_load_table(self) -> list | None:
        if self.spec.prefactor != "per-load":
            return None
        out = []
        for i, L in enumerate(self.values["ln_nu0"]):
            name = f"ln_nu0[{i}]"
            lo, hi = self.interval(name)
            d = self._param("ln_nu0", float(L), self.stderr.get(name), lo, hi, False)
            d["load"] = float(self.loads[i] * self.load_sign)
            out.append(d)
        return out

    def to_dict(self) -> dict:
        """JSON-ready: every non-finite number becomes None, numpy scalars become Python ones."""
        return _clean(self._dict())

    def _dict(self) -> dict:
        names = self.names
        return {
            "model": self.spec.model,
            "variant": self.spec.label,
            "equation": self.spec.equation,
            "prefactor": self.spec.prefactor,
            "divide_by_load": self.spec.divide_by_load,
            "P_ref": self.P_ref if self.spec.divide_by_load else None,
            "parameters": self.parameter_table(),
            "ln_nu0_per_load": self.per_load_table(),
            "correlation": {"names": names, "matrix": [[_f(v) for v in row] for row in self.corr]},
            "rms": _f(self.rms),
            "rss": _f(self.rss),
            "chi2": _f(self.chi2) if self.weighted else None,
            "dof": self.n_points - self.k,
            "n_points": self.n_points,
            "n_parameters": self.k,
            "aic": _f(self.aic),
            "bic": _f(self.bic),
            "weights": "1/stderr(ln rate)^2, absolute" if self.weighted else "none (errors scaled by the residual scatter)",
            "interval": (f"bootstrap percentile, {self.n_boot} resamples (seed {self.seed})" if self.n_boot
                         else "Wald (covariance), no bootstrap"),
            "bootstrap_failed": self.n_boot_failed,
            "wald_interval": {k: [_f(a), _f(b)] for k, (a, b) in self.wald.items()},
            "profiles": self.profiles,
            "start": {k: (v * self.load_sign if k == "Pc" else v) for k, v in self.start.items()},
            "arrhenius_lines": [dict(ln, load=ln["load"] * self.load_sign) for ln in self.lines],
            "derived": self.derived,
            "data": self.data,
            "converged": self.converged,
            "message": self.message,
            "warnings": self.warnings,
        }


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_clean(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def _f(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _aic_bic(rss, chi2, N, k, weighted):
    if weighted:
        return chi2 + 2 * k, chi2 + k * math.log(N)
    ll = N * math.log(max(rss / N, 1e-300))
    return ll + 2 * (k + 1), ll + (k + 1) * math.log(N)


def _global(prob: Problem, starts) -> tuple[dict, np.ndarray, object]:
    best = None
    for phys0, L0 in starts:
        phys, L, res = _solve(prob, phys0, L0)
        cost = float(np.sum(((prob.y - model_values(prob, phys, L)) / prob.sigma) ** 2))
        if best is None or cost < best[0] - 1e-12 * max(cost, 1e-300):
            best = (cost, phys, L, res)
    return best[1], best[2], best[3]


def _values_vector(prob, phys, L):
    v = [phys[p] for p in prob.free]
    if prob.L_free:
        v.extend(np.atleast_1d(L))
    return np.array(v, dtype=float)


def fit(table: RateTable, spec: ModelSpec, *, bootstrap: int = 500, seed: int = 0, profiles: bool = True,
        profile_points: int = 21) -> FitResult:
    """Fit one collapse law; see the module docstring for the procedure."""
    if bootstrap < 0:
        raise InputError(f"--bootstrap {bootstrap}: the number of resamples must be >= 0")
    prob = prepare(table, spec)
    st = staged_start(prob)
    phys, L, res = _global(prob, st["starts"])
    warnings = []
    converged = res is None or res.status > 0
    message = "no free parameters" if res is None else res.message
    if not converged:
        warnings.append(f"least_squares did not converge: {message}")
    pred = model_values(prob, phys, L)
    raw = prob.y - pred
    wres = raw / prob.sigma
    chi2 = float(np.sum(wres**2))
    N, k = len(prob.y), prob.k
    dof = N - k
    rss = float(np.sum(raw**2))
    s2 = 1.0 if prob.weighted else chi2 / dof
    J = phys_jacobian(prob, phys)
    names = prob.names
    if J.shape[1]:
        U, sv, Vt = np.linalg.svd(J, full_matrices=False)
        cond = sv[0] / sv[-1] if sv[-1] > 0 else np.inf
        if not np.isfinite(cond) or cond > 1e12:
            warnings.append(f"the Jacobian is (nearly) singular (condition number {cond:.3g}): some parameters "
                            "are not identifiable from these data; fix one of the correlated ones")
        inv_s = np.where(sv > sv[0] * 1e-15, 1.0 / np.where(sv > 0, sv, 1.0), 0.0)
        cov = (Vt.T * inv_s**2) @ Vt * s2
    else:
        cov = np.zeros((0, 0))
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se) if se.size else cov
    corr = np.where(np.isfinite(corr), corr, 0.0)
    q = stats.norm.ppf(0.975) if prob.weighted else stats.t.ppf(0.975, dof)
    vec = _values_vector(prob, phys, L)
    stderr = dict(zip(names, se))
    wald = {nm: (vec[i] - q * se[i], vec[i] + q * se[i]) for i, nm in enumerate(names)}
    if "Pc" in wald:  # Pc > max|P| by definition
        lo, hi = wald["Pc"]
        wald["Pc"] = (max(lo, prob.Pmax), hi)

    # bootstrap
    boot, n_failed = {}, 0
    if bootstrap and k:
        rng = np.random.default_rng(seed)
        e = wres - wres.mean()
        e = e * math.sqrt(N / dof)
        samples = []
        for _ in range(bootstrap):
            draw = rng.standard_normal(N) if prob.weighted else rng.choice(e, N, replace=True)
            bp = prob.with_y(pred + prob.sigma * draw)
            try:
                with np.errstate(all="ignore"):
                    ph, Lb, rb = _solve(bp, phys, L)
                if rb is not None and rb.status <= 0:
                    n_failed += 1
                    continue
                samples.append(_values_vector(bp, ph, Lb))
            except (ValueError, FloatingPointError, np.linalg.LinAlgError):
                n_failed += 1
        if samples:
            S = np.array(samples)
            lo, hi = np.percentile(S, [2.5, 97.5], axis=0)
            boot = {nm: (float(lo[i]), float(hi[i])) for i, nm in enumerate(names)}
        if n_failed > 0.05 * bootstrap:
            warnings.append(f"{n_failed} of {bootstrap} bootstrap refits failed; the bootstrap interval is unreliable")

    values = {p: float(phys[p]) for p in SHAPE}
    values["ln_nu0"] = np.array(L, dtype=float) if prob.per_load else float(L[0])
    aic, bic = _aic_bic(rss, chi2, N, k, prob.weighted)
    if prob.weighted and dof > 0:
        pval = float(stats.chi2.sf(chi2, dof))
        if pval < 1e-3:
            warnings.append(f"chi2/dof = {chi2 / dof:.3g} (p = {pval:.2g}): the law does not describe the data within "
                            "their errors; the standard errors assume it does and are too small")
    if "Pc" in prob.free and values["Pc"] / prob.Pmax - 1 < 1e-6:
        warnings.append("Pc ran onto its bound (just above the largest load): the data do not locate Pc")
    if "sigma1" in prob.free and values["sigma1"] + float(np.min(prob.inv_K)) < 1e-6 * prob.S:
        warnings.append("sigma1 ran onto its bound -min(1/K) (the shifted barrier would vanish at the "
                        "noisiest point): the shift is not supported by these data")
    if "n" in prob.free and (values["n"] <= N_BOUNDS[0] * 1.001 or values["n"] >= N_BOUNDS[1] * 0.999):
        warnings.append(f"n ran onto its bound {N_BOUNDS}")

    fr = FitResult(
        spec=spec, data=table.describe(), names=names, values=values, stderr=stderr, cov=cov, corr=corr,
        wald=wald, boot=boot, n_boot=bootstrap if k else 0, n_boot_failed=n_failed, rss=rss, chi2=chi2,
        rms=math.sqrt(rss / N), n_points=N, k=k, aic=aic, bic=bic, weighted=prob.weighted, s2=s2,
        loads=prob.loads, P_ref=prob.P_ref, load_sign=table.load_sign, fixed=dict(prob.fixed),
        start=_jsonable(st["info"]["start"]), lines=st["info"]["lines"], profiles={}, converged=converged,
        message=str(message), warnings=warnings, residuals=raw, seed=seed)
    fr.derived = _derived(table, fr)
    if profiles:
        fr.profiles = {p: profile(prob, fr, p, points=profile_points) for p in ("n", "Pc") if p in prob.free}
        if "Pc" in prob.fixed and "n" in prob.free:
            # Pc held fixed: show how the fitted n depends on that choice (they are correlated)
            # grid: +-4 standard errors of Pc as if it were free (J at the fixed-Pc optimum)
            fx = {k: v for k, v in prob.fixed.items() if k != "Pc"}
            pf = replace(prob, fixed=fx, free=[p for p in SHAPE if p not in fx])
            Jf = phys_jacobian(pf, phys)
            try:
                cf = np.linalg.pinv(Jf.T @ Jf) * s2
                se_pc = float(np.sqrt(max(cf[pf.free.index("Pc"), pf.free.index("Pc")], 0.0)))
            except np.linalg.LinAlgError:
                se_pc = 0.0
            fr.profiles["Pc"] = profile(prob, fr, "Pc", points=profile_points, held_fixed=True, se=se_pc)
    return fr


def _jsonable(d):
    return {k: (float(v) if isinstance(v, (int, float, np.floating)) else v) for k, v in d.items()}


def _derived(table: RateTable, fr: FitResult) -> dict:
    out = {}
    B, seB = fr.values["B"], fr.stderr.get("B")
    Bp = table.B_physical
    if Bp:
        out["B_physical"] = Bp
        out["B_over_physical"] = B / Bp
        out["B_over_physical_stderr"] = _f(seB / Bp) if seB is not None else None
    c = table.constants
    if "m" in c and "tau_L" in c:
        Ub = B * float(c["m"]) * float(c["tau_L"]) / 2.0
        out["U_b_fit_J"] = Ub
        out["sigma_J_s3_per_m2"] = fr.values["sigma1"] * Ub  # the paper's sigma = sigma1 U_b (fig. 6)
    if table.Pc_known:
        out["Pc_geometry"] = table.Pc_known * table.load_sign
    return out


# ----------------------------------------------------------------------------------
def profile(prob: Problem, fr: FitResult, name: str, points: int = 21, held_fixed: bool = False,
            se: float | None = None) -> dict:
    """Profile of chi^2 over `name` (n or Pc): refit the rest at each fixed value.

    delta = (RSS - RSS_min) / s^2 (chi^2 units); the profile 95% interval is where
    delta = 3.84.  For n the best Pc along the profile is reported and vice versa (they
    are strongly correlated, NOTES.md).  With held_fixed (Pc fixed in the fit) the grid
    spans +-4 `se` (Pc's standard error as if it were free) around the fixed value: the
    sensitivity of n to the assumed Pc; delta may then be negative (a better fit with
    another Pc) and no interval is reported.
    """
    v0 = fr.values[name]
    se = (se if se is not None else fr.stderr.get(name)) or 0.0
    if name == "Pc":
        z0 = math.log(v0 / prob.Pmax - 1.0)
        dz = se / (v0 - prob.Pmax) if se > 0 else 0.5
        dz = min(max(dz, 1e-4), 3.0)
        zs = z0 + np.linspace(-4, 4, points) * dz
        zs = zs[(zs > PC_LOG_BOUNDS[0]) & (zs < PC_LOG_BOUNDS[1])]
        grid = prob.Pmax * (1.0 + np.exp(zs))
    else:
        d = se if se > 0 else 0.05 * v0
        grid = v0 + np.linspace(-4, 4, points) * d
        grid = grid[(grid > N_BOUNDS[0]) & (grid < N_BOUNDS[1])]
    other = {"n": "Pc", "Pc": "n"}[name]
    delta, at = [], []
    phys0 = dict(fr.values)
    L0 = np.atleast_1d(fr.values["ln_nu0"])
    centre = int(np.argmin(np.abs(grid - v0)))
    results = [None] * grid.size
    for order in (range(centre, grid.size), range(centre - 1, -1, -1)):
        ph, L = dict(phys0), L0
        for i in order:
            sub = prob.with_fixed({name: float(grid[i])})
            ph = dict(ph)
            ph[name] = float(grid[i])
            if sub.k == 0:
                raise RuntimeError("profile: nothing left to fit")
            with np.errstate(all="ignore"):
                ph, L, _ = _solve(sub, ph, L)
            chi2 = float(np.sum(((sub.y - model_values(sub, ph, L)) / sub.sigma) ** 2))
            results[i] = (chi2, ph[other])
    chi2s = np.array([r[0] for r in results])
    delta = (chi2s - fr.chi2) / fr.s2
    at = [float(r[1]) for r in results]
    sign = fr.load_sign if name == "Pc" else 1.0
    lo, hi = _crossings(grid, delta, 3.841458820694124, v0)
    out = {"values": [float(g * sign) for g in grid], "delta_chi2": [float(d) for d in delta],
           f"{other}_at": [float(a * (fr.load_sign if other == "Pc" else 1.0)) for a in at],
           "ci_low": None, "ci_high": None, "held_fixed": held_fixed}
    if held_fixed:
        return out
    if lo is not None or hi is not None:
        lo_s = None if lo is None else lo * sign
        hi_s = None if hi is None else hi * sign
        out["ci_low"], out["ci_high"] = (hi_s, lo_s) if sign < 0 else (lo_s, hi_s)
    if np.min(delta) < -1e-6 * max(1.0, fr.chi2 / fr.s2):
        fr.warnings.append(f"the profile over {name} found a better fit than the global optimum "
                           f"(delta chi2 = {np.min(delta):.3g}); the fit may sit in a local minimum")
    return out


def _crossings(grid, delta, level, v0):
    lo = hi = None
    for i in range(len(grid) - 1):
        a, b = delta[i], delta[i + 1]
        if (a - level) * (b - level) <= 0 and a != b:
            x = grid[i] + (level - a) * (grid[i + 1] - grid[i]) / (b - a)
            if x < v0:
                lo = x
            elif hi is None:
                hi = x
    return lo, hi


# ----------------------------------------------------------------------------------
def standard_variants(prefactor: str, fixed: dict) -> list[ModelSpec]:
    """The --compare set: n free / 1.5 / 2; with and without shift; with and without division."""
    base = {k: v for k, v in fixed.items() if k != "n"}
    out = []
    for model in ("barrier", "shifted"):
        for divide in (False, True):
            if prefactor == "per-load" and (divide or model == "shifted"):
                continue
            for n in (None, 1.5, 2.0):
                fx = dict(base)
                if model == "barrier":
                    fx.pop("sigma1", None)
                if n is not None:
                    fx["n"] = n
                out.append(ModelSpec(model, prefactor, divide, fx))
    return out


def compare(table: RateTable, specs, *, bootstrap: int = 0, seed: int = 0) -> list[dict]:
    """Fit each variant; rank by AIC (delta AIC, Akaike weights, BIC beside)."""
    rows = []
    for spec in specs:
        try:
            fr = fit(table, spec, bootstrap=bootstrap, seed=seed, profiles=False)
            rows.append({"spec": spec, "fit": fr, "error": None})
        except InputError as exc:
            rows.append({"spec": spec, "fit": None, "error": str(exc)})
    ok = [r for r in rows if r["fit"] is not None]
    if ok:
        amin = min(r["fit"].aic for r in ok)
        bmin = min(r["fit"].bic for r in ok)
        w = np.array([math.exp(-0.5 * (r["fit"].aic - amin)) for r in ok])
        w = w / w.sum()
        for r, wi in zip(ok, w):
            r["delta_aic"] = r["fit"].aic - amin
            r["delta_bic"] = r["fit"].bic - bmin
            r["akaike_weight"] = float(wi)
    ok.sort(key=lambda r: r["fit"].aic)
    for i, r in enumerate(ok):
        r["rank"] = i + 1
    return ok + [r for r in rows if r["fit"] is None]
