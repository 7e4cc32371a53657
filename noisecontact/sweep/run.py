"""Run a sweep: config -> work units -> pool -> methods -> journal -> HDF5 (parent writes only).

Crash safety (store/writer.py, store/journal.py): each finished work unit is committed durably
the moment it arrives, so a `kill -9` at any point loses at most the units in flight;
`resume=True` recomputes only uncommitted rows.  SIGTERM / SIGINT / SIGUSR1 stop the
sweep cleanly: no new work is started, units in flight are dropped (they are recomputed
on resume; rows are pure functions of (config, row)), everything already finished is
committed, and `Interrupted` is raised (the CLI exits with EXIT_INTERRUPTED = 75).
"""
from __future__ import annotations

import shutil
import signal
import sys
import threading
from pathlib import Path

import numpy as np

from ..errors import InputError, Interrupted
from ..methods import get_method
from ..methods.dispatch import method_cost, run_method
from ..store import ResultsWriter, has_partial, journal_path, open_results_file, partial_path
from .executors import make_pool
from .progress import Progress
from .shard import assignment_sha256, shard_rows
from .tasks import WorkUnit, work_units

#: signals that stop a sweep cleanly (SLURM sends SIGTERM; `sbatch --signal` may pick USR1)
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGINT", "SIGUSR1") if hasattr(signal, n))


_GRID_CACHE: dict = {}


def _grid_of(config):
    """The config's grid, computed once per process (work units only index into it)."""
    key = config.sha256 or id(config)
    grid = _GRID_CACHE.get(key)
    if grid is None:
        _GRID_CACHE.clear()
        grid = _GRID_CACHE[key] = config.grid()
    return grid


def _run_unit(args):
    """Worker side: compute one work unit.  Pure: (config, unit) -> result."""
    config, unit = args
    method = get_method(unit.method)
    rows = _grid_of(config).take(unit.index)
    result = run_method(method, config, rows)  # per-row tau_L of a damping axis, grid columns
    return unit, result


def check_output(out, config, shard=None, *, overwrite: bool = False, resume: bool = False) -> str | None:
    """Before a sweep writes `out`: None if it should run; a message if there is nothing to
    do (`resume` on a finished run of this very sweep; a journal left by a kill after the
    file was published is removed).  InputError if `out` or an unfinished run is in the
    way and neither `overwrite` nor `resume` says what to do with it."""
    out = Path(out)
    if out.exists() and resume and not has_partial(out):
        _already_complete(out, config, shard)
        return f"{out} is already complete; nothing to resume"
    if out.exists() and resume:
        _already_complete(out, config, shard)  # finished, but killed before the journal was removed
        shutil.rmtree(journal_path(out), ignore_errors=True)
        partial_path(out).unlink(missing_ok=True)
        return f"{out} is already complete; removed its leftover journal"
    if out.exists() and not overwrite:
        raise InputError(f"{out} exists; pass --overwrite to replace it (existing results are never overwritten silently)")
    if has_partial(out) and not (overwrite or resume):
        where = journal_path(out) if journal_path(out).exists() else partial_path(out)
        raise InputError(f"{where} holds an interrupted run; pass --resume to continue it or --overwrite to discard it")
    return None


def _already_complete(out, config, shard) -> None:
    """With --resume on an existing OUTPUT: fine if it is this very sweep, finished."""
    h5 = open_results_file(out)
    try:
        a = h5.attrs
        same = (str(a.get("config_sha256", "")) == config.sha256 and int(a.get("seed", -1)) == config.seed)
        want_shard = str(shard) if shard is not None and shard.count > 1 else ""
        have_shard = a.get("shard", "")
        have_shard = have_shard.decode() if isinstance(have_shard, bytes) else str(have_shard)
        finished = bool(a.get("complete", False)) or (bool(have_shard) and "shard/rows" in h5)
    finally:
        h5.close()
    if not same or want_shard != have_shard or not finished:
        raise InputError(f"{out} exists and is not a finished run of this config/seed/shard; "
                         "pass --overwrite to replace it")


def open_writer(out_path, config, grid, methods, *, shard=None, **kw) -> ResultsWriter:
    """The `ResultsWriter` of a sweep (of shard I of N: its rows and the assignment's
    fingerprint are computed here, so the store never needs the sharding rules)."""
    if shard is not None and shard.count > 1:
        kw.update(rows=shard_rows(config, shard), assignment_sha256=assignment_sha256(config, shard.count))
    return ResultsWriter(out_path, config, grid, methods, shard=shard, **kw)


