"""A block of grid rows: the unit of work every method receives (bottom layer)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TaskRows:
    """A block of grid rows.  `index` are row numbers into the full grid (fixed order:
    load-major, noise-minor).  `load` is the SI load of the system (P in N for contacts,
    the bias F in N for rolling), `reduced_load` the load over its critical value, `K` the
    noise strength in m^2/s^3."""

    index: np.ndarray
    load: np.ndarray
    reduced_load: np.ndarray
    K: np.ndarray

    def __len__(self) -> int:
        return int(self.index.size)

    def take(self, sel) -> "TaskRows":
        return TaskRows(self.index[sel], self.load[sel], self.reduced_load[sel], self.K[sel])
