"""Figures from results and collapse fits (matplotlib, Agg backend: headless).

* `plot_fit`       the collapse (ln rate against the fitted abscissa, one colour per load,
                   the master line, residual panel) beside the Arrhenius plot (ln rate
                   against 1/K per load with the fitted lines): figs. 2, 3d, 5, 6 of the paper;
                   with a third panel for the profiles of n and Pc when they were computed.
* `plot_methods`   Arrhenius plots of every method of a results file side by side, with
                   ln(rate / reference rate) below when there are several methods.
* `plot_landscape` U(a) at several loads (fig. 1b).
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .errors import InputError  # noqa: E402


def check_png_path(path) -> Path:
    """The path as a Path if a PNG can be written there; InputError naming what is wrong otherwise."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise InputError(f"{path}: plots are written as PNG; give a file name ending in .png")
    if path.parent and not path.parent.exists():
        raise InputError(f"{path.parent}: no such directory for the plot")
    if path.is_dir():
        raise InputError(f"{path}: is a directory; give a file name ending in .png")
    return path


def _colors(n):
    cmap = plt.get_cmap("viridis")
    return [cmap(v) for v in (np.linspace(0.0, 0.9, n) if n > 1 else [0.3])]


def _save(fig, path):
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_fit(fr, table, path, title: str | None = None) -> Path:
    """Arrhenius plot + collapse + residuals (+ profiles) of one collapse fit."""
    from .collapse.models import abscissa
    from .collapse.problem import model_values, prepare_problem

    path = check_png_path(path)
    prob = prepare_problem(table, fr.spec)
    v = fr.values
    L = np.atleast_1d(v["ln_nu0"])
    pred = model_values(prob, v, L)
    Lp = L[prob.group] if prob.per_load else np.full(prob.y.size, L[0])
    X = abscissa(prob.P, prob.inv_K, v["n"], v["Pc"], v["sigma1"])
    has_prof = bool(fr.profiles)
    ncol = 3 if has_prof else 2
    fig = plt.figure(figsize=(5.0 * ncol, 5.6), layout="constrained")
    gs = fig.add_gridspec(2, ncol, height_ratios=(3, 1))
    ax_a = fig.add_subplot(gs[:, 0])
    ax_c = fig.add_subplot(gs[0, 1])
    ax_r = fig.add_subplot(gs[1, 1], sharex=ax_c)
    cols = _colors(prob.n_groups)
    ylab = "ln(rate P_ref/P)" if fr.spec.divide_by_load else "ln rate"
    ln = table.load_name
    err = prob.sigma if prob.weighted else None
    for g in range(prob.n_groups):
        m = prob.group == g
        o = np.argsort(prob.inv_K[m])
        lab = f"{ln} = {prob.loads[g] * table.load_sign:.3g} N"
        if err is not None:
            ax_a.errorbar(prob.inv_K[m][o], prob.y[m][o], yerr=err[m][o], fmt="o", ms=3.5, color=cols[g], label=lab)
        else:
            ax_a.plot(prob.inv_K[m][o], prob.y[m][o], "o", ms=3.5, color=cols[g], label=lab)
        xs = np.linspace(0.0 if v["sigma1"] > 0 else prob.inv_K[m].min(), prob.inv_K[m].max(), 50)
        Lg = L[g] if prob.per_load else L[0]
        ax_a.plot(xs, Lg - v["B"] * (v["sigma1"] + xs) * (1 - prob.loads[g] / v["Pc"]) ** v["n"], "-",
                  color=cols[g], lw=1)
        ax_c.plot(X[m], prob.y[m] - Lp[m], "o", ms=3.5, color=cols[g])
        ax_r.plot(X[m], prob.y[m] - pred[m], "o", ms=3, color=cols[g])
    ax_a.set_xlabel("1/K (s$^3$/m$^2$)")
    ax_a.set_ylabel(ylab)
    ax_a.set_title("Arrhenius plot, fitted lines")
    ax_a.legend(fontsize=7, loc="best")
    xx = np.linspace(0, X.max() * 1.02, 50)
    ax_c.plot(xx, -v["B"] * xx, "k-", lw=1.2, label=f"slope -B = {-v['B']:.4g}")
    ax_c.set_ylabel(f"{ylab} - ln nu0" + ("(P)" if prob.per_load else ""))
    sig = "" if fr.spec.model == "barrier" else f"($\\sigma_1$ = {v['sigma1']:.3g} + 1/K)"
    ax_c.set_title(f"collapse: {fr.spec.label}, n = {v['n']:.4g}")
    ax_c.legend(fontsize=8)
    ax_r.axhline(0, color="k", lw=0.8)
    ax_r.set_xlabel(f"{sig or '(1/K)'} (1 - {ln}/{ln}c)$^n$  (s$^3$/m$^2$)")
    ax_r.set_ylabel("residual")
    plt.setp(ax_c.get_xticklabels(), visible=False)
    if has_prof:
        ax_p = fig.add_subplot(gs[:, 2])
        for name, style in (("n", "C0"), ("Pc", "C3")):
            p = fr.profiles.get(name)
            if not p:
                continue
            vals = np.asarray(p["values"])
            x = (vals - vals.mean()) / (np.ptp(vals) or 1.0)
            held = " (held fixed in the fit)" if p.get("held_fixed") else ""
            ax_p.plot(x, p["delta_chi2"], "o--" if held else "o-", color=style, ms=3,
                      label=f"{name}{held}: {vals.min():.4g} .. {vals.max():.4g}")
        lowest = min(min(p["delta_chi2"]) for p in fr.profiles.values() if p)
        ax_p.set_ylim(min(-0.5, lowest - 0.5), 20.0)  # the 95% region; steeper parts are cut
        ax_p.axhline(3.84, color="k", ls="--", lw=0.8, label="95% level (3.84)")
        ax_p.set_xlabel("profiled value (scaled to its grid)")
        ax_p.set_ylabel("$\\Delta\\chi^2$")
        ax_p.set_title("profiles (others refitted)")
        ax_p.legend(fontsize=7)
    fig.suptitle(title or f"{table.source}" + (f" [{table.method}]" if table.method else ""), fontsize=10)
    return _save(fig, path)


