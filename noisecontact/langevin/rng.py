"""Lane-parallel xoshiro256++ with an exact ziggurat Gaussian, for numba kernels.

API (small on purpose; other engines may reuse it):

    state = seed_lanes(seed_seq, n_lanes)   # (4, n_lanes) uint64, structure of arrays,
                                            # from a numpy.random.SeedSequence
    # inside an @njit kernel, lane l:
    r = next_u64(state, l)                  # raw 64 bits, advances lane l
    u = next_double(state, l)               # uniform in [0, 1) with 53 bits
    z = normal(state, l)                    # exact N(0, 1) (256-layer ziggurat)

    # fast vectorisable path inside a kernel's lane loop (see steppers/overdamped.py):
    r, z, slow = ziggurat_fast(state, l)    # z exact unless `slow` (~0.7% of draws) ...
    z = normal_finish(state, l, r)          # ... which this finishes exactly
    # the same for a whole block of lanes:
    bad = normal_block(state, z, raw)       # fills z[l] for every lane (raw: uint64
                                            # scratch); returns how many lanes took the
                                            # slow path, already completed exactly

Generator: xoshiro256++ 1.0 (Blackman & Vigna 2019), period 2^256 - 1, one independent
state per lane seeded with 256 bits from SeedSequence.generate_state (a lane state can
never be all zero: SeedSequence output is hashed; we still guard it).  Streams are
derived by the caller as SeedSequence([ids..., root_seed]) so every (method, row, batch)
gets its own, independent of process and order.

Gaussian: the 256-layer ziggurat of Marsaglia & Tsang (2000) in the 64-bit form numpy
uses (8 bits of layer index, 1 sign bit, 52 bits of abscissa), exact: the rectangle test
accepts ~99.3% of draws; wedge and tail draws (Marsaglia's exact tail method) are
finished by `normal_finish`, which continues the same rejection loop.  The block
routine splits the two so the common path vectorises (AVX2/AVX-512 gathers).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from .steppers import FASTMATH

N_LAYERS = 256
_R = 3.6541528853610088  # start of the tail
_V = 0.00492867323399  # area of each layer
_M1 = float(2**52)


def _tables():
    """Ziggurat tables (ki uint64 thresholds, wi widths, fi densities), numpy's layout."""
    ki = np.zeros(N_LAYERS, dtype=np.uint64)
    wi = np.zeros(N_LAYERS)
    fi = np.zeros(N_LAYERS)
    dn = tn = _R
    q = _V / math.exp(-0.5 * dn * dn)
    ki[0] = np.uint64(int((dn / q) * _M1))
    ki[1] = 0
    wi[0] = q / _M1
    wi[N_LAYERS - 1] = dn / _M1
    fi[0] = 1.0
    fi[N_LAYERS - 1] = math.exp(-0.5 * dn * dn)
    for i in range(N_LAYERS - 2, 0, -1):
        dn = math.sqrt(-2.0 * math.log(_V / dn + math.exp(-0.5 * dn * dn)))
        ki[i + 1] = np.uint64(int((dn / tn) * _M1))
        tn = dn
        fi[i] = math.exp(-0.5 * dn * dn)
        wi[i] = dn / _M1
    return ki, wi, fi


KI, WI, FI = _tables()
_INV_R = 1.0 / _R
_MASK52 = np.uint64(0x000FFFFFFFFFFFFF)


def seed_lanes(seed_seq: np.random.SeedSequence, n_lanes: int) -> np.ndarray:
    """(4, n_lanes) uint64 lane states from a SeedSequence (256 bits per lane)."""
    st = seed_seq.generate_state(4 * n_lanes, dtype=np.uint64).reshape(n_lanes, 4).T.copy()
    zero = ~np.any(st != 0, axis=0)
    st[0, zero] = np.uint64(0x9E3779B97F4A7C15)  # never all-zero (probability 2^-256)
    return np.ascontiguousarray(st)


