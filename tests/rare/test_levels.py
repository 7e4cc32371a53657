"""The AMS level step `select_level` on hand-made arrays of running maxima: the level is
the k-th smallest maximum, every particle at or below it is killed (ties included), the
survivors are listed in index order, and extinction / absorption are what the kernel
reads them as."""
import numpy as np
import pytest

from noisecontact.langevin.ams import select_level


def _level(mx, k):
    mx = np.asarray(mx, dtype=float)
    srt = np.empty(mx.size)
    surv = np.full(mx.size, -1, dtype=np.int64)
    Z, ns = select_level(mx, k, srt, surv)
    return Z, ns, surv[:ns].tolist()


def test_k_th_smallest_sets_the_level_and_survivors_are_the_rest_in_order():
    mx = [0.7, 0.1, 0.5, 0.3, 0.9]
    assert _level(mx, 1) == (0.1, 4, [0, 2, 3, 4])
    assert _level(mx, 2) == (0.3, 3, [0, 2, 4])
    assert _level(mx, 3) == (0.5, 2, [0, 4])


def test_ties_at_the_level_are_all_killed():
    # k = 1 but two particles share the lowest maximum: both are killed (N - ns = 2),
    # which is what keeps the estimator prod (1 - K_j / N) unbiased in discrete time
    Z, ns, surv = _level([0.4, 0.2, 0.2, 0.6], 1)
    assert Z == 0.2 and ns == 2 and surv == [0, 3]
    # a tie above the k-th smallest is not touched
    assert _level([0.1, 0.5, 0.5, 0.3], 1) == (0.1, 3, [1, 2, 3])


def test_killed_set_is_the_complement_of_the_survivors():
    rng = np.random.default_rng(5)
    mx = np.round(rng.random(50), 1)  # coarse values: many ties
    for k in (1, 3, 10):
        Z, ns, surv = _level(mx, k)
        assert Z == np.sort(mx)[k - 1]
        killed = sorted(set(range(mx.size)) - set(surv))
        assert killed == np.flatnonzero(mx <= Z).tolist()
        assert surv == np.flatnonzero(mx > Z).tolist()
        assert len(killed) >= k


def test_all_equal_maxima_are_extinction():
    Z, ns, surv = _level([0.3, 0.3, 0.3], 1)
    assert Z == 0.3 and ns == 0 and surv == []


def test_level_at_one_means_k_particles_absorbed():
    # the kernel stops when Z >= 1: at least k particles reached score 1
    Z, ns, _ = _level([1.0, 1.0, 0.4], 1)
    assert Z == 0.4 and ns == 2
    Z, ns, _ = _level([1.0, 1.0, 0.4], 2)
    assert Z == 1.0 and ns == 0


@pytest.mark.parametrize("N, k", [(2, 1), (7, 3), (200, 1), (200, 10)])
def test_matches_a_plain_numpy_reference(N, k):
    mx = np.random.default_rng(N + k).random(N)
    Z, ns, surv = _level(mx, k)
    assert Z == np.partition(mx, k - 1)[k - 1]
    assert surv == np.flatnonzero(mx > Z).tolist() and ns == N - k  # continuous values: no ties
