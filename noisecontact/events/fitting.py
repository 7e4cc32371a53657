"""Maximum-likelihood fits of a rate law to events (docs/events.md, "Fitting").

The free parameters are mapped to unbounded coordinates (ln G; logit(n / 20); ln(Pc/P_max - 1),
so Pc stays above every observed load; ln(s + w_min), so every barrier stays positive),
ln k0 is profiled analytically (likelihood.profiled_nll), and the minimum of -ln L is
found by Nelder-Mead from the best few points of a small grid of starts, restarted
once from its own optimum.  The covariance is the inverse of the observed information
(the Hessian of -ln L by central differences in the unbounded coordinates, carried to
the natural ones by the delta method).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize

from .likelihood import Prepared, nll, profiled_nll
from .models import N_MAX, EventModel

_TRANSFORMED = ("delta_G_over_kT", "n", "Pc", "s")


@dataclass
class Optimum:
    values: dict  # every natural parameter (ln_k0 included)
    nll: float
    converged: bool
    n_evaluations: int


def _to_x(name, v, prep):
    if name == "ln_k0":
        return v
    if name == "delta_G_over_kT":
        return math.log(v)
    if name == "n":  # n in (0, N_MAX): logistic
        q = min(max(v / N_MAX, 1e-300), 1.0 - 1e-16)
        return math.log(q) - math.log1p(-q)
    if name == "Pc":
        return math.log(max(v / prep.P_max - 1.0, 1e-300))
    if name == "s":
        return math.log(max(v + float(np.min(prep.w)), 1e-300))
    raise KeyError(name)


def _from_x(name, x, prep):
    x = float(np.clip(x, -700.0, 700.0))
    if name == "ln_k0":
        return x
    if name == "delta_G_over_kT":
        return math.exp(x)
    if name == "n":
        return N_MAX / (1.0 + math.exp(-x))
    if name == "Pc":
        return prep.P_max * (1.0 + math.exp(x))
    if name == "s":
        return math.exp(x) - float(np.min(prep.w))
    raise KeyError(name)


def _objective(prep, model: EventModel, names):
    """f(x) = -ln L over the free `names` (ln k0 profiled unless it is among them or fixed)."""
    profiled = "ln_k0" not in model.fixed and "ln_k0" not in names

    def f(x):
        p = model.full({nm: _from_x(nm, xi, prep) for nm, xi in zip(names, x)})
        if profiled:
            return profiled_nll(prep, p, model.c)[0]
        return nll(prep, p, model.c)

    return f


def _complete(prep, model, values):
    """The natural parameters with ln k0 (its analytic optimum when it is free)."""
    p = model.full(values)
    if "ln_k0" not in p:
        val, L = profiled_nll(prep, p, model.c)
        p["ln_k0"] = L
    return p


def _starts(prep, model, names):
    grids = {"delta_G_over_kT": (1.0, 4.0, 15.0, 50.0, 150.0), "n": (1.1, 1.5, 2.2, 3.5),
             "Pc": tuple(prep.P_max * f for f in (1.01, 1.1, 1.5, 3.0)), "s": (0.0, 1.0)}
    axes = [grids[nm] for nm in names]
    return [dict(zip(names, combo)) for combo in itertools.product(*axes)]


def maximise(prep: Prepared, model: EventModel, start: dict | None = None, n_best: int = 3) -> Optimum:
    """The maximum-likelihood parameters of `model` for the prepared data."""
    names = [nm for nm in model.free if nm != "ln_k0"]
    f = _objective(prep, model, names)
    if not names:
        p = _complete(prep, model, {})
        v = nll(prep, p, model.c) if "ln_k0" in model.fixed else profiled_nll(prep, p, model.c)[0]
        return Optimum(p, float(v), bool(np.isfinite(v)), 1)
    if start is not None:
        c0 = {nm: start[nm] for nm in names}
        if "Pc" in c0 and not c0["Pc"] > prep.P_max:  # a resample ruptured above the warm start's Pc
            c0["Pc"] = prep.P_max * 1.01
        cands = [c0]
    else:
        grid = _starts(prep, model, names)
        vals = [f([_to_x(nm, c[nm], prep) for nm in names]) for c in grid]
        order = np.argsort(vals)[:n_best]
        cands = [grid[i] for i in order if np.isfinite(vals[i])]
        if not cands:
            return Optimum(_complete(prep, model, grid[0]), math.inf, False, len(grid))
    best, evals = None, 0
    warm = start is not None
    if warm:  # near the optimum already (a profile point, a bootstrap refit): quasi-Newton
        x0 = np.array([_to_x(nm, cands[0][nm], prep) for nm in names])
        r = _quasi_newton(f, x0)
        if r is not None:
            values = {nm: _from_x(nm, xi, prep) for nm, xi in zip(names, r.x)}
            return Optimum(_complete(prep, model, values), float(r.fun), True, int(r.nfev))
    opts = {"xatol": 1e-7, "fatol": 1e-9, "maxiter": 400 * len(names), "maxfev": 800 * len(names)}
    for c in cands:
        x0 = np.array([_to_x(nm, c[nm], prep) for nm in names])
        r = optimize.minimize(f, x0, method="Nelder-Mead",
                              options=dict(opts, initial_simplex=_simplex(x0, 0.05 if warm else 0.3)))
        evals += r.nfev
        if not warm or len(names) > 1:  # restart once from the optimum (a collapsed simplex)
            r2 = optimize.minimize(f, r.x, method="Nelder-Mead", options=dict(opts, initial_simplex=_simplex(r.x, 0.02)))
            evals += r2.nfev
            if r2.fun <= r.fun:
                r = r2
        if best is None or r.fun < best.fun:
            best = r
    values = {nm: _from_x(nm, xi, prep) for nm, xi in zip(names, best.x)}
    return Optimum(_complete(prep, model, values), float(best.fun), bool(np.isfinite(best.fun)), evals)


def _quasi_newton(f, x0):
    """BFGS from a warm start x0 (central-difference gradients; -ln L is smooth in the
    unbounded coordinates): the optimum in ~10 iterations of 2k + 1 evaluations, against
    the ~100-300 of Nelder-Mead.  None when it does not converge cleanly (the caller then
    runs Nelder-Mead, as before): a non-finite value, or a gradient left above gtol."""
    f0 = f(x0)
    if not np.isfinite(f0):
        return None
    h = 1e-6

    def grad(x):
        g = np.empty(x.size)
        for i in range(x.size):
            e = np.zeros(x.size)
            e[i] = h
            g[i] = (f(x + e) - f(x - e)) / (2.0 * h)
        return g

    with np.errstate(all="ignore"):
        try:
            r = optimize.minimize(f, x0, jac=grad, method="BFGS", options={"gtol": 1e-5, "maxiter": 200})
        except (ValueError, FloatingPointError):
            return None
    if not (np.isfinite(r.fun) and r.fun <= f0 and np.all(np.isfinite(r.x))):
        return None
    if r.status not in (0, 2) or np.max(np.abs(grad(r.x))) > 1e-3:  # 2: precision loss at the optimum
        return None
    r.nfev = int(r.nfev + r.njev * 2 * x0.size + 2 * x0.size)
    return r


def _simplex(x0, step=0.3):
    k = x0.size
    out = np.tile(x0, (k + 1, 1))
    for i in range(k):
        out[i + 1, i] += step
    return out


def event_covariance(prep: Prepared, model: EventModel, values: dict, names) -> np.ndarray:
    """Covariance of the natural parameters `names` (the inverse observed information)."""
    k = len(names)
    x0 = np.array([_to_x(nm, values[nm], prep) for nm in names])
    full_model = replace(model, fixed={kk: v for kk, v in model.fixed.items() if kk not in names})

    def f(x):
        p = full_model.full({nm: _from_x(nm, xi, prep) for nm, xi in zip(names, x)})
        for nm in model.fixed:
            p.setdefault(nm, model.fixed[nm])
        return nll(prep, p, model.c)

    h = np.full(k, 1e-4)
    H = np.empty((k, k))
    f0 = f(x0)
    for i in range(k):
        for j in range(i, k):
            ei, ej = np.eye(k)[i] * h[i], np.eye(k)[j] * h[j]
            if i == j:
                H[i, i] = (f(x0 + ei) - 2 * f0 + f(x0 - ei)) / h[i] ** 2
            else:
                H[i, j] = H[j, i] = (f(x0 + ei + ej) - f(x0 + ei - ej) - f(x0 - ei + ej) + f(x0 - ei - ej)) / (
                    4 * h[i] * h[j])
    if not np.all(np.isfinite(H)):
        return np.full((k, k), np.nan)
    try:
        cx = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return np.full((k, k), np.nan)
    if np.any(np.diag(cx) <= 0):
        return np.full((k, k), np.nan)
    J = np.diag([_dnat(nm, values[nm], prep) for nm in names])
    return J @ cx @ J.T


def _dnat(name, v, prep):
    """d(natural)/d(x) at the natural value v."""
    if name == "ln_k0":
        return 1.0
    if name == "delta_G_over_kT":
        return v
    if name == "n":
        return v * (1.0 - v / N_MAX)
    if name == "Pc":
        return v - prep.P_max
    if name == "s":
        return v + float(np.min(prep.w))
    raise KeyError(name)
