"""Events from a lab's CSV table (docs/events.md, "Inputs"): a header row, one event a row, SI units.

Clamp: `load` (N, sign as measured), `lifetime` (s, >= 0), optional `censored` (0/1:
the contact was still holding when the run stopped).  Ramp: `loading_rate` (N/s, > 0),
`rupture_load` (N), optional `start_load` (N, default 0) and `at_Pc` (0/1: reached the
instability).  Several noise strengths: a `K` column (m^2/s^3; with --m and --tau-L also
kT_eff = m K tau_L / 2, eq. 7) or a `kT` column (J).  Lines starting with '#' are
comments; the delimiter is comma, semicolon or tab.  A bad cell stops the read with one
line naming its line number and column.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..readers import finite_number, read_csv_table
from .data import EventData, noise_weights

CLAMP = ("load", "lifetime", "censored")
RAMP = ("loading_rate", "rupture_load", "start_load", "at_Pc")


def read_csv_events(path, *, m=None, tau_L=None) -> EventData:
    path = Path(path)
    header, body, linenos = read_csv_table(path, "a header row and one row per event")
    is_clamp, is_ramp = "lifetime" in header, "rupture_load" in header
    if is_clamp == is_ramp:
        what = "both 'lifetime' and 'rupture_load'" if is_clamp else "neither 'lifetime' nor 'rupture_load'"
        raise InputError(f"{path}: the header has {what}; clamp events need load, lifetime[, censored], ramp "
                         f"events loading_rate, rupture_load[, start_load, at_Pc] (header: {', '.join(header)})")
    if "K" in header and "kT" in header:
        raise InputError(f"{path}: both 'K' and 'kT' columns; give the noise strength once")
    if not body:
        raise InputError(f"{path}: the table has a header but no events")
    need = ("load", "lifetime") if is_clamp else ("loading_rate", "rupture_load")
    for name in need:
        if name not in header:
            raise InputError(f"{path}: no column '{name}'; the header has: {', '.join(header)}")
    idx = {h: i for i, h in enumerate(header)}

    def cell(r, name, lineno, default=None):
        if name not in idx:
            return default
        i = idx[name]
        v = r[i].strip() if i < len(r) else ""
        if v == "":
            if default is not None:
                return default
            raise InputError(f"{path}: line {lineno}: column '{name}' is empty")
        return finite_number(v, f"{path}: line {lineno}: column '{name}' value")

    def flag(r, name, lineno):
        x = cell(r, name, lineno, default=0.0)
        if x not in (0.0, 1.0):
            raise InputError(f"{path}: line {lineno}: column '{name}' must be 0 or 1 (got {x:g})")
        return bool(x)

    noise_name = "K" if "K" in idx else ("kT" if "kT" in idx else None)
    out = {k: [] for k in ("a", "b", "c", "d", "noise")}
    for r, ln in zip(body, linenos):
        if len(r) > len(header) and any(x.strip() for x in r[len(header):]):
            raise InputError(f"{path}: line {ln}: {len(r)} fields but the header has {len(header)}")
        if noise_name:
            v = cell(r, noise_name, ln)
            if not 1e-300 < v < 1e300:
                raise InputError(f"{path}: line {ln}: column '{noise_name}' must be > 0 (got {v:g})")
            out["noise"].append(v)
        if is_clamp:
            P, t = cell(r, "load", ln), cell(r, "lifetime", ln)
            if t < 0:
                raise InputError(f"{path}: line {ln}: column 'lifetime' must be >= 0 s (got {t:g})")
            out["a"].append(P)
            out["b"].append(t)
            out["c"].append(flag(r, "censored", ln))
        else:
            rate, F = cell(r, "loading_rate", ln), cell(r, "rupture_load", ln)
            P0 = cell(r, "start_load", ln, default=0.0)
            if rate <= 0:
                raise InputError(f"{path}: line {ln}: column 'loading_rate' must be > 0 N/s (the magnitude of "
                                 f"dP/dt; got {rate:g})")
            if F != 0 and P0 != 0 and np.sign(F) != np.sign(P0):
                raise InputError(f"{path}: line {ln}: 'rupture_load' {F:g} and 'start_load' {P0:g} have "
                                 "opposite signs")
            if abs(F) < abs(P0):
                raise InputError(f"{path}: line {ln}: column 'rupture_load' |{F:g}| is below the start load "
                                 f"|{P0:g}| (the ramp pulls away from it)")
            out["a"].append(F)
            out["b"].append(rate)
            out["c"].append(flag(r, "at_Pc", ln))
            out["d"].append(P0)
    loads = np.array(out["a"] + out["d"])
    if np.any(loads > 0) and np.any(loads < 0):
        col = "load" if is_clamp else "rupture_load / start_load"
        raise InputError(f"{path}: column '{col}' has loads of both signs; give every load with the sign of "
                         "the measurement (tensile loads all negative or all positive)")
    nz = loads[loads != 0]
    sign = float(np.sign(nz[0])) if nz.size else -1.0
    n = len(out["a"])
    noise, kind, ref, kT_ref, notes = None, None, None, None, []
    w = np.ones(n)
    if noise_name:
        noise = np.array(out["noise"])
        kind = noise_name
        w, ref = noise_weights(noise, kind)
        if kind == "kT":
            kT_ref = ref
        elif m is not None and tau_L is not None:
            kT_ref = m * ref * tau_L / 2.0
    if (m is None) != (tau_L is None):
        raise InputError("--m and --tau-L go together (kT_eff = m K tau_L / 2)")
    if m is not None and noise_name != "K":
        raise InputError("--m/--tau-L convert a 'K' column to kT_eff; the table has " +
                         ("a 'kT' column" if noise_name else "no noise column"))
    common = dict(noise=noise, noise_kind=kind, noise_ref=ref, kT_ref=kT_ref, source=str(path), input_kind="csv",
                  load_sign=sign, notes=tuple(notes))
    if is_clamp:
        return EventData("clamp", np.abs(np.array(out["a"])), w, t=np.array(out["b"], dtype=float),
                         censored=np.array(out["c"], dtype=bool), **common)
    return EventData("ramp", np.abs(np.array(out["a"])), w, rate=np.array(out["b"], dtype=float),
                     start=np.abs(np.array(out["d"], dtype=float)), at_Pc=np.array(out["c"], dtype=bool), **common)


def read_events(path, *, method=None, m=None, tau_L=None) -> EventData:
    """EventData from an HDF5 results file or a CSV table (detected by content)."""
    import h5py

    from .hdf5 import read_hdf5_events

    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if path.is_dir():
        raise InputError(f"{path}: is a directory, expected an HDF5 results file or a CSV table")
    try:
        is_h5 = h5py.is_hdf5(path)
    except OSError:
        is_h5 = False
    if is_h5:
        if m is not None or tau_L is not None:
            raise InputError(f"--m/--tau-L apply to CSV tables; {path} is an HDF5 results file (it has them)")
        return read_hdf5_events(path, method)
    if method is not None:
        raise InputError(f"--method applies to HDF5 results only; {path} is read as a CSV table")
    return read_csv_events(path, m=m, tau_L=tau_L)
