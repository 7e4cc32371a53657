"""Progress on stderr: a bar on a TTY, a plain periodic line in logs, nothing if quiet.

The fraction done (and so the ETA) is weighted by the methods' cost model (`Method.cost`,
the estimate `sweep --dry-run` prints, via `sweep.run.plan`), not by the count of work
units: one 9 kT Langevin row weighs as much as thousands of Kramers rows.  Nothing is
shown for sweeps that finish within a second; the sweep ends with one summary line.
Long rows report from inside (noisecontact/rowstate.py).
"""
from __future__ import annotations

import sys
import time

import numpy as np


def _unit_key(unit) -> tuple:
    return unit.method, int(unit.index[0]) if unit.index.size else -1


def unit_costs(plan, units) -> dict | None:
    """{(method, first row): estimated seconds} of each work unit from `plan()` (the
    sweep's (method, rows, cost per row) list); None if the estimate fails or is not
    positive (then units count equally)."""
    try:
        per_row = {}
        for method, rows, cost in plan():
            per_row[method.name] = dict(zip(np.asarray(rows.index).tolist(), np.asarray(cost, dtype=float).tolist()))
        out = {}
        for u in units:
            table = per_row[u.method]
            out[_unit_key(u)] = float(sum(table[int(i)] for i in u.index))
        vals = np.array(list(out.values()), dtype=float)
        if vals.size and not (np.all(np.isfinite(vals)) and np.all(vals >= 0) and vals.sum() > 0):
            return None
        return out
    except Exception:  # noqa: BLE001 - progress must never fail a sweep
        return None


class Progress:
    """`total`: the number of units, or {unit key: cost} from `unit_costs` (then the
    fraction done is the cost done over the total cost)."""

    def __init__(self, total, *, quiet: bool = False, stream=None, delay: float = 1.0,
                 log_every: float = 10.0):
        self.costs = total if isinstance(total, dict) else None
        if self.costs is not None:
            self.n_units = len(self.costs)
            self.total_cost = float(sum(self.costs.values())) or 1.0
        else:
            self.n_units = max(int(total or 0), 1) if total is not None else 1
            self.total_cost = float(self.n_units)
        self.total = max(self.n_units, 1)
        self.done = 0
        self.done_cost = 0.0
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.monotonic()
        self.delay = delay
        self.log_every = log_every
        self._last = 0.0
        self._shown = False

    def update(self, unit=1, label: str = "") -> None:
        """One unit finished (`unit`: the WorkUnit, or a count of units)."""
        if isinstance(unit, (int, np.integer)):
            self.done += int(unit)
            self.done_cost += float(unit) * (self.total_cost / self.total if self.costs is None else 0.0)
        else:
            self.done += 1
            self.done_cost += self.costs.get(_unit_key(unit), 0.0) if self.costs is not None else 1.0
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
        frac = min(self.done_cost / self.total_cost, 1.0) if self.done < self.total else 1.0
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        if self.tty:
            width = 30
            bar = "#" * int(width * frac) + "-" * (width - int(width * frac))
            self.stream.write(f"\r[{bar}] {self.done}/{self.total} {label} {elapsed:6.1f}s eta {eta:6.1f}s")
        else:
            self.stream.write(f"progress: {self.done}/{self.total} units ({100 * frac:.0f}% of the estimated cost) "
                              f"{label} elapsed {elapsed:.1f}s eta {eta:.1f}s\n")
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown and self.tty and not self.quiet:
            self.stream.write("\n")
            self.stream.flush()

    def summary(self, rows: int, methods: int, warnings: int) -> None:
        """The sweep's last line: rows, methods, wall time, warnings."""
        if self.quiet:
            return
        self.stream.write(f"done: {rows} rows x {methods} method(s) in {time.monotonic() - self.start:.1f} s, "
                          f"{warnings} warning(s)\n")
        self.stream.flush()