def plot_methods(results, path, methods=None) -> Path:
    """Arrhenius plots of every method side by side (+ ln ratios to a reference)."""
    path = check_png_path(path)
    methods = list(methods or results.methods)
    if not methods:
        raise InputError(f"{results.path}: no methods to plot")
    ref = "mfpt" if "mfpt" in methods else methods[0]
    nrow = 2 if len(methods) > 1 else 1
    fig, axes = plt.subplots(nrow, len(methods), figsize=(4.6 * len(methods), 4.2 * nrow), squeeze=False,
                             sharey="row", layout="constrained")
    rt = results.table(ref)
    load_name = "F" if "F" in rt else "P"
    for j, m in enumerate(methods):
        t = results.table(m)
        if "log_rate" not in t or "K" not in t or load_name not in t:
            raise InputError(f"{results.path}: method '{m}' has no log_rate/K/{load_name} columns to plot")
        P, K, lr = t[load_name], t["K"], t["log_rate"]
        done = t.get("done", np.ones_like(P)).astype(bool) & np.isfinite(lr)
        loads = np.unique(P[done])
        cols = _colors(loads.size)
        ax = axes[0, j]
        se = t.get("rate_stderr")
        for c, p in zip(cols, loads):
            sel = done & (P == p)
            o = np.argsort(1 / K[sel])
            x, y = (1 / K[sel])[o], lr[sel][o]
            if se is not None and np.any(np.isfinite(se[sel])):
                with np.errstate(all="ignore"):
                    e = np.exp(np.log(se[sel][o]) - y)
                ax.errorbar(x, y, yerr=np.where(np.isfinite(e), e, 0), fmt="o-", ms=3, lw=0.8, color=c,
                            label=f"{load_name} = {p:.3g} N")
            else:
                ax.plot(x, y, "o-", ms=3, lw=0.8, color=c, label=f"{load_name} = {p:.3g} N")
        ax.set_title(m)
        ax.set_xlabel("1/K (s$^3$/m$^2$)")
        if j == 0:
            ax.set_ylabel("ln(rate / s$^{-1}$)")
            ax.legend(fontsize=7)
        if nrow == 2:
            axr = axes[1, j]
            rdone = rt.get("done", np.ones_like(rt["K"])).astype(bool)
            ok = done & rdone & np.isfinite(rt["log_rate"])
            for c, p in zip(cols, loads):
                sel = ok & (P == p)
                o = np.argsort(1 / K[sel])
                axr.plot((1 / K[sel])[o], (lr[sel] - rt["log_rate"][sel])[o], "o-", ms=3, lw=0.8, color=c)
            axr.axhline(0, color="k", lw=0.8)
            axr.set_xlabel("1/K (s$^3$/m$^2$)")
            if j == 0:
                axr.set_ylabel(f"ln(rate / rate$_{{{ref}}}$)")
    fig.suptitle(f"{results.path.name}: Arrhenius plots by method", fontsize=10)
    return _save(fig, path)


