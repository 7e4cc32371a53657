"""Reading results files: open and check one (`open_results_file`), read it into memory
(`read_results`), one row's ragged data (`read_ragged`)."""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ..errors import InputError
from .layout import FORMAT, FORMAT_VERSION, journal_path


@dataclass
class Results:
    """A results file read into memory (small: one row per grid point).

    `table(method)` is the method's columns as stored; `columns(method)` the same with the
    grid columns (load_index, [damping_index,] noise_index) guaranteed, also for files
    written before they were stored; `to_pandas(method)` and `to_xarray(method)` the tidy
    table and the load x [damping x] noise array (docs/results.md)."""

    path: Path
    attrs: dict
    grid: dict
    constants: dict
    tables: dict  # method -> {column: array}
    units: dict  # method -> {column: units}
    warnings: list
    grid_attrs: dict = field(default_factory=dict)
    column_attrs: dict = field(default_factory=dict)  # method -> {column: {attr: value}} (besides units)

    @property
    def methods(self) -> list[str]:
        return list(self.tables)

    @property
    def has_damping(self) -> bool:
        """True when the sweep had a damping axis (sweep.damping)."""
        return "tau_L" in self.grid

    def shape(self) -> dict:
        """Axis name -> length in row order: {'load': nl, ['damping': nd,] 'noise': nn}.
        Files without the n_* grid attributes (older ones) are load-major, noise-minor:
        the number of loads is the number of runs of equal consecutive loads."""
        ga = self.grid_attrs
        n = int(self.grid["K"].size)
        if "n_load" in ga:
            out = {"load": int(ga["n_load"])}
            if self.has_damping:
                out["damping"] = int(ga.get("n_damping", 1))
            out["noise"] = int(ga["n_noise"])
            return out
        load = np.asarray(self.grid["load"])
        nl = int(1 + np.count_nonzero(load[1:] != load[:-1])) if n else 0
        if nl == 0 or n % nl or not np.array_equal(load, np.repeat(load[:: n // nl], n // nl)):
            raise InputError(f"{self.path}: cannot tell the load x noise shape of this grid")
        return {"load": nl, "noise": n // nl}

    def columns(self, method: str) -> dict:
        """The method's 1-D columns (aligned by row) with the grid indices present."""
        t = dict(self.table(method))
        n = int(self.grid["K"].size)
        t = {k: v for k, v in t.items() if np.ndim(v) == 1 and len(v) == n}
        shape = self.shape()
        i = np.arange(n, dtype=np.int64)
        nd = shape.get("damping", 1)
        nn = shape["noise"]
        t.setdefault("load_index", i // (nd * nn))
        if "damping" in shape:
            t.setdefault("damping_index", (i // nn) % nd)
        t.setdefault("noise_index", i % nn)
        return t

    def column_units(self, method: str) -> dict:
        u = dict(self.units.get(method, {}))
        for k in ("load_index", "damping_index", "noise_index"):
            u.setdefault(k, "1")
        return u

    def to_pandas(self, method: str):
        """The method's rows as a pandas DataFrame (one row per grid point, text decoded);
        units in `df.attrs['units']`, the noise key in `df.attrs['noise_key']`.  Needs pandas."""
        pd = optional_import("pandas", "to_pandas")
        cols = self.columns(method)
        first = [k for k in ("load_index", "damping_index", "noise_index") if k in cols]
        order = first + sorted(k for k in cols if k not in first)
        df = pd.DataFrame({k: _decoded(cols[k]) for k in order})
        df.index.name = "row"
        units = self.column_units(method)
        df.attrs["units"] = {k: units.get(k, "") for k in order}
        df.attrs["noise_key"] = self.grid_attrs.get("noise_key", "")
        df.attrs["method"] = method
        return df

    def to_xarray(self, method: str):
        """The method's columns as an xarray Dataset with dims load x [damping x] noise.
        Coordinates (each with a `units` attr): load (P or F in N) and reduced_load on
        `load`; noise (the configured value; attr noise_key) on `noise`; damping (the
        configured tau_L or omega_b_tau; attr damping_key) on `damping`.  Files written
        before the noise values were stored use the noise index as the noise coordinate.
        Needs xarray."""
        xr = optional_import("xarray", "to_xarray")
        shape = self.shape()
        dims = tuple(shape)
        sizes = tuple(shape.values())
        cols = self.columns(method)
        units = self.column_units(method)
        ga = self.grid_attrs
        nd = shape.get("damping", 1)
        step = nd * shape["noise"]
        coords = {
            "load": ("load", np.asarray(self.grid["load"])[::step], {"units": "N", "name": ga.get("load_name", "P")}),
            "reduced_load": ("load", np.asarray(self.grid["reduced_load"])[::step], {"units": "1"}),
        }
        if "noise_value" in cols:
            coords["noise"] = ("noise", np.asarray(cols["noise_value"])[: shape["noise"]],
                               {"units": str(ga.get("noise_units", units.get("noise_value", ""))),
                                "noise_key": str(ga.get("noise_key", ""))})
        else:
            coords["noise"] = ("noise", np.arange(shape["noise"]), {"units": "1", "noise_key": "noise_index"})
        if "damping" in shape:
            dv = np.asarray(ga.get("damping_values", np.arange(nd)), dtype=float)
            dkey = str(ga.get("damping_key", ""))
            coords["damping"] = ("damping", dv, {"units": "s" if dkey == "tau_L" else "1", "damping_key": dkey})
        skip = {"load_index", "damping_index", "noise_index", "noise_value", "reduced_load",
                str(ga.get("load_name", "P"))}  # the load coordinate
        data = {}
        for k, v in cols.items():
            if k in skip:
                continue
            data[k] = (dims, _decoded(v).reshape(sizes), {"units": units.get(k, "")})
        ds = xr.Dataset(data, coords=coords)
        ds.attrs.update(method=method, source=str(self.path))
        return ds

    def table(self, method: str) -> dict:
        if method not in self.tables:
            raise InputError(f"{self.path}: no results for method '{method}'; it has: {', '.join(self.methods)}")
        return self.tables[method]


def optional_import(name: str, what: str):
    """Import an optional dependency, or InputError with one line saying how to get it."""
    try:
        return importlib.import_module(name)
    except ImportError:
        raise InputError(f"{what} needs {name}, which is not installed (pip install {name})") from None


def _decoded(v) -> np.ndarray:
    v = np.asarray(v)
    if v.dtype.kind == "S":
        return np.char.decode(v, "utf-8", errors="replace").astype(object)
    return v


def decode_attr(v):
    if isinstance(v, bytes):
        return v.decode(errors="replace")
    if isinstance(v, np.ndarray) and v.dtype.kind in "OS":
        return [decode_attr(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _journal_hint(path: Path) -> str:
    j = journal_path(path)
    if not j.is_dir():
        return ""
    n = len(list((j / "units").glob("*.npz")))
    return (f"; an unfinished sweep's journal is at {j} ({n} committed work units): "
            "finish it with `noisecontact sweep CONFIG -o {0} --resume`".replace("{0}", str(path)))


def open_results_file(path, mode: str = "r") -> h5py.File:
    """Open an HDF5 file and check it is ours; InputError with one clear line otherwise."""
    path = Path(path)
    if path.is_dir():
        if (path / "header.json").exists():
            raise InputError(f"{path}: a sweep journal (unfinished run), not a results file; "
                             "finish it with `noisecontact sweep ... --resume`")
        raise InputError(f"{path}: is a directory, not a results file")
    if not path.exists():
        raise InputError(f"{path}: no such file{_journal_hint(path)}")
    try:
        is_h5 = h5py.is_hdf5(path)
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if not is_h5:
        raise InputError(f"{path}: not an HDF5 file")
    try:
        h5 = h5py.File(path, mode)
    except OSError as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{path}: cannot open as HDF5 (truncated or corrupt?): {msg}") from None
    try:
        fmt = decode_attr(h5.attrs.get("format", None))
        version = h5.attrs.get("format_version", -1)
        version = int(version) if np.ndim(version) == 0 else -1
    except (OSError, RuntimeError, ValueError, TypeError) as exc:
        h5.close()
        raise InputError(f"{path}: damaged HDF5 attributes ({exc})") from None
    if fmt != FORMAT:
        h5.close()
        raise InputError(f"{path}: an HDF5 file, but not noisecontact results (format attribute {fmt!r})")
    if version > FORMAT_VERSION:
        h5.close()
        raise InputError(f"{path}: format_version {version} is newer than this noisecontact understands ({FORMAT_VERSION}); upgrade")
    if version < 1:
        h5.close()
        raise InputError(f"{path}: noisecontact results without a valid format_version ({version})")
    return h5


def describe_rows(rows, limit: int = 12) -> str:
    """'3, 7-9, 12' style listing of sorted row numbers (shortened after `limit` runs)."""
    rows = np.asarray(sorted(set(int(r) for r in rows)), dtype=np.int64)
    if rows.size == 0:
        return "none"
    breaks = np.flatnonzero(np.diff(rows) != 1)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [rows.size - 1]])
    runs = [f"{rows[s]}" if s == e else f"{rows[s]}-{rows[e]}" for s, e in zip(starts, ends)]
    text = ", ".join(runs[:limit])
    if len(runs) > limit:
        text += f", ... ({rows.size} rows in {len(runs)} runs)"
    return text


def read_results(path, *, allow_incomplete: bool = False) -> Results:
    path = Path(path)
    h5 = open_results_file(path)
    try:
        attrs = {k: decode_attr(v) for k, v in h5.attrs.items()}
        extra_warnings = []
        if attrs.get("shard") and not allow_incomplete:
            raise InputError(f"{path}: shard {attrs['shard']} of a sharded sweep ({int(h5['shard/rows'].shape[0])} "
                             f"of {attrs.get('n_rows')} rows); combine the shards with `noisecontact merge`")
        if attrs.get("merge_allow_partial") and not attrs.get("complete", False):
            miss = h5["merge/missing_rows"][...] if "merge/missing_rows" in h5 else []
            extra_warnings.append(f"merged with --allow-partial: {len(miss)} rows missing "
                                  f"({describe_rows(miss)}); their columns are NaN/0 and done = 0")
        elif not attrs.get("complete", False) and not allow_incomplete:
            raise InputError(f"{path}: incomplete results (an interrupted run?); finish it with --resume")
        grid = {k: h5["grid"][k][...] for k in h5["grid"]}
        grid_attrs = {k: decode_attr(v) for k, v in h5["grid"].attrs.items()}
        res = h5["results"]
        constants = {k: decode_attr(v) for k, v in res.attrs.items()}
        tables, units, column_attrs = {}, {}, {}
        for m in res:
            g = res[m]
            tables[m] = {k: g[k][...] for k in g}
            units[m] = {k: decode_attr(g[k].attrs.get("units", "")) for k in g}
            column_attrs[m] = {k: {a: decode_attr(v) for a, v in g[k].attrs.items() if a != "units"}
                               for k in g if len(g[k].attrs) > 1}
        warnings = list(attrs.get("warnings", []) or [])
        if isinstance(warnings, str):
            warnings = [warnings]
        warnings += extra_warnings
    except InputError:
        raise
    except (KeyError, OSError, RuntimeError, ValueError, TypeError, AttributeError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{path}: damaged results file ({msg})") from None
    finally:
        h5.close()
    return Results(path, attrs, grid, constants, tables, units, warnings, grid_attrs, column_attrs)


def read_ragged(path, name: str, method: str, row: int) -> np.ndarray | None:
    """One row's ragged data (e.g. waiting times), or None when not stored."""
    h5 = open_results_file(path)
    try:
        g = h5.get(f"{name}/{method}")
        if g is None or str(row) not in g:
            return None
        return g[str(row)][...]
    except (OSError, RuntimeError, ValueError) as exc:
        raise InputError(f"{path}: damaged results file ({exc})") from None
    finally:
        h5.close()


def journal_summary(path) -> dict | None:
    """What an unfinished sweep has committed so far, read-only (no lock is taken): for a
    journal directory `X.h5.partial.d` or the final name `X.h5` of a run whose journal
    exists.  None if there is no journal.  Returns the header (methods, n_rows, n_owned,
    seed, config_sha256, created, shard), rows committed per method and the records that
    failed verification."""
    from .journal import Journal

    path = Path(path)
    root = path if path.name.endswith(".partial.d") and path.is_dir() else journal_path(path)
    if not root.is_dir():
        return None
    j = Journal(root)
    header = j.header()
    sha = header.get("config_sha256", "")
    n_rows = int(header.get("n_rows", 0) or 0)
    methods = [str(m) for m in header.get("methods", [])]
    done = {m: np.zeros(n_rows, dtype=bool) for m in methods}
    records, bad = 0, []
    for rec, meta, npz, index, exc in j.checked_records(sha, methods, n_rows):
        if exc is not None:
            bad.append(f"{rec.name}: {exc}")
            continue
        npz.close()
        done[meta["method"]][index] = True
        records += 1
    return {"journal": root, "header": header, "n_rows": n_rows, "methods": methods,
            "rows_done": {m: int(d.sum()) for m, d in done.items()}, "records": records, "corrupt": bad}
