"""Start values of a collapse fit from straight lines (the staged start).

docs/physics.md, "Collapse fits", steps 1-3:

1. per-load Arrhenius lines ln nu = a_i - b_i / K (weighted straight lines);
2. for the shifted law a_i = ln nu0 - sigma1 b_i: the lines' common crossing point at
   1/K = -sigma1 gives sigma1 and ln nu0 (a straight-line fit of a_i against b_i);
3. b_i = B (1 - P_i/Pc)^n: a profile over Pc (if free) of the straight line
   ln b_i = ln B + n ln(1 - P_i/Pc) gives Pc, n and B (up to three distinct
   candidates along the correlated (n, Pc) valley, each a start of the global fit).
"""
from __future__ import annotations

import math

import numpy as np

from .models import abscissa
from .problem import N_BOUNDS, CollapseProblem


def linear_B_L(prob: CollapseProblem, n, Pc, sigma1):
    """Best B (if free) and prefactor(s) for fixed shape (n, Pc, sigma1): linear LSQ."""
    X = abscissa(prob.P, prob.inv_K, n, Pc, sigma1)
    cols = []
    if "B" not in prob.fixed:
        cols.append(-X)
    if prob.per_load:
        G = np.zeros((prob.P.size, prob.n_groups))
        G[np.arange(prob.P.size), prob.group] = 1.0
        cols.extend(G.T)
    elif "ln_nu0" not in prob.fixed:
        cols.append(np.ones_like(X))
    yy = prob.y.copy()
    if "B" in prob.fixed:
        yy = yy + prob.fixed["B"] * X
    if "ln_nu0" in prob.fixed and not prob.per_load:
        yy = yy - prob.fixed["ln_nu0"]
    A = np.array(cols).T / prob.sigma[:, None]
    coef, *_ = np.linalg.lstsq(A, yy / prob.sigma, rcond=None)
    i = 0
    if "B" in prob.fixed:
        B = prob.fixed["B"]
    else:
        B, i = float(coef[0]), 1
    if prob.per_load:
        L = coef[i:]
    elif "ln_nu0" in prob.fixed:
        L = np.array([prob.fixed["ln_nu0"]])
    else:
        L = coef[i:i + 1]
    return B, np.atleast_1d(L)


def arrhenius_lines(prob: CollapseProblem) -> list[dict]:
    """Weighted straight line ln nu = a - b/K at each load (the first stage)."""
    out = []
    for g in range(prob.n_groups):
        m = prob.group == g
        x, y, w = prob.inv_K[m], prob.y[m], 1.0 / prob.sigma[m] ** 2
        line = {"load": float(prob.loads[g]), "n_points": int(m.sum()), "intercept": None, "slope": None,
                "intercept_stderr": None, "slope_stderr": None, "Sxx": 0.0}
        if np.unique(x).size >= 2:
            W = w.sum()
            xb, yb = (w * x).sum() / W, (w * y).sum() / W
            Sxx = (w * (x - xb) ** 2).sum()
            b = -(w * (x - xb) * (y - yb)).sum() / Sxx
            a = yb + b * xb
            r = y - (a - b * x)
            s2 = 1.0 if prob.weighted else ((w * r * r).sum() / (m.sum() - 2) if m.sum() > 2 else np.nan)
            line.update(intercept=float(a), slope=float(b), Sxx=float(Sxx),
                        slope_stderr=float(math.sqrt(s2 / Sxx)) if np.isfinite(s2) else None,
                        intercept_stderr=float(math.sqrt(s2 * (1 / W + xb * xb / Sxx))) if np.isfinite(s2) else None)
        out.append(line)
    return out


