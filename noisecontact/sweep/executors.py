"""Executors: anything with `.map(fn, iterable)` (and optionally `.imap_unordered`).

The runner never creates processes itself; it is handed a pool.  `make_pool(workers)`
builds the default one: in-process for one worker, a `ProcessPool` otherwise.
Results never depend on the pool: every work unit is a pure function of its rows.

Why not `multiprocessing.Pool`: its workers share one task queue guarded by a lock; a
worker killed while holding it (SLURM's SIGTERM to every process of a job, the OOM
killer) deadlocks `Pool.terminate()` and a dead worker's task simply never returns, so
the sweep hangs forever.  `ProcessPool` gives each worker its own pipe, notices a dead
worker at once (RuntimeError naming its exit status), and stops by SIGKILLing its
workers, which cannot deadlock.  Workers ignore SIGINT/SIGTERM: the parent decides
(it commits finished work and exits 75), and they die with the parent (PR_SET_PDEATHSIG).
"""
from __future__ import annotations

import multiprocessing as mp
import os
import signal
import traceback
from multiprocessing.connection import wait

from ..indexed import IndexedTask


class SerialPool:
    """Runs work units in this process, in order."""

    workers = 1

    def map(self, fn, iterable):
        return [fn(x) for x in iterable]

    def imap_unordered(self, fn, iterable):
        for x in iterable:
            yield fn(x)

    def close(self):
        pass

    def join(self):
        pass

    def terminate(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def _worker_init():
    # the parent handles stop signals (commit, exit 75) and kills us when it stops
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if hasattr(signal, "SIGUSR1"):
        signal.signal(signal.SIGUSR1, signal.SIG_IGN)
    try:  # die with the parent, even if it is SIGKILLed (Linux)
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
        if os.getppid() == 1:  # parent already gone
            os._exit(1)
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


def _worker_main(conn):
    _worker_init()
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            break
        if msg is None:
            break
        fn, arg = msg
        try:
            out = (True, fn(arg))
        except BaseException as exc:  # noqa: BLE001 - reported to the parent
            out = (False, (exc, traceback.format_exc()))
        try:
            conn.send(out)
        except Exception as exc:  # noqa: BLE001 - unpicklable result or exception
            conn.send((False, (RuntimeError(f"cannot send result to the parent: {exc}"), "")))
    conn.close()


class WorkerDied(RuntimeError):
    pass


class ProcessPool:
    """A minimal process pool with one pipe per worker (see the module docstring)."""

    def __init__(self, workers: int):
        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
        self._workers = []
        for _ in range(max(1, int(workers))):
            parent, child = ctx.Pipe(duplex=True)
            p = ctx.Process(target=_worker_main, args=(child,), daemon=True)
            p.start()
            child.close()
            self._workers.append((p, parent))

    @property
    def workers(self) -> int:
        """Worker processes (what a row may spread its pieces over)."""
        return len(self._workers)

    def imap_unordered(self, fn, iterable):
        todo = list(iterable)[::-1]
        idle = list(range(len(self._workers)))
        busy: dict[int, int] = {}
        while todo or busy:
            while todo and idle:
                w = idle.pop()
                self._workers[w][1].send((fn, todo.pop()))
                busy[w] = 1
            conns = {self._workers[w][1]: w for w in busy}
            sentinels = {self._workers[w][0].sentinel: w for w in busy}
            ready = wait(list(conns) + list(sentinels))
            for r in ready:
                w = conns.get(r)
                if w is None:  # a process ended: did it leave a result first?
                    w = sentinels[r]
                    if w not in busy:
                        continue
                    if not self._workers[w][1].poll():
                        p = self._workers[w][0]
                        p.join(1)
                        raise WorkerDied(f"worker process {p.pid} died with exit status {p.exitcode} "
                                         "(killed? out of memory?)")
                if w not in busy:
                    continue
                try:
                    ok, value = self._workers[w][1].recv()
                except (EOFError, OSError):
                    p = self._workers[w][0]
                    p.join(1)
                    raise WorkerDied(f"worker process {p.pid} died with exit status {p.exitcode} "
                                     "(killed? out of memory?)") from None
                del busy[w]
                idle.append(w)
                if not ok:
                    exc, tb = value
                    if os.environ.get("NOISECONTACT_DEBUG") and tb:
                        import sys

                        sys.stderr.write(f"worker traceback:\n{tb}")
                    raise exc
                yield value

    def map(self, fn, iterable):
        items = list(iterable)
        tagged = list(enumerate(items))
        out = [None] * len(items)
        for i, v in self.imap_unordered(IndexedTask(fn), tagged):
            out[i] = v
        return out

    def close(self):
        for p, conn in self._workers:
            try:
                conn.send(None)
            except (OSError, ValueError):
                pass

    def join(self):
        for p, conn in self._workers:
            p.join(10)
            if p.is_alive():
                p.kill()
                p.join()
            conn.close()
        self._workers = []

    def terminate(self):
        for p, _ in self._workers:
            if p.is_alive():
                p.kill()
        self.join()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.terminate()
        return False


class LazyPool:
    """A `ProcessPool` of `workers` processes made on first use (for a row that may
    spread its pieces over the workers, e.g. AMS replicas; most rows never use it)."""

    def __init__(self, workers: int):
        self.workers = max(1, int(workers))
        self._pool = None

    def _get(self):
        if self._pool is None:
            self._pool = ProcessPool(self.workers)
        return self._pool

    def map(self, fn, iterable):
        return self._get().map(fn, iterable)

    def imap_unordered(self, fn, iterable):
        return self._get().imap_unordered(fn, iterable)

    def close(self):
        if self._pool is not None:
            self._pool.close()

    def join(self):
        if self._pool is not None:
            self._pool.join()
            self._pool = None

    def terminate(self):
        if self._pool is not None:
            self._pool.terminate()
            self._pool = None


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1


def make_pool(workers: int | None):
    workers = default_workers() if workers is None else workers
    if workers <= 1:
        return SerialPool()
    return ProcessPool(workers)
