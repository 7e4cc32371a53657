"""Command `export`: a results file -> tidy CSV files for spreadsheets, R and pandas.

One CSV per method, `<DIR>/<method>.csv`: one line per grid row, the grid columns first
(load_index, [damping_index,] noise_index), then every column of the method in name
order.  Headers carry the units in brackets, `name [units]` (`[1]` for dimensionless
numbers; no brackets for text).  Numbers are written to round-trip exactly (shortest
repr), NaN as `NaN`, text decoded.  Ragged per-row data (waiting times) go to a second
file per method, `<DIR>/<method>.<name>.csv`, with the row number first.
Bad input raises InputError (one line, exit 2) before anything is written.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import click
import numpy as np

from .errors import InputError


def header_name(name: str, units: str) -> str:
    """`name [units]`, or `name` for columns without units (text)."""
    return f"{name} [{units}]" if units else name


def _cell(v) -> str:
    if isinstance(v, bytes):
        return v.decode("utf-8", errors="replace")
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return "NaN" if math.isnan(f) else repr(f)
    if isinstance(v, (np.integer, int, np.bool_, bool)):
        return str(int(v))
    return str(v)


def _ragged(path, method: str) -> dict:
    """name -> [(row, structured array)] of the method's ragged data in the file."""
    from .store import open_results_file

    out = {}
    h5 = open_results_file(path)
    try:
        for rname in h5:
            if rname in ("grid", "results", "shard", "merge", "collapse") or not hasattr(h5[rname], "keys"):
                continue
            g = h5[rname].get(method)
            if g is None:
                continue
            rows = sorted(int(k) for k in g)
            out[rname] = [(r, g[str(r)][...], str(g[str(r)].attrs.get("units", ""))) for r in rows]
    finally:
        h5.close()
    return out


def _field_units(units_attr: str) -> dict:
    """'t: s, censored: 1' -> {'t': 's', 'censored': '1'}."""
    out = {}
    for part in units_attr.split(","):
        if ":" in part:
            k, v = part.split(":", 1)
            out[k.strip()] = v.strip()
    return out


def export_csv(results_path, out_dir, *, methods=None, overwrite: bool = False) -> list[Path]:
    """Write the CSV files; returns their paths.  InputError if one exists (without overwrite)."""
    from .store import read_results

    res = read_results(results_path, allow_incomplete=True)
    methods = list(methods or res.methods)
    for m in methods:
        res.table(m)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--csv {out}: exists and is not a directory")
    ragged = {m: _ragged(results_path, m) for m in methods}
    targets = [out / f"{m}.csv" for m in methods] + [out / f"{m}.{r}.csv" for m in methods for r in ragged[m]]
    existing = [str(p) for p in targets if p.exists()]
    if existing and not overwrite:
        raise InputError(f"{existing[0]} exists ({len(existing)} of the {len(targets)} CSV files); "
                         "pass --overwrite to replace them")
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for m in methods:
        cols = res.columns(m)
        units = res.column_units(m)
        first = [k for k in ("load_index", "damping_index", "noise_index") if k in cols]
        order = first + sorted(k for k in cols if k not in first)
        text = {k for k in order if np.asarray(cols[k]).dtype.kind == "S"}
        path = out / f"{m}.csv"
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow([header_name(k, "" if k in text else (units.get(k, "") or "1")) for k in order])
            arrays = [np.asarray(cols[k]) for k in order]
            for i in range(len(arrays[0]) if arrays else 0):
                w.writerow([_cell(a[i]) for a in arrays])
        written.append(path)
        for rname, items in ragged[m].items():
            path = out / f"{m}.{rname}.csv"
            fields = items[0][1].dtype.names or ("value",)
            fu = _field_units(items[0][2])
            with open(path, "w", newline="", encoding="utf-8") as fh:
                w = csv.writer(fh)
                w.writerow(["row"] + [header_name(f, fu.get(f, "")) for f in fields])
                for row, arr, _u in items:
                    for rec in arr:
                        vals = [rec[f] for f in fields] if arr.dtype.names else [rec]
                        w.writerow([str(row)] + [_cell(v) for v in vals])
            written.append(path)
    return written


@click.command(short_help="Write one tidy CSV per method of a results file (units in the headers).",
               epilog="""Examples:

\b
  noisecontact export quickstart.h5 --csv quickstart_csv       # kramers.csv, mfpt.csv
  noisecontact export tour.h5 --csv tables --method langevin   # + langevin.waiting_times.csv
  noisecontact export tour.h5 --csv tables --overwrite
""")
@click.argument("results_path", metavar="RESULTS", type=click.Path(dir_okay=False))
@click.option("--csv", "csv_dir", type=click.Path(file_okay=False), required=True, metavar="DIR",
              help="Directory for the CSV files (created if missing): <method>.csv per method, "
                   "<method>.waiting_times.csv for ragged data.")
@click.option("--method", "methods", multiple=True, help="Export only these methods (repeatable).")
@click.option("--overwrite", is_flag=True, help="Replace existing CSV files of the same names.")
def export(results_path, csv_dir, methods, overwrite):
    """Write one tidy CSV per method of RESULTS (units in the headers, `name [units]`; `[1]`
    for dimensionless numbers, no brackets for text columns)."""
    for path in export_csv(results_path, csv_dir, methods=methods, overwrite=overwrite):
        click.echo(f"wrote {path}")
