"""One event fit from data to reported numbers, and the comparison of the nu choices.

`fit_events` runs the maximum-likelihood fit (fitting.maximise), the covariance, the
profile intervals of the free natural parameters, optionally the parametric bootstrap,
and derives the reported parameters (report.EventFit).  `compare_nu` refits the same
data with nu = 1/2, 2/3, 1 and free and ranks them by AIC = 2 k - 2 ln L.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from .data import EventData, check_events
from .fitting import event_covariance, maximise
from .intervals import bootstrap as run_bootstrap
from .intervals import profile_interval
from .likelihood import prepare
from .models import N_MAX, EventModel
from .result import EventFit, derived_values

#: the nu choices --nu offers and the AIC table compares (None: free)
NU_TABLE = (0.5, 2.0 / 3.0, 1.0, None)


def model_for(data: EventData, model: str, nu, fixed: dict) -> tuple[EventModel, list]:
    """The EventModel of a request, and notes on what had to be held (identifiability)."""
    fixed = dict(fixed)
    notes = []
    if nu is not None:
        if "n" in fixed and abs(fixed["n"] - 1.0 / nu) > 1e-12:
            raise InputError(f"--nu {nu:g} and --fix n={fixed['n']:g} contradict each other (n = 1/nu)")
        fixed["n"] = 1.0 / nu
    shift = model == "collapse" and data.n_noise > 1 and "s" not in fixed
    if model == "collapse" and data.n_noise == 1 and "s" in fixed and fixed["s"] != 0:
        raise InputError("--fix s/sigma1: with one noise strength the shift is one constant with ln k0; "
                         "it needs several noise strengths")
    if data.kind == "ramp" and "Pc" not in fixed and np.any(data.at_Pc):
        Pc = float(np.median(data.load[data.at_Pc]))
        fixed["Pc"] = Pc
        notes.append(f"Pc held at {Pc * data.load_sign:.6g} N, the load the {int(data.at_Pc.sum())} "
                     "walkers that reached the instability record")
    return EventModel(model, fixed, shift), notes


def fit_events(data: EventData, model: str = "dhs", nu=None, fixed=None, *, bootstrap: int = 0, seed: int = 0,
               profile: bool = True) -> EventFit:
    """Fit one law (nu None: free) to the events, with intervals."""
    check_events(data)
    spec, notes = model_for(data, model, nu, fixed or {})
    prep = prepare(data)
    if "Pc" in spec.fixed and not spec.fixed["Pc"] > prep.P_max:
        raise InputError(f"--fix Pc={spec.fixed['Pc'] * data.load_sign:g}: the data hold loads up to "
                         f"{prep.P_max * data.load_sign:g} N; |Pc| must exceed every load")
    degenerate = (spec.fixed.get("n") == 1.0 and data.n_noise == 1 and "Pc" not in spec.fixed)
    if degenerate:  # Bell with one noise: ln k = ln k0 + (dG/kT) P/Pc, only dG/(kT Pc) is identifiable
        spec = EventModel(spec.model, {**spec.fixed, "Pc": 2.0 * prep.P_max}, spec.shift)
        notes.append("nu = 1 (Bell) with one noise strength: ln k = ln k0 + (dG/kT) P/Pc, so only "
                     "dG/(kT Pc) is identifiable (reported as slope); Pc and dG/kT are not")
    if len(data) < len(spec.free):
        raise InputError(f"{data.source}: {len(data)} events cannot fix {len(spec.free)} parameters")
    opt = maximise(prep, spec)
    if not opt.converged:
        raise InputError(f"{data.source}: the {spec.model} fit found no finite likelihood (the law cannot "
                         "describe these events: check the loads, units and noise column)")
    names = list(spec.free)
    cov = event_covariance(prep, spec, opt.values, names)
    se = {nm: float(math.sqrt(cov[i, i])) if np.isfinite(cov[i, i]) else None for i, nm in enumerate(names)}
    prof = {}
    if profile:
        for nm in names:
            prof[nm] = profile_interval(prep, spec, opt, nm, se[nm])
    warnings = []
    for nm, (lo, hi) in prof.items():
        if lo is None or hi is None:
            side = "both sides" if lo is None and hi is None else ("below" if lo is None else "above")
            warnings.append(f"the 95% interval of {nm} is open {side}: the events do not bound it"
                            + ("" if "Pc" in spec.fixed else "; fixing Pc (--fix Pc=...) or nu (--nu) helps"))
    if data.kind == "ramp" and np.any(data.at_Pc):
        uniq, inv = data.conditions()
        share = np.bincount(inv, weights=data.at_Pc.astype(float)) / np.bincount(inv)
        fast = int(np.count_nonzero(share > 0.5))
        if fast:
            warnings.append(f"{fast} of {share.size} ramp conditions have most pulls reaching Pc: there the ramp is "
                            "fast against the escape and the adiabatic likelihood may not hold (docs/events.md)")
    if "n" in names and opt.values["n"] > 0.99 * N_MAX:
        warnings.append(f"n ran to the edge of its range ({N_MAX:g}): the law is not identified by these events")
    boot, boot_keys, boot_failed = None, [], 0
    if bootstrap:
        boot, boot_keys, boot_failed = run_bootstrap(data, spec, opt, bootstrap, seed,
                                                     lambda v: derived_values(v, data, spec, degenerate))
    return EventFit(data=data, spec=spec, opt=opt, names=names, cov=cov, stderr=se, profiles=prof,
                    boot=boot, boot_keys=boot_keys, n_boot=bootstrap, n_boot_failed=boot_failed, seed=seed,
                    degenerate=degenerate, notes=notes, warnings=warnings)


def compare_nu(data: EventData, model: str = "dhs", fixed=None) -> list[dict]:
    """The nu choices ranked by AIC (same events, same law): dicts with nu, n_parameters,
    log_likelihood, aic, delta_aic, akaike_weight, error."""
    fixed = {k: v for k, v in (fixed or {}).items() if k != "n"}
    rows = []
    for nu in NU_TABLE:
        try:
            fr = fit_events(data, model, nu, fixed, profile=False)
        except InputError as exc:
            rows.append({"nu": nu, "error": str(exc)})
            continue
        rows.append({"nu": 1.0 / fr.values["n"] if nu is None else nu, "nu_free": nu is None,
                     "n_parameters": fr.k, "log_likelihood": -fr.opt.nll, "aic": fr.aic, "error": None})
    ok = [r for r in rows if r["error"] is None]
    if ok:
        best = min(r["aic"] for r in ok)
        wsum = sum(math.exp(-(r["aic"] - best) / 2) for r in ok)
        for r in ok:
            r["delta_aic"] = r["aic"] - best
            r["akaike_weight"] = math.exp(-(r["aic"] - best) / 2) / wsum
    return sorted(rows, key=lambda r: (r["error"] is not None, r.get("aic", math.inf)))
