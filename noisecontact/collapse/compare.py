"""Model comparison: the standard variants of a collapse law fitted and ranked by AIC.

Every variant is fitted to the same points with the same weights, so AIC/BIC differences
are meaningful (docs/physics.md, "Collapse fits"); Akaike weights exp(-dAIC/2),
normalised, are reported beside dBIC.  Variants the data cannot support (an InputError
from the fit) are listed last with the reason.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from .data import RateTable
from .fitting import fit
from .models import ModelSpec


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


def compare_to_dict(rows) -> dict:
    """JSON-ready form of `compare`'s rows (what `collapse --compare --json` prints)."""
    return {"compare": [
        {"rank": r.get("rank"), "variant": r["spec"].label, "fixed": {k: float(v) for k, v in r["spec"].fixed.items()},
         "fit": None if r["fit"] is None else r["fit"].to_dict(), "error": r["error"],
         "delta_aic": r.get("delta_aic"), "delta_bic": r.get("delta_bic"),
         "akaike_weight": r.get("akaike_weight")} for r in rows]}
