"""Run a sweep: config -> work units -> pool -> methods -> journal -> HDF5 (parent writes only).

Crash safety (store/writer.py, store/journal.py): each finished work unit is committed durably
the moment it arrives, so a `kill -9` at any point loses at most the units in flight;
`resume=True` recomputes only uncommitted rows.  SIGTERM / SIGINT / SIGUSR1 stop the
sweep cleanly: no new work is started, units in flight are dropped (they are recomputed
on resume; rows are pure functions of (config, row)), everything already finished is
committed, and `Interrupted` is raised (the CLI exits with EXIT_INTERRUPTED = 75).
"""
from __future__ import annotations

import errno
import os
import shutil
import signal
import sys
import threading
from pathlib import Path

import numpy as np

from .. import rowstate
from ..errors import InputError, Interrupted, RunError
from ..methods import MethodResult, get_method
from ..methods.base import stitch_results
from ..methods.dispatch import grid_columns, method_cost, run_method
from ..store import ResultsWriter, has_partial, journal_path, open_results_file, partial_path
from ..store import Journal
from ..store.layout import STATUS_ERROR, STATUS_OK, check_output_path, disk_error, not_ours
from .executors import LazyPool, default_workers, make_pool
from .progress import Progress, unit_costs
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
    """Worker side: compute one work unit.  Pure: (config, unit[, row control]) -> result.
    The `RowControl` lets long rows checkpoint, report and stop (noisecontact/rowstate.py)."""
    config, unit, *control = args
    method = get_method(unit.method)
    rows = _grid_of(config).take(unit.index)
    with rowstate.activate(control[0].for_unit(unit.method) if control else None):
        result = run_rows_isolated(method, config, rows)
    return unit, result


#: longest `error` text stored for a failed row (characters)
ERROR_TEXT_MAX = 200


def _error_text(exc: BaseException) -> str:
    first = (str(exc).splitlines() or [""])[0].strip()
    text = f"{type(exc).__name__}: {first}" if first else type(exc).__name__
    return text if len(text) <= ERROR_TEXT_MAX else text[: ERROR_TEXT_MAX - 3] + "..."


def _with_status(result: MethodResult, errors: list) -> MethodResult:
    """Add the `status` ("ok"/"error") and `error` columns (one entry per row)."""
    result.columns["status"] = np.array([STATUS_OK if e is None else STATUS_ERROR for e in errors], dtype="S5")
    texts = [b"" if e is None else e.encode("utf-8", "replace") for e in errors]
    result.columns["error"] = np.array(texts, dtype=f"S{max([1] + [len(t) for t in texts])}")
    return result


def is_row_failure(exc: BaseException) -> bool:
    """Whether `exc` from a method is the row's own failure (recorded as status "error")
    rather than a request to stop the sweep: stop signals, `Interrupted` and any exception
    whose class sets `stops_sweep = True` (e.g. a row leaving its kernel loop on SIGTERM)
    pass through."""
    return (isinstance(exc, Exception) and not isinstance(exc, Interrupted)
            and not getattr(exc, "stops_sweep", False))


def run_rows_isolated(method, config, rows) -> MethodResult:
    """`run_method(method, config, rows)` (methods/dispatch.py: per-row tau_L of a damping
    axis, the grid columns), such that a row that raises fails alone.

    If the block raises, every row is computed on its own (rows are pure functions of
    (config, row), so the others get the numbers they would have had anyway); a row that
    still raises is a result with status "error", its exception in `error`, fill values
    (NaN, 0, "") in the other columns and a warning naming it.  Stop signals and
    KeyboardInterrupt (not `Exception`s) are never caught."""
    try:
        return _with_status(run_method(method, config, rows), [None] * len(rows))
    except Exception as exc:  # noqa: BLE001 - isolated row by row below
        if len(rows) == 0 or not is_row_failure(exc):
            raise
    parts, errors, warnings = [], [], []
    for j in range(len(rows)):
        one = rows.take([j])
        try:
            parts.append(([j], run_method(method, config, one)))
            errors.append(None)
        except Exception as exc:  # noqa: BLE001 - recorded in the row (status = error)
            if not is_row_failure(exc):
                raise
            parts.append(([j], None))
            errors.append(_error_text(exc))
            warnings.append(f"{method.name}: row {int(one.index[0])} (P/Pc = {float(one.reduced_load[0]):.6g}, "
                            f"K = {float(one.K[0]):.6g} m^2/s^3) failed: {errors[-1]}; stored with status = error")
    result = stitch_results(len(rows), parts, method.name)
    result.warnings = warnings + [w for w in result.warnings if w not in warnings]
    result.columns.update(grid_columns(rows))  # a failed row still knows where it sits in the grid
    return _with_status(result, errors)


def failure_message(exc: BaseException, committed: int, n_target, journal) -> str:
    """The one line a failed sweep ends with: what failed, what is kept, what to do."""
    disk = disk_error(exc)
    kept = (f"{committed} of {n_target} (method, row) results are committed in {journal}"
            if n_target is not None else "nothing is committed yet")
    if disk is not None:
        what = (disk.strerror or os.strerror(disk.errno)).lower()
        where = f" while writing {disk.filename}" if disk.filename else ""
        fix = "free space" if disk.errno != errno.EIO else "check the file system"
        return f"{what}{where}; {kept}; {fix} and rerun with --resume"
    return (f"{_error_text(exc)}; {kept}; `--resume` continues from them "
            "(only --overwrite discards them)")


