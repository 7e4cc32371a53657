"""The lane generator and its exact Gaussian."""
import numpy as np
import pytest
from scipy import stats

from noisecontact.langevin import rng
from noisecontact.testing import fill_normals, fill_normals_block


@pytest.mark.slow
def test_gaussian_is_exact_in_bulk_and_tails():
    st = rng.seed_lanes(np.random.SeedSequence([11, 0]), 256)
    out = np.empty((4000, 256))  # 1.02 M draws through the engine's block path
    fill_normals_block(st, out)
    z = out.ravel()
    n = z.size
    # KS against N(0,1): with 1e6 draws a biased ziggurat (e.g. a wrong layer table) fails
    assert stats.kstest(z, "norm").pvalue > 1e-3
    # moments within 5 standard errors (se of mean 1/sqrt(n), of variance sqrt(2/n))
    assert abs(z.mean()) < 5 / np.sqrt(n)
    assert abs(z.var() - 1) < 5 * np.sqrt(2 / n)
    # the tail path (|z| > r = 3.654) and the far tail: counts within 5 sigma of Poisson
    for c in (rng._R, 4.5):
        expect = 2 * stats.norm.sf(c) * n
        assert abs(np.count_nonzero(np.abs(z) > c) - expect) < 5 * np.sqrt(expect) + 1
    assert np.isfinite(z).all()


def test_block_path_equals_scalar_path():
    a = rng.seed_lanes(np.random.SeedSequence(5), 16)
    b = a.copy()
    o1 = np.empty((3000, 16))
    fill_normals_block(a, o1)
    o2 = np.empty((16, 3000))
    fill_normals(b, o2)
    assert np.array_equal(o1.T, o2)
    assert np.array_equal(a, b)


def test_xoshiro256pp_reference_sequence():
    # xoshiro256++ from state (1, 2, 3, 4); first output rotl(1 + 4, 23) + 1 = 5 * 2^23 + 1,
    # the next two from the published algorithm (Blackman & Vigna) run by hand in Python
    s = np.array([[1], [2], [3], [4]], dtype=np.uint64)
    got = [int(rng.next_u64(s, 0)) for _ in range(3)]
    assert got == [41943041, 58720359, 3588806011781223]


def test_seeding_is_deterministic_and_lanes_differ():
    a = rng.seed_lanes(np.random.SeedSequence([1, 2, 3]), 64)
    b = rng.seed_lanes(np.random.SeedSequence([1, 2, 3]), 64)
    c = rng.seed_lanes(np.random.SeedSequence([1, 2, 4]), 64)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert len({tuple(col) for col in a.T}) == 64
