"""Progress on stderr: a bar on a TTY, a plain periodic line in logs, nothing if quiet.

Nothing is shown for sweeps that finish within a second.
"""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, total: int, *, quiet: bool = False, stream=None, delay: float = 1.0,
                 log_every: float = 10.0):
        self.total = max(int(total), 1)
        self.done = 0
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.monotonic()
        self.delay = delay
        self.log_every = log_every
        self._last = 0.0
        self._shown = False

    def update(self, n: int = 1, label: str = "") -> None:
        self.done += n
        if self.quiet:
            return
        now = time.monotonic()
        elapsed = now - self.start
        if elapsed < self.delay:
            return
        interval = 0.2 if self.tty else self.log_every
        if now - self._last < interval and self.done < self.total:
            return
        self._last = now
        frac = self.done / self.total
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        if self.tty:
            width = 30
            bar = "#" * int(width * frac) + "-" * (width - int(width * frac))
            self.stream.write(f"\r[{bar}] {self.done}/{self.total} {label} {elapsed:6.1f}s eta {eta:6.1f}s")
        else:
            self.stream.write(f"progress: {self.done}/{self.total} units ({100 * frac:.0f}%) {label} "
                              f"elapsed {elapsed:.1f}s eta {eta:.1f}s\n")
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown and self.tty and not self.quiet:
            self.stream.write("\n")
            self.stream.flush()
