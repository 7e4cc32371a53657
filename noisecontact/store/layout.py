"""The HDF5 results contract: the file layout and the one function that writes it.

Layout (format_version 1; docs/results.md documents it, docs/cluster.md the sharding parts):

    /                      attrs: format, format_version, noisecontact_version, created,
                                  config, config_sha256, name, system, seed, n_rows,
                                  complete, warnings
                           shard files also: shard ("I/N"), shard_index, shard_count,
                                  shard_assignment_sha256 (and complete = False)
                           merged files also: merged_from (part names), merge_allow_partial,
                                  n_missing
    /grid/                 load, reduced_load, K [, tau_L with a damping axis] (the full grid, fixed
                           order); attrs load_name, noise_key, noise_units, n_load, n_damping,
                           n_noise [, damping_key]
    /shard/rows            (shard files) the grid rows this shard owns
    /merge/missing_rows    (files merged with --allow-partial) rows no part had
    /results/              attrs: geometry constants (Pc, U_b, a0, m, tau_L, ...)
    /results/<method>/     one 1-D dataset per column, aligned by row, each with `units`;
                           `done` (uint8): 1 where the row was computed; the grid columns
                           load_index, noise_index, noise_value [, damping_index, tau_L]
    /<ragged>/<method>/<row>  e.g. /waiting_times/langevin/17: structured array per row

Write discipline.  HDF5 is not safe against `kill -9` during a metadata write, so a
running sweep keeps nothing in HDF5: each finished work unit is committed as a
checksummed record in the journal `<out>.partial.d/` (store/journal.py: data written,
fsync'd, then renamed into place - the rename is the completion marker).  `--resume`
rebuilds the state from the journal.  `finalize` assembles the HDF5 file from the
records into `<out>.partial`, fsyncs it and renames it atomically to `<out>`, so a final
name only ever holds a complete file; then the journal is removed.

Every file is assembled by `write_results`, whatever produced its rows (one run, a
resumed run, or `merge` of shards), so datasets are laid out identically and are
bit-identical for the same rows.
"""
from __future__ import annotations

import datetime as _dt
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from .._version import __version__
from ..errors import InputError
from ..rows import GRID_COLUMN_UNITS, NOISE_UNITS
from .journal import fsync_dir

FORMAT = "noisecontact-results"
FORMAT_VERSION = 1
PARTIAL_SUFFIX = ".partial"
JOURNAL_SUFFIX = ".partial.d"


def partial_path(path) -> Path:
    """Where the final HDF5 file is assembled before its atomic rename."""
    path = Path(path)
    return path.with_name(path.name + PARTIAL_SUFFIX)


def journal_path(path) -> Path:
    """The crash-safe journal of an unfinished sweep writing `path`."""
    path = Path(path)
    return path.with_name(path.name + JOURNAL_SUFFIX)


def has_partial(path) -> bool:
    return partial_path(path).exists() or journal_path(path).exists()


#: units of the fields of ragged per-row arrays (their `units` attribute lists each field)
RAGGED_FIELD_UNITS = {"t": "s", "time": "s", "censored": "1"}


def ragged_units(dtype: np.dtype) -> str:
    """The `units` attribute of a ragged dataset: 'field: units' for each field ('t: s, censored: 1')."""
    if dtype.names is None:
        return RAGGED_FIELD_UNITS.get("t", "")
    return ", ".join(f"{n}: {RAGGED_FIELD_UNITS.get(n, '?')}" for n in dtype.names)


def grid_datasets(grid, setup, system: str) -> tuple[dict, dict]:
    """The /grid datasets (name -> (values, units)) and attributes of a sweep's grid rows:
    load, reduced_load, K, and tau_L with a damping axis; attrs load_name, the noise key and
    its units, the axis lengths n_load, n_damping, n_noise and (with the axis) damping_key."""
    data = {"load": (grid.load, "N"), "reduced_load": (grid.reduced_load, "1"), "K": (grid.K, "m^2/s^3")}
    attrs = {"load_name": "F" if system == "rolling" else "P"}
    if grid.tau_L is not None:
        data["tau_L"] = (grid.tau_L, "s")
    base = getattr(setup, "contact", setup)
    kind = getattr(base, "noise_kind", None)
    if kind is not None:
        attrs["noise_key"] = kind
        attrs["noise_units"] = NOISE_UNITS.get(kind, "")
    damping = getattr(base, "damping_kind", None)
    if damping is not None:
        attrs["damping_key"] = damping
        attrs["damping_values"] = np.asarray(base.damping_values, dtype=float)
    if grid.load_index is not None and len(grid):
        attrs["n_load"] = np.int64(grid.load_index.max() + 1)
        attrs["n_noise"] = np.int64(grid.noise_index.max() + 1)
        attrs["n_damping"] = np.int64(grid.damping_index.max() + 1 if grid.damping_index is not None else 1)
    return data, attrs


