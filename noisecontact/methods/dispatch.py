"""Running a method on grid rows: one place that adapts the grid to the methods.

* `run_method(method, config, rows)`: with a damping axis (rows.tau_L set) the rows are
  grouped by tau_L and the method runs once per group with a config whose setup has that
  tau_L (kT_eff = m K tau_L / 2 follows: docs/physics.md, "Noise and effective
  temperature"), so no method needs to know about the axis; the grid columns
  (`grid_columns`) are added to every result.
* `method_cost`, `method_dry_run_lines`: the same grouping for cost estimates and
  `--dry-run` lines.

Without a damping axis the method is called exactly as before (bit-identical columns).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..rows import TaskRows
from .base import Method, MethodResult, stitch_results


#: `--dry-run` prints a method's extra lines for at most this many tau_L values
MAX_DRY_RUN_GROUPS = 6


def with_tau_L(config, tau_L: float):
    """`config` whose setup has the scalar tau_L (s) of one group of rows."""
    return replace(config, setup=replace(config.setup, tau_L=float(tau_L)))


def _groups(rows: TaskRows):
    """[(tau_L or None, boolean selection)] in order of first appearance."""
    if rows.tau_L is None:
        return [(None, None)]
    tau = np.asarray(rows.tau_L, dtype=float)
    _, first, inverse = np.unique(tau, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    return [(float(tau[first[g]]), inverse == g) for g in order]


def grid_columns(rows: TaskRows) -> dict:
    """The grid columns of these rows: load/damping/noise indices, tau_L, noise_value."""
    out = {}
    for name in ("load_index", "damping_index", "noise_index"):
        v = getattr(rows, name)
        if v is not None:
            out[name] = np.asarray(v, dtype=np.int64)
    if rows.tau_L is not None:
        out["tau_L"] = np.asarray(rows.tau_L, dtype=float)
    if rows.noise_value is not None:
        out["noise_value"] = np.asarray(rows.noise_value, dtype=float)
    return out


def run_method(method: Method, config, rows: TaskRows) -> MethodResult:
    """method.run on `rows`, one call per tau_L of a damping axis, plus the grid columns."""
    groups = _groups(rows)
    if groups[0][0] is None:
        result = method.run(config, rows)
    else:
        parts = [(sel, method.run(with_tau_L(config, tau), rows.take(sel))) for tau, sel in groups]
        result = parts[0][1] if len(parts) == 1 else stitch_results(len(rows), parts, method.name)
    result.columns.update(grid_columns(rows))
    return result


def method_cost(method: Method, config, rows: TaskRows, default: float = 1e-5) -> np.ndarray:
    """Estimated CPU-s per row (`default` where the method gives no estimate)."""
    if method.cost is None:
        return np.full(len(rows), default)
    out = np.empty(len(rows))
    for tau, sel in _groups(rows):
        if tau is None:
            return np.broadcast_to(np.asarray(method.cost(config, rows), dtype=float), (len(rows),)).copy()
        part = method.cost(with_tau_L(config, tau), rows.take(sel))
        out[sel] = np.broadcast_to(np.asarray(part, dtype=float), (int(sel.sum()),))
    return out


def method_dry_run_lines(method: Method, config, rows: TaskRows) -> list[str]:
    """The method's extra `--dry-run` lines (per tau_L group under a damping axis)."""
    if method.dry_run_lines is None:
        return []
    out = []
    groups = _groups(rows)
    for k, (tau, sel) in enumerate(groups):
        if tau is None:
            return list(method.dry_run_lines(config, rows))
        if k == MAX_DRY_RUN_GROUPS:
            out.append(f"... ({len(groups) - k} more tau_L values)")
            break
        out.extend(f"[tau_L = {tau:.4g} s] {line}" for line in method.dry_run_lines(with_tau_L(config, tau),
                                                                                    rows.take(sel)))
    return out
