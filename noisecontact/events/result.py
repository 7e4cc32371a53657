"""The result of an event fit and its JSON form (`fit-events --json`, what `--save` stores).

Reported parameters (`parameters` of `to_dict`), each {value, stderr, ci_low, ci_high,
fixed, unit, interval}: n and nu = 1/n, Pc (with the loads' sign), delta_G_over_kT (at
the reference noise, the smallest in the data), ln_k0 (ln of the zero-load rate there,
1/s) and ln_nu0 (ln k at Pc for the collapse law, ln k0 + dG/kT for dhs: the attempt
rate), the shift s of the collapse law with several noise strengths (sigma1 = s / K_ref
and B = (dG/kT) K_ref when the noise is K), delta_G_J and x_dagger_m = dG / (nu Pc) when
kT is known.  Intervals: the profile likelihood for the fitted parameters and their
monotone transforms (nu, B, sigma1, delta_G_J), the bootstrap percentiles for the others
(Wald, value +- 1.96 stderr by the delta method, without a bootstrap).  Non-finite
numbers become null.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..collapse.result import finite_or_none
from .models import EQUATIONS

UNITS = {"n": "1", "nu": "1", "Pc": "N", "delta_G_over_kT": "1", "ln_k0": "ln(1/s)", "ln_nu0": "ln(1/s)",
         "s": "1", "sigma1": "s^3/m^2", "B": "m^2/s^3", "delta_G_J": "J", "x_dagger_m": "m",
         "slope_per_N": "1/N"}
#: natural parameter -> (reported name, f(value, fit)) for intervals carried by a monotone map
_MAPPED = {"n": [("nu", lambda v, fr: 1.0 / v)],
           "delta_G_over_kT": [("B", lambda v, fr: v * fr.data.noise_ref if fr.data.noise_kind == "K" else None),
                               ("delta_G_J", lambda v, fr: v * fr.data.kT_ref if fr.data.kT_ref else None)],
           "s": [("sigma1", lambda v, fr: v / fr.data.noise_ref if fr.data.noise_kind == "K" else None)]}


def derived_values(v: dict, data, spec, degenerate=False) -> dict:
    """Every reported quantity from the natural parameters v (magnitudes; Pc unsigned)."""
    n, G, s, Pc = v["n"], v["delta_G_over_kT"], v["s"], v["Pc"]
    out = {"n": n, "nu": 1.0 / n, "Pc": Pc, "delta_G_over_kT": G, "ln_k0": v["ln_k0"]}
    out["ln_nu0"] = v["ln_k0"] + G * (s + 1.0)
    if spec.shift:
        out["s"] = s
        if data.noise_kind == "K":
            out["sigma1"] = s / data.noise_ref
    if spec.model == "collapse" and data.noise_kind == "K":
        out["B"] = G * data.noise_ref
    if data.kT_ref:
        out["delta_G_J"] = G * data.kT_ref
        if spec.model == "dhs":
            out["x_dagger_m"] = G * data.kT_ref * n / Pc
    if degenerate:
        out["slope_per_N"] = G / Pc
        for k in ("Pc", "delta_G_over_kT", "ln_nu0", "delta_G_J", "x_dagger_m", "B"):
            out.pop(k, None)
    return out


@dataclass
class EventFit:
    data: object
    spec: object
    opt: object
    names: list
    cov: np.ndarray
    stderr: dict
    profiles: dict
    boot: np.ndarray | None
    boot_keys: list
    n_boot: int
    n_boot_failed: int
    seed: int
    degenerate: bool = False
    notes: list = field(default_factory=list)
    warnings: list = field(default_factory=list)

    @property
    def values(self) -> dict:
        return self.opt.values

    @property
    def k(self) -> int:
        return len(self.names)

    @property
    def log_likelihood(self) -> float:
        return -self.opt.nll

    @property
    def aic(self) -> float:
        return 2.0 * self.k + 2.0 * self.opt.nll

    @property
    def bic(self) -> float:
        return self.k * math.log(max(len(self.data), 1)) + 2.0 * self.opt.nll

    def _delta_stderr(self) -> dict:
        """Delta-method stderr of every derived quantity (numeric gradient in the free parameters)."""
        base = derived_values(self.values, self.data, self.spec, self.degenerate)
        if not self.names or not np.all(np.isfinite(self.cov)):
            return {k: (0.0 if not self.names else None) for k in base}
        grads = {k: np.zeros(len(self.names)) for k in base}
        for i, nm in enumerate(self.names):
            h = 1e-6 * max(abs(self.values[nm]), 1e-300 if nm == "Pc" else 1.0)
            up = derived_values({**self.values, nm: self.values[nm] + h}, self.data, self.spec, self.degenerate)
            dn = derived_values({**self.values, nm: self.values[nm] - h}, self.data, self.spec, self.degenerate)
            for k in base:
                grads[k][i] = (up[k] - dn[k]) / (2 * h)
        return {k: float(math.sqrt(max(g @ self.cov @ g, 0.0))) for k, g in grads.items()}

    def parameter_table(self) -> dict:
        """Reported name -> {value, stderr, ci_low, ci_high, fixed, unit, interval, bootstrap}."""
        vals = derived_values(self.values, self.data, self.spec, self.degenerate)
        se = self._delta_stderr()
        boot = {}
        if self.boot is not None and self.boot.shape[0] >= 20:
            for j, k in enumerate(self.boot_keys):
                col = self.boot[:, j]
                col = col[np.isfinite(col)]
                if col.size >= 20:
                    boot[k] = (float(np.percentile(col, 2.5)), float(np.percentile(col, 97.5)))
        ci = {}
        for nm, (lo, hi) in self.profiles.items():
            if nm in vals:
                ci[nm] = (lo, hi, "profile")
            for rep, f in _MAPPED.get(nm, []):  # increasing maps, except nu = 1/n
                if rep in vals:
                    a = None if lo is None else f(lo, self)
                    b = None if hi is None else f(hi, self)
                    ci[rep] = ((b, a) if rep == "nu" else (a, b)) + ("profile",)
        if self.degenerate and "delta_G_over_kT" in self.profiles:
            lo, hi = self.profiles["delta_G_over_kT"]
            Pc = self.values["Pc"]
            ci["slope_per_N"] = (None if lo is None else lo / Pc, None if hi is None else hi / Pc, "profile")
        out = {}
        for k, v in vals.items():
            fixed = (k in ("n", "nu") and "n" in self.spec.fixed) or (k == "Pc" and "Pc" in self.spec.fixed) or \
                    (k in ("delta_G_over_kT",) and k in self.spec.fixed) or (k == "ln_k0" and k in self.spec.fixed)
            if fixed:
                lo, hi, how, s = None, None, "fixed", None
            elif k in ci:
                lo, hi, how = ci[k]
                s = se.get(k)
            elif k in boot:
                (lo, hi), how, s = boot[k], "bootstrap", se.get(k)
            else:
                s = se.get(k)
                lo, hi, how = (v - 1.96 * s, v + 1.96 * s, "wald") if s is not None else (None, None, "none")
            sign = self.data.load_sign if k == "Pc" else 1.0
            if sign < 0:
                v, lo, hi = -v, (None if hi is None else -hi), (None if lo is None else -lo)
            b = None if fixed else boot.get(k)
            if b is not None and sign < 0:
                b = (-b[1], -b[0])
            out[k] = {"value": finite_or_none(v), "stderr": finite_or_none(s), "ci_low": finite_or_none(lo),
                      "ci_high": finite_or_none(hi), "fixed": bool(fixed), "unit": UNITS[k], "interval": how,
                      "bootstrap": None if b is None else [finite_or_none(b[0]), finite_or_none(b[1])]}
        return out

    def to_dict(self) -> dict:
        n_ev = len(self.data)
        d = {"command": "fit-events", "model": self.spec.model, "label": self.spec.label,
             "equation": EQUATIONS[self.spec.model], "kind": self.data.kind,
             "parameters": self.parameter_table(),
             "log_likelihood": finite_or_none(self.log_likelihood), "aic": finite_or_none(self.aic),
             "bic": finite_or_none(self.bic), "n_parameters": self.k, "n_events": n_ev,
             "n_censored": self.data.n_censored, "free": list(self.names),
             "correlation": self.correlation(),
             "bootstrap": {"n": self.n_boot, "failed": self.n_boot_failed, "seed": self.seed},
             "data": self.data.describe(), "notes": list(self.notes), "warnings": list(self.warnings),
             "converged": bool(self.opt.converged)}
        return d

    def correlation(self) -> dict:
        c = self.cov
        if not self.names or not np.all(np.isfinite(c)):
            return {"names": list(self.names), "matrix": None}
        s = np.sqrt(np.diag(c))
        m = c / np.outer(s, s)
        return {"names": list(self.names), "matrix": [[finite_or_none(x) for x in row] for row in m]}
