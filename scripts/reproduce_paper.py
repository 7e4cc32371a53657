#!/usr/bin/env python
"""Reproduce the paper's collapse exponents with the library, and print a table.

    python scripts/reproduce_paper.py [--out DIR] [--bootstrap N] [--json] [--only NAME ...]

Runs the shipped configs (configs/fig2_kramers_sphere.yaml, flat_punch.yaml, cone.yaml,
methods kramers + mfpt) through `noisecontact.sweep.run.run_sweep` into a temporary
directory, fits their collapses with `noisecontact.collapse` and prints one row per
quantity: the paper's value, ours (value +- standard error [95% interval]), the
procedure and the ranges used.  PNGs of every collapse go to --out.

Extending: a figure is a callable `fig(ctx) -> list[dict]` appended to FIGURES; each
row has keys figure, quantity, paper, ours, procedure, ranges.  `ctx` (a `Context`)
gives `ctx.sweep(config_path) -> results path` (cached per config), `ctx.fit(path,
method, **spec) -> FitResult` (with ctx.bootstrap resamples), `ctx.row(...)`,
`ctx.plot(fit, table, name)`, `ctx.out` (PNG directory), `ctx.work` (scratch) and
`ctx.configs` (the configs/ directory).  If `scripts/reproduce_systems.py` exists and
exposes FIGURES (Langevin fig. A1, rolling fig. A2, fibrils fig. 6, ...), those figures
are run after ours.
"""
from __future__ import annotations

import argparse
import importlib.util
import io
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from noisecontact.collapse import ModelSpec, fit, load_table  # noqa: E402
from noisecontact.config import load_config  # noqa: E402
from noisecontact.plotting import plot_fit, plot_methods  # noqa: E402
from noisecontact.store import read_results  # noqa: E402
from noisecontact.sweep.executors import SerialPool  # noqa: E402
from noisecontact.sweep.run import run_sweep  # noqa: E402


class Context:
    def __init__(self, out: Path, work: Path, bootstrap: int, seed: int = 0, fig2_grid: str = "full",
                 fig2_cache=None):
        self.out, self.work, self.bootstrap, self.seed = out, work, bootstrap, seed
        self.fig2_grid = fig2_grid  # "full" | "reduced" (FIG2_UNDERDAMPED)
        self.fig2_cache = fig2_cache  # directory of per-row exact solves (fig2_cached_exact), or None
        self.configs = ROOT / "configs"
        self._sweeps: dict = {}
        self.timings: dict = {}

    def sweep(self, config_path) -> Path:
        config_path = Path(config_path)
        if config_path not in self._sweeps:
            cfg = load_config(config_path)
            dst = self.work / (config_path.stem + ".h5")
            t0 = time.perf_counter()
            run_sweep(cfg, dst, pool=SerialPool(), quiet=True, overwrite=True, warn_stream=io.StringIO())
            self.timings[config_path.stem] = time.perf_counter() - t0
            self._sweeps[config_path] = (dst, cfg)
        return self._sweeps[config_path][0]

    def config(self, config_path):
        self.sweep(config_path)
        return self._sweeps[Path(config_path)][1]

    def fit(self, path, method, model="barrier", prefactor="shared", divide_by_load=False, fixed=None,
            free_Pc=False, B_physical=False):
        table = load_table(path, method=method)
        fx = dict(fixed or {})
        if not free_Pc and table.Pc_known:
            fx.setdefault("Pc", table.Pc_known)
        if B_physical:
            fx["B"] = table.B_physical
        fr = fit(table, ModelSpec(model, prefactor, divide_by_load, fx), bootstrap=self.bootstrap, seed=self.seed)
        return fr, table

    def plot(self, fr, table, name, title=None):
        return plot_fit(fr, table, self.out / f"{name}.png", title=title)

    @staticmethod
    def ours(fr, name="n"):
        p = fr.to_dict()["parameters"][name]
        if p["fixed"]:
            return f"{p['value']:.4g} (fixed)"
        return f"{p['value']:.4f} +- {p['stderr']:.2g} [{p['ci_low']:.4f}, {p['ci_high']:.4f}]"

    @staticmethod
    def ranges(fr):
        d = fr.data
        r = d.get("reduced_load_range")
        s = f"P/Pc {r[0]:.2g}-{r[1]:.2g}" if r else f"|P| {d['load_range_N'][0]:.3g}-{d['load_range_N'][1]:.3g} N"
        return (f"{s} ({d['n_loads']} loads), 1/K {d['inv_K_range'][0]:.3g}-{d['inv_K_range'][1]:.3g} s^3/m^2 "
                f"({d['n_points']} pts)")

    def row(self, figure, quantity, paper, fr=None, ours=None, procedure="", ranges=None, name="n"):
        if fr is not None:
            ours = ours or self.ours(fr, name)
            ranges = ranges or self.ranges(fr)
            interval = (f"bootstrap {fr.n_boot}" if fr.n_boot else "Wald")
            procedure = f"{procedure}; rms {fr.rms:.3g}; 95% CI {interval}"
        return {"figure": figure, "quantity": quantity, "paper": paper, "ours": ours, "procedure": procedure,
                "ranges": ranges or ""}


