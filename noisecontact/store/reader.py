"""Reading results files: open and check one (`open_results_file`), read it into memory
(`read_results`), one row's ragged data (`read_ragged`)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from ..errors import InputError
from .layout import FORMAT, FORMAT_VERSION, journal_path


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
        res = h5["results"]
        constants = {k: decode_attr(v) for k, v in res.attrs.items()}
        tables, units = {}, {}
        for m in res:
            g = res[m]
            tables[m] = {k: g[k][...] for k in g}
            units[m] = {k: decode_attr(g[k].attrs.get("units", "")) for k in g}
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
