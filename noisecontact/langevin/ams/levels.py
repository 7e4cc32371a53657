"""The AMS level step (Brehier et al. 2016, generalised unbiased form): given the running
maximum score of every particle, the level is the k-th smallest maximum, and *every*
particle at or below it is killed (ties included: in discrete time several particles
can share a level, and killing them all is what keeps the estimator unbiased).

A pure function of its inputs (the buffers are scratch and output), jitted so the AMS
kernel inlines it and callable from Python for tests.
"""
from __future__ import annotations

import numba as nb

from ..steppers import FASTMATH



@nb.njit(inline="always")
def _sift(a, i, n):
    """Sift a[i] down the max-heap a[:n]."""
    while True:
        c = 2 * i + 1
        if c >= n:
            return
        if c + 1 < n and a[c + 1] > a[c]:
            c += 1
        if a[c] <= a[i]:
            return
        a[i], a[c] = a[c], a[i]
        i = c


@nb.njit(inline="always")
def _heapsort(a, n):
    """Sort a[:n] ascending in place (no allocation: the AMS kernels run without NRT;
    `ndarray.sort` allocates its work stack)."""
    for i in range(n // 2 - 1, -1, -1):
        _sift(a, i, n)
    for e in range(n - 1, 0, -1):
        a[0], a[e] = a[e], a[0]
        _sift(a, 0, e)


@nb.njit(inline="always", error_model="numpy", fastmath=FASTMATH)
def select_level(mx, k, srt, surv):
    """Level step on the running maxima mx (N,), killing at least k of them.

    Returns (Z, n_surv): Z the k-th smallest of mx; the survivors are the particles with
    mx > Z, written in index order to surv[:n_surv]; the killed set is {i: mx[i] <= Z}.
    Z >= 1 means at least k particles were absorbed (the run is over); n_surv == 0 is
    extinction (every particle shares the level: p_hat = 0).  srt (N,) is scratch."""
    if k == 1:  # the minimum: one pass instead of a sort (the same Z)
        Z = mx[0]
        for i in range(1, mx.shape[0]):
            if mx[i] < Z:
                Z = mx[i]
    else:
        n = mx.shape[0]
        for i in range(n):
            srt[i] = mx[i]
        _heapsort(srt, n)
        Z = srt[k - 1]
    ns = 0
    for i in range(mx.shape[0]):
        if mx[i] > Z:
            surv[ns] = i
            ns += 1
    return Z, ns