# ----------------------------------------------------------------------------------
def _barrier_exponent(landscape, s):
    """n of a least-squares line ln(dU/U_b) = n ln(1 - s) + c over the loads s (barrier alone)."""
    du = landscape.reduced_barrier(np.asarray(s))
    n, c = np.polyfit(np.log1p(-np.asarray(s)), np.log(du), 1)
    return float(n), float(math.exp(c))


def _geometry_figure(ctx, config_name, figure, paper_n, tag):
    path = ctx.sweep(ctx.configs / config_name)
    cfg = ctx.config(ctx.configs / config_name)
    ls = cfg.setup.landscape
    rows = []
    plot_methods(read_results(path), ctx.out / f"{tag}_arrhenius_methods.png")
    fr, table = ctx.fit(path, "kramers")
    ctx.plot(fr, table, f"{tag}_collapse_kramers_shared", title=f"{figure}: kramers, shared nu0, Pc fixed")
    rows.append(ctx.row(figure, "n, kramers (eq. 6)", paper_n, fr,
                        procedure="barrier law eq. 7, one shared nu0, Pc = geometry's, B free, unweighted"))
    fr2, table2 = ctx.fit(path, "kramers", prefactor="per-load")
    ctx.plot(fr2, table2, f"{tag}_collapse_kramers_perload", title=f"{figure}: kramers, per-load nu0, Pc fixed")
    rows.append(ctx.row(figure, "n, kramers, per-load nu0", paper_n, fr2,
                        procedure="barrier law, nu0 per load (exactly linear per load), Pc fixed, B free"))
    fr3, _ = ctx.fit(path, "kramers", B_physical=True)
    rows.append(ctx.row(figure, "n, kramers, B = 2U_b/(m tau_L)", paper_n, fr3,
                        procedure="barrier law, shared nu0, Pc fixed, B fixed to its physical value (eq. 7)"))
    fr4, _ = ctx.fit(path, "kramers", free_Pc=True)
    rows.append(ctx.row(figure, "n, kramers, Pc free", paper_n, fr4,
                        procedure=f"barrier law, shared nu0, Pc fitted ({fr4.values['Pc'] / abs(ls.critical_load):.4f}"
                                  " x geometry's), B free"))
    fr5, table5 = ctx.fit(path, "mfpt")
    ctx.plot(fr5, table5, f"{tag}_collapse_mfpt_shared", title=f"{figure}: exact MFPT, shared nu0, Pc fixed")
    rows.append(ctx.row(figure, "n, exact MFPT (same diffusion)", "-", fr5,
                        procedure="barrier law, shared nu0, Pc fixed, B free"))
    s = np.unique(np.round(table.load / abs(ls.critical_load), 12))
    n_b, c_b = _barrier_exponent(ls, s)
    rows.append(ctx.row(figure, "n of the barrier alone, dU/U_b ~ c (1-P/Pc)^n", paper_n,
                        ours=f"{n_b:.4f} (c = {c_b:.4f})",
                        procedure="log-log line through the exact barrier at the sweep's loads (no rates)",
                        ranges=f"P/Pc {s.min():.2g}-{s.max():.2g} ({s.size} loads)"))
    s_near = np.array([0.99, 0.995, 0.999])
    n_near, _ = _barrier_exponent(ls, s_near)
    rows.append(ctx.row(figure, "n of the barrier as P -> Pc", "1.5 (Garg)" if tag != "flat" else "2",
                        ours=f"{n_near:.4f}", procedure="local log-log slope of the exact barrier",
                        ranges="P/Pc 0.99-0.999"))
    res = read_results(path)
    dr = res.tables["kramers"]["damping_ratio"]
    rows.append(ctx.row(figure, "omega_b tau_L (eq. 2 needs << 1)", "not stated",
                        ours=f"{dr.min():.3g} - {dr.max():.3g}",
                        procedure="barrier frequency x tau_L at the sweep's loads (docs/physics.md, \"Two inertias: the a-coordinate mass and eq. A4\": underdamped)",
                        ranges=f"P/Pc {s.min():.2g}-{s.max():.2g}"))
    return rows


