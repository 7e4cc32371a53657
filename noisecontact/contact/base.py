"""The Landscape interface shared by every contact geometry.

Every geometry of the paper (sphere eq. 1, flat punch eq. 9, cone eq. 11) has an energy
that is a sum of powers of the contact radius a.  In dimensionless units

    x = a / a2(0)          (the stable contact radius at zero load; a_p for the punch)
    u = U / U_b            (U_b = well depth at zero load)
    s = P / Pc in [0, 1)   (reduced load; P and Pc are both negative, tensile)

each energy is universal in (x, s):

    u(x; s) = sum_k c_k(s) x**p_k,     p = POWERS = (5, 3, 2, 1, -1)

so one numba kernel serves every geometry given the 5 coefficients (the polynomial and
its derivatives live in `power_sum`), and the analytic work (roots, barrier,
curvatures) is done once per geometry, cancellation-free.

A geometry may have a reflecting wall at x = x_wall (the flat punch: the crack front
cannot pass the punch edge, docs/physics.md "The flat punch"); for the others
x_wall = inf.

Time unit: tau0 = gamma a2(0)^2 / U_b with gamma = m / tau_L, the overdamped relaxation
time of the well; diffusion in x is then 1 / beta with beta = U_b / kT_eff.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

# (the rate modules and the Langevin setup also import these three from here)
from .power_sum import reduced_curvature, reduced_energy, reduced_force

#: below this reduced load every landscape quantity that rate formulas use (roots, barrier,
#: curvatures, the exact MFPT) is taken at it: they tend to finite limits as P -> 0 with
#: corrections of relative order (P/Pc)^(2/3) (the barrier top a1 ~ (P/Pc)^(2/3) a0
#: shrinks into the absorbing point; measured: ln T moves by < 1e-14 from 1e-24 to 0),
#: while s^2 underflows below ~1e-154 and a1 below ~1e-27 falls under the resolution of
#: the quadrature nodes (docs/physics.md, "Units and dimensionless scales").
SMALLEST_REDUCED_LOAD = 1e-24

# 32-point Gauss-Legendre rule on [0, 1] for barrier integrals near Pc.
_GL_T, _GL_W = np.polynomial.legendre.leggauss(32)
_GL_T = 0.5 * (_GL_T + 1.0)
_GL_W = 0.5 * _GL_W


def _quotient_poly(c: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Coefficients (highest first, degree 4) of Q with x^2 u'(x) = (x-x1)(x-x2) Q(x).

    x^2 u' = 5c5 x^6 + 3c3 x^4 + 2c2 x^3 + c1 x^2 - c_{-1}; synthetic division by the
    two known roots (the remainder, zero up to rounding, is dropped).
    """
    p = np.stack([5 * c[..., 0], np.zeros_like(c[..., 0]), 3 * c[..., 1], 2 * c[..., 2],
                  c[..., 3], np.zeros_like(c[..., 0]), -c[..., 4]], axis=-1)
    out = p
    for r in (x1, x2):
        r = np.asarray(r)[..., None]
        q = np.empty_like(out[..., :-1])
        acc = np.zeros_like(out[..., 0])
        for k in range(out.shape[-1] - 1):
            acc = acc * r[..., 0] + out[..., k]
            q[..., k] = acc
        out = q
    return out


def _polyval(q: np.ndarray, x: np.ndarray) -> np.ndarray:
    acc = np.zeros(np.broadcast_shapes(q.shape[:-1], np.shape(x)))
    for k in range(q.shape[-1]):
        acc = acc * x + q[..., k]
    return acc


