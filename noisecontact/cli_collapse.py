"""Commands `collapse`, `plot` and `landscape` (auto-registered by noisecontact.cli).

Bad input raises InputError (one line, exit 2) before anything is written.
"""
from __future__ import annotations

import json
from pathlib import Path

import click

from .errors import InputError
from .readers import finite_number, split_fix_item

FIXABLE = ("n", "sigma1", "Pc", "B", "ln_nu0")


def _parse_fix(items, table, model) -> dict:
    fixed = {}
    for item in items:
        name, value = split_fix_item(item, FIXABLE)
        if name in fixed:
            raise InputError(f"--fix {name} is given twice")
        if name == "sigma1" and model == "barrier":
            raise InputError("--fix sigma1: the barrier model has no shift (sigma1 = 0); use --model shifted")
        if value == "physical":
            if name != "B":
                raise InputError(f"--fix {name}=physical: only B has a physical value (2 U_b / (m tau_L))")
            if table.B_physical is None:
                raise InputError("--fix B=physical needs U_b, m and tau_L, which only HDF5 results carry; "
                                 "give a number instead")
            fixed["B"] = table.B_physical
            continue
        v = finite_number(value, f"--fix {item!r}:")
        fixed[name] = abs(v) if name == "Pc" else v
    return fixed


def _fmt(v, w=12):
    if v is None:
        return f"{'-':>{w}}"
    return f"{v:>{w}.6g}"


def format_fit(fr) -> str:
    d = fr.to_dict()
    data = d["data"]
    ln = data["load_name"]
    lines = [f"collapse  {d['variant']}: {d['equation']}"]
    src = data["source"] + (f", method {data['method']}" if data["method"] else "")
    rng = f"|{ln}| in [{data['load_range_N'][0]:.4g}, {data['load_range_N'][1]:.4g}] N"
    if "reduced_load_range" in data:
        r = data["reduced_load_range"]
        rng += f" ({ln}/{ln}c in [{r[0]:.3g}, {r[1]:.3g}])"
    lines.append(f"data      {src}: {data['n_points']} points, {data['n_loads']} loads, {rng}, "
                 f"1/K in [{data['inv_K_range'][0]:.4g}, {data['inv_K_range'][1]:.4g}] s^3/m^2")
    lines.append(f"weights   {d['weights']}; 95% intervals: {d['interval']}")
    if d["divide_by_load"]:
        lines.append(f"divided   rate / (|{ln}| / P_ref), P_ref = {d['P_ref']:.6g} N")
    lines.append("")
    lines.append(f"{'parameter':<12}{'value':>14}{'stderr':>12}{'95% low':>13}{'95% high':>13}  unit")
    for name, p in d["parameters"].items():
        if p is None:
            continue
        tag = " (fixed)" if p["fixed"] else ""
        lines.append(f"{name + tag:<12}{_fmt(p['value'], 14)}{_fmt(p['stderr'])}{_fmt(p['ci_low'], 13)}"
                     f"{_fmt(p['ci_high'], 13)}  {p['unit']}")
    if d["ln_nu0_per_load"]:
        lines.append(f"ln_nu0 per load ({ln} in N):")
        for p in d["ln_nu0_per_load"]:
            lines.append(f"  {p['load']:<10.4g}{_fmt(p['value'], 14)}{_fmt(p['stderr'])}{_fmt(p['ci_low'], 13)}"
                         f"{_fmt(p['ci_high'], 13)}")
    names = d["correlation"]["names"]
    shown = [i for i, n in enumerate(names) if not n.startswith("ln_nu0[")]
    if len(shown) > 1:
        lines.append("")
        lines.append("correlation " + "".join(f"{names[i]:>9}" for i in shown))
        M = d["correlation"]["matrix"]
        for i in shown:
            lines.append(f"{names[i]:<12}" + "".join(f"{M[i][j]:>9.3f}" for j in shown))
    for name, p in (d["profiles"] or {}).items():
        other = "Pc" if name == "n" else "n"
        at = p[f"{other}_at"]
        if p.get("held_fixed"):
            vals = p["values"]
            lines.append(f"profile   Pc held fixed; refitting at Pc = {vals[0]:.4g} .. {vals[-1]:.4g} N gives "
                         f"n = {at[0]:.4g} .. {at[-1]:.4g} (delta chi2 {min(p['delta_chi2']):.3g} .. "
                         f"{max(p['delta_chi2']):.3g})")
            continue
        along = "" if fr.spec.fixed.get(other) is not None or other in fr.fixed else \
            f"; along it {other} runs {at[0]:.4g} .. {at[-1]:.4g}"
        lines.append(f"profile   {name}: 95% (delta chi2 = 3.84) [{_fmt(p['ci_low'], 0)}, {_fmt(p['ci_high'], 0)}]"
                     + along)
    lines.append("")
    q = f"rms {d['rms']:.4g} (ln units), N = {d['n_points']}, k = {d['n_parameters']}, dof = {d['dof']}"
    if d["chi2"] is not None:
        q += f", chi2/dof = {d['chi2'] / max(d['dof'], 1):.4g}"
    q += f", AIC = {d['aic']:.6g}, BIC = {d['bic']:.6g}"
    lines.append("quality   " + q)
    der = d["derived"]
    if "B_over_physical" in der:
        lines.append(f"derived   B / (2 U_b/(m tau_L)) = {der['B_over_physical']:.5g} (physical B = "
                     f"{der['B_physical']:.6g} m^2/s^3); U_b from B = {der['U_b_fit_J']:.5g} J")
    for note in data["notes"]:
        lines.append(f"note      {note}")
    for w in d["warnings"]:
        lines.append(f"warning   {w}")
    return "\n".join(lines)


