"""What a method is: `Method` (how to compute rows of results), `MethodResult` (what it
returns) and the columns every contact-system method writes.

A method takes the validated `Config` and a `TaskRows` (a block of grid rows, arrays
aligned by row) and returns a `MethodResult` with one value per row for each column.
The sweep runner splits the grid into work units of `batch_size` rows, maps them over
the injected pool, and only the parent writes HDF5.  Methods must be pure functions
of (config, rows): the same rows give bit-identical columns in any process, in any
order, so sharding and worker counts never change a number.  The methods themselves
are listed in `methods/table.py`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable

import numpy as np

from ..errors import InputError
from ..rows import TaskRows

if TYPE_CHECKING:  # pragma: no cover
    from ..config import Config

#: columns every contact-system method writes, with their units (HDF5 `units` attribute)
COMMON_COLUMNS: dict[str, str] = {
    "P": "N",
    "K": "m^2/s^3",
    "reduced_load": "1",
    "barrier": "J",
    "kT_eff": "J",
    "rate": "1/s",
    "log_rate": "ln(1/s)",
    "rate_stderr": "1/s",
    "damping_ratio": "1",
}


@dataclass
class MethodResult:
    """Output of a method for a block of rows.

    columns: name -> 1-D array aligned with the rows (float, int or bytes for strings).
    ragged:  name -> list (one entry per row, or None) of numpy structured arrays, stored
             as /<name>/<method>/<row index> (e.g. name "waiting_times").
    warnings: human-readable strings, deduplicated by the runner and stored in the file.
    """

    columns: dict[str, np.ndarray]
    ragged: dict[str, list] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Method:
    name: str
    run: Callable[["Config", TaskRows], MethodResult]
    #: all column names it writes -> units (include COMMON_COLUMNS where they apply)
    columns: dict[str, str]
    systems: tuple[str, ...] = ("contact",)
    stochastic: bool = False
    #: rows per work unit (large for vectorised deterministic methods, 1 for ensembles)
    batch_size: int = 4096
    #: estimated cost in CPU-seconds per row, for --dry-run and shard balancing
    cost: Callable[["Config", TaskRows], np.ndarray] | None = None
    description: str = ""
    #: config sections this method reads (for validation: e.g. ("langevin",))
    sections: tuple[str, ...] = ()
    #: extra lines for `sweep --dry-run` (e.g. auto's per-row choice), or None
    dry_run_lines: Callable[["Config", TaskRows], list[str]] | None = None
    #: load protocols it serves (top-level `protocol:`; "ramp": docs/ramps.md)
    protocols: tuple[str, ...] = ("clamp",)


def stack_row_values(per_row: list[dict], names, *, ints=(), strings=()) -> dict[str, np.ndarray]:
    """Per-row result dicts -> typed columns: ints as int64, strings as fixed-width bytes
    (HDF5-friendly), everything else float64."""
    out = {}
    for name in names:
        vals = [r[name] for r in per_row]
        if name in strings:
            out[name] = np.array([v.encode() for v in vals], dtype="S20")
        elif name in ints:
            out[name] = np.array(vals, dtype=np.int64)
        else:
            out[name] = np.array(vals, dtype=float)
    return out


def fill_value(dtype: np.dtype):
    """The value of a column's row that no result fills: NaN (float, complex), b"" (text), 0."""
    if dtype.kind == "f":
        return np.nan
    if dtype.kind == "c":
        return complex(np.nan, np.nan)
    if dtype.kind == "S":
        return b""
    return 0


def merge_column_dtype(dtypes, what: str) -> np.dtype:
    """The dtype a column gets from the dtypes of its pieces (max width for strings)."""
    dtypes = list(dtypes)
    kinds = {d.kind for d in dtypes}
    if kinds == {"S"}:
        return np.dtype(f"S{max(d.itemsize for d in dtypes)}")
    if "S" in kinds:
        raise InputError(f"{what}: mixes text and numbers across rows")
    return np.result_type(*dtypes)


def stitch_results(n: int, parts, what: str = "") -> MethodResult:
    """Results of subsets of n rows -> one result in row order.  parts: [(rows, result)] with
    rows a boolean mask or the indices of the subset's rows and result a MethodResult, or
    None for a subset without one (its rows get `fill_value`s and no ragged entry).  Each
    column (every name any part has, text read as bytes) takes `merge_column_dtype`'s type
    (`what` names the method in its error); ragged data go per row (None where missing);
    warnings once each, in order.  The one stitch of `methods.dispatch.run_method` (groups
    of a damping axis) and `sweep.run.run_rows_isolated` (rows run one by one)."""
    ok = [(np.flatnonzero(sel) if np.asarray(sel).dtype == bool else np.asarray(sel, dtype=np.int64), r)
          for sel, r in parts if r is not None]
    names: list = []
    for _idx, r in ok:
        names.extend(k for k in r.columns if k not in names)
    columns = {}
    for name in names:
        have = [(idx, np.asarray(r.columns[name])) for idx, r in ok if name in r.columns]
        have = [(idx, v.astype("S") if v.dtype.kind == "U" else v) for idx, v in have]
        dtype = merge_column_dtype([v.dtype for _, v in have], f"{what}.{name}")
        full = np.full(n, fill_value(dtype), dtype=dtype)
        for idx, v in have:
            full[idx] = v
        columns[name] = full
    ragged: dict = {}
    for idx, r in ok:
        for name, per_row in r.ragged.items():
            lst = ragged.setdefault(name, [None] * n)
            for k, item in zip(idx, per_row):
                lst[int(k)] = item
    warnings: list = []
    for _idx, r in ok:
        warnings.extend(w for w in r.warnings if w not in warnings)
    return MethodResult(columns, ragged=ragged, warnings=warnings)
