"""Grid -> work units, in a fixed, deterministic order.

A work unit is (method name, row indices).  Deterministic methods take many rows per
unit (vectorised), stochastic ones one row each.  The order never affects a number:
each row's random stream is derived from (root seed, method, row index) alone.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WorkUnit:
    method: str
    index: np.ndarray  # row numbers into the grid


def work_units(method, rows_index: np.ndarray, max_batch: int | None = None) -> list[WorkUnit]:
    """Split the given rows (sorted) into units of method.batch_size rows (at most
    `max_batch`: smaller units commit more often, so a kill loses less work)."""
    rows_index = np.sort(np.asarray(rows_index, dtype=np.int64))
    size = max(1, int(method.batch_size))
    if max_batch is not None:
        size = max(1, min(size, int(max_batch)))
    return [WorkUnit(method.name, rows_index[i:i + size]) for i in range(0, rows_index.size, size)]