@dataclass(frozen=True)
class LocalEnergy:
    """u about the barrier top, cancellation-free near Pc (arrays over loads).

    With e = x - x1 and u'(x1) = 0 exactly, the Taylor form

        u(x1 + e) - u(x1) = a2 e^2 + a3 e^3 + a4 e^4 + a5 e^5 + cm e^4 / (x1^4 (x1 + e))

    is an identity for the power sum (the last term is the exact remainder of cm / x after
    its cubic Taylor polynomial).  a2 = -k1/2 comes from the cancellation-free curvature
    and a3 = u'''(x1) / 6 has no cancellation near Pc, so near the merging roots
    (e ~ x2 - x1 ~ (1 - P/Pc)^(1/2)) every term is of the barrier's order and keeps its
    relative accuracy: energies relative to the barrier top or the well keep all their
    digits where u(x) - u(x2) would lose them.  e itself is the quadrature variable, so no
    node is rounded to the resolution of x (docs/physics.md, "Units and dimensionless scales").
    """

    x1: np.ndarray
    gap: np.ndarray  # x2 - x1
    a2: np.ndarray
    a3: np.ndarray
    a4: np.ndarray
    a5: np.ndarray
    cm: np.ndarray

    def _cols(self, e):
        e = np.asarray(e, dtype=float)
        extra = e.ndim - np.ndim(self.x1)
        return [np.reshape(v, np.shape(v) + (1,) * extra) for v in
                (self.x1, self.a2, self.a3, self.a4, self.a5, self.cm)], e

    def energy(self, e):
        """u(x1 + e) - u(x1); e of the loads' shape plus trailing axes."""
        (x1, a2, a3, a4, a5, cm), e = self._cols(e)
        e2 = e * e
        return e2 * (a2 + e * (a3 + e * (a4 + e * a5))) + cm * (e2 * e2) / (x1**4 * (x1 + e))

    def force(self, e):
        """u'(x1 + e)."""
        (x1, a2, a3, a4, a5, cm), e = self._cols(e)
        x = x1 + e
        return (e * (2 * a2 + e * (3 * a3 + e * (4 * a4 + e * 5 * a5)))
                + cm * e**3 * (4 * x1 + 3 * e) / (x1**4 * x * x))

    def curvature(self, e):
        """u''(x1 + e)."""
        (x1, a2, a3, a4, a5, cm), e = self._cols(e)
        x = x1 + e
        return (2 * a2 + e * (6 * a3 + e * (12 * a4 + e * 20 * a5))
                + cm * e * e * (12 * x1 * x1 + 16 * x1 * e + 6 * e * e) / (x1**4 * x**3))


@dataclass(frozen=True)
class Equilibria:
    """Critical points at reduced load s (all dimensionless, arrays).

    x1: barrier top (unstable), x2: stable state (the wall x_wall for the punch),
    gap: x2 - x1 computed without cancellation.
    """

    x1: np.ndarray
    x2: np.ndarray
    gap: np.ndarray


@dataclass(frozen=True)
class Analysis:
    """Everything rate formulas need at reduced loads s, computed in one pass."""

    coeffs: np.ndarray
    x1: np.ndarray
    x2: np.ndarray
    gap: np.ndarray
    barrier: np.ndarray  # Delta u
    k1: np.ndarray  # |u''(x1)|
    k2: np.ndarray  # u''(x2) (curvature at the wall for the punch)


