"""The `fit-events --plot` figure (matplotlib, Agg).

Clamp: left, the Kaplan-Meier survival of the lifetimes of each condition (censoring
taken into account) with the fitted exp(-k t); right, ln k of each condition (the MLE
D/T with its 95% interval) against the load with the fitted law at each noise strength.
Ramp: left, the rupture-load histogram of each condition with the fitted density
p(F) = k(F)/r exp(-int k/r dP); right, the binned rates (binned.binned_rates) with the
fitted ln k(F).
"""
from __future__ import annotations

import numpy as np

from .binned import binned_rates
from .models import log_hazard_integral, log_rate


def _condition_colors(n):
    import matplotlib.pyplot as plt

    cmap = plt.get_cmap("viridis")
    return [cmap(v) for v in (np.linspace(0.0, 0.9, n) if n > 1 else [0.3])]


def kaplan_meier(t, censored):
    """(times, survival just after each) of the product-limit estimator."""
    order = np.argsort(t, kind="stable")
    t, c = t[order], censored[order]
    at_risk = t.size - np.arange(t.size)
    factor = np.where(c, 1.0, 1.0 - 1.0 / at_risk)
    return t, np.cumprod(factor)


def plot_event_fit(fr, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plotting import check_png_path

    path = check_png_path(path)
    data, p, c = fr.data, fr.values, fr.spec.c
    uniq, inv = data.conditions()
    ncond = uniq.shape[0]
    cols = _condition_colors(ncond)
    sign = data.load_sign
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.8))
    if data.kind == "clamp":
        for j in range(ncond):
            sel = inv == j
            t, S = kaplan_meier(data.t[sel], data.censored[sel])
            k = float(np.exp(log_rate(np.array([uniq[j, 0]]), uniq[j, 1], p, c))[0])
            a1.step(t * k, S, where="post", color=cols[j], lw=1.2,
                    label=f"P = {uniq[j, 0] * sign:.3g} N" + (f", w = {uniq[j, 1]:.3g}" if data.n_noise > 1 else ""))
        x = np.linspace(0, 6, 100)
        a1.plot(x, np.exp(-x), "k--", lw=1, label="fit: exp(-k t)")
        a1.set_yscale("log")
        a1.set_ylim(max(1.0 / len(data), 1e-4), 1.05)
        a1.set_xlabel("k(P) t  (lifetime x fitted rate)")
        a1.set_ylabel("survival (Kaplan-Meier)")
        D = np.bincount(inv, weights=(~data.censored).astype(float), minlength=ncond)
        T = np.bincount(inv, weights=data.t, minlength=ncond)
        for wv in np.unique(uniq[:, 1]):
            m = uniq[:, 1] == wv
            ok = m & (D > 0)
            ln = np.log(D[ok] / T[ok])
            err = 1.96 / np.sqrt(D[ok])
            a2.errorbar(uniq[ok, 0] * sign, ln, yerr=err, fmt="o", ms=4, capsize=2,
                        color=cols[int(np.flatnonzero(m)[0])])
            P = np.linspace(0.8 * uniq[:, 0].min(), min(1.05 * uniq[:, 0].max(), p["Pc"] * (1 - 1e-9)), 200)
            a2.plot(P * sign, log_rate(P, wv, p, c), "-", color=cols[int(np.flatnonzero(m)[0])], lw=1)
        a2.set_ylabel("ln k  (1/s): events D/T per condition, fitted law")
    else:
        for j in range(ncond):
            sel = inv == j
            F = data.load[sel & data.ruptured]
            r, P0, wv = uniq[j]
            if F.size:
                label = f"r = {r:.3g} N/s" + (f", w = {wv:.3g}" if data.n_noise > 1 else "")
                if np.any(data.at_Pc[sel]):
                    label += f", {np.mean(data.at_Pc[sel]):.0%} at Pc"
                a1.hist(F * sign, bins=30, density=False, weights=np.full(F.size, 1.0 / sel.sum()),
                        histtype="step", color=cols[j], label=label)
            grid = np.linspace(P0, min(p["Pc"] * (1 - 1e-6), 1.1 * data.load.max()), 400)
            dens = np.exp(log_rate(grid, wv, p, c) - np.log(r)
                          - np.exp(log_hazard_integral(np.full(grid.size, P0), grid, wv, p, c) - np.log(r)))
            if F.size:
                width = (F.max() - F.min()) / 30 if F.max() > F.min() else 1.0
                a1.plot(grid * sign, dens * width, "-", color=cols[j], lw=1)
        a1.set_xlabel("rupture load (N)")
        a1.set_ylabel("fraction of pulls per bin; lines: fitted density")
        br = binned_rates(data)
        for j in range(ncond):
            m = br["condition"] == j
            if np.any(m):
                a2.plot(br["load"][m] * sign, br["log_rate"][m], "o", ms=3, color=cols[j])
        for wv in np.unique(uniq[:, 2]):
            P = np.linspace(data.load.min(), min(1.02 * data.load.max(), p["Pc"] * (1 - 1e-9)), 200)
            a2.plot(P * sign, log_rate(P, wv, p, c), "k-", lw=1)
        a2.set_ylabel("ln k (1/s): binned rates (points), fitted law (line)")
    a1.legend(fontsize=7)
    a2.set_xlabel("load P (N)")
    n = fr.to_dict()["parameters"]["n"]
    fig.suptitle(f"fit-events {fr.spec.model}: n = {n['value']:.4g}" +
                 ("" if n["fixed"] else f" [{n['ci_low'] or float('nan'):.4g}, {n['ci_high'] or float('nan'):.4g}]"))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
