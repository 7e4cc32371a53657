"""`fit`: one collapse law fitted to a rate table, with errors, warnings and profiles.

The procedure (docs/physics.md, "Collapse fits") runs through one module per job:
`problem` (the points, weights and coordinates), `start` (per-load Arrhenius lines,
their crossing point, a profile over Pc), `solve` (global weighted least squares),
`uncertainty` (covariance, Wald and bootstrap intervals, profiles) and `result` (the
FitResult and its JSON).  AIC/BIC: see `result.information_criteria`; only fits of the
same points with the same weights are comparable (the division by the load moves each
point by a known constant and keeps them comparable).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import stats

from ..errors import InputError
from .data import RateTable
from .models import ModelSpec
from .problem import N_BOUNDS, SHAPE, free_values, model_values, prepare_problem
from .result import FitResult, finite_or_none, information_criteria
from .solve import global_fit
from .start import staged_start
from .uncertainty import SINGULAR_CONDITION, bootstrap_intervals, covariance, fit_profiles, wald_intervals


def fit(table: RateTable, spec: ModelSpec, *, bootstrap: int = 500, seed: int = 0, profiles: bool = True,
        profile_points: int = 21) -> FitResult:
    """Fit one collapse law; see the module docstring for the procedure."""
    if bootstrap < 0:
        raise InputError(f"--bootstrap {bootstrap}: the number of resamples must be >= 0")
    prob = prepare_problem(table, spec)
    st = staged_start(prob)
    phys, L, res = global_fit(prob, st["starts"])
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
    names = prob.names
    cv = covariance(prob, phys, s2)
    if cv.condition is not None and (not np.isfinite(cv.condition) or cv.condition > SINGULAR_CONDITION):
        warnings.append(f"the Jacobian is (nearly) singular (condition number {cv.condition:.3g}): some parameters "
                        "are not identifiable from these data; fix one of the correlated ones")
    stderr = dict(zip(names, cv.stderr))
    wald = wald_intervals(prob, free_values(prob, phys, L), cv.stderr)

    boot, n_failed = {}, 0
    if bootstrap and k:
        boot, n_failed = bootstrap_intervals(prob, phys, L, pred, wres, bootstrap, seed)
        if n_failed > 0.05 * bootstrap:
            warnings.append(f"{n_failed} of {bootstrap} bootstrap refits failed; the bootstrap interval is unreliable")

    values = {p: float(phys[p]) for p in SHAPE}
    values["ln_nu0"] = np.array(L, dtype=float) if prob.per_load else float(L[0])
    aic, bic = information_criteria(rss, chi2, N, k, prob.weighted)
    warnings.extend(_fit_warnings(prob, values, chi2, dof))

    fr = FitResult(
        spec=spec, data=table.describe(), names=names, values=values, stderr=stderr, cov=cv.cov, corr=cv.corr,
        wald=wald, boot=boot, n_boot=bootstrap if k else 0, n_boot_failed=n_failed, rss=rss, chi2=chi2,
        rms=math.sqrt(rss / N), n_points=N, k=k, aic=aic, bic=bic, weighted=prob.weighted, s2=s2,
        loads=prob.loads, P_ref=prob.P_ref, load_sign=table.load_sign, fixed=dict(prob.fixed),
        start=_floats(st["info"]["start"]), lines=st["info"]["lines"], profiles={}, converged=converged,
        message=str(message), warnings=warnings, residuals=raw, seed=seed)
    fr.derived = derived_quantities(table, fr)
    if profiles:
        fr.profiles = fit_profiles(prob, fr, phys, profile_points)
    return fr


def _fit_warnings(prob, values, chi2, dof) -> list[str]:
    """A misfit beyond the errors, and parameters that ran onto their bounds."""
    out = []
    if prob.weighted and dof > 0:
        pval = float(stats.chi2.sf(chi2, dof))
        if pval < 1e-3:
            out.append(f"chi2/dof = {chi2 / dof:.3g} (p = {pval:.2g}): the law does not describe the data within "
                       "their errors; the standard errors assume it does and are too small")
    if "Pc" in prob.free and values["Pc"] / prob.Pmax - 1 < 1e-6:
        out.append("Pc ran onto its bound (just above the largest load): the data do not locate Pc")
    if "sigma1" in prob.free and values["sigma1"] + float(np.min(prob.inv_K)) < 1e-6 * prob.S:
        out.append("sigma1 ran onto its bound -min(1/K) (the shifted barrier would vanish at the "
                   "noisiest point): the shift is not supported by these data")
    if "n" in prob.free and (values["n"] <= N_BOUNDS[0] * 1.001 or values["n"] >= N_BOUNDS[1] * 0.999):
        out.append(f"n ran onto its bound {N_BOUNDS}")
    return out


def _floats(d):
    return {k: (float(v) if isinstance(v, (int, float, np.floating)) else v) for k, v in d.items()}


def derived_quantities(table: RateTable, fr: FitResult) -> dict:
    """B against its physical value 2 U_b/(m tau_L), U_b and the paper's sigma from the fit, Pc of the geometry."""
    out = {}
    B, seB = fr.values["B"], fr.stderr.get("B")
    Bp = table.B_physical
    if Bp:
        out["B_physical"] = Bp
        out["B_over_physical"] = B / Bp
        out["B_over_physical_stderr"] = finite_or_none(seB / Bp) if seB is not None else None
    c = table.constants
    if "m" in c and "tau_L" in c:
        Ub = B * float(c["m"]) * float(c["tau_L"]) / 2.0
        out["U_b_fit_J"] = Ub
        out["sigma_J_s3_per_m2"] = fr.values["sigma1"] * Ub  # the paper's sigma = sigma1 U_b (fig. 6)
    if table.Pc_known:
        out["Pc_geometry"] = table.Pc_known * table.load_sign
    return out