def format_compare(rows) -> str:
    out = [f"{'rank':<5}{'variant':<24}{'n':>9}{'Pc':>12}{'sigma1':>10}{'B':>11}{'rms':>9}{'AIC':>11}"
           f"{'dAIC':>9}{'dBIC':>9}{'weight':>8}"]
    for r in rows:
        spec = r["spec"]
        tag = spec.label + ("" if "n" not in spec.fixed else f" n={spec.fixed['n']:g}")
        if r["fit"] is None:
            out.append(f"{'-':<5}{tag:<24}  not fitted: {r['error']}")
            continue
        fr = r["fit"]
        v = fr.values
        tag += " *" if fr.warnings else ""
        out.append(f"{r['rank']:<5}{tag:<24}{v['n']:>9.4g}{v['Pc'] * fr.load_sign:>12.4g}{v['sigma1']:>10.4g}"
                   f"{v['B']:>11.4g}{fr.rms:>9.3g}{fr.aic:>11.5g}{r['delta_aic']:>9.3g}{r['delta_bic']:>9.3g}"
                   f"{r['akaike_weight']:>8.3f}")
    out.append("ranked by AIC; dAIC/dBIC from the best; weight = Akaike weight. Same points and weights in every row.")
    flagged = [r for r in rows if r["fit"] is not None and r["fit"].warnings]
    for r in flagged:
        for w in r["fit"].warnings:
            out.append(f"* {r['spec'].label}{'' if 'n' not in r['spec'].fixed else ' n=%g' % r['spec'].fixed['n']}: {w}")
    return "\n".join(out)


def _choice(option, value, allowed):
    if value not in allowed:
        raise InputError(f"{option} {value!r} is not one of {', '.join(allowed)}")


def _check_png_arg(path):
    if path is None:
        return None
    from .plotting import check_png_path

    return check_png_path(path)


@click.command(short_help="Fit the collapse law to rates (HDF5 results or a CSV table) with error bars.",
               epilog="""Examples:

\b
  noisecontact collapse quickstart.h5 --method mfpt
  noisecontact collapse quickstart.h5 --method mfpt --compare
  noisecontact collapse quickstart.h5 --method mfpt --fix n=1.5 --plot fit.png --save
  noisecontact collapse lab.csv --noise-col inv_K --json     # columns load, inv_K, rate[, rate_stderr]
""")
@click.argument("input_path", metavar="INPUT", type=click.Path(dir_okay=True))
@click.option("--method", default=None, help="Method of an HDF5 file (default: its only method).")
@click.option("--model", default="barrier", show_default=True, metavar="barrier|shifted",
              help="barrier: eq. 7; shifted: fig. 5b / second eq. 15 (with sigma1).")
@click.option("--prefactor", default="shared", show_default=True, metavar="shared|per-load",
              help="One ln nu0 for all loads, or one per load.")
@click.option("--divide-by-load", is_flag=True, help="Fit ln(rate / load) (fig. 5a, curve II).")
@click.option("--fix", "fix", multiple=True, metavar="NAME=VALUE",
              help="Hold a parameter fixed (n, sigma1, Pc, B, ln_nu0); B=physical uses 2 U_b/(m tau_L). Repeatable.")
