"""Long rows: stop requests, row checkpoints and progress between bounded kernel calls.

The stochastic engines (langevin/ensemble.py, langevin/ams/driver.py, methods/rolling.py)
run their jitted kernels in bounded calls (a step budget of ~0.2 s each) and, between
two calls, ask the `RowControl` of the work unit they run in (`current()`, installed by
the sweep runner with `activate`; a no-op control outside a sweep) three things:

* stop?  In the process that handles stop signals (the sweep's parent, which runs the
  rows itself with --workers 1), `activate` wraps the signal handlers: while a row is
  inside `RowControl.row`, SIGTERM/SIGINT/SIGUSR1 only set a flag; at its next kernel
  return the row saves its checkpoint and raises `RowStopped`, and `activate` hands
  the signal on to the sweep's own handler (which commits nothing more and exits 75).
  Outside a row, signals go straight to the old handlers, as before.  Workers of a
  process pool ignore stop signals and are SIGKILLed by the parent: they keep the
  state of their last periodic checkpoint.
* checkpoint?  Every `every_s` seconds (and on a stop), the row's state - everything
  needed to continue it bit-identically: accumulated results, counters, and the lane
  states of the batch in flight - is written atomically (temporary file, fsync,
  rename, directory fsync) to `<journal>/rows/<method>.<row>.npz`.  The journal writer
  reads only `<journal>/units/`, so checkpoints never become results; the runner
  removes a row's checkpoint once the row is committed.  On --resume a row starts from
  its checkpoint (verified: config hash, method, row, format; anything else is ignored
  and the row starts over, which is always correct).
* progress?  A row running longer than `report_every_s` prints one line every
  `report_every_s` seconds to stderr (one os.write per line, so lines from workers
  never interleave), unless the sweep is quiet.

docs/cluster.md ("Long rows: signals, wall-clock limits, checkpoints") states the
guarantees; tests/langevin/test_chunked.py and tests/sweep/test_long_rows.py check them.
"""
from __future__ import annotations

import io
import json
import os
import signal
import threading
import time
import uuid
import zipfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

#: signals that stop a sweep (the same set the sweep runner handles)
ROW_STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGINT", "SIGUSR1") if hasattr(signal, n))
CHECKPOINT_VERSION = 1
#: the subfolder of a sweep journal holding row checkpoints
ROWS_DIR = "rows"


class RowStopped(Exception):
    """A row left its kernel loop because a stop signal arrived (its checkpoint is saved).
    Not a failure of the row: `sweep.run.is_row_failure` lets it stop the sweep."""

    stops_sweep = True


class RowControl:
    """What a work unit's rows may do between kernel calls (see the module docstring).

    journal_dir: the sweep's journal (checkpoints go to its `rows/`), or None (no
    checkpoints); config_sha256: the sweep's config hash (a checkpoint of another config
    is never used); quiet: no progress lines; every_s / report_every_s: seconds between
    checkpoints / progress lines of one row; chunk_s: target seconds per kernel call."""

    def __init__(self, journal_dir=None, config_sha256: str = "", *, quiet: bool = True,
                 every_s: float = 2.0, report_every_s: float = 10.0, chunk_s: float = 0.2):
        self.journal_dir = Path(journal_dir) if journal_dir is not None else None
        self.config_sha256 = str(config_sha256)
        self.quiet = quiet
        self.every_s = float(every_s)
        self.report_every_s = float(report_every_s)
        self.chunk_s = float(chunk_s)
        self.stop_signum = None  # set by the deferring handler of `activate`
        self.in_row = False
        self.unit_method = ""  # the sweep method of the work unit (checkpoint names)
        #: a process pool (`.map`, optionally `.imap_unordered`, `.workers`) a long row may
        #: spread its independent pieces over (AMS replicas), or None; set by the sweep
        #: when it runs a single work unit in its own process, never sent to workers
        self.pool = None

    def for_unit(self, method: str) -> "RowControl":
        """A copy for one work unit of `method` (its rows' checkpoints carry the name)."""
        c = RowControl(self.journal_dir, self.config_sha256, quiet=self.quiet, every_s=self.every_s,
                       report_every_s=self.report_every_s, chunk_s=self.chunk_s)
        c.unit_method = method
        c.pool = self.pool
        return c

    def __getstate__(self):  # sent to workers: no signal state
        d = dict(self.__dict__)
        d["stop_signum"] = None
        d["in_row"] = False
        d["pool"] = None
        return d

    @property
    def rows_dir(self) -> Path | None:
        return self.journal_dir / ROWS_DIR if self.journal_dir is not None else None

    def path(self, engine: str, row: int) -> Path | None:
        """<journal>/rows/<unit method>.<engine>.<row>.npz (`method: auto` runs both
        engines under one method name)."""
        d = self.rows_dir
        return d / f"{self.unit_method or engine}.{engine}.{int(row):09d}.npz" if d is not None else None

    @contextmanager
    def row(self, engine: str, row: int):
        """The context of one long row of `engine` (langevin, ams, rolling): yields its `RowRun`."""
        run = RowRun(self, engine, int(row))
        self.in_row = True
        try:
            yield run
        finally:
            self.in_row = False

    def discard(self, method: str, rows) -> None:
        """Remove the checkpoints of committed rows (the runner calls it after a commit)."""
        if self.rows_dir is None or not self.rows_dir.exists():
            return
        for r in np.atleast_1d(np.asarray(rows)).tolist():
            for p in self.rows_dir.glob(f"{method}.*.{int(r):09d}.npz"):
                p.unlink(missing_ok=True)


