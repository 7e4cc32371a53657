"""Errors of a collapse fit: covariance and Wald intervals, bootstrap, chi^2 profiles.

docs/physics.md, "Collapse fits".  The covariance is (J^T J)^-1 times s^2, where
s^2 = 1 when the rates carry standard errors (weights 1/se^2 of ln rate, absolute) and
s^2 = RSS/(N - k) otherwise (then the error bars measure how well the law describes
the data, which for deterministic methods is model misfit, not noise).  Wald 95%
intervals use Student's t (N - k dof) or the normal quantile (absolute weights).
Bootstrap 95% intervals are percentile intervals of refits to resampled data: Gaussian
draws with the given standard errors (weighted) or resampled, centred and dof-rescaled
residuals (unweighted).  Profiles refit the rest at each fixed n or Pc.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np
from scipy import stats

from .problem import N_BOUNDS, PC_LOG_BOUNDS, SHAPE, CollapseProblem, free_values, model_values, phys_jacobian
from .solve import solve_collapse

CHI2_95_ONE_DOF = 3.841458820694124  # delta chi^2 of a 95% profile interval (chi^2 quantile, 1 dof)
SINGULAR_CONDITION = 1e12  # Jacobian condition number above which the fit is reported as not identifiable


class Covariance(NamedTuple):
    cov: np.ndarray  # of the free parameters, prob.names order
    stderr: np.ndarray
    corr: np.ndarray
    condition: float | None  # of the Jacobian; None without free parameters


def covariance(prob: CollapseProblem, phys: dict, s2: float) -> Covariance:
    """s^2 (J^T J)^-1 from the SVD of the weighted-residual Jacobian (a pseudo-inverse:
    directions with singular values below 1e-15 of the largest are dropped)."""
    J = phys_jacobian(prob, phys)
    cond = None
    if J.shape[1]:
        U, sv, Vt = np.linalg.svd(J, full_matrices=False)
        cond = sv[0] / sv[-1] if sv[-1] > 0 else np.inf
        inv_s = np.where(sv > sv[0] * 1e-15, 1.0 / np.where(sv > 0, sv, 1.0), 0.0)
        cov = (Vt.T * inv_s**2) @ Vt * s2
    else:
        cov = np.zeros((0, 0))
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se) if se.size else cov
    corr = np.where(np.isfinite(corr), corr, 0.0)
    return Covariance(cov, se, corr, cond)


def wald_intervals(prob: CollapseProblem, values: np.ndarray, se: np.ndarray) -> dict:
    """name -> 95% (lo, hi): normal quantile when weighted, else Student's t with N - k dof; Pc >= max|P|."""
    dof = len(prob.y) - prob.k
    q = stats.norm.ppf(0.975) if prob.weighted else stats.t.ppf(0.975, dof)
    wald = {nm: (values[i] - q * se[i], values[i] + q * se[i]) for i, nm in enumerate(prob.names)}
    if "Pc" in wald:  # Pc > max|P| by definition
        lo, hi = wald["Pc"]
        wald["Pc"] = (max(lo, prob.Pmax), hi)
    return wald


def bootstrap_intervals(prob: CollapseProblem, phys: dict, L, pred: np.ndarray, wres: np.ndarray,
                        resamples: int, seed: int) -> tuple[dict, int]:
    """(name -> 95% percentile interval, number of failed refits) of `resamples` refits
    started at the fit (phys, L) to pred + sigma * draw, draw Gaussian (weighted) or
    resampled centred residuals rescaled by sqrt(N / (N - k)) (unweighted)."""
    N = len(prob.y)
    boot, n_failed = {}, 0
    rng = np.random.default_rng(seed)
    e = wres - wres.mean()
    e = e * math.sqrt(N / (N - prob.k))
    samples = []
    for _ in range(resamples):
        draw = rng.standard_normal(N) if prob.weighted else rng.choice(e, N, replace=True)
        bp = prob.with_y(pred + prob.sigma * draw)
        try:
            with np.errstate(all="ignore"):
                ph, Lb, rb = solve_collapse(bp, phys, L)
            if rb is not None and rb.status <= 0:
                n_failed += 1
                continue
            samples.append(free_values(bp, ph, Lb))
        except (ValueError, FloatingPointError, np.linalg.LinAlgError):
            n_failed += 1
    if samples:
        S = np.array(samples)
        lo, hi = np.percentile(S, [2.5, 97.5], axis=0)
        boot = {nm: (float(lo[i]), float(hi[i])) for i, nm in enumerate(prob.names)}
    return boot, n_failed


def chi2_profile(prob: CollapseProblem, fr, name: str, points: int = 21, held_fixed: bool = False,
                 se: float | None = None) -> dict:
    """Profile of chi^2 over `name` (n or Pc) of the fit `fr`: refit the rest at each fixed value.

    delta = (RSS - RSS_min) / s^2 (chi^2 units); the profile 95% interval is where
    delta = 3.84.  For n the best Pc along the profile is reported and vice versa (they
    are strongly correlated, docs/physics.md "Collapse fits").  With held_fixed (Pc fixed
    in the fit) the grid spans +-4 `se` (Pc's standard error as if it were free) around
    the fixed value: the sensitivity of n to the assumed Pc; delta may then be negative
    (a better fit with another Pc) and no interval is reported.  A profile below the
    optimum appends a warning to fr.warnings.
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
                ph, L, _ = solve_collapse(sub, ph, L)
            chi2 = float(np.sum(((sub.y - model_values(sub, ph, L)) / sub.sigma) ** 2))
            results[i] = (chi2, ph[other])
    chi2s = np.array([r[0] for r in results])
    delta = (chi2s - fr.chi2) / fr.s2
    at = [float(r[1]) for r in results]
    sign = fr.load_sign if name == "Pc" else 1.0
    lo, hi = level_crossings(grid, delta, CHI2_95_ONE_DOF, v0)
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


def level_crossings(grid, delta, level, v0):
    """Where delta crosses `level` (linear interpolation): the last crossing below v0 and the
    first above it (None where there is none)."""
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


def pc_stderr_if_free(prob: CollapseProblem, phys: dict, s2: float) -> float:
    """Pc's standard error as if it were free, from J at the fixed-Pc optimum (0 if singular)."""
    fx = {k: v for k, v in prob.fixed.items() if k != "Pc"}
    pf = replace(prob, fixed=fx, free=[p for p in SHAPE if p not in fx])
    Jf = phys_jacobian(pf, phys)
    try:
        cf = np.linalg.pinv(Jf.T @ Jf) * s2
        return float(np.sqrt(max(cf[pf.free.index("Pc"), pf.free.index("Pc")], 0.0)))
    except np.linalg.LinAlgError:
        return 0.0


def fit_profiles(prob: CollapseProblem, fr, phys: dict, points: int) -> dict:
    """The profiles of a fit: over n and Pc where free; with Pc fixed and n free, how the
    fitted n depends on that choice (they are correlated) over +-4 standard errors of Pc."""
    out = {p: chi2_profile(prob, fr, p, points=points) for p in ("n", "Pc") if p in prob.free}
    if "Pc" in prob.fixed and "n" in prob.free:
        se_pc = pc_stderr_if_free(prob, phys, fr.s2)
        out["Pc"] = chi2_profile(prob, fr, "Pc", points=points, held_fixed=True, se=se_pc)
    return out