def column_units(name: str, units: dict, grid_attrs: dict) -> str:
    """A method column's units: the method's own, else those of the grid columns."""
    if name in units:
        return units[name]
    if name == "noise_value":
        return str(grid_attrs.get("noise_units", ""))
    return GRID_COLUMN_UNITS.get(name, "")


def fill_value(dtype: np.dtype):
    if dtype.kind == "f":
        return np.nan
    if dtype.kind == "c":
        return complex(np.nan, np.nan)
    if dtype.kind == "S":
        return b""
    return 0


def string_array(items) -> np.ndarray:
    return np.array([str(x) for x in items], dtype=h5py.string_dtype())


# ----------------------------------------------------------------------------------
# assembling a results file (one code path for runs, resumes and merges)


@dataclass
class MethodData:
    """Everything `write_results` stores for one method."""

    name: str
    stochastic: bool
    description: str
    units: dict  # column -> units
    columns: dict  # column -> full-length 1-D array
    done: np.ndarray  # uint8, full length
    warnings: list


def merge_column_dtype(dtypes, what: str) -> np.dtype:
    """The dtype a column gets from the dtypes of its pieces (max width for strings)."""
    dtypes = list(dtypes)
    kinds = {d.kind for d in dtypes}
    if kinds == {"S"}:
        return np.dtype(f"S{max(d.itemsize for d in dtypes)}")
    if "S" in kinds:
        raise InputError(f"{what}: mixes text and numbers across rows")
    return np.result_type(*dtypes)


def write_results(path, *, attrs: dict, grid: dict, grid_attrs: dict, constants: dict,
                  methods: list, ragged_rows: dict, fetch_ragged, shard_rows=None,
                  missing_rows=None) -> Path:
    """Write a complete results file at `path` (a temporary name), flush and fsync it.

    grid: name -> (values, units).  ragged_rows: (ragged name, method) -> sorted rows;
    fetch_ragged(name, method, row) -> array, or an h5py Dataset of a results file
    (written by this function, so with the same filters and chunks) copied verbatim.  Datasets are created in a fixed order
    from the data alone, so equal data gives equal datasets.
    """
    path = Path(path)
    with h5py.File(path, "w") as h5:
        a = h5.attrs
        for key, value in attrs.items():
            a[key] = value
        g = h5.create_group("grid")
        for key, value in grid_attrs.items():
            g.attrs[key] = value
        for name, (values, units) in grid.items():
            ds = g.create_dataset(name, data=np.asarray(values, dtype=float))
            ds.attrs["units"] = units
        if shard_rows is not None:
            h5.create_group("shard").create_dataset("rows", data=np.asarray(shard_rows, dtype=np.int64))
        if missing_rows is not None:
            h5.create_group("merge").create_dataset("missing_rows", data=np.asarray(missing_rows, dtype=np.int64))
        res = h5.create_group("results")
        for key, value in constants.items():
            res.attrs[key] = value
        for m in methods:
            mg = res.create_group(m.name)
            mg.attrs["stochastic"] = bool(m.stochastic)
            mg.attrs["description"] = m.description
            mg.attrs["warnings"] = string_array(m.warnings)
            mg.create_dataset("done", data=np.asarray(m.done, dtype="u1")).attrs["units"] = "1"
            for name in sorted(m.columns):
                ds = mg.create_dataset(name, data=m.columns[name])
                ds.attrs["units"] = column_units(name, m.units, grid_attrs)
                if name == "noise_value" and "noise_key" in grid_attrs:
                    ds.attrs["noise_key"] = grid_attrs["noise_key"]
        for (rname, method) in sorted(ragged_rows):
            rg = h5.require_group(rname).require_group(method)
            for row in ragged_rows[(rname, method)]:
                arr = fetch_ragged(rname, method, row)
                if isinstance(arr, h5py.Dataset):  # from another results file (merge):
                    rg.copy(arr, rg, name=str(int(row)))  # raw chunk copy, no recompression
                    if "units" not in rg[str(int(row))].attrs:  # a part from before units attrs
                        rg[str(int(row))].attrs["units"] = ragged_units(arr.dtype)
                    continue
                arr = np.asarray(arr)
                if arr.size:
                    ds = rg.create_dataset(str(int(row)), data=arr, compression="gzip", compression_opts=4,
                                           shuffle=True)
                else:
                    ds = rg.create_dataset(str(int(row)), data=arr)
                ds.attrs["units"] = ragged_units(arr.dtype)
        h5.flush()
    with open(path, "rb+") as fh:
        os.fsync(fh.fileno())
    return path


def publish(tmp: Path, final: Path) -> Path:
    """Atomically rename a finished file to its final name and make the rename durable."""
    os.replace(tmp, final)
    fsync_dir(Path(final).parent)
    return Path(final)


def base_attrs(config, n_rows: int) -> dict:
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "noisecontact_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "config": config.text,
        "config_sha256": config.sha256,
        "name": config.name,
        "system": config.system,
        "seed": np.int64(config.seed),
        "n_rows": np.int64(n_rows),
        "complete": False,
    }