def staged_start(prob: CollapseProblem) -> dict:
    """Start values from the per-load lines, their crossing point and a profile over Pc."""
    lines = arrhenius_lines(prob)
    fx = prob.fixed
    good = [ln for ln in lines if ln["slope"] is not None]
    info = {"lines": lines}
    # crossing point -> sigma1
    sigma1 = fx.get("sigma1", None)
    if sigma1 is None:
        if len(good) >= 2:
            a = np.array([ln["intercept"] for ln in good])
            b = np.array([ln["slope"] for ln in good])
            if np.ptp(b) > 0:
                slope, c = np.polyfit(b, a, 1)
                sigma1 = -slope
                info["crossing_point"] = {"inv_K": float(slope), "ln_rate": float(c)}
        if sigma1 is None:
            sigma1 = 0.0
        sigma1 = float(np.clip(sigma1, -0.9 * prob.inv_K.min(), 1e6 * prob.S))
    # slopes -> n, Pc, B
    n = fx.get("n", None)
    Pc = fx.get("Pc", None)
    pos = [ln for ln in good if ln["slope"] > 0]
    candidates = []
    if len(pos) >= 2 and not (n is None and Pc is None and len(pos) < 3):
        Pl = np.array([ln["load"] for ln in pos])
        lb = np.log([ln["slope"] for ln in pos])
        wts = np.array([ln["slope"] ** 2 * ln["Sxx"] for ln in pos])
        wts = wts / wts.max()

        def line_fit(Pc_try):
            lphi = np.log(1.0 - Pl / Pc_try)
            if n is None and "B" not in fx:
                A = np.stack([np.ones_like(lphi), lphi], 1)
                coef = np.linalg.lstsq(A * np.sqrt(wts)[:, None], lb * np.sqrt(wts), rcond=None)[0]
                lB, nn = coef
            elif n is None:
                lB = math.log(fx["B"])
                nn = float(np.sum(wts * lphi * (lb - lB)) / max(np.sum(wts * lphi**2), 1e-300))
            else:
                nn = n
                lB = float(np.sum(wts * (lb - nn * lphi)) / wts.sum()) if "B" not in fx else math.log(fx["B"])
            rss = float(np.sum(wts * (lb - lB - nn * lphi) ** 2))
            return rss, float(np.clip(nn, N_BOUNDS[0] * 1.01, N_BOUNDS[1] * 0.99)), float(math.exp(lB))

        if Pc is None:
            grid = prob.Pmax * (1.0 + np.geomspace(1e-4, 1e2, 121))
            prof = np.array([line_fit(pc)[0] for pc in grid])
            order = np.argsort(prof)
            picks = [grid[i] for i in order[:1]]
            # also a few distinct local candidates along the (n, Pc) valley
            for i in order[1:]:
                zi = math.log(grid[i] / prob.Pmax - 1.0)
                if all(abs(zi - math.log(p / prob.Pmax - 1.0)) > 1.0 for p in picks):
                    picks.append(grid[i])
                if len(picks) >= 3:
                    break
            info["Pc_profile"] = {"Pc": grid.tolist(), "rss": prof.tolist()}
            for pc in picks:
                _, nn, B = line_fit(pc)
                candidates.append((nn, pc, B))
        else:
            _, nn, B = line_fit(Pc)
            candidates.append((nn, Pc, B))
    if not candidates:
        nn = n if n is not None else 1.5
        for pc in ([Pc] if Pc is not None else [prob.Pmax * f for f in (1.2, 1.5, 3.0)]):
            candidates.append((nn, pc, None))
    starts = []
    for nn, pc, B in candidates:
        B_lin, L = linear_B_L(prob, nn, pc, sigma1)
        B = fx.get("B", B_lin if B_lin > 0 else (B if B else 1.0 / prob.S))
        if "B" not in fx and B_lin <= 0:
            B = B if B and B > 0 else 1.0 / prob.S
        starts.append(({"n": nn, "Pc": pc, "B": float(B), "sigma1": sigma1}, L))
    info["starts"] = [dict(s[0]) for s in starts]
    info["start"] = starts[0][0]
    return {"info": info, "starts": starts}