@nb.njit(inline="always")
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@nb.njit(inline="always", cache=True)
def next_u64(s, l):
    s0 = s[0, l]
    s1 = s[1, l]
    s2 = s[2, l]
    s3 = s[3, l]
    result = _rotl(s0 + s3, 23) + s0
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    s[0, l] = s0
    s[1, l] = s1
    s[2, l] = s2
    s[3, l] = s3
    return result


@nb.njit(inline="always", cache=True)
def next_double(s, l):
    return float(next_u64(s, l) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@nb.njit(inline="always", cache=True, fastmath=FASTMATH, error_model="numpy")
def ziggurat_fast(s, l):
    """The vectorisable common path of one Gaussian draw on lane l (advances the lane).

    Returns (r, z, slow): z is exact N(0, 1) unless `slow` (the ~0.7% of draws that fail
    the rectangle test), which the caller finishes with `normal_finish(s, l, r)`.
    Inlined into the engine's lane loops so the generator fuses with the step.
    """
    r = next_u64(s, l)
    idx = np.int64(r & np.uint64(0xFF))
    rr = r >> np.uint64(8)
    rabs = (rr >> np.uint64(1)) & _MASK52
    z = float(np.int64(rabs)) * WI[idx] * (1.0 - 2.0 * float(np.int64(rr & np.uint64(1))))
    return r, z, rabs >= KI[idx]


@nb.njit(inline="always", cache=True)
def took_slow_path(r):
    """Whether the draw whose first 64 bits are `r` failed the rectangle test: the `slow`
    flag of `ziggurat_fast`, recomputed from the saved r by the kernels' rare passes."""
    return ((r >> np.uint64(9)) & _MASK52) >= KI[np.int64(r & np.uint64(0xFF))]


@nb.njit(cache=True, error_model="numpy")
def normal_finish(s, l, r):
    """Finish one ziggurat draw from its first 64 bits `r`: the exact N(0, 1) value.  For
    an r that passed the rectangle test it returns the fast-path value of `ziggurat_fast`
    without drawing more."""
    while True:
        idx = r & np.uint64(0xFF)
        r = r >> np.uint64(8)
        sign = r & np.uint64(1)
        rabs = (r >> np.uint64(1)) & _MASK52
        i = np.int64(idx)
        x = float(rabs) * WI[i]
        if sign:
            x = -x
        if rabs < KI[i]:
            return x
        if i == 0:
            while True:
                xx = -_INV_R * math.log1p(-next_double(s, l))
                yy = -math.log1p(-next_double(s, l))
                if yy + yy > xx * xx:
                    return -(_R + xx) if sign else _R + xx
        else:
            if ((FI[i - 1] - FI[i]) * next_double(s, l) + FI[i]) < math.exp(-0.5 * x * x):
                return x
        r = next_u64(s, l)


@nb.njit(cache=True, error_model="numpy")
def normal(s, l):
    """One exact N(0, 1) draw from lane l."""
    r = next_u64(s, l)
    idx = np.int64(r & np.uint64(0xFF))
    rr = r >> np.uint64(8)
    rabs = (rr >> np.uint64(1)) & _MASK52
    if rabs < KI[idx]:
        x = float(rabs) * WI[idx]
        return -x if (rr & np.uint64(1)) else x
    return normal_finish(s, l, r)


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def normal_block(s, z, raw):
    """Fill z[:L] with exact N(0, 1) draws, one per lane; `raw` is a uint64 scratch of
    length L.  Returns how many lanes took the (exact) slow path."""
    L = z.shape[0]
    nbad = 0
    for l in range(L):  # vectorised: xoshiro + table gathers + select
        r, zl, slow = ziggurat_fast(s, l)
        z[l] = zl
        raw[l] = r
        nbad += slow
    if nbad:
        for l in range(L):
            if took_slow_path(raw[l]):
                z[l] = normal_finish(s, l, raw[l])
    return nbad