@click.option("--free", "free", multiple=True, metavar="Pc",
              help="Fit Pc although the HDF5 file gives the geometry's value.")
@click.option("--compare", is_flag=True, help="Fit the standard variants and rank them by AIC.")
@click.option("--bootstrap", type=int, default=500, show_default=True,
              help="Bootstrap resamples for the 95% intervals (0: covariance-based intervals).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Bootstrap seed.")
@click.option("--profile-points", type=click.IntRange(min=5, max=401), default=21, show_default=True,
              help="Points of the n and Pc profiles.")
@click.option("--unweighted", is_flag=True, help="Ignore rate_stderr (equal weights).")
@click.option("--load-range", nargs=2, type=float, default=None, metavar="LO HI",
              help="Use only loads with LO <= |load| <= HI (N).")
@click.option("--inv-k-range", nargs=2, type=float, default=None, metavar="LO HI",
              help="Use only points with LO <= 1/K <= HI (s^3/m^2).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
              help="Write the collapse and Arrhenius plots to this PNG.")
@click.option("--save", is_flag=True, help="Also write the fit into the HDF5 file under /collapse/<variant>/<method>.")
@click.option("--load-col", default=None, help="CSV: name of the load column (default 'load').")
@click.option("--noise-col", default=None, help="CSV: name of the noise column (default 'K' or 'inv_K').")
@click.option("--noise-kind", default=None, metavar="K|inv_K",
              help="CSV: what --noise-col holds (default: inv_K if its name starts with 'inv', else K).")
@click.option("--rate-col", default=None, help="CSV: name of the rate column (default 'rate').")
@click.option("--stderr-col", default=None, help="CSV: name of the rate's standard-error column (default 'rate_stderr').")
def collapse(input_path, method, model, prefactor, divide_by_load, fix, free, compare, bootstrap, seed,
             profile_points, unweighted, load_range, inv_k_range, as_json, plot_path, save, load_col, noise_col,
             noise_kind, rate_col, stderr_col):
    """Fit the collapse law to a table of rates (HDF5 results or CSV) with error bars."""
    from .collapse import ModelSpec, compare_to_dict, fit, load_table, standard_variants
    from .collapse import compare as run_compare
    from .store.fits import save_fits
    from .collapse.models import COLLAPSE_MODELS, PREFACTORS

    if bootstrap < 0:
        raise InputError(f"--bootstrap {bootstrap}: must be >= 0")
    _choice("--model", model, COLLAPSE_MODELS)
    _choice("--prefactor", prefactor, PREFACTORS)
    if noise_kind is not None:
        _choice("--noise-kind", noise_kind, ("K", "inv_K"))
    plot_path = _check_png_arg(plot_path)
    table = load_table(input_path, method=method, unweighted=unweighted, load_col=load_col,
                             noise_col=noise_col, noise_kind=noise_kind, rate_col=rate_col, stderr_col=stderr_col)
    if save and table.kind != "hdf5":
        raise InputError("--save writes into an HDF5 results file; the input is a CSV table")
    if load_range or inv_k_range:
        table = table.select(load_range, inv_k_range)
    fixed = _parse_fix(fix, table, model)
    for name in free:
        if name != "Pc":
            raise InputError(f"--free {name}: only Pc is fixed by default (to the geometry's value); "
                             "other parameters are free unless --fix is given")
        if "Pc" in fixed:
            raise InputError("--free Pc and --fix Pc contradict each other")
    if table.kind == "hdf5" and "Pc" not in fixed and "Pc" not in free and table.Pc_known:
        fixed["Pc"] = table.Pc_known
    if compare:
        specs = standard_variants(prefactor, fixed)
        rows = run_compare(table, specs, bootstrap=0, seed=seed)
        ok = [r for r in rows if r["fit"] is not None]
        if not ok:
            raise InputError(f"no variant could be fitted: {rows[0]['error']}")
        best = ok[0]["fit"]
        if as_json:
            click.echo(json.dumps(compare_to_dict(rows), allow_nan=False))
        else:
            click.echo(format_compare(rows))
        fits = [r["fit"] for r in ok]
    else:
        spec = ModelSpec(model, prefactor, divide_by_load, fixed)
        best = fit(table, spec, bootstrap=bootstrap, seed=seed, profile_points=profile_points)
        if as_json:
            click.echo(json.dumps(best.to_dict(), allow_nan=False))
        else:
            click.echo(format_fit(best))
        fits = [best]
    if plot_path is not None:
        from .plotting import plot_fit

        plot_fit(best, table, plot_path)
        click.echo(f"wrote {plot_path}", err=True)
    if save:  # one atomic replacement of the file for all fits (store.fits.save_fits)
        for key in save_fits(input_path, fits, table.method):
            click.echo(f"saved {input_path}:{key}", err=True)


