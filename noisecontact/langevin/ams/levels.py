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
        srt[:] = mx
        srt.sort()
        Z = srt[k - 1]
    ns = 0
    for i in range(mx.shape[0]):
        if mx[i] > Z:
            surv[ns] = i
            ns += 1
    return Z, ns
