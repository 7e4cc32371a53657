"""Run a sweep: config -> work units -> pool -> methods -> store (parent writes only)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..methods import get_method
from ..store import ResultsWriter
from .executors import make_pool
from .progress import Progress
from .tasks import WorkUnit, work_units


def _run_unit(args):
    """Worker side: compute one work unit.  Pure: (config, unit) -> result."""
    config, unit = args
    method = get_method(unit.method)
    rows = config.grid().take(unit.index)
    result = method.run(config, rows)
    return unit, result


def plan(config) -> list[tuple]:
    """(method, rows, estimated seconds) for every method of the config."""
    grid = config.grid()
    out = []
    for name in config.methods:
        m = get_method(name)
        cost = m.cost(config, grid) if m.cost is not None else np.full(len(grid), 1e-5)
        out.append((m, grid, np.asarray(cost, dtype=float)))
    return out


def run_sweep(config, out_path, *, pool=None, workers: int | None = None, overwrite: bool = False,
              quiet: bool = False, warn_stream=None) -> Path:
    """Compute every (method, row) of the config and write `out_path` atomically.

    `pool` is any object with `.map` (and optionally `.imap_unordered`); if None, one
    is made for `workers` and closed at the end.
    """
    warn_stream = warn_stream or sys.stderr
    grid = config.grid()
    methods = [get_method(n) for n in config.methods]
    writer = ResultsWriter(out_path, config, grid, methods, overwrite=overwrite)
    own_pool = pool is None
    try:
        units: list[WorkUnit] = []
        for m in methods:
            units.extend(work_units(m, np.flatnonzero(~writer.done(m.name))))
        progress = Progress(len(units), quiet=quiet)
        if own_pool:
            pool = make_pool(workers if len(units) > 1 else 1)
        mapper = getattr(pool, "imap_unordered", None) or pool.map
        for unit, result in mapper(_run_unit, [(config, u) for u in units]):
            writer.commit(unit.method, unit.index, result)  # also records its warnings once
            progress.update(1, unit.method)
        progress.close()
        for w in writer._warnings:
            warn_stream.write(f"warning: {w}\n")
        path = writer.finalize()
    except BaseException:
        writer.abandon()
        raise
    finally:
        if own_pool and pool is not None:
            pool.close()
            pool.join()
    return path
