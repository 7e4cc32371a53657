"""Confidence intervals: profile likelihood and parametric bootstrap (docs/events.md).

Profile: the 95% interval of a parameter is where 2 [min -ln L at that value - min -ln L]
stays below 3.841 (the chi^2_1 quantile: Wilks' theorem), found by stepping out from
the optimum in steps of its standard error (doubling) and refining the crossing with
Brent's method; each point refits every other parameter from the previous point.  An
interval the data do not close (the profile stays below 3.841 up to the edge of the
parameter's domain, or 40 doublings) is open on that side (None).

Bootstrap: `n` data sets of the same design are drawn from the fitted law
(simulate.resample, one numpy Generator seeded with `seed`: deterministic) and refitted
from the optimum; the 2.5% and 97.5% percentiles of each parameter are its interval.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy import optimize

from .fitting import maximise
from .likelihood import prepare
from .models import N_MAX
from .simulate import resample

#: chi^2 with one degree of freedom, 95% quantile
CHI2_95 = 3.841458820694124


def _domain(name, prep):
    """(low, high) open bounds of a natural parameter."""
    if name == "Pc":
        return prep.P_max, math.inf
    if name == "n":
        return 0.0, N_MAX
    if name == "delta_G_over_kT":
        return 0.0, math.inf
    if name == "s":
        return -prep.w_min, math.inf
    return -math.inf, math.inf


def profile_value(prep, model, name, value, warm):
    """min -ln L with `name` held at `value` (the others refitted from `warm`)."""
    m = replace(model, fixed={**model.fixed, name: value})
    start = {k: warm[k] for k in m.free if k != "ln_k0"}
    opt = maximise(prep, m, start=start)
    return opt.nll, opt.values


def profile_interval(prep, model, opt, name, se, level=CHI2_95):
    """(low, high) of the profile-likelihood interval of `name` (None where open)."""
    v0 = opt.values[name]
    lo_dom, hi_dom = _domain(name, prep)
    step0 = se if (se is not None and math.isfinite(se) and se > 0) else max(abs(v0) * 0.05, 1e-3)
    out = []
    for side in (-1.0, 1.0):
        warm = opt.values
        prev_v, found = v0, None
        step = 1.7 * step0  # the quadratic approximation puts the crossing near 1.96 stderr
        for _ in range(40):
            v = prev_v + side * step
            if side < 0 and v <= lo_dom:
                v = lo_dom + (prev_v - lo_dom) * 0.5 if math.isfinite(lo_dom) else v
            if side > 0 and v >= hi_dom:
                break
            val, vals = profile_value(prep, model, name, v, warm)
            d = 2.0 * (val - opt.nll)
            if np.isfinite(d) and d > level:
                found = (prev_v, v, warm)
                break
            if np.isfinite(d):
                warm = vals
            prev_v = v
            step = 0.3 * step0 if step == 1.7 * step0 else step * 2.0
            if side < 0 and math.isfinite(lo_dom) and prev_v - lo_dom < 1e-9 * max(abs(lo_dom), 1e-300):
                break
        if found is None:
            out.append(None)
            continue
        a, b, warm = found

        def g(v):
            val, _ = profile_value(prep, model, name, v, warm)
            return 2.0 * (val - opt.nll) - level if np.isfinite(val) else level

        try:
            out.append(float(optimize.brentq(g, a, b, xtol=2e-3 * step0, rtol=1e-10, maxiter=60)))
        except ValueError:
            out.append(float(b))
    return out[0], out[1]


def bootstrap(data, model, opt, n, seed, derive):
    """(array n_ok x len(keys) of derived values, keys, n_failed) of a parametric bootstrap;
    derive(values) -> dict of the quantities to collect."""
    rng = np.random.default_rng(seed)
    rows, failed, keys = [], 0, None
    start = {k: opt.values[k] for k in model.free if k != "ln_k0"}
    for _ in range(n):
        sample = resample(data, opt.values, model.c, rng)
        if not np.any(sample.ruptured):
            failed += 1
            continue
        o = maximise(prepare(sample), model, start=start)
        if not o.converged:
            failed += 1
            continue
        d = derive(o.values)
        keys = keys or list(d)
        rows.append([d[k] for k in keys])
    return np.array(rows, dtype=float).reshape(len(rows), len(keys or [])), keys or [], failed
