"""Executors: anything with `.map(fn, iterable)` (and optionally `.imap_unordered`).

The runner never creates processes itself; it is handed a pool.  `make_pool(workers)`
builds the default one: in-process for one worker, a `multiprocessing` pool otherwise.
Results never depend on the pool: every work unit is a pure function of its rows.
"""
from __future__ import annotations

import multiprocessing as mp
import os


class SerialPool:
    """Runs work units in this process, in order."""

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


def _ignore_sigint():
    import signal

    # workers leave SIGINT/SIGTERM to the parent, which commits and stops cleanly
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1


def make_pool(workers: int | None):
    workers = default_workers() if workers is None else workers
    if workers <= 1:
        return SerialPool()
    # spawn-free fork is fastest on Linux; numba caches compiled kernels on disk
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
    return ctx.Pool(workers, initializer=_ignore_sigint)
