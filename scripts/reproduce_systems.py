#!/usr/bin/env python
"""Figures A2 (rolling) and 6 (fibrils) for scripts/reproduce_paper.py.

Each entry of FIGURES is `fig(ctx) -> list[row]` (see reproduce_paper.py for `ctx`);
rows carry the paper's value beside ours and the procedure.  Fits use the team's
collapse fitter (`noisecontact.collapse.fit`, via ctx.fit or directly for windows).

    python scripts/reproduce_paper.py --only fig_A2_rolling fig6_fibrils
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from noisecontact.collapse import ModelSpec, fit, load_table  # noqa: E402
from noisecontact.rates.drift import log_drift_exact  # noqa: E402
from noisecontact.store import read_results  # noqa: E402


def fig_A2_rolling(ctx):
    """Fig. A2: rolling on a tilted sinusoid, Langevin (eq. A5, inertia 7/5) vs exact overdamped
    drift: the exponent n of ln V = ln V0 - B phi^n / K, phi = 1 - F/Fc."""
    cfg_path = ctx.configs / "rolling_fig_A2.yaml"
    path = ctx.sweep(cfg_path)
    cfg = ctx.config(cfg_path)
    st = cfg.setup
    rows = []
    try:
        from noisecontact.plotting import plot_methods

        plot_methods(read_results(path), ctx.out / "figA2_rolling_methods.png")
    except Exception as exc:  # plotting is a convenience; the numbers do not depend on it
        print(f"note: figA2 methods plot skipped: {exc}", file=sys.stderr)
    for method, label in (("rolling_langevin", "Langevin eq. A5 (inertia 7/5)"),
                          ("drift_exact", "exact overdamped drift")):
        fr, table = ctx.fit(path, method)
        ctx.plot(fr, table, f"figA2_collapse_{method}", title=f"fig. A2: {label}, Fc fixed")
        rows.append(ctx.row("fig. A2 rolling", f"n, {label}", "1.5 (Langevin)", fr,
                            procedure="barrier law ln V = ln V0 - B (1-F/Fc)^n / K, shared V0, Fc = pi U_b/lambda "
                                      "fixed, B free" + ("; weighted by velocity_stderr" if method ==
                                                         "rolling_langevin" else ", unweighted")))
        fr2, _ = ctx.fit(path, method, B_physical=True)
        rows.append(ctx.row("fig. A2 rolling", f"n, {label}, B = 2U_b/(m tau_L)", "1.5", fr2,
                            procedure="as above with B fixed: abscissa 2 U_b phi^n / (m K tau_L) (docs/physics.md, \"Rolling on a tilted periodic potential\")"))
    # the barrier itself: Delta V / U_b = sin(theta) - s theta ~ (2 phi)^{3/2} / 3
    s = np.unique(read_results(path).grid["reduced_load"])
    du = st.reduced_barrier(s)
    n_b = np.polyfit(np.log1p(-s), np.log(du), 1)[0]
    rows.append(ctx.row("fig. A2 rolling", "n of the barrier alone at the sweep's biases", "-",
                        ours=f"{n_b:.4f}", procedure="log-log line through Delta V(F) of the sinusoid",
                        ranges=f"F/Fc {s.min():.2g}-{s.max():.2g}"))
    # exact drift near Fc: Arrhenius slope, log-log against phi
    sn = 1 - np.geomspace(1e-2, 5e-2, 6)
    kT1 = st.U_b / 1.06e4
    K1 = 2 * kT1 / (st.m * st.tau_L)
    K2 = 0.8 * K1
    lv1 = log_drift_exact(sn * st.critical_force, K1, st.wavelength, st.U_b, st.m, st.tau_L)
    lv2 = log_drift_exact(sn * st.critical_force, K2, st.wavelength, st.U_b, st.m, st.tau_L)
    dV = -(lv1 - lv2) / (1 / kT1 - 1 / (0.8 * kT1))
    n_near = np.polyfit(np.log(1 - sn), np.log(dV), 1)[0]
    rows.append(ctx.row("fig. A2 rolling", "n near Fc from the exact drift's Arrhenius slope", "1.5 (Garg)",
                        ours=f"{n_near:.4f}", procedure="-d ln V/d(1/kT) at 10-110 kT, log-log slope vs 1-F/Fc",
                        ranges="1-F/Fc 0.01-0.05"))
    t = read_results(path).table("rolling_langevin")
    ratio = t["velocity"] / t["velocity_overdamped_exact"]
    rows.append(ctx.row("fig. A2 rolling", "V_Langevin / V_exact overdamped (inertia effect)", "not stated",
                        ours=f"{ratio.min():.3f} - {ratio.max():.3f} (median {np.median(ratio):.3f}; "
                             f"stderr ~{np.median(t['velocity_stderr'] / t['velocity']):.3f})",
                        procedure=f"damping ratio omega*mu*tau_L = {st.omega_tau:.3f} (m = {st.m:.3g} kg, our choice)",
                        ranges=f"F/Fc {s.min():.2g}-{s.max():.2g}"))
    return rows


def _sigma_fit(table, B, Pc, n=1.5, load_range=None, inv_K_range=None):
    """Shifted law ln nu = ln nu0 - B (sigma1 + 1/K) (1 - P/Pc)^n with n, B, Pc fixed."""
    tb = table.select(load_range=load_range, inv_K_range=inv_K_range) if (load_range or inv_K_range) else table
    fr = fit(tb, ModelSpec("shifted", "shared", False, {"n": n, "B": B, "Pc": Pc}), bootstrap=0, profiles=False)
    return fr, tb


def fig6_fibrils(ctx):
    """Fig. 6: fibrils (eq. 15 mean field with eq. 14 rates) at W = 0.04 and 0.01 J/m^2;
    the shifted collapse ln(nu m / W tau_L) vs (2U_b/m tau_L)(sigma1 + 1/K)(1-P/Pc)^1.5 and
    sigma = sigma1 U_b (paper: 48 pJ s^3/m^2)."""
    rows = []
    sigmas = {}
    for W in ("0.04", "0.01"):
        cfg_path = ctx.configs / f"fibrils_fig6_W{W}.yaml"
        path = ctx.sweep(cfg_path)
        cfg = ctx.config(cfg_path)
        ls = cfg.setup.landscape
        U_b = ls.energy_scale
        B = 2 * U_b / (cfg.setup.m * cfg.setup.tau_L)
        Pc = abs(ls.critical_load)
        table = load_table(path, method="fibrils_meanfield")
        fr, tb = _sigma_fit(table, B, Pc)
        ctx.plot(fr, tb, f"fig6_shifted_W{W}", title=f"fig. 6, W = {W}: shifted law, n = 1.5, B physical")
        s1, se1 = fr.values["sigma1"], fr.stderr.get("sigma1", float("nan"))
        sig = s1 * U_b * 1e12
        sigmas[W] = sig
        rows.append(ctx.row("fig. 6 fibrils", f"sigma = sigma1 U_b, W = {W} J/m^2 (pJ s^3/m^2)", "48", fr,
                            ours=f"{sig:.4g} +- {se1 * U_b * 1e12:.2g} (sigma1 = {s1:.4g} s^3/m^2)",
                            procedure="fibrils_meanfield with single_rate paper_eq14 (nu0 = W tau_L/m); shifted "
                                      "law, shared nu0, n = 1.5, B = 2U_b/(m tau_L), Pc fixed; fit of sigma1, ln nu0",
                            name="sigma1"))
        # sensitivity of sigma to the fit window (README: how sensitive sigma is)
        P = np.unique(tb.load)
        iK = np.unique(tb.inv_K)
        windows = {
            "low loads (P/Pc <= 0.5)": dict(load_range=(P.min(), 0.5 * Pc * 1.0001)),
            "high loads (P/Pc >= 0.4)": dict(load_range=(0.4 * Pc * 0.9999, P.max())),
            "weak noise half (large 1/K)": dict(inv_K_range=(np.median(iK), iK.max())),
            "strong noise half (small 1/K)": dict(inv_K_range=(iK.min(), np.median(iK))),
        }
        spread = []
        for label, win in windows.items():
            frw, _ = _sigma_fit(table, B, Pc, **win)
            spread.append(f"{label}: {frw.values['sigma1'] * U_b * 1e12:.3g}")
        frn, _ = _sigma_fit(table, B, Pc, n=1.4)
        spread.append(f"n = 1.4: {frn.values['sigma1'] * U_b * 1e12:.3g}")
        rows.append(ctx.row("fig. 6 fibrils", f"sigma vs fit window, W = {W} (pJ s^3/m^2)", "48 (no window given)",
                            ours="; ".join(spread), procedure="same fit on sub-windows of the sweep",
                            ranges=f"P/Pc {P.min() / Pc:.2g}-{P.max() / Pc:.2g}, 1/K {iK.min():.3g}-{iK.max():.3g}"))
        # bundle (N = 100) vs mean field on the same grid
        res = read_results(path)
        mf = res.table("fibrils_meanfield")["mean_rupture_time"]
        bd = res.table("fibril_bundle")["exact_mean_rupture_time"]
        r = bd / mf
        rows.append(ctx.row("fig. 6 fibrils", f"T bundle(N=100) / T mean field, W = {W}", "not computed",
                            ours=f"{r.min():.3f} - {r.max():.3f} (median {np.median(r):.3f})",
                            procedure="exact death-chain mean (fibril_bundle) over eq. 15, same eq. 14 rates",
                            ranges=f"P/Pc {P.min() / Pc:.2g}-{P.max() / Pc:.2g}"))
    rows.append(ctx.row("fig. 6 fibrils", "one sigma for both W? (sigma(0.01) / sigma(0.04))", "1 (one master line)",
                        ours=f"{sigmas['0.01'] / sigmas['0.04']:.3f}",
                        procedure="ratio of the two fitted sigma (pJ s^3/m^2)", ranges="-"))
    return rows


def fig_A1_contact(ctx):
    """Fig. A1: the appendix contact model (eq. A4, overdamped, Stratonovich) by AMS with
    error bars beside its exact quadrature, and the collapse exponent (paper: 1.38)."""
    cfg_path = ctx.configs / "figA1_contact.yaml"
    path = ctx.sweep(cfg_path)
    res = read_results(path)
    rows = []
    ams, exact = res.tables["ams"], res.tables["mfpt_contact"]
    z = (ams["log_rate"] - exact["log_rate"]) / (ams["rate_stderr"] / ams["rate"])
    span = exact["log_rate"].max() - exact["log_rate"].min()
    rows.append(ctx.row("fig. A1 contact", "AMS vs exact quadrature (same model)", "-",
                        ours=f"rms z = {np.sqrt(np.mean(z**2)):.2f}, max |z| = {np.abs(z).max():.2f}",
                        procedure="z = (ln rate_AMS - ln rate_exact) / (relative stderr of AMS)",
                        ranges=f"{z.size} points, ln rate spans {span:.1f} units"))
    for method, label in (("ams", "AMS (Langevin, eq. A4 overdamped)"), ("mfpt_contact", "exact quadrature")):
        for prefactor in ("per-load", "shared"):
            fr, table = ctx.fit(path, method, prefactor=prefactor)
            if prefactor == "shared":
                ctx.plot(fr, table, f"figA1_collapse_{method}", title=f"fig. A1: {label}, Pc fixed")
            rows.append(ctx.row("fig. A1 contact", f"n, {label}, {prefactor} nu0", "1.38", fr,
                                procedure=f"barrier law, {prefactor} prefactor, Pc = geometry's, B free"
                                          + ("; weighted by rate_stderr" if method == "ams" else "")))
    return rows


FIGURES = [fig_A2_rolling, fig6_fibrils, fig_A1_contact]


if __name__ == "__main__":
    import subprocess

    sys.exit(subprocess.call([sys.executable, str(ROOT / "scripts" / "reproduce_paper.py"), "--only",
                              *[f.__name__ for f in FIGURES], *sys.argv[1:]]))