class Landscape(ABC):
    """A contact geometry: SI scales plus a universal dimensionless energy u(x; s).

    Subclasses are frozen dataclasses holding SI parameters; they implement
    `coefficients`, `equilibria` and the three scales.  Everything else is generic.
    """

    geometry: str = ""
    #: reflecting wall in x (inf where the energy itself confines the well)
    x_wall: float = math.inf

    # ---- SI scales -------------------------------------------------------------
    @property
    @abstractmethod
    def critical_load(self) -> float:
        """Pc in N (negative: tensile)."""

    @property
    @abstractmethod
    def length_scale(self) -> float:
        """a2(0) in m: the stable contact radius at zero load (a0; a_p for the punch)."""

    @property
    @abstractmethod
    def energy_scale(self) -> float:
        """U_b in J: the well depth at zero load."""

    # ---- dimensionless core ----------------------------------------------------
    @abstractmethod
    def coefficients(self, s: np.ndarray) -> np.ndarray:
        """c_k(s), shape s.shape + (5,), for powers (5, 3, 2, 1, -1)."""

    @abstractmethod
    def equilibria(self, s: np.ndarray) -> Equilibria:
        """Barrier top x1 and stable state x2 for 0 < s < 1 (cancellation-free)."""

    def analyze(self, s: np.ndarray) -> Analysis:
        """Roots, barrier and curvatures at reduced loads s (any shape), cancellation-free.

        Away from Pc the direct difference u(x1) - u(x2) is exact enough; where it is
        small (< 0.25) the barrier is int_{x1}^{x2} -u'(x) dx with -u' in the factored form
        (x - x1)(x2 - x) Q(x) / x^2, whose factors carry no cancellation, and the
        curvatures are u''(x_i) = +-(x2 - x1) Q(x_i) / x_i^2.
        """
        shape = np.shape(s)
        s = np.maximum(np.atleast_1d(np.asarray(s, dtype=float)).ravel(), SMALLEST_REDUCED_LOAD)
        c = self.coefficients(s)
        eq = self.equilibria(s)
        du = self._direct_or_exact_barrier(s, c, eq)
        k1 = np.abs(reduced_curvature(c, eq.x1))
        k2 = reduced_curvature(c, eq.x2)
        if not math.isfinite(self.x_wall):
            near = du < 0.25
            if np.any(near):
                x1, x2, d = eq.x1[near], eq.x2[near], eq.gap[near]
                q = _quotient_poly(c[near], x1, x2)
                x = x1[:, None] + d[:, None] * _GL_T
                integrand = -(d[:, None] * _GL_T) * (d[:, None] * (1.0 - _GL_T)) * _polyval(q[:, None, :], x) / x**2
                du[near] = np.abs(d * np.sum(integrand * _GL_W, axis=-1))
                k1[near] = np.abs(d * _polyval(q, x1) / x1**2)
                k2[near] = np.abs(d * _polyval(q, x2) / x2**2)
        r = lambda v: v.reshape(shape)  # noqa: E731
        return Analysis(c.reshape(shape + (5,)), r(eq.x1), r(eq.x2), r(eq.gap), r(np.maximum(du, 0.0)), r(k1), r(k2))

    def local_energy(self, an: Analysis) -> LocalEnergy:
        """The Taylor form of u about the barrier top (`LocalEnergy`) at the loads of `an`."""
        c = an.coeffs
        x1 = an.x1
        c5, c3, cm = c[..., 0], c[..., 1], c[..., 4]
        return LocalEnergy(x1, an.gap, -0.5 * an.k1, 10.0 * c5 * x1**2 + c3 - cm / x1**4,
                           5.0 * c5 * x1, c5, cm)

    def _direct_or_exact_barrier(self, s, c, eq) -> np.ndarray:
        """Delta u by direct difference (geometries with a closed form override this)."""
        return reduced_energy(c, eq.x1) - reduced_energy(c, eq.x2)

    def reduced_barrier(self, s: np.ndarray) -> np.ndarray:
        """Delta u(s) = u(x1) - u(x2) >= 0, accurate to rounding also near Pc."""
        return self.analyze(s).barrier

    def reduced_curvatures(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k1, k2) = (|u''(x1)|, u''(x2)), cancellation-free near Pc.

        For a well at a wall (punch) k2 is the curvature there, which does not set the
        escape rate; use `wall_force` instead.
        """
        a = self.analyze(s)
        return a.k1, a.k2

    def wall_force(self, s: np.ndarray) -> np.ndarray:
        """|du/dx| at the wall (a well bounded by a wall, not by curvature)."""
        c = self.coefficients(np.asarray(s, dtype=float))
        return np.abs(reduced_force(c, np.full(np.shape(s), self.x_wall)))

    # ---- SI conveniences (vectorised) -------------------------------------------
    def reduced_load(self, P: np.ndarray) -> np.ndarray:
        return np.asarray(P, dtype=float) / self.critical_load

    def energy(self, a: np.ndarray, P: np.ndarray) -> np.ndarray:
        """U(a, P) in J."""
        s = self.reduced_load(P)
        return self.energy_scale * reduced_energy(self.coefficients(s), np.asarray(a) / self.length_scale)

    def energy_gradient(self, a: np.ndarray, P: np.ndarray) -> np.ndarray:
        """dU/da in N."""
        s = self.reduced_load(P)
        return (self.energy_scale / self.length_scale) * reduced_force(
            self.coefficients(s), np.asarray(a) / self.length_scale)

    def energy_curvature(self, a: np.ndarray, P: np.ndarray) -> np.ndarray:
        """d2U/da2 in N/m."""
        s = self.reduced_load(P)
        return (self.energy_scale / self.length_scale**2) * reduced_curvature(
            self.coefficients(s), np.asarray(a) / self.length_scale)

    def contact_radii(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(a1, a2) in m: barrier top and stable contact radius (eq. 4 for the sphere)."""
        eq = self.equilibria(self.reduced_load(P))
        return eq.x1 * self.length_scale, eq.x2 * self.length_scale

    def barrier_height(self, P: np.ndarray) -> np.ndarray:
        """Delta U(P) in J."""
        return self.energy_scale * self.reduced_barrier(self.reduced_load(P))

    def spring_constants(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(|U''(a1)|, U''(a2)) in N/m (eq. 5: m omega_i^2)."""
        k1, k2 = self.reduced_curvatures(self.reduced_load(P))
        f = self.energy_scale / self.length_scale**2
        return k1 * f, k2 * f

    def describe(self) -> dict[str, float]:
        """Geometry constants stored as attributes of /results."""
        return {"Pc": self.critical_load, "U_b": self.energy_scale, "a0": self.length_scale}

