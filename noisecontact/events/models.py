"""Rate laws for event fits, vectorised, with the closed-form integral a ramp needs.

Both laws share one form (docs/events.md, docs/physics.md "Collapse fits"):

    ln k(P) = ln k0 + c (n - 1) ln u + G [(s + 1) - (s + w) u^n],   u = 1 - P/Pc,

with n = 1/nu, G = Delta G / kT_ref (the barrier at zero load at the reference noise),
w = kT_ref / kT_eff of the event (1 for a single noise strength; kT_eff = m K tau_L / 2,
eq. 7, so w = K_ref / K) and ln k0 the zero-load rate at the reference noise:

* ``dhs``  (c = 1, s = 0): Dudko-Hummer-Szabo, ln k = ln k0 + (1/nu - 1) ln u
  + (Delta G/kT) (1 - u^(1/nu)); nu = 1/2 cusp, 2/3 linear-cubic, 1 Bell.
* ``collapse`` (c = 0): the collapse law of `noisecontact collapse` (eq. 7 and its
  shifted form, fig. 5b / 2nd eq. 15), ln k = ln nu0 - B (sigma1 + 1/K) u^n with
  B = G K_ref, sigma1 = s / K_ref and ln nu0 = ln k0 + G (s + 1).

The hazard a ramp accumulates, int_{P0}^{P} k dP' = Pc int_{u}^{u0} k du', is closed:
with y = b u^n, b = G (s + w), a = ln k0 + G (s + 1) and alpha = (c (n - 1) + 1) / n,

    int_{u1}^{u0} k du = e^a Gamma(alpha) [P(alpha, y0) - P(alpha, y1)] / (n b^alpha),

P the regularised lower incomplete gamma function (for dhs alpha = 1: e^-y1 - e^-y0,
the DHS formula).  `log_hazard_integral` evaluates its logarithm without overflow.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import special

from ..errors import InputError

EVENT_MODELS = ("dhs", "collapse")
#: the named nu choices of --nu (0.667 is read as 2/3)
NU_CHOICES = {"0.5": 0.5, "0.667": 2.0 / 3.0, "2/3": 2.0 / 3.0, "1": 1.0}
#: natural parameters; ln_k0 is profiled analytically in every fit
NAMES = ("ln_k0", "delta_G_over_kT", "n", "Pc", "s")
#: the largest exponent n = 1/nu a fit or a profile explores
N_MAX = 20.0
FIXABLE = ("n", "nu", "Pc", "delta_G_over_kT", "ln_k0", "s")

EQUATIONS = {
    "dhs": "ln k = ln k0 + (1/nu - 1) ln(1 - P/Pc) + (dG/kT) [1 - (1 - P/Pc)^(1/nu)]",
    "collapse": "ln k = ln nu0 - B (sigma1 + 1/K) (1 - P/Pc)^n",
}


@dataclass(frozen=True)
class EventModel:
    """Which law and what is held fixed (natural parameters: NAMES; Pc a magnitude in N).

    `shift` says whether the collapse shift s (sigma1 K_ref) is fitted: only with the
    collapse law and more than one noise strength (with one it is one constant with ln k0)."""

    model: str = "dhs"
    fixed: dict = field(default_factory=dict)
    shift: bool = False

    def __post_init__(self):
        if self.model not in EVENT_MODELS:
            raise InputError(f"--model {self.model!r} is not one of {', '.join(EVENT_MODELS)}")
        for k in self.fixed:
            if k not in NAMES:
                raise InputError(f"--fix {k}: unknown parameter; allowed: {', '.join(FIXABLE)}")
        n = self.fixed.get("n")
        if n is not None and not 0.0 < n <= N_MAX:
            raise InputError(f"--fix n={n:g}: n = 1/nu must lie in (0, {N_MAX:g}]")
        if "Pc" in self.fixed and not self.fixed["Pc"] > 0:
            raise InputError("--fix Pc: the critical load must be non-zero (its magnitude is used)")
        if "delta_G_over_kT" in self.fixed and not self.fixed["delta_G_over_kT"] > 0:
            raise InputError("--fix delta_G_over_kT: the barrier must be > 0")

    @property
    def c(self) -> float:
        return 1.0 if self.model == "dhs" else 0.0

    @property
    def free(self) -> tuple:
        out = [p for p in NAMES if p not in self.fixed]
        if not self.shift and "s" in out:
            out.remove("s")
        return tuple(out)

    def full(self, values: dict) -> dict:
        """Every natural parameter: the free ones from `values`, the fixed ones, s = 0 if not fitted."""
        out = {"s": 0.0}
        out.update(self.fixed)
        out.update(values)
        return out

    @property
    def label(self) -> str:
        n = self.fixed.get("n")
        nu = "free" if n is None else f"{1.0 / n:.4g}"
        return f"{self.model}-nu-{nu}"


def log_rate(P, w, p: dict, c: float) -> np.ndarray:
    """ln k at loads P (magnitudes, N) and inverse noises w; -inf/NaN never leak (P >= Pc gives -inf)."""
    u = 1.0 - np.asarray(P, dtype=float) / p["Pc"]
    with np.errstate(divide="ignore", invalid="ignore"):
        lu = np.log(u)
        un = np.exp(p["n"] * lu)
        out = p["ln_k0"] + c * (p["n"] - 1.0) * lu + p["delta_G_over_kT"] * ((p["s"] + 1.0) - (p["s"] + w) * un)
    return np.where(u > 0, out, -np.inf if c > 0 and p["n"] > 1 else out)


def _log_lower(alpha, y):
    """ln P(alpha, y) (regularised lower incomplete gamma), with the small-y series where it underflows."""
    with np.errstate(divide="ignore"):
        v = np.log(special.gammainc(alpha, y))
    bad = ~np.isfinite(v) & (y > 0)
    if np.any(bad):
        a = alpha if np.ndim(alpha) == 0 else alpha[bad]
        yb = y[bad]
        v[bad] = a * np.log(yb) - special.gammaln(a + 1.0) + np.log1p(-a * yb / (a + 1.0))
    return v


def _log_upper(alpha, y):
    """ln Q(alpha, y), with the large-y asymptotic series where gammaincc underflows."""
    q = special.gammaincc(alpha, y)
    with np.errstate(divide="ignore"):
        v = np.log(q)
    bad = q <= 1e-280
    if np.any(bad):
        a = alpha if np.ndim(alpha) == 0 else alpha[bad]
        yy = np.maximum(y[bad], 1.0)
        v[bad] = (-y[bad] + (a - 1.0) * np.log(yy) - special.gammaln(a)
                  + np.log1p((a - 1.0) / yy + (a - 1.0) * (a - 2.0) / yy**2))
    return v


def log_gamma_difference(alpha, y1, y0):
    """ln[P(alpha, y0) - P(alpha, y1)] for 0 <= y1 <= y0, without cancellation or underflow
    (-inf where y1 == y0).  One incomplete-gamma call per point, a second only where the
    other tail is the accurate one; the series only where the functions underflow."""
    y1 = np.asarray(y1, dtype=float)
    y0 = np.asarray(y0, dtype=float)
    shape = np.broadcast_shapes(np.shape(alpha), y1.shape, y0.shape)
    alpha = np.broadcast_to(np.asarray(alpha, dtype=float), shape)
    y1 = np.broadcast_to(y1, shape)
    y0 = np.broadcast_to(y0, shape)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if np.all(alpha == 1.0):
            return -y1 + np.log(-np.expm1(-(y0 - y1)))
        if not np.all(alpha == alpha.flat[0]):
            raise ValueError("log_gamma_difference: one alpha for all points")
        a = float(alpha.flat[0])
        # y0 (the start of each ramp) takes few values: the gamma functions there once each
        u0, inv = np.unique(y0, return_inverse=True)
        inv = inv.reshape(shape)
        lower_u = special.gammainc(a, u0) < 0.5
        lower = lower_u[inv]
        out = np.empty(shape)
        if np.any(lower):  # both ends in the lower tail: ln P0 + log1p(-P1/P0)
            lo0 = _log_lower(a, u0)[inv[lower]]
            lo1 = _log_lower(a, y1[lower])
            out[lower] = lo0 + np.log(-np.expm1(lo1 - lo0))
        up = ~lower
        if np.any(up):  # y0 in the upper tail: ln Q1 + log1p(-Q0/Q1)
            up0 = _log_upper(a, u0)[inv[up]]
            up1 = _log_upper(a, y1[up])
            out[up] = up1 + np.log(-np.expm1(up0 - up1))
    return out


def log_hazard_integral(P0, P1, w, p: dict, c: float, atom=None) -> np.ndarray:
    """ln int_{P0}^{P1} k(P') dP' (N/s) for loads P0 <= P1 < Pc (magnitudes); where `atom`
    is True the upper end is Pc itself (u = 0), the walkers that reach the instability."""
    n, G, s, Pc = p["n"], p["delta_G_over_kT"], p["s"], p["Pc"]
    u0 = np.clip(1.0 - np.asarray(P0, dtype=float) / Pc, 0.0, None)
    u1 = np.clip(1.0 - np.asarray(P1, dtype=float) / Pc, 0.0, None)
    if atom is not None:
        u1 = np.where(atom, 0.0, u1)
    u1 = np.minimum(u1, u0)
    a = p["ln_k0"] + G * (s + 1.0)
    b = G * (s + w)
    alpha = (c * (n - 1.0) + 1.0) / n
    with np.errstate(divide="ignore", invalid="ignore"):
        y0 = b * u0**n
        y1 = b * u1**n
        out = (np.log(Pc) + a - np.log(n) - alpha * np.log(b) + special.gammaln(alpha)
               + log_gamma_difference(alpha, y1, y0))
    return out