def check_output(out, config, shard=None, *, overwrite: bool = False, resume: bool = False,
                 config_path=None) -> str | None:
    """Before a sweep writes `out`: None if it should run; a message if there is nothing to
    do (`resume` on a finished run of this very sweep; a journal left by a kill after the
    file was published is removed).  InputError if `out` or an unfinished run is in the
    way and neither `overwrite` nor `resume` says what to do with it, if `out` is the
    config itself, if `out` is anything but a noisecontact results file (--overwrite
    replaces only those), or if its name or folder cannot be used."""
    out = Path(out)
    check_output_path(out, config_path)
    if out.exists() and resume and not has_partial(out):
        _already_complete(out, config, shard)
        return f"{out} is already complete; nothing to resume"
    if out.exists() and resume:
        _already_complete(out, config, shard)  # finished, but killed before the journal was removed
        if journal_path(out).exists() and Journal.looks_like(journal_path(out)):
            shutil.rmtree(journal_path(out), ignore_errors=True)
        partial_path(out).unlink(missing_ok=True)
        return f"{out} is already complete; removed its leftover journal"
    if out.exists() and not overwrite:
        raise InputError(f"{out} exists; pass --overwrite to replace it (existing results are never overwritten silently)")
    if out.exists():
        why = not_ours(out)
        if why:
            raise InputError(f"{out}: {why}; --overwrite replaces only noisecontact results files, never this")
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
              max_batch: int | None = None, handle_signals: bool = True, report: dict | None = None) -> Path:
    """Compute every (method, row) of the config (of `shard`) and write `out_path` atomically.

    `pool` is any object with `.map` (and optionally `.imap_unordered`); if None, one
    is made for `workers` and closed at the end.  `resume=True` continues an interrupted
    run (or starts one if there is none).  `shard` is a `ShardSpec` (rows owned by shard
    I of N).  `max_batch` caps rows per work unit (commit granularity).

    A row whose method raises fails alone (`run_rows_isolated`: status "error", a
    warning); the file is still written.  `report`, if given, receives "n_target" and
    "failed" (method -> rows with status "error").  Any other failure keeps the journal of
    committed work and raises `RunError` saying so (`--resume` continues from it).
    """
    warn_stream = warn_stream or sys.stderr
    grid = config.grid()
    methods = [get_method(n) for n in config.methods]
    notes: list[str] = []
    try:
        writer = open_writer(out_path, config, grid, methods, overwrite=overwrite, resume=resume,
                             shard=shard, notes=notes)
    except OSError as exc:
        if disk_error(exc) is None:
            raise
        raise RunError(failure_message(exc, 0, None, journal_path(out_path))) from exc
    for n in notes:
        warn_stream.write(f"warning: {n}\n")
    n_target = int(writer.rows.size) * len(methods)
    if writer.n_resumed and not quiet:
        warn_stream.write(f"resuming {writer.journal_dir}: {writer.n_resumed} of {n_target} (method, row) "
                          "results already committed\n")
    own_pool = pool is None
    row_pool = None
    guard = _SignalGuard(handle_signals)
    committed = writer.n_resumed
    try:
        units: list[WorkUnit] = []
        for m in methods:
            units.extend(work_units(m, writer.todo(m.name), max_batch))
        progress = Progress(unit_costs(lambda: plan(config, shard), units), quiet=quiet)
        control = rowstate.RowControl(writer.journal_dir, config.sha256, quiet=quiet)
        if own_pool:
            pool = make_pool(workers if len(units) > 1 else 1)
            n_workers = default_workers() if workers is None else workers
            if len(units) == 1 and n_workers > 1:
                # one work unit runs here; its row may spread its pieces (AMS replicas)
                # over the workers (made only if it does)
                row_pool = control.pool = LazyPool(n_workers)
        with guard:
            guard.check()
            if units:
                mapper = getattr(pool, "imap_unordered", None) or pool.map
                for unit, result in mapper(_run_unit, [(config, u, control) for u in units]):
                    with guard.defer():
                        writer.commit(unit.method, unit.index, result)  # durable on return
                        committed += int(unit.index.size)
                    control.discard(unit.method, unit.index)
                    guard.check()
                    progress.update(unit, unit.method)
            progress.close()
            with guard.defer():
                path = writer.finalize()
        for w in writer.warnings:
            warn_stream.write(f"warning: {w}\n")
        if report is not None:
            report.update(n_target=n_target, failed={m: sorted(r) for m, r in writer.failed.items() if r})
        progress.summary(int(writer.rows.size), len(methods), len(writer.warnings))
    except _Stop:
        pool = _terminate(pool, own_pool)
        raise Interrupted(f"{guard.name}: stopped after committing {committed} of {n_target} (method, row) results "
                          f"to {writer.journal_dir}; rerun with --resume to finish") from None
    except KeyboardInterrupt:
        pool = _terminate(pool, own_pool)
        raise Interrupted(f"interrupted after committing {committed} of {n_target} (method, row) results "
                          f"to {writer.journal_dir}; rerun with --resume to finish") from None
    except BaseException as exc:
        pool = _terminate(pool, own_pool)
        # a failure never deletes committed work: the journal stays for --resume (only
        # --overwrite discards it); a half-assembled file is removed
        try:
            writer.discard_partial()
        except (OSError, InputError):
            pass
        if isinstance(exc, (InputError, RunError)) or not isinstance(exc, Exception):
            raise
        raise RunError(failure_message(exc, committed, n_target, writer.journal_dir)) from exc
    finally:
        writer.close()  # releases the journal lock (the kernel does it on any exit, too)
        if own_pool and pool is not None:
            pool.close()
            pool.join()
        if row_pool is not None:
            row_pool.terminate()
    return path
