"""Command `fit-events` (registered by noisecontact.cli): likelihood fits of rate laws to
per-event data (docs/events.md).  Bad input raises InputError (one line, exit 2) before
anything is written."""
from __future__ import annotations

import json
import math

import click

from .errors import InputError
from .readers import finite_number, split_fix_item

FIX_NAMES = ("n", "nu", "Pc", "delta_G_over_kT", "ln_k0", "s", "sigma1")


def parse_event_fix(items) -> dict:
    """--fix NAME=VALUE items -> {name: value} (nu becomes n = 1/nu; Pc a magnitude)."""
    fixed = {}
    for item in items:
        name, value = split_fix_item(item, FIX_NAMES)
        v = finite_number(value, f"--fix {item!r}:")
        if name == "nu":
            if not 0.05 <= v <= 1.0:
                raise InputError(f"--fix nu={v:g}: nu must lie in [0.05, 1]")
            name, v = "n", 1.0 / v
        if name == "n" and not 1.0 <= v <= 20.0:
            raise InputError(f"--fix n={v:g}: n = 1/nu must lie in [1, 20] (nu in [0.05, 1])")
        if name == "Pc":
            v = abs(v)
        if name in fixed:
            raise InputError(f"--fix {name} is given twice")
        fixed[name] = v
    return fixed


def parse_nu(text):
    """--nu free|0.5|0.667|1 (or any number in (0, 1]) -> nu or None (free); 0.667 and 2/3 mean 2/3."""
    from .events.models import NU_CHOICES

    if text == "free":
        return None
    if text in NU_CHOICES:
        return NU_CHOICES[text]
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"--nu {text!r}: expected free, 0.5, 0.667 (2/3), 1 or a number in [0.05, 1]") from None
    if not 0.05 <= v <= 1.0:
        raise InputError(f"--nu {text}: nu must lie in [0.05, 1] (n = 1/nu in [1, 20])")
    return v


@click.command("fit-events", short_help="Maximum-likelihood fits of rate laws to per-event data "
                                        "(lifetimes or rupture loads).",
               epilog="""Examples:

\b
  noisecontact fit-events langevin_sphere.h5                       # clamp lifetimes, nu free, Pc the geometry's
  noisecontact fit-events langevin_sphere.h5 --model collapse --json
  noisecontact fit-events pulls.csv --nu 0.667 --plot fit.png      # loading_rate, rupture_load[, at_Pc]
  noisecontact fit-events holds.csv --fix Pc=-2e-5 --bootstrap 500 # load, lifetime, censored
  noisecontact fit-events ramp.h5 --method langevin --save
""")
@click.argument("data_path", metavar="DATA", type=click.Path(dir_okay=True))
@click.option("--model", default="dhs", show_default=True, metavar="dhs|collapse",
              help="dhs: Dudko-Hummer-Szabo ln k(P); collapse: the collapse law (eq. 7 / shifted) of `collapse`.")
@click.option("--nu", "nu_text", default="free", show_default=True, metavar="free|0.5|0.667|1",
              help="The exponent nu = 1/n (0.667 means 2/3), or free.")
@click.option("--fix", "fix", multiple=True, metavar="NAME=VALUE",
              help="Hold a parameter fixed: n, nu, Pc (N), delta_G_over_kT, ln_k0, s, sigma1 (s^3/m^2). Repeatable.")
@click.option("--free", "free", multiple=True, metavar="Pc",
              help="Fit Pc although the HDF5 file gives the geometry's value.")
@click.option("--method", default=None, help="HDF5: the method whose events to fit (default: the only one).")
@click.option("--select", "select", multiple=True, metavar="NAME=LO:HI",
              help="Fit only the conditions in a range (magnitudes, SI; LO or HI may be empty): load, "
                   "loading_rate, start_load or noise (K or kT). Repeatable (all must hold).")
@click.option("--bootstrap", type=click.IntRange(min=0, max=100000), default=100, show_default=True,
              help="Parametric bootstrap resamples (0: profile intervals only).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Bootstrap seed.")
@click.option("--no-compare", is_flag=True, help="Skip the AIC comparison of nu = 1/2, 2/3, 1 and free.")
@click.option("--m", "m", type=float, default=None, help="CSV with a K column: particle mass m (kg), for kT_eff.")
@click.option("--tau-L", "tau_L", type=float, default=None,
              help="CSV with a K column: tau_L (s); kT_eff = m K tau_L / 2 (eq. 7).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
              help="Write survival curves / rupture-load densities with the fit to this PNG.")
@click.option("--save", is_flag=True, help="Also write the fit into the HDF5 file under /fit_events/<label>/<method>.")
def fit_events_command(data_path, model, nu_text, fix, free, method, select, bootstrap, seed, no_compare, m,
                       tau_L, as_json, plot_path, save):
    """Maximum-likelihood fit of ln k(P) to per-event data: clamp lifetimes (censored
    allowed) or ramp rupture loads (with their loading rate), at one or several noise
    strengths, with profile-likelihood and bootstrap intervals and the AIC of the nu choices."""
    from .events.csvfile import read_events
    from .events.estimate import compare_nu, fit_events
    from .events.models import EVENT_MODELS
    from .events.report import format_event_fit, nu_rows_to_json

    if model not in EVENT_MODELS:
        raise InputError(f"--model {model!r} is not one of {', '.join(EVENT_MODELS)}")
    nu = parse_nu(nu_text)
    fixed = parse_event_fix(fix)
    for name, v in (("--m", m), ("--tau-L", tau_L)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise InputError(f"{name} {v:g}: must be a finite number > 0")
    if plot_path is not None:
        from .plotting import check_png_path

        check_png_path(plot_path)
    from .events.data import select_conditions

    data = select_conditions(read_events(data_path, method=method, m=m, tau_L=tau_L), select)
    if save and data.input_kind != "hdf5":
        raise InputError("--save writes into an HDF5 results file; the input is a CSV table")
    for name in free:
        if name != "Pc":
            raise InputError(f"--free {name}: only Pc is fixed by default (HDF5: the geometry's value)")
        if "Pc" in fixed:
            raise InputError("--free Pc and --fix Pc contradict each other")
    if data.input_kind == "hdf5" and "Pc" not in fixed and "Pc" not in free and data.Pc_known:
        fixed["Pc"] = data.Pc_known
    if "sigma1" in fixed:
        if data.noise_kind != "K":
            raise InputError("--fix sigma1 needs K noise values (HDF5, or a CSV K column); use --fix s=VALUE")
        fixed["s"] = fixed.pop("sigma1") * data.noise_ref
    if ("s" in fixed) and model != "collapse":
        raise InputError("--fix s/sigma1: only the collapse law has a shift")
    fr = fit_events(data, model, nu, fixed, bootstrap=bootstrap, seed=seed)
    rows = None if no_compare else compare_nu(data, model, fixed)
    d = fr.to_dict()
    if rows is not None:
        d["nu_comparison"] = nu_rows_to_json(rows)
    if as_json:
        click.echo(json.dumps(d, allow_nan=False))
    else:
        click.echo(format_event_fit(d, rows))
    if plot_path is not None:
        from .events.plot import plot_event_fit

        plot_event_fit(fr, plot_path)
        click.echo(f"wrote {plot_path}", err=True)
    if save:
        from .events.save import save_event_fit

        key = save_event_fit(data_path, d, data.method)
        click.echo(f"saved {data_path}:{key}", err=True)
