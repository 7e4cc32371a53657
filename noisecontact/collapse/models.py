"""The collapse laws of the paper, vectorised, with analytic derivatives.

Two laws for a table of rates nu(P, K) (loads P as magnitudes, Pc > max |P|):

* ``barrier`` (eq. 7, fig. 2b, eq. 12):
      ln nu = ln nu0 - B (1 - P/Pc)^n / K
* ``shifted`` (fig. 5b, fig. 6, the second eq. 15):
      ln nu = ln nu0 - B (sigma1 + 1/K) (1 - P/Pc)^n

B has the units of K (m^2/s^3); its physical value for a contact is 2 U_b / (m tau_L)
(eq. 7).  sigma1 has the units of 1/K (s^3/m^2); the paper's sigma (fig. 6) is
sigma1 * U_b.  The prefactor ln nu0 is either shared by all loads or one per load.

Optionally the rate is divided by the load before fitting (fig. 5a, curve II):
y = ln(nu / (P / P_ref)) with a fixed reference load P_ref; this only moves each point
by a known constant, so likelihoods (AIC/BIC) stay comparable with the undivided fit.
A per-load prefactor absorbs both the division and the shift sigma1 (their effect is
one constant per load), so those combinations are not identifiable and are refused.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError

COLLAPSE_MODELS = ("barrier", "shifted")
PREFACTORS = ("shared", "per-load")
#: every physical parameter (ln_nu0 stands for the shared one or the per-load ones)
PARAMETERS = ("n", "sigma1", "Pc", "B", "ln_nu0")
PARAMETER_UNITS = {"n": "1", "sigma1": "s^3/m^2", "Pc": "N", "B": "m^2/s^3", "ln_nu0": "ln(rate units)"}

EQUATIONS = {
    "barrier": "ln nu = ln nu0 - B (1 - P/Pc)^n / K   (eq. 7)",
    "shifted": "ln nu = ln nu0 - B (sigma1 + 1/K) (1 - P/Pc)^n   (fig. 5b, 2nd eq. 15)",
}


@dataclass(frozen=True)
class ModelSpec:
    """Which law, how the prefactor is shared, and what is held fixed.

    fixed: name -> value for any of n, sigma1, Pc (magnitude, N), B, ln_nu0 (shared
    prefactor only).  For ``barrier`` sigma1 is always fixed at 0.
    """

    model: str = "barrier"
    prefactor: str = "shared"
    divide_by_load: bool = False
    fixed: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.model not in COLLAPSE_MODELS:
            raise InputError(f"model {self.model!r} is not one of {', '.join(COLLAPSE_MODELS)}")
        if self.prefactor not in PREFACTORS:
            raise InputError(f"--prefactor {self.prefactor!r} is not one of {', '.join(PREFACTORS)}")
        for k in self.fixed:
            if k not in PARAMETERS:
                raise InputError(f"--fix {k}: unknown parameter; allowed: {', '.join(PARAMETERS)}")
        if self.model == "barrier" and self.fixed.get("sigma1", 0.0) != 0.0:
            raise InputError("sigma1: the barrier model has no shift (sigma1 = 0); use the shifted model")
        if self.prefactor == "per-load":
            if self.divide_by_load:
                raise InputError("--divide-by-load has no effect with --prefactor per-load "
                                 "(a per-load prefactor absorbs it); use --prefactor shared")
            if self.model == "shifted" and self.fixed.get("sigma1", None) is None:
                raise InputError("the shifted model with --prefactor per-load is not identifiable "
                                 "(sigma1 B (1-P/Pc)^n is one constant per load); use --prefactor shared "
                                 "or --fix sigma1=VALUE")
            if "ln_nu0" in self.fixed:
                raise InputError("--fix ln_nu0 needs --prefactor shared (per-load prefactors are always fitted)")
        if "Pc" in self.fixed and not self.fixed["Pc"] > 0:
            raise InputError("--fix Pc: the critical load must be non-zero (its magnitude is used)")
        if "B" in self.fixed and not self.fixed["B"] > 0:
            raise InputError(f"--fix B={self.fixed['B']!r}: B must be > 0")
        if "n" in self.fixed and not 0 < self.fixed["n"] <= 20:
            raise InputError(f"--fix n={self.fixed['n']!r}: n must lie in (0, 20]")

    @property
    def effective_fixed(self) -> dict:
        out = dict(self.fixed)
        if self.model == "barrier":
            out["sigma1"] = 0.0
        return out

    @property
    def label(self) -> str:
        """Name of the variant (used for /collapse/<label> and in --compare)."""
        out = self.model
        if self.prefactor == "per-load":
            out += "+per-load"
        if self.divide_by_load:
            out += "+divided"
        return out

    @property
    def equation(self) -> str:
        eq = EQUATIONS[self.model]
        if self.prefactor == "per-load":
            eq = eq.replace("ln nu0", "ln nu0(P)")
        if self.divide_by_load:
            eq = eq.replace("ln nu =", "ln(nu P_ref / P) =")
        return eq


def reduced_bias(P, Pc):
    """phi = 1 - P/Pc (magnitudes)."""
    return 1.0 - np.asarray(P, dtype=float) / Pc


def abscissa(P, inv_K, n, Pc, sigma1=0.0):
    """The collapse abscissa X = (sigma1 + 1/K) (1 - P/Pc)^n, so that ln nu = ln nu0 - B X."""
    return (sigma1 + np.asarray(inv_K, dtype=float)) * reduced_bias(P, Pc) ** n


def predict(P, inv_K, group, n, sigma1, Pc, B, ln_nu0):
    """Model ln nu at each point; ln_nu0 is a scalar or an array indexed by `group`."""
    L = np.asarray(ln_nu0, dtype=float)
    L = L[group] if L.ndim else L
    return L - B * abscissa(P, inv_K, n, Pc, sigma1)


def jacobian(P, inv_K, group, n_groups, n, sigma1, Pc, B, per_load: bool):
    """d(prediction)/d(parameter) for (n, sigma1, Pc, B, ln_nu0 or ln_nu0_0..ln_nu0_{G-1})."""
    P = np.asarray(P, dtype=float)
    phi = reduced_bias(P, Pc)
    f = phi**n
    g = sigma1 + inv_K
    cols = {
        "n": -B * g * f * np.log(phi),
        "sigma1": -B * f,
        "Pc": -B * g * n * phi ** (n - 1) * P / Pc**2,
        "B": -g * f,
    }
    if per_load:
        L = np.zeros((P.size, n_groups))
        L[np.arange(P.size), group] = 1.0
    else:
        L = np.ones((P.size, 1))
    return cols, L