def plan(config, shard=None) -> list[tuple]:
    """(method, rows, estimated seconds per row) for every method of the config (of the shard)."""
    grid = config.grid()
    if shard is not None:
        grid = grid.take(shard_rows(config, shard))
    out = []
    for name in config.methods:
        m = get_method(name)
        out.append((m, grid, method_cost(m, config, grid)))
    return out


class _Stop(BaseException):
    """Raised by the signal handler to leave whatever the parent is waiting on."""


class _SignalGuard:
    """Turns stop signals into `_Stop`, except while a commit is being written."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled and threading.current_thread() is threading.main_thread()
        self.signum = None
        self.deferring = False
        self._old = {}

    def _handler(self, signum, frame):
        if self.signum is None:
            self.signum = signum
        if not self.deferring:
            raise _Stop()

    def __enter__(self):
        if self.enabled:
            for s in STOP_SIGNALS:
                self._old[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc):
        for s, old in self._old.items():
            signal.signal(s, old)
        self._old.clear()
        return False

    def defer(self):
        guard = self

        class _D:
            def __enter__(self_inner):
                guard.deferring = True

            def __exit__(self_inner, *exc):
                guard.deferring = False
                return False

        return _D()

    def check(self):
        if self.signum is not None:
            raise _Stop()

    @property
    def name(self) -> str:
        try:
            return signal.Signals(self.signum).name
        except (ValueError, TypeError):
            return f"signal {self.signum}"


def _terminate(pool, own_pool: bool):
    """Stop a pool we made without waiting for its work (on signals and failures); an
    injected pool belongs to the caller.  Returns the pool still to be closed, if any."""
    if own_pool and pool is not None:
        pool.terminate()
        pool.join()
        return None
    return pool


def run_sweep(config, out_path, *, pool=None, workers: int | None = None, overwrite: bool = False,
              quiet: bool = False, warn_stream=None, resume: bool = False, shard=None,
              max_batch: int | None = None, handle_signals: bool = True) -> Path:
    """Compute every (method, row) of the config (of `shard`) and write `out_path` atomically.

    `pool` is any object with `.map` (and optionally `.imap_unordered`); if None, one
    is made for `workers` and closed at the end.  `resume=True` continues an interrupted
    run (or starts one if there is none).  `shard` is a `ShardSpec` (rows owned by shard
    I of N).  `max_batch` caps rows per work unit (commit granularity).
    """
    warn_stream = warn_stream or sys.stderr
    grid = config.grid()
    methods = [get_method(n) for n in config.methods]
    notes: list[str] = []
    writer = open_writer(out_path, config, grid, methods, overwrite=overwrite, resume=resume,
                         shard=shard, notes=notes)
    for n in notes:
        warn_stream.write(f"warning: {n}\n")
    n_target = int(writer.rows.size) * len(methods)
    if writer.n_resumed and not quiet:
        warn_stream.write(f"resuming {writer.journal_dir}: {writer.n_resumed} of {n_target} (method, row) "
                          "results already committed\n")
    own_pool = pool is None
    guard = _SignalGuard(handle_signals)
    committed = writer.n_resumed
    try:
        units: list[WorkUnit] = []
        for m in methods:
            units.extend(work_units(m, writer.todo(m.name), max_batch))
        progress = Progress(len(units), quiet=quiet)
        if own_pool:
            pool = make_pool(workers if len(units) > 1 else 1)
        with guard:
            guard.check()
            if units:
                mapper = getattr(pool, "imap_unordered", None) or pool.map
                for unit, result in mapper(_run_unit, [(config, u) for u in units]):
                    with guard.defer():
                        writer.commit(unit.method, unit.index, result)  # durable on return
                        committed += int(unit.index.size)
                    guard.check()
                    progress.update(1, unit.method)
            progress.close()
            with guard.defer():
                path = writer.finalize()
        for w in writer.warnings:
            warn_stream.write(f"warning: {w}\n")
    except _Stop:
        pool = _terminate(pool, own_pool)
        raise Interrupted(f"{guard.name}: stopped after committing {committed} of {n_target} (method, row) results "
                          f"to {writer.journal_dir}; rerun with --resume to finish") from None
    except KeyboardInterrupt:
        pool = _terminate(pool, own_pool)
        raise Interrupted(f"interrupted after committing {committed} of {n_target} (method, row) results "
                          f"to {writer.journal_dir}; rerun with --resume to finish") from None
    except BaseException:
        pool = _terminate(pool, own_pool)
        # a failure (not a stop signal) is a bug or bad data that would recur on resume:
        # leave nothing behind (the documented contract); signals keep the journal
        writer.abandon()
        raise
    finally:
        writer.close()  # releases the journal lock (the kernel does it on any exit, too)
        if own_pool and pool is not None:
            pool.close()
            pool.join()
    return path
