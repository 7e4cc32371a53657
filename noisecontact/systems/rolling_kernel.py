"""numba kernel for eq. A5: BAOAB splitting of the inertial Langevin equation of a sphere
rolling on a tilted sinusoidal potential, in units of (wavelength, tau_L, m):

    mu dv = [-v + pi eps (s - cos 2 pi x)] dt + sqrt(2 T) dW,     dx = v dt

mu = inertia_factor (7/5 for rolling), eps = U_b tau_L^2 / (m lambda^2), s = F / Fc,
T = kT_eff tau_L^2 / (m lambda^2).  B (half kick), A (half drift), O (exact
Ornstein-Uhlenbeck velocity update), A, B: one force evaluation per step, exact
Boltzmann velocity statistics for any step, second-order weak accuracy.

Random numbers: the team's `noisecontact.langevin.rng` (xoshiro256++ lanes, one
independent 256-bit stream per walker from numpy.random.SeedSequence([tag, row, root]),
exact 256-layer ziggurat Gaussians with a vectorisable block path).  All walkers advance
together (structure of arrays), so the inner loop over walkers vectorises.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ..langevin.rng import normal_block, seed_lanes

_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True)
def advance(x, v, state, n_steps, h, mu, eps, s, T):
    """Advance all walkers (lanes) n_steps BAOAB steps of size h in place.

    x, v: float64 (n,); state: (4, n) uint64 lane states (`lane_states`)."""
    n = x.size
    c = math.exp(-h / mu)
    sig = math.sqrt(T / mu * (1.0 - c * c))
    half_kick = 0.5 * h * math.pi * eps / mu
    half_h = 0.5 * h
    z = np.empty(n)
    raw = np.empty(n, dtype=np.uint64)
    a = np.empty(n)
    for i in range(n):
        a[i] = half_kick * (s - math.cos(_TWO_PI * x[i]))
    for _ in range(n_steps):
        normal_block(state, z, raw)
        for i in range(n):
            vi = v[i] + a[i]
            xi = x[i] + half_h * vi
            vi = c * vi + sig * z[i]
            xi += half_h * vi
            ai = half_kick * (s - math.cos(_TWO_PI * xi))
            v[i] = vi + ai
            x[i] = xi
            a[i] = ai


def lane_states(n_walkers: int, row: int, root: int, tag: int) -> np.ndarray:
    """(4, n) lane states for one grid row: SeedSequence([tag, row, root]) (ids first)."""
    return seed_lanes(np.random.SeedSequence([int(tag), int(row), int(root)]), n_walkers)


def maxwell(state, n, scale):
    """n exact Gaussian velocities times scale from the lanes (one draw per lane)."""
    z = np.empty(n)
    normal_block(state, z, np.empty(n, dtype=np.uint64))
    return z * scale
