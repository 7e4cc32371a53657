"""JKR sphere, eq. (1):  U = E* a^5/(15 R^2) - P^2/(3 E* a) - P a^2/(3 R) - pi W a^2.

Dimensionless (x = a/a0, s = P/Pc, u = U/U_b), with a0^3 = 6 pi W R^2 / E*,
Pc = -3 pi W R / 2 and U_b = 0.6 pi W a0^2 = (6 pi W)^(5/3) R^(4/3) / (10 E*^(2/3)):

    u = [ (2/5) x^5 + (s/2 - 1) x^2 - (s^2/8) / x ] / 0.6

Equilibria (eq. 4b) in y = x^3:  y^2 - (1 - s/2) y + s^2/16 = 0, so
y2 = (1 - s/2 + sqrt(1 - s)) / 2 and y1 = s^2 / (16 y2) (the product of the roots is
s^2/16, so the small root needs no subtraction), y2 - y1 = sqrt(1 - s) exactly: no
cancellation anywhere.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .base import Equilibria, Landscape


@dataclass(frozen=True)
class Sphere(Landscape):
    """A JKR sphere of radius R (m), contact modulus E_star (Pa), work of adhesion W (J/m^2)."""

    R: float
    E_star: float
    W: float
    geometry = "sphere"

    @property
    def critical_load(self) -> float:
        return -1.5 * math.pi * self.W * self.R

    @property
    def length_scale(self) -> float:
        return (6 * math.pi * self.W * self.R**2 / self.E_star) ** (1.0 / 3.0)

    @property
    def energy_scale(self) -> float:
        return (6 * math.pi * self.W) ** (5.0 / 3.0) * self.R ** (4.0 / 3.0) / (10 * self.E_star ** (2.0 / 3.0))

    def coefficients(self, s):
        s = np.asarray(s, dtype=float)
        z = np.zeros_like(s)
        return np.stack([np.full_like(s, 2.0 / 3.0), z, (s / 2 - 1) / 0.6, z, -(s**2) / 4.8], axis=-1)

    def equilibria(self, s):
        s = np.asarray(s, dtype=float)
        root = np.sqrt(1.0 - s)
        y2 = 0.5 * (1.0 - 0.5 * s + root)
        y1 = s**2 / (16.0 * y2)
        x1, x2 = np.cbrt(y1), np.cbrt(y2)
        gap = root / (x1 * x1 + x1 * x2 + x2 * x2)
        return Equilibria(x1, x2, gap)

    def analyze(self, s):
        # closed forms: u''(x1) = -u''(x2) = 10 sqrt(1 - s), so omega1 = omega2 (eq. 5)
        a = super().analyze(s)
        k = 10.0 * np.sqrt(1.0 - np.asarray(s, dtype=float))
        return dataclasses.replace(a, k1=k, k2=k.copy())