def plot_landscape(setup, path, reduced_loads=None) -> Path:
    """U(a) at several loads (fig. 1b) from `setup.landscape.energy(a, P)`."""
    path = check_png_path(path)
    ls = setup.landscape
    s_all = np.asarray(reduced_loads if reduced_loads is not None else (0.0, 0.2, 0.4, 0.6, 0.8, 1.0), dtype=float)
    if np.any((s_all < 0) | (s_all > 1)):
        raise InputError("landscape loads: reduced loads P/Pc must lie in [0, 1]")
    a0 = ls.length_scale
    x_hi = ls.x_wall if math.isfinite(ls.x_wall) else 1.4
    x = np.linspace(0.02, x_hi, 600)
    fig, ax = plt.subplots(figsize=(6.4, 4.6), layout="constrained")
    cols = _colors(s_all.size)
    tops, wells = [], []
    for c, s in zip(cols, s_all):
        P = s * ls.critical_load
        U = ls.energy(x * a0, np.full_like(x, P))
        ax.plot(x * a0 * 1e6, U * 1e12, color=c, label=f"P = {abs(P) * 1e6:.3g} uN tensile (P/Pc = {s:.2g})")
        if 0 < s < 1:
            eq = ls.equilibria(np.array([s]))
            for xi, mk in ((eq.x1[0], "^"), (eq.x2[0], "v")):
                Ui = float(ls.energy(np.array([xi * a0]), np.array([P]))[0])
                ax.plot(xi * a0 * 1e6, Ui * 1e12, mk, color=c, ms=6)
                (tops if mk == "^" else wells).append(Ui)
        else:
            wells.append(float(U[-1]) if math.isfinite(ls.x_wall) else float(np.min(U[x > 0.5])))
    Ub = ls.energy_scale
    lo = min(wells) - 0.25 * Ub
    hi = (max(tops) if tops else 0.0) + 0.6 * Ub
    ax.set_ylim(lo * 1e12, hi * 1e12)
    ax.set_xlim(0, x_hi * a0 * 1e6)
    if math.isfinite(ls.x_wall):
        ax.axvline(ls.x_wall * a0 * 1e6, color="k", lw=1.5, ls="-")
    ax.set_xlabel("contact radius a (um)")
    ax.set_ylabel("U (pJ)")
    ax.set_title(f"{ls.geometry}: Pc = {ls.critical_load * 1e6:.4g} uN, U_b = {ls.energy_scale * 1e12:.4g} pJ"
                 "  (^ barrier top, v well)", fontsize=9)
    ax.legend(fontsize=7)
    return _save(fig, path)


