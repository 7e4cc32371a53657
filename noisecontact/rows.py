"""A block of grid rows: the unit of work every method receives (bottom layer), and the
bound on grid sizes (checked before any grid array is built)."""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .errors import ConfigError

#: the most rows a sweep grid may have (loads x damping values x noise values);
#: docs/config.md, "Grid limits".  Larger grids are refused before anything is built.
MAX_GRID_ROWS = 1_000_000


@dataclass(frozen=True)
class TaskRows:
    """A block of grid rows.  `index` are row numbers into the full grid (fixed order:
    load-major, then damping, then noise).  `load` is the SI load of the system (P in N for
    contacts, the bias F in N for rolling), `reduced_load` the load over its critical
    value, `K` the noise strength in m^2/s^3.

    Optional (None when a grid does not give them): `tau_L` (s) per row when the grid has a
    damping axis (methods then run with that row's tau_L: methods/dispatch.py);
    `noise_value` the configured noise value as given (K, 1/K or barrier/kT); the grid
    indices `load_index`, `noise_index` and `damping_index`."""

    index: np.ndarray
    load: np.ndarray
    reduced_load: np.ndarray
    K: np.ndarray
    tau_L: np.ndarray | None = None
    noise_value: np.ndarray | None = None
    load_index: np.ndarray | None = None
    noise_index: np.ndarray | None = None
    damping_index: np.ndarray | None = None
    #: protocol: ramp (systems/ramp.py): the loading rate |dP/dt| of each row (N/s); `load`
    #: and `reduced_load` are then the ramp's start load, and `load_index` indexes the rates
    loading_rate: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.index.size)

    def take(self, sel) -> "TaskRows":
        return TaskRows(**{f.name: (None if getattr(self, f.name) is None else getattr(self, f.name)[sel])
                           for f in fields(self)})


def check_grid_size(path: str, counts: dict) -> int:
    """The number of grid rows, the product of `counts` (axis name -> length); ConfigError
    naming the count and the limit when it exceeds MAX_GRID_ROWS (before any array exists)."""
    n = 1
    for c in counts.values():
        n *= int(c)
    if n > MAX_GRID_ROWS:
        dims = " x ".join(f"{int(c)} {name}" for name, c in counts.items())
        raise ConfigError(path, f"the grid has {n:,} rows ({dims}), more than the limit of {MAX_GRID_ROWS:,} "
                                "rows per sweep; split it into several sweeps (docs/config.md, 'Grid limits')")
    return n


def grid_indices(n_load: int, n_damping: int, n_noise: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(load_index, damping_index, noise_index) of every row of a load-major, then damping,
    then noise grid."""
    n = n_load * n_damping * n_noise
    i = np.arange(n, dtype=np.int64)
    return i // (n_damping * n_noise), (i // n_noise) % n_damping, i % n_noise


#: units of the grid columns every method group carries (`noise_value`'s: NOISE_UNITS)
GRID_COLUMN_UNITS = {"load_index": "1", "damping_index": "1", "noise_index": "1", "tau_L": "s",
                     "loading_rate": "N/s"}
#: units of the configured noise value, by noise key (sweep.noise.<key>)
NOISE_UNITS = {"K": "m^2/s^3", "inv_K": "s^3/m^2", "barrier_over_kT": "1"}
