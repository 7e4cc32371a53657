"""An independent high-precision reference for the exact MFPT near Pc and at P -> 0.

Shares no code with noisecontact: the landscape's coefficients, roots and energies are
recomputed in 50-digit decimal arithmetic from the float load s itself (exact), and the
MFPT double integral

    T = beta d^2 int_{tb}^{1} dt int_t^{tR} dtau exp(phi(t) - phi(tau)),
    phi(t) = beta (u(x1 + d t) - u(x2)),  d = x2 - x1,

is evaluated in the well-conditioned variable t (the merging roots sit at t = 0 and 1
whatever 1 - P/Pc is).  `ode_log_mfpt` integrates the equivalent backward equation of
the inner integral,

    f(t) = int_t^{tR} exp(phi(t) - phi(tau)) dtau:   df/dt = phi'(t) f - 1,  f(tR) = 0,
    T = beta d^2 int_{tb}^{1} f dt,

with scipy's implicit Radau method (the slide past the barrier, where phi' grows like
t^2, in v = ln(-t)); it needs only phi'(t) = beta d u'(x1 + d t), formed in decimal, so no
difference of large exponents is ever rounded.  (A nested scipy quad of the double
integral in t with decimal exponent differences agrees to 3e-12 at 1 - P/Pc = 1e-3 and 1e-6
but its slide part stalls at 2.6e-8 with IntegrationWarnings at 1e-15, and it takes
minutes; the ODE takes 30-200 s per point on a loaded 2-core machine, so the tests
that use it are marked slow.)
"""
from __future__ import annotations

import math
from decimal import Decimal, localcontext


PREC = 50


def _coeffs(geometry: str, s: Decimal):
    """(c5, c3, c2, c1, cm) of docs/physics.md's table, exact in s."""
    if geometry == "sphere":
        six = Decimal(6) / 10
        return (Decimal(2) / 3, Decimal(0), (s / 2 - 1) / six, Decimal(0), -(s * s) / (Decimal(48) / 10))
    if geometry == "flat":
        return (Decimal(0), Decimal(0), Decimal(-1), Decimal(0), -2 * s * s)
    if geometry == "cone":
        return (Decimal(0), Decimal(2), Decimal(-3), Decimal(81) * s / 64, -Decimal(2187) * s * s / 32768)
    raise ValueError(geometry)


class DecimalLandscape:
    def __init__(self, geometry: str, s: float, x1_guess: float, x2_guess: float):
        self.geometry = geometry
        with localcontext() as ctx:
            ctx.prec = PREC
            self.s = Decimal(s)
            self.c = _coeffs(geometry, self.s)
            self.x1 = self._root(Decimal(x1_guess)) if s > 0 else Decimal(0)
            self.x2 = Decimal(1) if geometry == "flat" else self._root(Decimal(x2_guess))
            self.u2 = self.u(self.x2)
            self.barrier = self.u(self.x1) - self.u2
            self.d = self.x2 - self.x1

    def _root(self, x):
        c5, c3, c2, c1, cm = self.c
        for _ in range(12):  # Newton on x^2 u'(x), quadratic from a float start
            p = (((5 * c5 * x * x + 3 * c3) * x + 2 * c2) * x + c1) * x * x - cm
            dp = ((30 * c5 * x * x + 12 * c3) * x + 6 * c2) * x * x + 2 * c1 * x
            x = x - p / dp
        return x

    def u(self, x):
        c5, c3, c2, c1, cm = self.c
        v = (((c5 * x * x + c3) * x + c2) * x + c1) * x
        return v + cm / x if cm != 0 else v

    def curvature(self, x):
        c5, c3, c2, c1, cm = self.c
        v = 20 * c5 * x**3 + 6 * c3 * x + 2 * c2
        return v + 2 * cm / x**3 if cm != 0 else v


def ode_log_mfpt(dl: DecimalLandscape, beta: float, absorb_at: float, rtol: float = 1e-11) -> float:
    """log(T / tau0) from the backward equation for the inner integral (see module doc)."""
    import numpy as np
    from scipy.integrate import solve_ivp

    with localcontext() as ctx:
        ctx.prec = PREC
        x1, d = dl.x1, dl.d
        bd = Decimal(beta) * d
        c5, c3, c2, c1, cm = dl.c
        tb = float((Decimal(absorb_at) * x1 - x1) / d)

    def a(t: float) -> float:  # phi'(t) = beta d u'(x1 + d t), in decimal
        with localcontext() as c_:
            c_.prec = PREC
            x = x1 + d * Decimal(t)
            du = (((5 * c5 * x * x + 3 * c3) * x + 2 * c2) * x + c1)
            if cm != 0:
                du -= cm / (x * x)
            return float(bd * du)

    tR = 1.0
    if dl.geometry != "flat":
        tR = 2.0
        while True:  # where phi(tR) - phi(1) > 80 (phi' grows beyond the well)
            ts = np.linspace(1.0, tR, 200)
            if np.trapezoid([a(v) for v in ts], ts) > 80.0:
                break
            tR = 1.0 + 2.0 * (tR - 1.0)
    opts = dict(method="Radau", rtol=rtol, atol=1e-40)
    # the well side, t from tR down to 1 (f only)
    sol = solve_ivp(lambda t, y: [a(t) * y[0] - 1.0], (tR, 1.0), [0.0],
                    jac=lambda t, y: [[a(t)]], **opts)
    f = sol.y[0, -1]
    # t from 1 down to max(tb, -1): f and S = int_t^1 f
    lo = max(tb, -1.0)
    sol = solve_ivp(lambda t, y: [a(t) * y[0] - 1.0, -y[0]], (1.0, lo), [f, 0.0],
                    jac=lambda t, y: [[a(t), 0.0], [-1.0, 0.0]], **opts)
    f, S = sol.y[:, -1]
    if tb < -1.0:  # t = -exp(v), v from 0 to ln(-tb)
        def rhs(v, y):
            ev = math.exp(v)
            return [-ev * (a(-ev) * y[0] - 1.0), ev * y[0]]

        def jac(v, y):
            ev = math.exp(v)
            return [[-ev * a(-ev), 0.0], [ev, 0.0]]

        sol = solve_ivp(rhs, (0.0, math.log(-tb)), [f, S], jac=jac, **opts)
        S = sol.y[1, -1]
    return math.log(beta * float(d) ** 2 * S)