@click.command(short_help="Arrhenius plots of every method of a results file, side by side.",
               epilog="""Examples:

\b
  noisecontact plot quickstart.h5                 # -> ./quickstart_arrhenius.png
  noisecontact plot quickstart.h5 --out figs/ --method kramers --method mfpt
""")
@click.argument("results_path", metavar="RESULTS", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=".", show_default=True,
              help="Directory for the PNG (created if missing).")
@click.option("--method", "methods", multiple=True, help="Plot only these methods (repeatable).")
@click.option("--load-index", type=click.IntRange(min=0), default=None,
              help="Turnover figure: only the panels of this load (counted from 0).")
@click.option("--noise-index", type=click.IntRange(min=0), default=None,
              help="Turnover figure: only the panels of this noise value (counted from 0).")
def plot(results_path, out_dir, methods, load_index, noise_index):
    """Arrhenius plots of every method of a results file, side by side; with a damping axis
    also the turnover figure (rate / rate_TST against omega_b tau_L, <name>_turnover.png);
    for a `protocol: ramp` file the dynamic-loading figure instead (<name>_ramp.png: mean and
    most probable rupture load against ln(loading rate), rupture-load histograms and exact
    densities)."""
    from .plotting import plot_methods, plot_turnover
    from .store import read_results

    res = read_results(results_path)
    for m in methods:
        res.table(m)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    if (load_index is not None or noise_index is not None) and not res.has_damping:
        raise InputError(f"{results_path}: --load-index/--noise-index select turnover panels, but the file has "
                         "no damping axis")
    if res.has_damping:  # check the panel selection before anything is written
        shape = res.shape()
        for name, v, n in (("--load-index", load_index, shape["load"]), ("--noise-index", noise_index, shape["noise"])):
            if v is not None and v >= n:
                raise InputError(f"{name} {v}: the file has {n} values (0..{n - 1})")
    if res.grid_attrs.get("protocol") == "ramp":  # the dynamic-loading figure (docs/ramps.md)
        from .plotting import plot_ramp

        click.echo(f"wrote {plot_ramp(res, out / f'{Path(results_path).stem}_ramp.png', list(methods) or None)}")
        return
    path = plot_methods(res, out / f"{Path(results_path).stem}_arrhenius.png", methods=list(methods) or None)
    click.echo(f"wrote {path}")
    if res.has_damping:
        path = plot_turnover(res, out / f"{Path(results_path).stem}_turnover.png", methods=list(methods) or None,
                             load_index=load_index, noise_index=noise_index)
        click.echo(f"wrote {path}")


@click.command(short_help="Plot the energy landscape U(a) of a config's contact at several loads (fig. 1b).",
               epilog="""Examples:

\b
  noisecontact landscape configs/quickstart.yaml               # -> ./quickstart_landscape.png
  noisecontact landscape configs/cone.yaml --out U.png --loads 0,0.5,0.9
""")
@click.argument("config_path", metavar="CONFIG", type=click.Path())
@click.option("--out", "out_path", type=click.Path(dir_okay=False), default=None,
              help="PNG file (default: the config file's stem + _landscape.png in the current folder).")
@click.option("--loads", default=None, metavar="S1,S2,...",
              help="Reduced loads P/Pc in [0, 1] (default 0,0.2,0.4,0.6,0.8,1).")
def landscape(config_path, out_path, loads):
    """Plot U(a) at several loads (fig. 1b) for the contact of CONFIG (YAML)."""
    from .config import load_config
    from .plotting import check_png_path, plot_landscape

    out = check_png_path(out_path or f"{Path(config_path).stem}_landscape.png")
    s = None
    if loads is not None:
        try:
            s = [float(v) for v in loads.split(",") if v.strip()]
        except ValueError:
            raise InputError(f"--loads {loads!r}: expected comma-separated numbers in [0, 1]") from None
        if not s or any(not (0 <= v <= 1) for v in s):
            raise InputError(f"--loads {loads!r}: reduced loads P/Pc must lie in [0, 1]")
    config = load_config(config_path)
    if not hasattr(config.setup, "landscape"):
        raise InputError(f"{config_path}: system '{config.system}' has no contact landscape to plot")
    path = plot_landscape(config.setup, out, s)
    click.echo(f"wrote {path}")
