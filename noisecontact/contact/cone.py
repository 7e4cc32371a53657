"""Cone, eq. (11), semi-angle pi/2 - beta:

    U = pi^2 sec(b) tan^2(b) E* a^3/48 - P^2 sec(b)/(4 E* a) - pi sec(b) tan(b) P a/4
        - pi W a^2 sec(b).

With L = c4/c1 = 48 W / (pi tan^2(b) E*) and E0 = pi W sec(b) L^2 the energy is universal,
u' = x'^3 - x'^2 - p x' - p^2/(12 x') with p = P / (4 W L / tan b).  Its critical points
satisfy p = 6 z^4 - 2 sqrt(6) z^3 (z = sqrt(x')), whose minimum pc = -9/32 sits at
z* = sqrt(6)/4.  Hence

    Pc  = -54 W^2 / (pi E* tan^3 b),
    a2(0) = (2/3) L,   U_b = (4/27) E0 = 9216 W^3 sec(b) / (27 pi E*^2 tan^4 b)  (~ W^3/E*^2).

In x = a/a2(0), u = U/U_b:  u = 2 x^3 - 3 x^2 + (81 s/64) x - (2187 s^2/32768)/x.

The roots come from z = z* + w with 4.5 w^2 + 4 sqrt(6) w^3 + 6 w^4 = (9/32)(1 - s), an
exact rewriting whose roots are well conditioned as s -> 1; for s < 1/2 the small root
is solved in z itself (2 z^3 (sqrt 6 - 3 z) = 9 s/32), where z* + w would cancel.
Both by safeguarded Newton in numba.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from .base import Equilibria, Landscape

_Z_STAR = math.sqrt(6.0) / 4.0
_R6 = math.sqrt(6.0)


@numba.njit(cache=True)
def _g(w):
    return w * w * (4.5 + w * (4.0 * _R6 + 6.0 * w))


@numba.njit(cache=True)
def _dg(w):
    return w * (9.0 + w * (12.0 * _R6 + 24.0 * w))


@numba.njit(cache=True)
def _solve(delta, lo, hi, w, increasing):
    # safeguarded Newton for the monotone g(w) = delta on the bracket [lo, hi]
    for _ in range(100):
        f = _g(w) - delta
        if f == 0.0:
            return w
        if (f > 0.0) == increasing:
            hi = w
        else:
            lo = w
        d = _dg(w)
        w_new = w - f / d if d != 0.0 else 0.5 * (lo + hi)
        if not (lo < w_new < hi):
            w_new = 0.5 * (lo + hi)
        if abs(w_new - w) <= 4e-16 * abs(w_new) or hi - lo <= 4e-16 * abs(w_new):
            return w_new
        w = w_new
    return w


@numba.njit(cache=True)
def _small_root(s):
    # 2 z^3 (sqrt6 - 3 z) = 9 s / 32 on (0, z*): increasing in z, well conditioned for
    # small s, where z* + w would lose the digits of a tiny z to cancellation
    target = 9.0 * s / 32.0
    lo, hi = 0.0, _Z_STAR
    z = (target / (2.0 * _R6)) ** (1.0 / 3.0)
    for _ in range(200):
        f = 2.0 * z**3 * (_R6 - 3.0 * z) - target
        if f > 0.0:
            hi = z
        else:
            lo = z
        d = 6.0 * z * z * (_R6 - 4.0 * z)
        z_new = z - f / d if d > 0.0 else 0.5 * (lo + hi)
        if not (lo < z_new < hi):
            z_new = 0.5 * (lo + hi)
        if abs(z_new - z) <= 2e-16 * z:
            return z_new
        z = z_new
    return z


@numba.njit(cache=True)
def _cone_roots(s, z1, z2, dz):
    for i in range(s.size):
        delta = (9.0 / 32.0) * (1.0 - s[i])
        w_pos = min(math.sqrt(delta / 4.5), _R6 / 12.0)
        w2 = _solve(delta, 0.0, _R6 / 12.0 + 1e-15, w_pos, True)
        z2[i] = _Z_STAR + w2
        if s[i] < 0.5:
            z1[i] = _small_root(s[i])
            dz[i] = z2[i] - z1[i]
        else:
            w1 = _solve(delta, -_Z_STAR, 0.0, -min(math.sqrt(delta / 4.5), 0.9 * _Z_STAR), False)
            z1[i] = _Z_STAR + w1
            dz[i] = w2 - w1


@dataclass(frozen=True)
class Cone(Landscape):
    """Cone of angle beta_deg (eq. 11; semi-angle 90 - beta), modulus E_star, adhesion W."""

    beta_deg: float
    E_star: float
    W: float
    geometry = "cone"

    @property
    def _beta(self) -> float:
        return math.radians(self.beta_deg)

    @property
    def critical_load(self) -> float:
        return -54.0 * self.W**2 / (math.pi * self.E_star * math.tan(self._beta) ** 3)

    @property
    def length_scale(self) -> float:
        return (2.0 / 3.0) * 48.0 * self.W / (math.pi * math.tan(self._beta) ** 2 * self.E_star)

    @property
    def energy_scale(self) -> float:
        b = self._beta
        return 4.0 * 2304.0 * self.W**3 / (27.0 * math.pi * self.E_star**2 * math.tan(b) ** 4 * math.cos(b))

    def coefficients(self, s):
        s = np.asarray(s, dtype=float)
        z = np.zeros_like(s)
        return np.stack([z, np.full_like(s, 2.0), np.full_like(s, -3.0), 81.0 * s / 64.0,
                         -2187.0 * s**2 / 32768.0], axis=-1)

    def equilibria(self, s):
        s = np.asarray(s, dtype=float)
        flat = np.ascontiguousarray(s.ravel())
        z1, z2, dz = np.empty_like(flat), np.empty_like(flat), np.empty_like(flat)
        _cone_roots(flat, z1, z2, dz)
        z1, z2, dz = z1.reshape(s.shape), z2.reshape(s.shape), dz.reshape(s.shape)
        x1, x2 = 1.5 * z1 * z1, 1.5 * z2 * z2
        gap = 1.5 * dz * (z1 + z2)
        return Equilibria(x1, x2, gap)
