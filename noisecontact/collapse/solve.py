"""The global weighted least-squares fit of a collapse law.

docs/physics.md, "Collapse fits", step 4: all points at once with
scipy.optimize.least_squares (trust-region reflective, analytic Jacobian) in the
bounded, well-scaled coordinates of `problem.pack`, from each start of the staged
start; the lowest chi^2 wins.
"""
from __future__ import annotations

import numpy as np
from scipy import optimize

from .problem import CollapseProblem, model_values, pack, phys_jacobian, unpack

TOL = 1e-13  # ftol = xtol = gtol of least_squares


def solve_collapse(prob: CollapseProblem, phys0: dict, L0) -> tuple[dict, np.ndarray, object]:
    """Least squares from one start: (physical shape values, prefactor(s), the scipy result or None)."""
    z0, lo, hi, sc = pack(prob, phys0, L0)

    def fun(z):
        phys, L, _ = unpack(prob, z, sc)
        return (prob.y - model_values(prob, phys, L)) / prob.sigma

    def jac(z):
        phys, L, d = unpack(prob, z, sc)
        J = phys_jacobian(prob, phys)
        m = len(prob.free)
        J[:, :m] *= d
        return J

    if z0.size == 0:
        phys, L, _ = unpack(prob, z0, sc)
        return phys, L, None
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        res = optimize.least_squares(fun, z0, jac=jac, bounds=(lo, hi), method="trf", x_scale=1.0,
                                     ftol=TOL, xtol=TOL, gtol=TOL, max_nfev=500)
    phys, L, _ = unpack(prob, res.x, sc)
    return phys, L, res


def global_fit(prob: CollapseProblem, starts) -> tuple[dict, np.ndarray, object]:
    """`solve_collapse` from every start; the lowest chi^2 wins (a later start by more than 1e-12 relative)."""
    best = None
    for phys0, L0 in starts:
        phys, L, res = solve_collapse(prob, phys0, L0)
        cost = float(np.sum(((prob.y - model_values(prob, phys, L)) / prob.sigma) ** 2))
        if best is None or cost < best[0] - 1e-12 * max(cost, 1e-300):
            best = (cost, phys, L, res)
    return best[1], best[2], best[3]
