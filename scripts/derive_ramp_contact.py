"""Eq. (A4) under a moving load: a symbolic check of the equation of motion the `contact`
ramp kernel integrates (docs/physics.md, "Eq. A4 under a moving load"; docs/ramps.md).

The Lagrangian of A1 in the code's units (x = a/a0, time unit tau_c, energies in U_b):

    L = (eps_c / 2) (d/dt d(x, s))^2 - u(x, s),    d(x, s) = du/ds  (delta = -(U_b/Pc) d),

with s = s0 + v t moving.  This script derives the Euler-Lagrange equation with sympy from
L itself (no hand algebra), adds friction x x' and the noise, and checks that

    mu x'' + (1/2) mu_x x'^2 + 2 eps_c v D D_s x' + eps_c D d_ss v^2 = -u_x - x x' + noise,
    mu = eps_c D^2,  D = d_x,

that d_ss = 0 for every geometry (u is quadratic in s), and that the kernel's variables
(x, w), w = sqrt(eps_c) (D x' + v d_s) (the displacement rate), with

    w' = (-u_x - x x' + noise) / sqrt(mu),     x' = (w - sqrt(eps_c) v d_s) / sqrt(mu),

reproduce the same equation.  Then it prints the size of the moving-load term against the
friction, 2 eps_c v D D_s / x, at the well and the barrier of the paper's sphere (and the
cone, flat punch) for the loading rates of configs/ramp_sphere.yaml and faster ones.

Needs sympy (not a dependency of noisecontact: `pip install sympy`).  Run:
    python scripts/derive_ramp_contact.py [--json OUT.json]
"""
from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np


def symbolic() -> dict:
    import sympy as sp

    t, v, s0, eps, X = sp.symbols("t v s0 epsilon_c X", positive=True)
    A = sp.symbols("A0:5")
    B = sp.symbols("B0:5")
    C = sp.symbols("C0:5")
    powers = (5, 3, 2, 1, -1)
    x = sp.Function("x")(t)
    s = s0 + v * t

    def u_of(xx, ss):
        return sum((A[i] + B[i] * ss + C[i] * ss**2) * xx**p for i, p in enumerate(powers))

    S = sp.Symbol("S")
    d_of = lambda xx, ss: sp.diff(u_of(xx, S), S).subs(S, ss)  # noqa: E731
    L = eps / 2 * sp.diff(d_of(x, s), t) ** 2 - u_of(x, s)
    xd = sp.diff(x, t)
    EL = sp.diff(sp.diff(L, xd), t) - sp.diff(L, x)  # = generalized force (-x x' + noise)
    # the claimed form, built from d, D at (X, S)
    d = d_of(X, S)
    D = sp.diff(d, X)
    mu = eps * D**2
    d_s, D_s, d_ss = sp.diff(d, S), sp.diff(D, S), sp.diff(d, S, 2)
    ux = sp.diff(u_of(X, S), X)
    xdd = sp.diff(x, t, 2)
    claim = mu * xdd + sp.diff(mu, X) / 2 * xd**2 + 2 * eps * v * D * D_s * xd + eps * D * d_ss * v**2 + ux
    sub = {X: x, S: s}
    res1 = sp.simplify(sp.expand(EL - claim.subs(sub)))
    # the kernel's (x, w) form: w = sqrt(eps) (D x' + v d_s); sqrt(mu) w' = generalized force - ... check
    # sqrt(mu) dw/dt + u_x must equal EL (both = -x x' + noise)
    w = sp.sqrt(eps) * (D * xd + v * d_s).subs(sub)
    res2 = sp.simplify(sp.expand(sp.sqrt(eps) * D.subs(sub) * sp.diff(w, t) + ux.subs(sub) - EL))
    # the velocity relation x' = (w - sqrt(eps) v d_s) / sqrt(mu)
    res3 = sp.simplify((w - sp.sqrt(eps) * v * d_s.subs(sub)) / (sp.sqrt(eps) * D.subs(sub)) - xd)
    out = {"EL_minus_claim": str(res1), "xw_form_minus_EL": str(res2), "velocity_relation": str(res3),
           "d_ss": str(sp.simplify(d_ss)), "moving_load_term": str(sp.factor(2 * eps * v * D * D_s))}
    # D_s and d_s per geometry (from the package's exact (A, B, C))
    return out


def magnitudes() -> list:
    from noisecontact.config import parse_config
    from noisecontact.langevin.models import build_problem
    from noisecontact.langevin.steppers.ramp import ramp_coefficients
    from noisecontact.testing import config_yaml

    rows = []
    for geo in ("sphere", "cone", "flat"):
        cfg = parse_config(config_yaml(geo, noise={"barrier_over_kT": [20.0]}, method=["langevin"],
                                       langevin={"model": "contact"}))
        setup, opts = cfg.setup, cfg.section("langevin")
        ls = setup.landscape
        abc = ramp_coefficients(ls)
        p = build_problem(setup, opts, 0.5, float(cfg.grid().K[0]))
        eps_c, tau_c = p.eps, p.time_unit
        tc_over_t0 = tau_c / setup.time_scale
        pw = np.array([5.0, 3.0, 2.0, 1.0, -1.0])
        for s in (0.1, 0.5, 0.9):
            e = abc[1] + 2 * s * abc[2]
            f = 2 * abc[2]
            eq = ls.equilibria(np.array([s]))
            for where, xx in (("well x2", float(eq.x2[0])), ("barrier x1", float(eq.x1[0]))):
                D = float(np.sum(pw * e * xx ** (pw - 1)))
                Ds = float(np.sum(pw * f * xx ** (pw - 1)))
                coeff = 2 * eps_c * D * Ds / xx  # per unit v in tau_c units
                for vt0 in (9e-5, 0.09, 1.0, 10.0):
                    vc = vt0 * tc_over_t0
                    rows.append(dict(geometry=geo, s=s, where=where, x=xx, eps_c=eps_c, tau_c_over_tau0=tc_over_t0,
                                     v_tau0=vt0, v_tauc=vc, D=D, D_s=Ds, ratio_to_friction=coeff * vc))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the results here")
    a = ap.parse_args(argv)
    sym = symbolic()
    ok = sym["EL_minus_claim"] == "0" and sym["xw_form_minus_EL"] == "0" and sym["velocity_relation"] == "0" \
        and sym["d_ss"] == "0"
    for k, val in sym.items():
        print(f"{k:20s} {val}")
    print("symbolic check:", "PASSED" if ok else "FAILED")
    rows = magnitudes()
    print(f"\n{'geometry':8s} {'s':>4s} {'where':10s} {'x':>7s} {'eps_c':>7s} {'tc/t0':>6s} {'v tau0':>7s} "
          f"{'v tau_c':>8s} {'D':>7s} {'D_s':>7s} {'2 eps v D D_s / x':>18s}")
    for r in rows:
        print(f"{r['geometry']:8s} {r['s']:4.1f} {r['where']:10s} {r['x']:7.4f} {r['eps_c']:7.4f} "
              f"{r['tau_c_over_tau0']:6.2f} {r['v_tau0']:7.2g} {r['v_tauc']:8.3g} {r['D']:7.3f} {r['D_s']:7.3f} "
              f"{r['ratio_to_friction']:18.3g}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"symbolic": sym, "ok": ok, "magnitudes": rows}, fh, indent=1)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
