"""The HDF5 results contract: commit rows crash-safely, assemble atomically, read.

Layout (format_version 1; docs/sections/cluster.md documents the sharding parts):

    /                      attrs: format, format_version, noisecontact_version, created,
                                  config, config_sha256, name, system, seed, n_rows,
                                  complete, warnings
                           shard files also: shard ("I/N"), shard_index, shard_count,
                                  shard_assignment_sha256 (and complete = False)
                           merged files also: merged_from (part names), merge_allow_partial,
                                  n_missing
    /grid/                 load, reduced_load, K  (the full grid, fixed order)
    /shard/rows            (shard files) the grid rows this shard owns
    /merge/missing_rows    (files merged with --allow-partial) rows no part had
    /results/              attrs: geometry constants (Pc, U_b, a0, m, tau_L, ...)
    /results/<method>/     one 1-D dataset per column, aligned by row, each with `units`;
                           `done` (uint8): 1 where the row was computed
    /<ragged>/<method>/<row>  e.g. /waiting_times/langevin/17: structured array per row

Write discipline.  HDF5 is not safe against `kill -9` during a metadata write, so a
running sweep keeps nothing in HDF5: each finished work unit is committed as a
checksummed record in the journal `<out>.partial.d/` (sweep/journal.py: data written,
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
import json
import os
import shutil
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from ._version import __version__
from .errors import InputError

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


def _fill_for(dtype: np.dtype):
    if dtype.kind == "f":
        return np.nan
    if dtype.kind == "c":
        return complex(np.nan, np.nan)
    if dtype.kind == "S":
        return b""
    return 0


def _str_array(items) -> np.ndarray:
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
            mg.attrs["warnings"] = _str_array(m.warnings)
            mg.create_dataset("done", data=np.asarray(m.done, dtype="u1"))
            for name in sorted(m.columns):
                ds = mg.create_dataset(name, data=m.columns[name])
                ds.attrs["units"] = m.units.get(name, "")
        for (rname, method) in sorted(ragged_rows):
            rg = h5.require_group(rname).require_group(method)
            for row in ragged_rows[(rname, method)]:
                arr = fetch_ragged(rname, method, row)
                if isinstance(arr, h5py.Dataset):  # from another results file (merge):
                    rg.copy(arr, rg, name=str(int(row)))  # raw chunk copy, no recompression
                    continue
                arr = np.asarray(arr)
                if arr.size:
                    rg.create_dataset(str(int(row)), data=arr, compression="gzip", compression_opts=4,
                                      shuffle=True)
                else:
                    rg.create_dataset(str(int(row)), data=arr)
        h5.flush()
    with open(path, "rb+") as fh:
        os.fsync(fh.fileno())
    return path


def publish(tmp: Path, final: Path) -> Path:
    """Atomically rename a finished file to its final name and make the rename durable."""
    from .sweep.journal import fsync_dir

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


# ----------------------------------------------------------------------------------
# writing a sweep: journal while running, HDF5 at the end


class ResultsWriter:
    """Commits the rows of one sweep (or one shard of it).  Only the parent process uses it.

    `resume=True` continues the journal of an interrupted run with the same config,
    seed, format and code version (refused otherwise, with the reason); with no journal
    it simply starts.  `shard` (a `sweep.shard.ShardSpec`) restricts the rows owned.
    """

    def __init__(self, path, config, grid, methods, *, overwrite: bool = False, resume: bool = False,
                 shard=None, rows=None, extra_attrs: dict | None = None, notes=None):
        from .sweep.journal import JOURNAL_VERSION, Journal
        from .sweep.shard import assignment_sha256, shard_rows

        self.path = Path(path)
        self.partial = partial_path(self.path)
        self.journal_dir = journal_path(self.path)
        if self.path.exists() and not overwrite:
            raise InputError(f"{self.path} exists; pass --overwrite to replace it")
        self.config = config
        self.grid = grid
        self.methods = {m.name: m for m in methods}
        self.n_rows = len(grid)
        self.extra_attrs = dict(extra_attrs or {})
        self.shard = shard if shard is not None and shard.count > 1 else None
        if rows is None:
            rows = shard_rows(config, self.shard) if self.shard else np.arange(self.n_rows)
        self.rows = np.asarray(rows, dtype=np.int64)
        self.owned = np.zeros(self.n_rows, dtype=bool)
        self.owned[self.rows] = True
        self._notes = notes if notes is not None else []  # messages for the user (stderr)
        self._warnings: list[str] = []
        self._method_warnings: dict[str, list[str]] = {m: [] for m in self.methods}
        self._done = {m: np.zeros(self.n_rows, dtype=bool) for m in self.methods}
        self._records: list[tuple[str, Path, np.ndarray]] = []  # (method, path, index)
        self.n_resumed = 0
        self.header = {
            "journal_version": JOURNAL_VERSION,
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "noisecontact_version": __version__,
            "config_sha256": config.sha256,
            "seed": int(config.seed),
            "n_rows": int(self.n_rows),
            "methods": list(self.methods),
            "shard": str(self.shard) if self.shard else None,
            "shard_assignment_sha256": assignment_sha256(config, self.shard.count) if self.shard else None,
            "n_owned": int(self.rows.size),
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        }
        exists = self.journal_dir.exists()
        if self.partial.exists() and not exists and resume and not overwrite:
            raise InputError(f"{self.partial} is an unfinished file without a journal (from an older noisecontact "
                             "or a crash while assembling) and cannot be resumed; pass --overwrite to start over")
        if exists and resume and not overwrite:
            self.journal = Journal(self.journal_dir)
            self._check_header(self.journal.header())
            self._lock = self.journal.lock()
            self._load_journal()
            self.partial.unlink(missing_ok=True)  # a half-assembled file from a kill at the very end
        elif (exists or self.partial.exists()) and not overwrite:
            if exists:
                os.close(Journal(self.journal_dir).lock())  # a running sweep: say so, not "interrupted"
            raise InputError(f"{self.journal_dir if exists else self.partial} holds an interrupted run; "
                             "pass --resume to continue it or --overwrite to discard it")
        else:
            if exists:
                os.close(Journal(self.journal_dir).lock())  # never delete a running sweep's journal
                shutil.rmtree(self.journal_dir)
            self.partial.unlink(missing_ok=True)
            self.partial.parent.mkdir(parents=True, exist_ok=True)
            self.journal = Journal.create(self.journal_dir, self.header)
            self._lock = self.journal.lock()

    # ------------------------------------------------------------------------------
    def _check_header(self, old: dict) -> None:
        where = self.journal_dir
        checks = (
            ("journal_version", "journal format version"),
            ("format_version", "file format version"),
            ("noisecontact_version", "noisecontact version"),
            ("seed", "seed"),
            ("config_sha256", "config (its sha256)"),
            ("n_rows", "grid size"),
            ("methods", "methods"),
            ("shard", "shard"),
            ("shard_assignment_sha256", "shard assignment"),
        )
        for key, what in checks:
            if old.get(key) != self.header.get(key):
                mine, theirs = self.header.get(key), old.get(key)
                if key == "config_sha256":
                    mine, theirs = str(mine)[:12], str(theirs)[:12]
                raise InputError(f"cannot resume {where}: it was written with a different {what} "
                                 f"({theirs!r}, now {mine!r}); pass --overwrite to discard it and start over")

    def _load_journal(self) -> None:
        from .sweep.journal import CorruptRecord

        j = self.journal
        j.clean_temporaries()
        for path in j.record_paths():
            try:
                meta, npz = j.load(path, self.config.sha256)
                method = meta["method"]
                if method not in self.methods:
                    raise CorruptRecord(f"unknown method {method!r}")
                index = npz["index"]
                if index.size and (index.min() < 0 or index.max() >= self.n_rows):
                    raise CorruptRecord("rows outside the grid")
                if not self.owned[index].all():
                    raise CorruptRecord("rows outside this shard")
                if self._done[method][index].any() or np.unique(index).size != index.size:
                    raise CorruptRecord("rows already committed by another record")
            except CorruptRecord as exc:
                bad = j.quarantine(path)
                self._notes.append(f"discarded journal record {path.name}: {exc}; moved to {bad.name}, "
                                   "its rows are recomputed")
                continue
            self._done[method][index] = True
            self._records.append((method, path, index))
            self.n_resumed += int(index.size)
            for w in meta.get("warnings", []):
                self.warn(w, method)

    # ------------------------------------------------------------------------------
    def done(self, method: str) -> np.ndarray:
        """Rows committed so far (bool over the whole grid)."""
        return self._done[method].copy()

    def todo(self, method: str) -> np.ndarray:
        """Rows this writer owns that are not committed yet (sorted)."""
        return np.flatnonzero(self.owned & ~self._done[method])

    def commit(self, method: str, index, result) -> None:
        """Commit one block of rows durably (record fsync'd, then renamed into place)."""
        index = np.asarray(index, dtype=np.int64)
        if method not in self.methods:
            raise KeyError(method)
        if not self.owned[index].all():
            raise ValueError(f"rows {index[~self.owned[index]][:5].tolist()} are not owned by this writer")
        if self._done[method][index].any():
            raise ValueError(f"rows {index[self._done[method][index]][:5].tolist()} of {method} committed twice")
        path = self.journal.write(method, index, result, self.config.sha256)
        self._done[method][index] = True
        self._records.append((method, path, index))
        for w in result.warnings:
            self.warn(w, method)

    def warn(self, message: str, method: str | None = None) -> bool:
        """Record a warning once; returns True if it is new."""
        if method is not None and message not in self._method_warnings[method]:
            self._method_warnings[method].append(message)
        if message in self._warnings:
            return False
        self._warnings.append(message)
        return True

    # ------------------------------------------------------------------------------
    def _assemble(self, tmp: Path) -> None:
        pieces: dict[str, dict[str, list]] = {m: {} for m in self.methods}
        ragged_rows: dict[tuple, list] = {}
        ragged_where: dict[tuple, Path] = {}
        for method, path, index in self._records:
            with np.load(path, allow_pickle=False) as npz:
                meta = json.loads(npz["meta"].tobytes())
                for name in meta["columns"]:
                    pieces[method].setdefault(name, []).append((index, npz[f"c.{name}"]))
                for rname, rows in meta["ragged"].items():
                    ragged_rows.setdefault((rname, method), []).extend(rows)
                    for row in rows:
                        ragged_where[(rname, method, int(row))] = path
        methods = []
        for name, m in self.methods.items():
            cols = {}
            for col, parts in pieces[name].items():
                dtype = merge_column_dtype([v.dtype for _, v in parts], f"{name}.{col}")
                full = np.full(self.n_rows, _fill_for(dtype), dtype=dtype)
                for index, values in parts:
                    full[index] = values
                cols[col] = full
            methods.append(MethodData(name, m.stochastic, m.description, dict(m.columns), cols,
                                      self._done[name].astype("u1"), sorted(self._method_warnings[name])))
        for key in ragged_rows:
            ragged_rows[key] = sorted(int(r) for r in ragged_rows[key])
        cache: OrderedDict = OrderedDict()

        def fetch(rname, method, row):
            path = ragged_where[(rname, method, row)]
            if path not in cache:
                cache[path] = np.load(path, allow_pickle=False)
                if len(cache) > 16:
                    cache.popitem(last=False)[1].close()
            return cache[path][f"r.{rname}.{row}"]

        attrs = base_attrs(self.config, self.n_rows)
        complete = all(self._done[m].all() for m in self.methods)
        attrs["complete"] = bool(complete)
        attrs["warnings"] = _str_array(sorted(self._warnings))
        if self.shard is not None:
            attrs.update(shard=str(self.shard), shard_index=np.int64(self.shard.index),
                         shard_count=np.int64(self.shard.count),
                         shard_assignment_sha256=self.header["shard_assignment_sha256"])
        attrs.update(self.extra_attrs)
        grid = self.grid
        try:
            write_results(tmp, attrs=attrs,
                          grid={"load": (grid.load, "N"), "reduced_load": (grid.reduced_load, "1"),
                                "K": (grid.K, "m^2/s^3")},
                          grid_attrs={"load_name": "F" if self.config.system == "rolling" else "P"},
                          constants=self.config.setup.describe(), methods=methods,
                          ragged_rows=ragged_rows, fetch_ragged=fetch,
                          shard_rows=self.rows if self.shard is not None else None)
        finally:
            for npz in cache.values():
                npz.close()

    def finalize(self) -> Path:
        """Assemble the HDF5 file, fsync, rename atomically; then drop the journal."""
        missing = {m: int((self.owned & ~self._done[m]).sum()) for m in self.methods}
        if any(missing.values()):
            raise RuntimeError(f"cannot finalize: rows still missing {missing}")
        self._assemble(self.partial)
        publish(self.partial, self.path)
        # one atomic step makes the journal disappear, then it is deleted at leisure
        trash = self.journal_dir.with_name(f".trash-{os.getpid()}-{self.journal_dir.name}")
        try:
            os.replace(self.journal_dir, trash)
        except OSError:
            trash = self.journal_dir
        self._unlock()
        shutil.rmtree(trash, ignore_errors=True)
        return self.path

    def _unlock(self) -> None:
        fd = getattr(self, "_lock", None)
        if fd is not None:
            os.close(fd)
            self._lock = None

    def abandon(self) -> None:
        """Delete the journal and any partial file (a failed run leaves nothing behind)."""
        shutil.rmtree(self.journal_dir, ignore_errors=True)
        self.partial.unlink(missing_ok=True)
        self._unlock()

    def close(self) -> None:
        """Nothing to flush: every commit is already durable; releases the journal lock."""
        self._unlock()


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
        return v.decode(errors="replace")
    if isinstance(v, np.ndarray) and v.dtype.kind in "OS":
        return [_decode(x) for x in v.tolist()]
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
        fmt = _decode(h5.attrs.get("format", None))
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
        attrs = {k: _decode(v) for k, v in h5.attrs.items()}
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
        res = h5["results"]
        constants = {k: _decode(v) for k, v in res.attrs.items()}
        tables, units = {}, {}
        for m in res:
            g = res[m]
            tables[m] = {k: g[k][...] for k in g}
            units[m] = {k: _decode(g[k].attrs.get("units", "")) for k in g}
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
    return Results(path, attrs, grid, constants, tables, units, warnings)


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
