"""The HDF5 results contract: create, commit rows, finalize atomically, read.

Layout (format_version 1; README documents it):

    /                      attrs: format, format_version, noisecontact_version, created,
                                  config, config_sha256, name, system, seed, n_rows,
                                  complete, warnings
    /grid/                 load, reduced_load, K  (the full grid, fixed order)
    /results/              attrs: geometry constants (Pc, U_b, a0, m, tau_L, ...)
    /results/<method>/     one 1-D dataset per column, aligned by row, each with `units`;
                           `done` (uint8): 1 once the row is committed
    /<ragged>/<method>/<row>  e.g. /waiting_times/langevin/17: structured array per row

Write discipline (emcee-style): a commit writes the row data and flushes, and only then
sets `done` and flushes again, so a killed run never shows a row as done whose data is
missing.  Work happens in `<out>.partial`; `finalize` marks the file complete, fsyncs and
renames it to its final name, so a final name only ever holds a complete file.
"""
from __future__ import annotations

import datetime as _dt
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from . import __version__
from .errors import InputError

FORMAT = "noisecontact-results"
FORMAT_VERSION = 1
PARTIAL_SUFFIX = ".partial"


def partial_path(path) -> Path:
    path = Path(path)
    return path.with_name(path.name + PARTIAL_SUFFIX)


def _fill_for(dtype: np.dtype):
    if dtype.kind == "f":
        return np.nan
    if dtype.kind == "S":
        return b""
    return 0