def fig2_sphere(ctx):
    """Fig. 2: Kramers rates of the JKR sphere, collapse exponent 1.45."""
    return _geometry_figure(ctx, "fig2_kramers_sphere.yaml", "fig. 2b sphere", "1.45", "fig2_sphere")


def flat_punch(ctx):
    """Sec. 2.1, eq. 9-10: flat punch, barrier ~ (1 - P/Pc)^2."""
    return _geometry_figure(ctx, "flat_punch.yaml", "eq. 10 flat punch", "~2", "flat")


def cone(ctx):
    """Sec. 2.1, eq. 11: cone, barrier ~ (1 - P/Pc)^1.4."""
    return _geometry_figure(ctx, "cone.yaml", "eq. 11 cone", "1.4", "cone")


def constants(ctx):
    """Known misprints of the paper (docs/physics.md, "Units and dimensionless scales" and "The flat punch"), computed."""
    from noisecontact.contact import FlatPunch

    rows = [ctx.row("eq. 7 / A2", "U_b coefficient (6 pi)^(5/3) / 10", "13.3",
                    ours=f"{(6 * math.pi) ** (5 / 3) / 10:.4f}", procedure="exact; the paper rounds it",
                    ranges="-")]
    fp = FlatPunch(punch_radius=20e-6, E_star=1e6, W=0.04)
    s = np.array([0.1, 0.3, 0.5, 0.8])
    ratio = fp.barrier_height(s * fp.critical_load) / fp.paper_eq10_barrier(s * fp.critical_load)
    rows.append(ctx.row("eq. 10", "flat-punch barrier eq. 9 / eq. 10 (prefactor pi vs 4/9)",
                        f"{4 / 9:.4f} W a^2 [...]", ours=f"ratio {ratio.min():.3f} - {ratio.max():.3f} "
                        f"(pi/(4/9) = {math.pi / (4 / 9):.3f}; 0.89, 0.44 are 8/9, 4/9 rounded)",
                        procedure="exact barrier from eq. 9 against eq. 10 as printed",
                        ranges="P/Pc 0.1-0.8"))
    return rows


#: the two grids of fig2_underdamped: the shipped config at the solver's default resolution, and
#: a reduced grid (2 loads x the 3 largest 1/K, resolution 0.3: ~3 CPU-s) for the script's CI test
FIG2_UNDERDAMPED = {"full": {"loads": None, "noise_index": None, "resolution": 1.0},
                    "reduced": {"loads": (0.3, 0.6), "noise_index": (1, 2, 3), "resolution": 0.3}}


def fig2_grid_rows(cfg, grid="full"):
    """The config's grid rows restricted to FIG2_UNDERDAMPED[grid]."""
    g = FIG2_UNDERDAMPED[grid]
    rows = cfg.grid()
    if g["loads"] is None:
        return rows
    inv_K = np.round(1.0 / rows.K, 9)
    levels = np.unique(inv_K)
    keep = np.isin(np.round(rows.reduced_load, 9), np.round(g["loads"], 9))
    keep &= np.isin(inv_K, levels[list(g["noise_index"])])
    return rows.take(np.flatnonzero(keep))


