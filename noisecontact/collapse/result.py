"""The result of a collapse fit and its JSON form.

`FitResult.to_dict()` is what `noisecontact collapse --json` prints and what
`--save` stores: every non-finite number becomes null, numpy types become Python
ones; the load sign of the data (tensile loads are negative) is restored in Pc,
the profiles and the per-load tables.  `information_criteria` gives AIC and BIC
(docs/physics.md, "Collapse fits").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .models import PARAMETER_UNITS, ModelSpec


@dataclass
class FitResult:
    """One fitted collapse law: values, errors, intervals, quality, starts and profiles.

    Loads and Pc are magnitudes here (load_sign restores the data's sign in `to_dict`).
    """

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
        """The reported 95% interval: bootstrap when computed, else Wald."""
        if name in self.boot:
            return self.boot[name]
        return self.wald.get(name, (None, None))

    def _param(self, name, value, se, lo, hi, fixed, sign=1.0):
        if sign < 0:
            value, lo, hi = -value, (None if hi is None else -hi), (None if lo is None else -lo)
        unit = PARAMETER_UNITS[name.split("[")[0]]
        if name.startswith("ln_nu0"):
            unit = f"ln({self.data.get('rate_units', 'rate units')})"
        return {"value": finite_or_none(value), "stderr": finite_or_none(se), "ci_low": finite_or_none(lo),
                "ci_high": finite_or_none(hi), "fixed": bool(fixed), "unit": unit}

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
        return jsonable(self._dict())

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
            "correlation": {"names": names, "matrix": [[finite_or_none(v) for v in row] for row in self.corr]},
            "rms": finite_or_none(self.rms),
            "rss": finite_or_none(self.rss),
            "chi2": finite_or_none(self.chi2) if self.weighted else None,
            "dof": self.n_points - self.k,
            "n_points": self.n_points,
            "n_parameters": self.k,
            "aic": finite_or_none(self.aic),
            "bic": finite_or_none(self.bic),
            "weights": "1/stderr(ln rate)^2, absolute" if self.weighted else "none (errors scaled by the residual scatter)",
            "interval": (f"bootstrap percentile, {self.n_boot} resamples (seed {self.seed})" if self.n_boot
                         else "Wald (covariance), no bootstrap"),
            "bootstrap_failed": self.n_boot_failed,
            "wald_interval": {k: [finite_or_none(a), finite_or_none(b)] for k, (a, b) in self.wald.items()},
            "profiles": self.profiles,
            "start": {k: (v * self.load_sign if k == "Pc" else v) for k, v in self.start.items()},
            "arrhenius_lines": [dict(ln, load=ln["load"] * self.load_sign) for ln in self.lines],
            "derived": self.derived,
            "data": self.data,
            "converged": self.converged,
            "message": self.message,
            "warnings": self.warnings,
        }


def jsonable(obj):
    """obj with numpy arrays/scalars as Python lists/numbers and non-finite floats as None."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def finite_or_none(v):
    """float(v), or None when v is None or not finite (JSON has no NaN)."""
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def information_criteria(rss, chi2, N, k, weighted) -> tuple[float, float]:
    """(AIC, BIC): chi^2 + 2k, chi^2 + k ln N when weighted; with the variance estimated
    (one more parameter) N ln(RSS/N) + 2(k+1), N ln(RSS/N) + (k+1) ln N otherwise."""
    if weighted:
        return chi2 + 2 * k, chi2 + k * math.log(N)
    ll = N * math.log(max(rss / N, 1e-300))
    return ll + 2 * (k + 1), ll + (k + 1) * math.log(N)