class ResultsWriter:
    """Writes one results file.  Only the parent process uses it."""

    def __init__(self, path, config, grid, methods, *, overwrite: bool = False,
                 extra_attrs: dict | None = None):
        self.path = Path(path)
        self.partial = partial_path(self.path)
        if self.path.exists() and not overwrite:
            raise InputError(f"{self.path} exists; pass --overwrite to replace it")
        self.partial.parent.mkdir(parents=True, exist_ok=True)
        self.methods = {m.name: m for m in methods}
        self.n_rows = len(grid)
        self._warnings: list[str] = []
        self.h5 = h5py.File(self.partial, "w")
        a = self.h5.attrs
        a["format"] = FORMAT
        a["format_version"] = FORMAT_VERSION
        a["noisecontact_version"] = __version__
        a["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        a["config"] = config.text
        a["config_sha256"] = config.sha256
        a["name"] = config.name
        a["system"] = config.system
        a["seed"] = np.int64(config.seed)
        a["n_rows"] = np.int64(self.n_rows)
        a["complete"] = False
        a["warnings"] = np.array([], dtype=h5py.string_dtype())
        for key, value in (extra_attrs or {}).items():
            a[key] = value
        g = self.h5.create_group("grid")
        g.attrs["load_name"] = "F" if config.system == "rolling" else "P"
        for name, values, units in (("load", grid.load, "N"), ("reduced_load", grid.reduced_load, "1"),
                                    ("K", grid.K, "m^2/s^3")):
            ds = g.create_dataset(name, data=np.asarray(values, dtype=float))
            ds.attrs["units"] = units
        res = self.h5.create_group("results")
        for key, value in config.setup.describe().items():
            res.attrs[key] = value
        for m in methods:
            mg = res.create_group(m.name)
            mg.attrs["stochastic"] = m.stochastic
            mg.attrs["description"] = m.description
            mg.attrs["warnings"] = np.array([], dtype=h5py.string_dtype())
            mg.create_dataset("done", shape=(self.n_rows,), dtype="u1", fillvalue=0)
        self.h5.flush()

    # ------------------------------------------------------------------------------
    def done(self, method: str) -> np.ndarray:
        return self.h5["results"][method]["done"][...].astype(bool)

    def commit(self, method: str, index: np.ndarray, result) -> None:
        """Write one block of rows: data first, flush, then the done flags, flush."""
        index = np.asarray(index, dtype=np.int64)
        mg = self.h5["results"][method]
        units = self.methods[method].columns
        order = np.argsort(index)
        sorted_index = index[order]
        for name, values in result.columns.items():
            values = np.asarray(values)
            if values.dtype.kind == "U":
                values = values.astype("S")
            if name not in mg:
                ds = mg.create_dataset(name, shape=(self.n_rows,), dtype=values.dtype,
                                       fillvalue=_fill_for(values.dtype))
                ds.attrs["units"] = units.get(name, "")
            ds = mg[name]
            ds[sorted_index] = values[order]
        for rname, per_row in result.ragged.items():
            rg = self.h5.require_group(rname).require_group(method)
            for row, arr in zip(index, per_row):
                if arr is None:
                    continue
                key = str(int(row))
                if key in rg:
                    del rg[key]
                rg.create_dataset(key, data=arr, compression="gzip", compression_opts=4, shuffle=True)
        self.h5.flush()
        done = mg["done"]
        done[sorted_index] = 1
        self.h5.flush()
        for w in result.warnings:
            self.warn(w, method)

    def warn(self, message: str, method: str | None = None) -> bool:
        """Record a warning once; returns True if it is new."""
        if message in self._warnings:
            return False
        self._warnings.append(message)
        self.h5.attrs["warnings"] = np.array(self._warnings, dtype=h5py.string_dtype())
        if method is not None:
            mg = self.h5["results"][method]
            old = [w.decode() if isinstance(w, bytes) else w for w in mg.attrs["warnings"]]
            mg.attrs["warnings"] = np.array(old + [message], dtype=h5py.string_dtype())
        return True

    def finalize(self) -> Path:
        """Mark complete, fsync and atomically rename to the final name."""
        missing = {m: int((~self.done(m)).sum()) for m in self.methods}
        if any(missing.values()):
            raise RuntimeError(f"cannot finalize: rows still missing {missing}")
        self.h5.attrs["complete"] = True
        self.h5.flush()
        self.h5.close()
        with open(self.partial, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(self.partial, self.path)
        try:
            fd = os.open(self.path.parent, os.O_RDONLY)
            os.fsync(fd)
            os.close(fd)
        except OSError:
            pass
        return self.path

    def abandon(self) -> None:
        """Close and delete the partial file (a failed run leaves nothing behind)."""
        try:
            self.h5.close()
        finally:
            self.partial.unlink(missing_ok=True)

    def close(self) -> None:
        if self.h5.id.valid:
            self.h5.flush()
            self.h5.close()


# ----------------------------------------------------------------------------------
# reading


@dataclass
class Results:
    """A results file read into memory (small: one row per grid point)."""

    path: Path
    attrs: dict
    grid: dict
    constants: dict
    tables: dict  # method -> {column: array}
    units: dict  # method -> {column: units}
    warnings: list

    @property
    def methods(self) -> list[str]:
        return list(self.tables)

    def table(self, method: str) -> dict:
        if method not in self.tables:
            raise InputError(f"{self.path}: no results for method '{method}'; it has: {', '.join(self.methods)}")
        return self.tables[method]


def _decode(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray) and v.dtype.kind in "OS":
        return [_decode(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        return v.item()
    return v


def open_results_file(path, mode: str = "r") -> h5py.File:
    """Open an HDF5 file and check it is ours; InputError with one clear line otherwise."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if not h5py.is_hdf5(path):
        raise InputError(f"{path}: not an HDF5 file")
    try:
        h5 = h5py.File(path, mode)
    except OSError as exc:
        raise InputError(f"{path}: cannot open as HDF5 (truncated or corrupt?): {exc}") from None
    fmt = _decode(h5.attrs.get("format", None))
    if fmt != FORMAT:
        h5.close()
        raise InputError(f"{path}: an HDF5 file, but not noisecontact results (format attribute {fmt!r})")
    version = int(h5.attrs.get("format_version", -1))
    if version > FORMAT_VERSION:
        h5.close()
        raise InputError(f"{path}: format_version {version} is newer than this noisecontact understands ({FORMAT_VERSION}); upgrade")
    return h5


def read_results(path, *, allow_incomplete: bool = False) -> Results:
    path = Path(path)
    h5 = open_results_file(path)
    try:
        attrs = {k: _decode(v) for k, v in h5.attrs.items()}
        if not attrs.get("complete", False) and not allow_incomplete:
            raise InputError(f"{path}: incomplete results (an interrupted run?); finish it with --resume")
        grid = {k: h5["grid"][k][...] for k in h5["grid"]}
        res = h5["results"]
        constants = {k: _decode(v) for k, v in res.attrs.items()}
        tables, units = {}, {}
        for m in res:
            g = res[m]
            tables[m] = {k: g[k][...] for k in g}
            units[m] = {k: _decode(g[k].attrs.get("units", "")) for k in g}
        warnings = list(attrs.get("warnings", []) or [])
    except (KeyError, OSError) as exc:
        raise InputError(f"{path}: damaged results file ({exc})") from None
    finally:
        h5.close()
    return Results(path, attrs, grid, constants, tables, units, warnings)


def read_ragged(path, name: str, method: str, row: int) -> np.ndarray | None:
    """One row's ragged data (e.g. waiting times), or None when not stored."""
    h5 = open_results_file(path)
    try:
        g = h5.get(f"{name}/{method}")
        if g is None or str(row) not in g:
            return None
        return g[str(row)][...]
    finally:
        h5.close()
