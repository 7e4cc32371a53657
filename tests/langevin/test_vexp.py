"""The kernels' own exponential (langevin/steppers/vexp.py) against libm, and its lane loop
vectorises.

Tolerance: 1e-15 relative (the issue's accuracy bar; measured max 4.4e-16, i.e. 2 ulp,
over [-708, 709]); exactness where it is free: exp(0) = 1 and the clamp ends.
"""
import math
import platform
import re

import numba as nb
import numpy as np
import pytest

from noisecontact.langevin.steppers import FASTMATH
from noisecontact.langevin.steppers.vexp import vexp


@nb.njit(fastmath=FASTMATH, error_model="numpy")
def _lanes(a, out):
    for i in range(a.size):
        out[i] = vexp(a[i])


def test_vexp_matches_libm_to_1e15_inside_a_fastmath_loop():
    rng = np.random.default_rng(7)
    a = np.concatenate([rng.uniform(-0.35, 0.35, 200_000), rng.uniform(-40, 40, 200_000),
                        rng.uniform(-708, 709, 200_000), -np.geomspace(1e-300, 700, 2000)])
    out = np.empty_like(a)
    _lanes(a, out)
    rel = np.abs(out / np.exp(a) - 1)
    assert rel.max() < 1e-15, rel.max()
    assert vexp(0.0) == 1.0
    assert vexp(-1e300) == vexp(-708.0) > 0 and math.isfinite(vexp(1e300))
    # compiled first inside the fast-math loop above: fast-math reassociation would have folded
    # the rounding shift (t + M) - M (numba passes a caller's flags on unless a function sets its own)
    assert abs(vexp(0.3) / math.exp(0.3) - 1) < 1e-15


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86 assembly")
def test_vexp_lane_loop_vectorises():
    """The loop compiles to packed AVX arithmetic (no libm call keeps it scalar)."""
    f = nb.njit(fastmath=FASTMATH, error_model="numpy")(_lanes.py_func)
    a = np.linspace(-5, 0, 64)
    f(a, np.empty_like(a))
    asm = "\n".join(f.inspect_asm().values())
    assert re.search(r"v(fmadd\d+|mul|add)pd\s+%[yz]mm", asm), "vexp's lane loop did not vectorise"
