"""The reduced energy u(x) = c5 x^5 + c3 x^3 + c2 x^2 + c1 x + cm / x and its derivatives.

Every geometry (sphere eq. 1, flat punch eq. 9, cone eq. 11) is this power sum with its
own coefficients (`Landscape.coefficients`, powers `POWERS`), so the polynomial and its
derivatives are written here once, in two forms:

* vectorised NumPy (`reduced_energy`, `reduced_force`, `reduced_curvature`): coefficient
  arrays of shape (..., 5) broadcasting against x, powers by `x**p`.  Used by the
  analytic work (roots, barriers, rates, dt choice).
* scalar numba (`u`, `du`, `du_d2u`, `du_d2u_inv`), inlined into the Langevin kernels
  and compiled there under the kernels' fastmath flags (`langevin.steppers.FASTMATH`):
  products of x^2 instead of `pow`, one reciprocal.

The two forms agree to rounding, not bit for bit (`x**4` is `pow` in NumPy, x2 * x2
here), and the numba results depend on how 1/x^2 is rounded: `du` and `du_d2u` take it as
one division 1 / (x x), `du_d2u_inv` as the square of 1 / x.  They differ in the last
bit for about one x in ten, so each kernel keeps the reading it has always used (the
results of every shipped config are bit-identical across refactorings): the overdamped
sweep and the contact model use the direct reciprocal, the overdamped guarded step and
the underdamped model the squared one.

numba's on-disk cache keys a kernel on its own file only: after editing the numba forms
here, delete the `__pycache__` of `langevin/steppers` and `langevin` (or touch those
files), or the cached kernels keep the old polynomial.
"""
from __future__ import annotations

import numba as nb
import numpy as np

POWERS = np.array([5.0, 3.0, 2.0, 1.0, -1.0])


# ---- vectorised NumPy ---------------------------------------------------------------

def reduced_energy(coeffs: np.ndarray, x: np.ndarray) -> np.ndarray:
    """u(x) = sum_k c_k x^p_k; coeffs has shape (..., 5) broadcasting against x[..., None]."""
    x = np.asarray(x, dtype=float)
    c = np.asarray(coeffs, dtype=float)
    return (c[..., 0] * x**5 + c[..., 1] * x**3 + c[..., 2] * x**2 + c[..., 3] * x
            + c[..., 4] / x)


def reduced_force(coeffs: np.ndarray, x: np.ndarray) -> np.ndarray:
    """du/dx."""
    x = np.asarray(x, dtype=float)
    c = np.asarray(coeffs, dtype=float)
    return (5 * c[..., 0] * x**4 + 3 * c[..., 1] * x**2 + 2 * c[..., 2] * x + c[..., 3]
            - c[..., 4] / x**2)


def reduced_curvature(coeffs: np.ndarray, x: np.ndarray) -> np.ndarray:
    """d2u/dx2."""
    x = np.asarray(x, dtype=float)
    c = np.asarray(coeffs, dtype=float)
    return (20 * c[..., 0] * x**3 + 6 * c[..., 1] * x + 2 * c[..., 2]
            + 2 * c[..., 4] / x**3)


# ---- scalar numba (inlined into the kernels) ---------------------------------------
# The kernels pass the five coefficients as scalars (c5, c3, c2, c1, cm) = c[0..4].

@nb.njit(inline="always")
def _du_terms(x, x2, ix2, c5, c3, c2, c1, cm):
    # u'(x) given x^2 and 1/x^2
    return 5.0 * c5 * x2 * x2 + 3.0 * c3 * x2 + 2.0 * c2 * x + c1 - cm * ix2


@nb.njit(inline="always")
def _d2u_terms(x, x2, ix, ix2, c5, c3, c2, cm):
    # u''(x) given x^2, 1/x and 1/x^2
    return 20.0 * c5 * x2 * x + 6.0 * c3 * x + 2.0 * c2 + 2.0 * cm * ix2 * ix


@nb.njit(inline="always")
def u(x, c5, c3, c2, c1, cm):
    """u(x)."""
    return c5 * x**5 + c3 * x**3 + c2 * x * x + c1 * x + cm / x


@nb.njit(inline="always")
def du(x, c5, c3, c2, c1, cm):
    """u'(x), with 1/x^2 as one division."""
    x2 = x * x
    return _du_terms(x, x2, 1.0 / x2, c5, c3, c2, c1, cm)


@nb.njit(inline="always")
def du_d2u(x, c5, c3, c2, c1, cm):
    """(u'(x), u''(x)), with 1/x^2 as one division (the reading of `du`)."""
    x2 = x * x
    ix2 = 1.0 / x2
    return (_du_terms(x, x2, ix2, c5, c3, c2, c1, cm),
            _d2u_terms(x, x2, 1.0 / x, ix2, c5, c3, c2, cm))


@nb.njit(inline="always")
def du_d2u_inv(x, c5, c3, c2, c1, cm):
    """(u'(x), u''(x)), with 1/x^2 as the square of 1/x."""
    ix = 1.0 / x
    ix2 = ix * ix
    x2 = x * x
    return (_du_terms(x, x2, ix2, c5, c3, c2, c1, cm),
            _d2u_terms(x, x2, ix, ix2, c5, c3, c2, cm))