def fig2_solver_key(cfg) -> str:
    """What a cached fig. 2 solve depends on beyond its row and resolution: the config (its
    sha256) and the solver's source, i.e. every module the exact solver can reach
    (noisecontact/rates/ and contact/, errors.py, rows.py: the layering rule for rates/,
    tests/test_layering.py) and the package version.  16 hex digits of their sha256."""
    import hashlib

    import noisecontact

    pkg = Path(noisecontact.__file__).resolve().parent
    files = sorted([*pkg.joinpath("rates").rglob("*.py"), *pkg.joinpath("contact").rglob("*.py"),
                    pkg / "errors.py", pkg / "rows.py"])
    h = hashlib.sha256(f"{noisecontact.__version__}\n{cfg.sha256}\n".encode())
    for f in files:
        h.update(f.relative_to(pkg).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def fig2_cached_exact(cfg, rows, resolution, cache=None):
    """contact_underdamped_rates row by row; with `cache` (a directory) each row's result is
    stored as JSON (key: grid row index, resolution and `fig2_solver_key`, so a changed
    solver or config never reads a stale result) and read back on a rerun, so a long run
    can be resumed or filled by several processes."""
    from noisecontact.rates.underdamped_mfpt import contact_underdamped_rates

    keys = ("log_rate", "rate_error_estimate", "damping_ratio")
    out = {k: np.full(len(rows), np.nan) for k in keys}
    cpu = 0.0
    tag = None if cache is None else fig2_solver_key(cfg)
    for j in range(len(rows)):
        f = None if cache is None else Path(cache) / f"row{int(rows.index[j])}_res{resolution:g}_{tag}.json"
        if f is not None and f.exists():
            d = json.loads(f.read_text())
        else:
            t0 = time.process_time()
            r = contact_underdamped_rates(cfg.setup, rows.take([j]), resolution=resolution, quasi_stationary=False)
            d = {k: float(np.asarray(r[k])[0]) for k in keys}
            d["cpu_s"] = time.process_time() - t0
            if f is not None:
                f.parent.mkdir(parents=True, exist_ok=True)
                f.write_text(json.dumps(d))
        for k in keys:
            out[k][j] = d[k]
        cpu += d.get("cpu_s", 0.0)
    return out, cpu


def fig2_underdamped_rates(cfg, grid="full", cache=None):
    """Per grid row of `cfg` (restricted to FIG2_UNDERDAMPED[grid]): the exact underdamped rate
    (`rates.underdamped_mfpt.contact_underdamped_rates`, the machinery of `method:
    mfpt_underdamped`; at resolution 1 its numbers are that method's), eq. 2 (`method: kramers`)
    and Mel'nikov-Meshkov (`method: kramers_turnover`).  Returns (rows, dict of arrays, CPU
    seconds of the exact solves)."""
    from noisecontact.methods import get_method

    rows = fig2_grid_rows(cfg, grid)
    ud, cpu = fig2_cached_exact(cfg, rows, FIG2_UNDERDAMPED[grid]["resolution"], cache)
    k = get_method("kramers").run(cfg, rows).columns
    t = get_method("kramers_turnover").run(cfg, rows).columns
    out = {"reduced_load": np.asarray(rows.reduced_load, dtype=float), "P": k["P"], "inv_K": 1.0 / k["K"],
           "barrier_over_kT": k["barrier"] / k["kT_eff"], "damping_ratio": k["damping_ratio"],
           "log_rate_exact": ud["log_rate"], "rate_error_estimate": ud["rate_error_estimate"],
           "log_rate_eq2": np.asarray(k["log_rate"], dtype=float),
           "log_rate_turnover": np.asarray(t["log_rate"], dtype=float)}
    out["log_ratio_exact_eq2"] = out["log_rate_exact"] - out["log_rate_eq2"]
    return rows, out, cpu


def _rate_table(cfg, d, key, name):
    from noisecontact.collapse import RateTable

    ls = cfg.setup.landscape
    return RateTable(load=np.abs(d["P"]), inv_K=d["inv_K"], log_rate=d[key], log_stderr=None,
                     source="paper_fig2_underdamped", kind="hdf5", method=name,
                     constants={"Pc": float(ls.critical_load), "U_b": float(ls.energy_scale),
                                "m": float(cfg.setup.m), "tau_L": float(cfg.setup.tau_L)})


def _plot_fig2_underdamped(d, path):
    from noisecontact.plotting import check_png_path
    import matplotlib.pyplot as plt

    path = check_png_path(path)
    loads = np.unique(d["reduced_load"])
    cols = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, loads.size))
    fig, (ax, axr) = plt.subplots(1, 2, figsize=(10.0, 4.6), layout="constrained")
    for c, s in zip(cols, loads):
        m = d["reduced_load"] == s
        o = np.argsort(d["inv_K"][m])
        x = d["inv_K"][m][o]
        ax.plot(x, d["log_rate_exact"][m][o], "o-", color=c, ms=4, lw=1.2, label=f"P/Pc = {s:.2g}")
        ax.plot(x, d["log_rate_eq2"][m][o], "--", color=c, lw=1.0)
        axr.plot(x, d["log_ratio_exact_eq2"][m][o] / math.log(10.0), "o-", color=c, ms=4, lw=1.0)
    ax.plot([], [], "k-", marker="o", ms=4, label="exact (mfpt_underdamped)")
    ax.plot([], [], "k--", label="eq. 2 (kramers)")
    ax.set_xlabel("1/K (s$^3$/m$^2$)")
    ax.set_ylabel("ln rate (1/s)")
    ax.set_title(f"fig. 2 at m = 4.2 ug, tau_L = 0.01 s (omega_b tau_L = "
                 f"{d['damping_ratio'].min():.0f}-{d['damping_ratio'].max():.0f})", fontsize=9)
    ax.legend(fontsize=7)
    axr.axhline(0.0, color="k", lw=0.8)
    axr.set_xlabel("1/K (s$^3$/m$^2$)")
    axr.set_ylabel("log10 (exact rate / eq. 2 rate)")
    axr.set_title("exact / eq. 2", fontsize=9)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def fig2_underdamped(ctx):
    """Fig. 2 at the paper's own parameters with the right damping: exact underdamped rates
    (mfpt_underdamped) beside eq. 2, their collapse exponents and their ratio
    (configs/paper_fig2_underdamped.yaml; docs/physics.md, "Fig. 2 with the right damping")."""
    grid = ctx.fig2_grid
    cfg = load_config(ctx.configs / "paper_fig2_underdamped.yaml")
    t0 = time.perf_counter()
    _rows, d, cpu = fig2_underdamped_rates(cfg, grid, ctx.fig2_cache)
    ctx.timings["paper_fig2_underdamped"] = time.perf_counter() - t0
    fig = "fig. 2, exact damping"
    tag = "fig2_underdamped"
    names = list(d)
    with open(ctx.out / f"{tag}_rates.csv", "w") as f:
        f.write(",".join(names) + "\n")
        for j in range(d["P"].size):
            f.write(",".join(f"{d[k][j]:.10g}" for k in names) + "\n")
    _plot_fig2_underdamped(d, ctx.out / f"{tag}_rates_ratio.png")
    s = np.unique(d["reduced_load"])
    rng = (f"P/Pc {s.min():.2g}-{s.max():.2g} ({s.size} loads), 1/K {d['inv_K'].min():.3g}-"
           f"{d['inv_K'].max():.3g} s^3/m^2 ({d['P'].size} pts), omega_b tau_L "
           f"{d['damping_ratio'].min():.3g}-{d['damping_ratio'].max():.3g}, "
           f"{d['barrier_over_kT'].min():.2g}-{d['barrier_over_kT'].max():.2g} kT_eff")
    rows = []
    fits = {}
    for key, name, label in (("log_rate_exact", "mfpt_underdamped", "exact (mfpt_underdamped)"),
                             ("log_rate_eq2", "kramers", "eq. 2 (kramers)")):
        table = _rate_table(cfg, d, key, name)
        for pref in ("shared", "per-load"):
            fr = fit(table, ModelSpec("barrier", pref, False, {"Pc": table.Pc_known}),
                     bootstrap=ctx.bootstrap, seed=ctx.seed, profiles=grid == "full")
            fits[(name, pref)] = fr
            if pref == "shared":
                ctx.plot(fr, table, f"{tag}_collapse_{name}", title=f"{fig}: {label}, shared nu0, Pc fixed")
            rows.append(ctx.row(fig, f"n, {label}, {pref} nu0", "1.45", fr,
                                procedure=f"barrier law, {pref} nu0, Pc = geometry's, B free, unweighted"))
    lr = d["log_ratio_exact_eq2"]
    err = d["rate_error_estimate"]
    worst = int(np.argmax(err))
    rows.append(ctx.row(fig, "rate ratio exact / eq. 2 over the grid", "1 (implied)",
                        ours=f"{math.exp(lr.min()):.3g} - {math.exp(lr.max()):.3g} "
                             f"(ln ratio {lr.min():.2f} to {lr.max():.2f}, median {math.exp(np.median(lr)):.3g})",
                        procedure=f"exact rate (resolution {FIG2_UNDERDAMPED[grid]['resolution']:g}, "
                                  f"{cpu:.0f} CPU-s) over eq. 2 at the same rows; table "
                                  f"{tag}_rates.csv, figure {tag}_rates_ratio.png",
                        ranges=rng))
    rows.append(ctx.row(fig, "exact solver's error estimate (relative)", "-",
                        ours=f"{np.min(err):.2g} - {np.max(err):.2g} (median {np.median(err):.2g}; "
                             f"{int(np.sum(err > 1e-3))} of {err.size} rows above 1e-3)",
                        procedure="rate_error_estimate of mfpt_underdamped (weak friction: above its 1e-3 "
                                  "target; still << the exact / eq. 2 gap)",
                        ranges=f"largest at P/Pc {d['reduced_load'][worst]:.2g}, 1/K {d['inv_K'][worst]:.3g} "
                               f"({d['barrier_over_kT'][worst]:.2g} kT_eff)"))
    lt = d["log_rate_turnover"] - d["log_rate_exact"]
    rows.append(ctx.row(fig, "rate ratio kramers_turnover / exact", "-",
                        ours=f"{math.exp(lt.min()):.3g} - {math.exp(lt.max()):.3g}",
                        procedure="Mel'nikov-Meshkov at the same rows", ranges=rng))
    return rows


