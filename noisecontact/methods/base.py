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
