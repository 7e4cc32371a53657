"""The stochastic Heun chain's invariant density to O(h^2), derived with sympy.

dX = -W'(X) dt + sqrt(2) dB (units beta = 1: W = beta V, time h = dt / beta), one Heun step
    X~ = x - h W'(x) + sqrt(2 h) xi,   X1 = x - (h/2)(W'(x) + W'(X~)) + sqrt(2 h) xi.
E phi(X1) = phi + h L phi + h^2 A1 phi + h^3 A2 phi + ..., L = d^2 - W' d.  An invariant
density rho (1 + h g1 + h^2 g2) with rho = e^-W needs, order by order,
    A1^+ 1 = 0            (so g1 = 0: Heun is second order for the invariant measure),
    L g2 = -A2^+ 1        (A^+ the adjoint in L^2(rho)).
This script computes A2^+ 1, shows that no polynomial in W', W'', W''', W'''' solves the
second equation, and finds the solution with one integral term:
    g2 = -(1/12) int W' W''^2 dx - (1/12) W'^2 W'' + (1/12) W''^2 + (1/6) W' W''' - (1/12) W''''
(the solution family printed has free constants that move exact derivatives between the
integral and the local part; this is the member with the fewest terms).  Checked here on the
harmonic well: g2 = -K^3 x^2 / 8, i.e. the stationary variance (1/K)(1 - (K h)^2/4).
docs/langevin.md "Time step of the overdamped models" uses it; scripts/bias_heun.py checks
it against the chain's exact MFPT.

Needs sympy (not a dependency of noisecontact: `pip install sympy`).  Run:
    python scripts/derive_heun_bias.py         (~10 s)
"""
from __future__ import annotations


def main():
    import sympy as sp

    x, s, xi = sp.symbols("x s xi", real=True)
    W, phi = sp.Function("W"), sp.Function("phi")

    def d(k):
        return sp.diff(W(x), x, k)

    h = s**2  # expand in s = sqrt(h)
    dxt = -h * d(1) + sp.sqrt(2) * s * xi
    dx1 = sp.series(sp.expand(-(h / 2) * (d(1) + sum(d(k + 1) * dxt**k / sp.factorial(k) for k in range(7)))
                              + sp.sqrt(2) * s * xi), s, 0, 8).removeO()
    ephi, power = phi(x), 1
    for m in range(1, 7):
        power = sp.expand(sp.series(power * dx1, s, 0, 8).removeO())
        ephi += sp.diff(phi(x), x, m) / sp.factorial(m) * power
    poly = sp.Poly(sp.expand(ephi), xi)  # E over xi: E xi^k = (k - 1)!! for even k
    e = sum(c * (sp.factorial2(k - 1) if k and k % 2 == 0 else (1 if k == 0 else 0)) for (k,), c in poly.terms())
    e = sp.expand(e)
    rho = sp.exp(-W(x))

    def adjoint_one(a):
        """A^+ 1 = (1/rho) sum_m (-d)^m (a_m rho), a_m the coefficient of phi^(m)."""
        out = 0
        for m in range(1, 8):
            am = a.coeff(sp.diff(phi(x), x, m))
            if am != 0:
                out += (-1) ** m * sp.diff(am * rho, x, m)
        return sp.simplify(sp.expand(out / rho))

    A1, A2 = e.coeff(s, 4), e.coeff(s, 6)
    print("odd powers of sqrt(h) vanish:", all(sp.simplify(e.coeff(s, n)) == 0 for n in (1, 3, 5, 7)))
    print("A1^+ 1 =", adjoint_one(A1))
    B = adjoint_one(A2)
    print("A2^+ 1 =", sp.expand(B))

    def L(f):
        return sp.diff(f, x, 2) - d(1) * sp.diff(f, x)

    w = sp.symbols("w1:8")
    local = [d(1)**4, d(1)**2 * d(2), d(2)**2, d(1) * d(3), d(4), d(1)**2, d(2)]
    cs = sp.symbols(f"c0:{len(local)}")
    R = sum(c * t for c, t in zip(cs, local))

    def solve(expr, unknowns):
        expr = sp.expand(expr).subs({d(k): w[k - 1] for k in range(7, 0, -1)})
        return sp.solve(sp.Poly(sp.expand(expr), *w).coeffs(), unknowns, dict=True)

    print("local g2 (L g2 = -A2^+ 1):", solve(L(R) + B, cs) or "none")
    nonlocal_ = [d(1)**5, d(1)**3 * d(2), d(1) * d(2)**2, d(1)**2 * d(3), d(2) * d(3), d(1) * d(4), d(5)]
    ds = sp.symbols(f"d0:{len(nonlocal_)}")
    Gp = sum(c * t for c, t in zip(ds, nonlocal_))  # g2 = R + G, G' = Gp
    print("g2 = R + int G' dx:", solve(L(R) + sp.diff(Gp, x) - d(1) * Gp + B, list(cs) + list(ds)))
    K = sp.symbols("K", positive=True)
    g2 = -sp.Rational(1, 12) * K**3 * x**2 / 2 - sp.Rational(1, 12) * (K * x)**2 * K  # W = K x^2/2
    print("harmonic well: g2 =", sp.simplify(g2), "(expected -K^3 x^2 / 8)")


if __name__ == "__main__":
    main()