class RowRun:
    """One row inside `RowControl.row`: `restore`, then `between` after every kernel call."""

    def __init__(self, ctrl: RowControl, engine: str, row: int):
        self.ctrl = ctrl
        self.method = engine
        self.row = row
        self.t0 = time.perf_counter()
        self.elapsed0 = 0.0  # wall seconds spent on this row before a resume
        self._last_save = self.t0
        self._last_report = self.t0

    @property
    def elapsed(self) -> float:
        """Wall seconds this row has run, including the runs before a resume."""
        return self.elapsed0 + time.perf_counter() - self.t0

    def chunk_budget(self, steps_per_s: float) -> int:
        """Lane-steps per kernel call: ~chunk_s seconds at the model's measured speed."""
        return int(max(1e4, steps_per_s * self.ctrl.chunk_s))

    def restore(self) -> dict | None:
        """The row's checkpoint (scalars and arrays by name), or None."""
        path = self.ctrl.path(self.method, self.row)
        if path is None or not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as npz:
                meta = json.loads(npz["__meta"].tobytes())
                if (meta.get("version") != CHECKPOINT_VERSION or meta.get("method") != self.method
                        or meta.get("row") != self.row or meta.get("config_sha256") != self.ctrl.config_sha256):
                    return None
                out = {k: npz[k] for k in npz.files if k != "__meta"}  # reading checks the zip CRCs
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError):
            return None
        out.update(meta["scalars"])
        self.elapsed0 = float(meta.get("elapsed", 0.0))
        return out

    def save(self, state: dict) -> None:
        """Write the row's checkpoint atomically (no-op without a journal)."""
        path = self.ctrl.path(self.method, self.row)
        if path is None:
            return
        arrays = {k: np.asarray(v) for k, v in state.items() if isinstance(v, np.ndarray)}
        scalars = {k: v for k, v in state.items() if not isinstance(v, np.ndarray)}
        meta = {"version": CHECKPOINT_VERSION, "method": self.method, "row": self.row,
                "config_sha256": self.ctrl.config_sha256, "elapsed": self.elapsed, "scalars": scalars}
        buf = io.BytesIO()
        np.savez(buf, __meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays)
        path.parent.mkdir(exist_ok=True)
        _atomic_write(path, buf.getvalue())
        self._last_save = time.perf_counter()

    def between(self, snapshot, progress=None) -> None:
        """After a kernel call, at a point where `snapshot()` (a dict) describes the row
        completely: save it if a stop was requested (then raise RowStopped) or
        `every_s` has passed; print `progress()` (a string) every report_every_s."""
        now = time.perf_counter()
        if self.ctrl.stop_signum is not None:
            self.save(snapshot())
            raise RowStopped(self.ctrl.stop_signum)
        if now - self._last_save >= self.ctrl.every_s:
            self.save(snapshot())
        if progress is not None and not self.ctrl.quiet and now - self._last_report >= self.ctrl.report_every_s:
            self._last_report = now
            line = f"progress: {self.ctrl.unit_method or self.method} row {self.row}: {progress()}, {self.elapsed:.0f} s\n"
            try:
                os.write(2, line.encode())
            except OSError:
                pass


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}-{path.name}")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)
    try:
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:  # pragma: no cover - platforms without directory fds
        pass


_CURRENT = RowControl()


def current() -> RowControl:
    """The RowControl of the work unit being run (a no-op one outside a sweep)."""
    return _CURRENT


@contextmanager
def activate(ctrl: RowControl | None):
    """Run a work unit under `ctrl`: `current()` returns it, and in the main thread a
    stop signal that arrives while a row is inside `ctrl.row` is deferred to the row's
    next kernel return (the row checkpoints and raises RowStopped, which this swallows),
    then handed on to the handler that was installed before (the sweep's).  Handlers
    that are not Python callables (SIG_IGN in pool workers, SIG_DFL) are left alone."""
    global _CURRENT
    ctrl = ctrl if ctrl is not None else RowControl()
    prev, _CURRENT = _CURRENT, ctrl
    old = {}
    if threading.current_thread() is threading.main_thread():
        for s in ROW_STOP_SIGNALS:
            h = signal.getsignal(s)
            if callable(h):
                old[s] = h

        def handler(signum, frame):
            if ctrl.in_row:
                if ctrl.stop_signum is None:
                    ctrl.stop_signum = signum
                return
            old[signum](signum, frame)

        for s in old:
            signal.signal(s, handler)
    try:
        try:
            yield ctrl
        except RowStopped:
            pass
        if ctrl.stop_signum is None and old:
            return
    finally:
        _CURRENT = prev
        for s, h in old.items():
            signal.signal(s, h)
    if ctrl.stop_signum is not None:
        signum, ctrl.stop_signum = ctrl.stop_signum, None
        if signum in old:
            old[signum](signum, None)  # the sweep's handler: raises its stop exception
        raise RowStopped(signum)  # pragma: no cover - the old handler did not raise