FIGURES = [fig2_sphere, flat_punch, cone, constants, fig2_underdamped]


def _extra_figures(path=None):
    """FIGURES of scripts/reproduce_systems.py (later figures), if that module exists."""
    path = Path(path) if path else Path(__file__).resolve().parent / "reproduce_systems.py"
    if not path.exists():
        return []
    spec = importlib.util.spec_from_file_location("reproduce_systems", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return list(getattr(mod, "FIGURES", []))


def format_table(rows) -> str:
    cols = ("figure", "quantity", "paper", "ours", "procedure", "ranges")
    widths = {c: min(max(len(c), *(len(str(r[c])) for r in rows)), 70) for c in cols[:4]}
    out = ["  ".join(f"{c:<{widths[c]}}" for c in cols[:4]) + "  procedure / ranges"]
    for r in rows:
        out.append("  ".join(f"{str(r[c]):<{widths[c]}}" for c in cols[:4]) + f"  {r['procedure']}")
        out.append(" " * (sum(widths[c] + 2 for c in cols[:4])) + f"  ranges: {r['ranges']}")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--out", type=Path, default=Path("paper_figures"), help="directory for the PNGs")
    ap.add_argument("--bootstrap", type=int, default=200, help="bootstrap resamples per fit (0: Wald)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    ap.add_argument("--only", nargs="*", default=None, help="run only these figure functions (by name)")
    ap.add_argument("--fig2-grid", choices=sorted(FIG2_UNDERDAMPED), default="full",
                    help="grid of fig2_underdamped: the config's (~10 CPU-s per row) or a reduced one (tests)")
    ap.add_argument("--fig2-cache", type=Path, default=None,
                    help="directory keeping fig2_underdamped's per-row exact solves (resume a long run)")
    args = ap.parse_args(argv)
    if args.bootstrap < 0:
        print("error: --bootstrap must be >= 0", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    figures = FIGURES + _extra_figures()
    if args.only:
        names = {f.__name__ for f in figures}
        unknown = set(args.only) - names
        if unknown:
            print(f"error: --only {', '.join(sorted(unknown))}: unknown; have {', '.join(sorted(names))}",
                  file=sys.stderr)
            return 2
        figures = [f for f in figures if f.__name__ in args.only]
    t0 = time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory(prefix="noisecontact-paper-") as work:
        ctx = Context(args.out, Path(work), args.bootstrap, args.seed, args.fig2_grid, args.fig2_cache)
        for fig in figures:
            rows.extend(fig(ctx))
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        print(format_table(rows))
        print(f"\n{len(rows)} rows, {time.perf_counter() - t0:.1f} s; PNGs in {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