#: line styles of the deterministic methods in the turnover figure (others cycle)
_TURNOVER_STYLE = {"mfpt_underdamped": dict(color="k", ls="-", lw=1.8),
                   "kramers": dict(color="C3", ls="--", lw=1.2),
                   "kramers_moderate": dict(color="C2", ls=":", lw=1.4),
                   "kramers_turnover": dict(color="C0", ls="-.", lw=1.4),
                   "mfpt": dict(color="C5", ls=(0, (5, 1, 1, 1)), lw=1.2)}
#: at most this many (load, noise) panels unless the caller selects some
MAX_TURNOVER_PANELS = 12


def log_tst_rates(config, reduced_load, K, tau_L) -> np.ndarray:
    """ln rate_TST (1/s) of the a-coordinate per row: (omega_w / 2 pi) exp(-barrier/kT_eff)
    (at the flat punch with the wall's partition function), by `rates.kramers.log_tst_rate`
    with each row's tau_L (kT_eff = m K tau_L / 2)."""
    from .methods.dispatch import with_tau_L
    from .rates.common import contact_scales
    from .rates.kramers import log_tst_rate
    from .rows import TaskRows

    s, K, tau = (np.asarray(v, dtype=float) for v in (reduced_load, K, tau_L))
    out = np.full(s.size, np.nan)
    Pc = config.setup.landscape.critical_load
    for t in np.unique(tau):
        sel = tau == t
        cfg = with_tau_L(config, t)
        rows = TaskRows(np.flatnonzero(sel), s[sel] * Pc, s[sel], K[sel])
        du, beta, _k1, k2, _cols = contact_scales(cfg.setup, rows)
        out[sel] = log_tst_rate(cfg.setup, rows, du, beta, k2)
    return out


