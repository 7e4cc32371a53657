"""Flat punch, eq. (9):  U = -P^2/(3 E* a) - pi W a^2,  read as in docs/physics.md
"The flat punch".

a is the radius of the contact (crack front) under a rigid flat punch of radius a_p,
constrained to a <= a_p: the stable state is the wall a = a_p, the barrier top is at
dU/da = 0, a1^3 = P^2/(6 pi W E*), and Pc^2 = 6 pi W E* a_p^3.

Dimensionless (x = a/a_p, s = P/Pc, U_b = pi W a_p^2):  u = -x^2 - 2 s^2 / x,
x1 = s^(2/3), and with t = s^(2/3) the barrier is exactly
    Delta u = 1 + 2 s^2 - 3 s^(4/3) = (1 - t)^2 (1 + 2 t),
which is free of cancellation when 1 - t = -expm1((2/3) log s) is computed directly.
Near Pc this is (4/3)(1 - s)^2.  (Eq. (10) of the paper has the right dependence on
P/Pc but a prefactor 4/9 in place of pi; see `paper_eq10_barrier`.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import Equilibria, Landscape


@dataclass(frozen=True)
class FlatPunch(Landscape):
    """Rigid flat punch of radius punch_radius (m) on a substrate of modulus E_star, adhesion W."""

    punch_radius: float
    E_star: float
    W: float
    geometry = "flat"
    x_wall = 1.0

    @property
    def critical_load(self) -> float:
        return -math.sqrt(6 * math.pi * self.W * self.E_star * self.punch_radius**3)

    @property
    def length_scale(self) -> float:
        return self.punch_radius

    @property
    def energy_scale(self) -> float:
        return math.pi * self.W * self.punch_radius**2

    def coefficients(self, s):
        s = np.asarray(s, dtype=float)
        z = np.zeros_like(s)
        return np.stack([z, z, np.full_like(s, -1.0), z, -2.0 * s**2], axis=-1)

    def equilibria(self, s):
        s = np.asarray(s, dtype=float)
        log_s = np.log(s)
        x1 = np.exp((2.0 / 3.0) * log_s)
        gap = -np.expm1((2.0 / 3.0) * log_s)
        return Equilibria(x1, np.ones_like(s), gap)

    def _direct_or_exact_barrier(self, s, c, eq):
        # exact and cancellation-free; u''(x1) = -2 - 4 s^2 / x1^3 = -6 for every load
        return eq.gap**2 * (1.0 + 2.0 * eq.x1)

    def wall_force(self, s):
        # |u'(1)| = 2 (1 - s^2) = 2 (1 - x1)(1 + x1 + x1^2) (s^2 = x1^3): the factored form
        # near Pc, where 1 - s^2 would lose its digits (docs/physics.md, "The flat punch")
        s = np.asarray(s, dtype=float)
        direct = super().wall_force(s)
        near = s > 0.95
        if not np.any(near):
            return direct
        eq = self.equilibria(s)
        return np.where(near, 2.0 * eq.gap * (1.0 + eq.x1 + eq.x1 * eq.x1), direct)

    def paper_eq10_barrier(self, P):
        """Eq. (10) as printed, W a^2 [0.89 (P/Pc)^2 (1 - (Pc/P)^(2/3)) + 0.44 (1 - (P/Pc)^(4/3))],
        kept only to show its discrepancy with eq. (9) (docs/physics.md "The flat punch")."""
        s = self.reduced_load(P)
        return self.W * self.punch_radius**2 * (
            0.89 * s**2 * (1 - s ** (-2.0 / 3.0)) + 0.44 * (1 - s ** (4.0 / 3.0)))
