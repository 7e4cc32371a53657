"""numba kernel for eq. A5: BAOAB splitting of the inertial Langevin equation of a sphere
rolling on a tilted sinusoidal potential, in units of (wavelength, tau_L, m):

    mu dv = [-v + pi eps (s - cos 2 pi x)] dt + sqrt(2 T) dW,     dx = v dt

mu = inertia_factor (7/5 for rolling), eps = U_b tau_L^2 / (m lambda^2), s = F / Fc,
T = kT_eff tau_L^2 / (m lambda^2).  B (half kick), A (half drift), O (exact
Ornstein-Uhlenbeck velocity update), A, B: one force evaluation per step, exact
Boltzmann velocity statistics for any step, second-order weak accuracy.

Random numbers: xoshiro256** (Blackman & Vigna), one independent 256-bit stream per
walker seeded from numpy.random.SeedSequence; Gaussians by Marsaglia's polar method on
53-bit uniforms in the stepper (exact, both outputs used) and by Box-Muller in `gaussians`.  This duplicates in spirit the team's
`noisecontact.langevin.rng`, which did not exist when this module was written.
"""
from __future__ import annotations

import math

import numba
import numpy as np

_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, inline="always")
def _rotl(x, k):
    return (x << numba.uint64(k)) | (x >> numba.uint64(64 - k))


@numba.njit(cache=True, inline="always")
def _next(st):
    """xoshiro256** on st[0:4] (uint64), returns a uint64."""
    s0, s1, s2, s3 = st[0], st[1], st[2], st[3]
    result = _rotl(s1 * numba.uint64(5), 7) * numba.uint64(9)
    t = s1 << numba.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    st[0], st[1], st[2], st[3] = s0, s1, s2, s3
    return result


@numba.njit(cache=True, inline="always")
def _uniform_open0(st):
    """Uniform on (0, 1]: 53 random bits."""
    return ((_next(st) >> numba.uint64(11)) + numba.uint64(1)) * (1.0 / 9007199254740992.0)


@numba.njit(cache=True)
def advance(x, v, state, n_steps, h, mu, eps, s, T):
    """Advance every walker n_steps BAOAB steps of size h (in place).

    x, v: float64 (n,); state: uint64 (n, 4) xoshiro states.
    """
    c = math.exp(-h / mu)
    sig = math.sqrt(T / mu * (1.0 - c * c))
    half_kick = 0.5 * h * math.pi * eps / mu
    half_h = 0.5 * h
    for i in range(x.size):
        xi = x[i]
        vi = v[i]
        st = state[i]
        a = half_kick * (s - math.cos(_TWO_PI * xi))
        spare = 0.0
        have = False
        for _ in range(n_steps):
            vi += a
            xi += half_h * vi
            if have:
                g = spare
                have = False
            else:  # Marsaglia's polar method: exact, no trigonometry
                while True:
                    p = 2.0 * _uniform_open0(st) - 1.0
                    q = 2.0 * _uniform_open0(st) - 1.0
                    r2 = p * p + q * q
                    if 0.0 < r2 < 1.0:
                        break
                fac = math.sqrt(-2.0 * math.log(r2) / r2)
                g = p * fac
                spare = q * fac
                have = True
            vi = c * vi + sig * g
            xi += half_h * vi
            a = half_kick * (s - math.cos(_TWO_PI * xi))
            vi += a
        x[i] = xi
        v[i] = vi


@numba.njit(cache=True)
def gaussians(state, n):
    """n standard normals from the first stream (used by tests of the generator)."""
    out = np.empty(n)
    st = state[0]
    for k in range(0, n - 1, 2):
        u1 = _uniform_open0(st)
        u2 = _uniform_open0(st)
        r = math.sqrt(-2.0 * math.log(u1))
        out[k] = r * math.cos(_TWO_PI * u2)
        out[k + 1] = r * math.sin(_TWO_PI * u2)
    if n % 2:
        u1 = _uniform_open0(st)
        u2 = _uniform_open0(st)
        out[n - 1] = math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)
    return out


def seed_states(n_walkers: int, row: int, root: int, tag: int) -> np.ndarray:
    """Independent xoshiro states for each walker of one grid row: SeedSequence with the
    ids first (method tag, row index) and the root seed last."""
    ss = np.random.SeedSequence([int(tag), int(row), int(root)])
    st = ss.generate_state(4 * n_walkers, dtype=np.uint64).reshape(n_walkers, 4)
    st[np.all(st == 0, axis=1), 0] = 1  # the all-zero state is the one forbidden state
    return st