def plot_turnover(results, path, methods=None, load_index=None, noise_index=None) -> Path:
    """The Kramers turnover: rate / rate_TST against omega_b tau_L (log-log), one panel per
    (load, noise) pair of a file with a damping axis; deterministic methods as lines,
    ensembles (finite rate_stderr) as points with error bars."""
    from .config import parse_config

    path = check_png_path(path)
    if not results.has_damping:
        raise InputError(f"{results.path}: no damping axis (sweep.damping) in this file; nothing to draw a "
                         "turnover figure from")
    methods = list(methods or results.methods)
    config = parse_config(str(results.attrs.get("config", "")))
    if not hasattr(config.setup, "landscape"):
        raise InputError(f"{results.path}: system '{config.system}' has no contact barrier for a turnover figure")
    g = results.grid
    shape = results.shape()
    log_tst = log_tst_rates(config, g["reduced_load"], g["K"], g["tau_L"])
    cols = {m: results.columns(m) for m in methods}
    ref = cols[methods[0]]
    x_all = None
    for m in methods:
        if "damping_ratio" in cols[m] and np.all(np.isfinite(cols[m]["damping_ratio"])):
            x_all = cols[m]["damping_ratio"]
            break
    if x_all is None:
        raise InputError(f"{results.path}: no damping_ratio column to plot against")
    li, ni = ref["load_index"], ref["noise_index"]
    pairs = [(i, j) for i in range(shape["load"]) for j in range(shape["noise"])
             if (load_index is None or i == load_index) and (noise_index is None or j == noise_index)]
    if not pairs:
        raise InputError(f"--load-index/--noise-index: no such panel (the file has {shape['load']} loads "
                         f"x {shape['noise']} noise values, counted from 0)")
    if len(pairs) > MAX_TURNOVER_PANELS:
        pairs = pairs[:MAX_TURNOVER_PANELS]
    ncol = min(3, len(pairs))
    nrow = math.ceil(len(pairs) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.8 * ncol, 4.0 * nrow), squeeze=False, layout="constrained")
    noise_key = str(results.grid_attrs.get("noise_key", "noise"))
    for k, (i, j) in enumerate(pairs):
        ax = axes[k // ncol, k % ncol]
        cell = (li == i) & (ni == j)
        for n_m, m in enumerate(methods):
            t = cols[m]
            if "log_rate" not in t:
                continue
            done = t.get("done", np.ones(cell.size)).astype(bool)
            sel = cell & done & np.isfinite(t["log_rate"])
            if not sel.any():
                continue
            o = np.argsort(x_all[sel])
            x = x_all[sel][o]
            y = np.exp(t["log_rate"][sel][o] - log_tst[sel][o])
            se = t.get("rate_stderr")
            if se is not None and np.any(np.isfinite(se[sel])):
                e = np.where(np.isfinite(se[sel][o]), se[sel][o], 0.0) * np.exp(-log_tst[sel][o])
                ax.errorbar(x, y, yerr=e, fmt="o", ms=4, capsize=2, color=f"C{(n_m + 6) % 10}", label=m)
            else:
                style = _TURNOVER_STYLE.get(m, dict(color=f"C{(n_m + 6) % 10}", ls="-", lw=1.0))
                ax.plot(x, y, marker="." if sel.sum() < 8 else None, label=m, **style)
        ax.axhline(1.0, color="0.6", lw=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("$\\omega_b \\tau_L$")
        if k % ncol == 0:
            ax.set_ylabel("rate / rate$_{TST}$")
        b = ref["barrier"][cell] / ref["kT_eff"][cell] if "barrier" in ref and "kT_eff" in ref else np.array([np.nan])
        bt = f"{b.min():.3g}" if np.ptp(b) <= 1e-9 * abs(b.max()) else f"{b.min():.3g}-{b.max():.3g}"
        nv = ref["noise_value"][cell][0] if "noise_value" in ref else j
        ax.set_title(f"P/Pc = {g['reduced_load'][cell][0]:.3g}, {noise_key} = {nv:.4g}\n"
                     f"barrier/kT_eff = {bt}", fontsize=9)
        if k == 0:
            ax.legend(fontsize=7)
    for k in range(len(pairs), nrow * ncol):
        axes[k // ncol, k % ncol].set_visible(False)
    fig.suptitle(f"{results.path.name}: Kramers turnover (rate over the transition-state rate)", fontsize=10)
    return _save(fig, path)


def plot_ramp(results, path, methods=None) -> Path:
    """The dynamic-loading figure of a `protocol: ramp` file (docs/ramps.md): the mean (filled)
    and most probable (open) rupture load |P| against ln(loading rate) at each noise, exact
    methods as lines and stochastic ones with their standard errors; below, per loading rate
    (columns) and noise (rows), the histogram of the rupture loads of each stochastic method
    (`/rupture_loads/<method>/<row>`, the pulls that reached Pc left out and counted in the
    legend) with ramp_exact's density (`/rupture_load_density/ramp_exact/<row>`)."""
    from .store import read_ragged

    path = check_png_path(path)
    methods = [m for m in (methods or results.methods) if "mean_rupture_load" in results.table(m)]
    if not methods:
        raise InputError(f"{results.path}: no ramp method (mean_rupture_load column) to plot")
    t0 = results.table(methods[0])
    n_rate = int(np.max(t0["load_index"])) + 1
    n_noise = int(np.max(t0["noise_index"])) + 1
    shown = list(range(n_rate)) if n_rate <= 6 else list(np.linspace(0, n_rate - 1, 6).round().astype(int))
    noises = list(range(n_noise)) if n_noise <= 4 else list(np.linspace(0, n_noise - 1, 4).round().astype(int))
    fig = plt.figure(figsize=(max(9.0, 2.3 * len(shown)), 4.0 + 2.0 * len(noises)), layout="constrained")
    gs = fig.add_gridspec(1 + len(noises), len(shown), height_ratios=[2.2] + [1.0] * len(noises))
    ax = fig.add_subplot(gs[0, :])
    cols = _colors(n_noise)
    markers = {"ramp_exact": None}
    for mi, m in enumerate(methods):
        t = results.table(m)
        done = t.get("done", np.ones_like(t["K"])).astype(bool)
        for k in range(n_noise):
            sel = done & (t["noise_index"] == k)
            if not sel.any():
                continue
            o = np.argsort(t["loading_rate"][sel])
            x = np.log(t["loading_rate"][sel][o])
            mean, mode = -t["mean_rupture_load"][sel][o], -t["mode_rupture_load"][sel][o]
            nv = t["noise_value"][sel][0] if "noise_value" in t else t["K"][sel][0]
            lab = f"{m}, {results.grid_attrs.get('noise_key', 'K')} = {nv:.3g}"
            if m in markers:
                ax.plot(x, mean, "-", color=cols[k], lw=1.2, label=f"{lab}: mean")
                ax.plot(x, mode, "--", color=cols[k], lw=1.0, label=f"{lab}: most probable")
            else:
                se = t.get("mean_rupture_load_stderr")
                sm = t.get("mode_rupture_load_stderr")
                ax.errorbar(x, mean, yerr=None if se is None else se[sel][o], fmt="os^dv"[mi % 5], ms=4,
                            color=cols[k], lw=0, elinewidth=0.8, label=f"{lab}: mean")
                ax.errorbar(x, mode, yerr=None if sm is None else np.nan_to_num(sm[sel][o]), fmt="os^dv"[mi % 5],
                            ms=4, mfc="none", color=cols[k], lw=0, elinewidth=0.6, label=f"{lab}: most probable")
    ax.set_xlabel("ln(loading rate / N s$^{-1}$)")
    ax.set_ylabel("rupture load |P| (N)")
    Pc = results.constants.get("Pc")
    if Pc is not None:
        ax.axhline(-Pc, color="k", lw=0.6, ls=":")
    ax.legend(fontsize=6, ncol=2)
    stoch = [m for m in methods if m != "ramp_exact"]
    for r, k in enumerate(noises):
        for c, i in enumerate(shown):
            axh = fig.add_subplot(gs[1 + r, c])
            row = int(np.flatnonzero((t0["load_index"] == i) & (t0["noise_index"] == k))[0])
            for m in stoch:
                ev = read_ragged(results.path, "rupture_loads", m, row)
                if ev is None or ev.size == 0:
                    continue
                cont = -ev["rupture_load"][~ev["at_Pc"] & ~(ev["censored"] if "censored" in ev.dtype.names else False)]
                if cont.size:
                    w = np.full(cont.size, 1.0 / ev.size)
                    bins = min(40, max(8, int(np.sqrt(cont.size))))
                    cnt, edges = np.histogram(cont, bins=bins, weights=w)
                    axh.stairs(cnt / np.diff(edges), edges, fill=True, alpha=0.4,
                               label=f"{m} ({int(ev['at_Pc'].sum())}/{ev.size} at Pc)")
            if "ramp_exact" in methods:
                d = read_ragged(results.path, "rupture_load_density", "ramp_exact", row)
                if d is not None and d.size:
                    axh.plot(-d["rupture_load"], d["density"], "k-", lw=1.0, label="ramp_exact")
            rate = t0["loading_rate"][row]
            axh.set_title(f"r = {rate:.3g} N/s", fontsize=7)
            axh.tick_params(labelsize=6)
            if c == 0:
                nv = t0["noise_value"][row] if "noise_value" in t0 else t0["K"][row]
                axh.set_ylabel(f"{results.grid_attrs.get('noise_key', 'K')} = {nv:.3g}\ndensity (1/N)", fontsize=7)
            axh.legend(fontsize=5)
    fig.suptitle(f"{results.path.name}: rupture load against ln(loading rate), and its distributions", fontsize=10)
    return _save(fig, path)
