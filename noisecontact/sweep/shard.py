"""Sharding: which grid rows shard I of N computes.

A shard owns whole grid rows (every method of the config for those rows).  The assignment
is deterministic (a pure function of the config and N) and balanced by estimated cost:
longest-processing-time-first over the rows' summed `Method.cost` estimates, ties broken
by row number, each row going to the least-loaded shard (lowest shard number on ties).
With equal costs this is round-robin, so each shard gets rows from the whole grid.

Costs are quantised (to about 1 part in 2^-6 in log2) before balancing, so that last-bit
differences in the cost estimate between machines cannot change the assignment; `merge`
still checks that the parts agree (same assignment hash, no duplicates, nothing missing).
"""
from __future__ import annotations

import hashlib
import heapq
import os
import re
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: a row's default cost when its method gives no estimate (CPU-s)
DEFAULT_COST = 1e-5


@dataclass(frozen=True)
class ShardSpec:
    index: int
    count: int
    source: str = ""  # how it was given ("2/8", "slurm array task 5 of 0-7")

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"


def parse_shard(text: str, environ=None) -> ShardSpec:
    """'I/N' (0 <= I < N) or 'slurm' (from SLURM_ARRAY_TASK_ID/COUNT/MIN[/STEP])."""
    environ = os.environ if environ is None else environ
    text = str(text).strip()
    if text.lower() == "slurm":
        need = ("SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT")
        missing = [k for k in need if not environ.get(k)]
        if missing:
            raise InputError(f"--shard slurm: {', '.join(missing)} not set (not inside a SLURM job array? "
                             "submit with sbatch --array=0-N, or give --shard I/N)")
        try:
            task = int(environ["SLURM_ARRAY_TASK_ID"])
            count = int(environ["SLURM_ARRAY_TASK_COUNT"])
            low = int(environ.get("SLURM_ARRAY_TASK_MIN", "0") or 0)
            step = int(environ.get("SLURM_ARRAY_TASK_STEP", "1") or 1)
        except ValueError:
            raise InputError("--shard slurm: SLURM_ARRAY_TASK_ID/COUNT/MIN/STEP are not integers") from None
        if step < 1 or (task - low) % step:
            raise InputError(f"--shard slurm: task id {task} is not on the array's grid (min {low}, step {step})")
        index = (task - low) // step
        if count < 1 or not 0 <= index < count:
            raise InputError(f"--shard slurm: array task {task} (min {low}, step {step}) is outside 0..{count - 1} "
                             f"of SLURM_ARRAY_TASK_COUNT={count}; use a contiguous --array range such as 0-{count - 1}")
        return ShardSpec(index, count, f"slurm array task {task} (min {low}, count {count})")
    m = re.fullmatch(r"(\d+)\s*/\s*(\d+)", text)
    if not m:
        raise InputError(f"--shard: expected I/N with 0 <= I < N (e.g. 0/4) or 'slurm', got {text!r}")
    index, count = int(m.group(1)), int(m.group(2))
    if count < 1 or index >= count:
        raise InputError(f"--shard {text}: need N >= 1 and 0 <= I < N (I counts from 0), got I={index}, N={count}")
    return ShardSpec(index, count, text)


def row_costs(config) -> np.ndarray:
    """Estimated CPU-seconds per grid row, summed over the config's methods."""
    from ..methods import get_method
    from ..methods.dispatch import method_cost

    grid = config.grid()
    total = np.zeros(len(grid))
    for name in config.methods:
        m = get_method(name)
        c = method_cost(m, config, grid, DEFAULT_COST)  # per tau_L group under a damping axis
        total += np.where(np.isfinite(c) & (c > 0), c, DEFAULT_COST)
    return total


def _quantise(cost: np.ndarray) -> np.ndarray:
    """Integers monotone in cost, insensitive to last-bit differences."""
    return np.round(np.log2(np.maximum(cost, 1e-300)) * 64).astype(np.int64)


def assign(costs, count: int) -> np.ndarray:
    """Shard number (0..count-1) of each row: LPT greedy on quantised costs."""
    costs = np.asarray(costs, dtype=float)
    n = costs.size
    out = np.empty(n, dtype=np.int64)
    if count == 1:
        out[:] = 0
        return out
    q = _quantise(costs)
    weight = np.exp2(q / 64.0)  # the quantised cost, exactly reproducible
    order = np.lexsort((np.arange(n), -q))  # descending cost, then row number
    if np.all(q == q[0]):  # equal costs: plain round-robin (fast path, same result)
        out[order] = np.arange(n) % count
        return out
    heap = [(0.0, s) for s in range(count)]
    for row in order.tolist():
        load, s = heapq.heappop(heap)
        out[row] = s
        heapq.heappush(heap, (load + float(weight[row]), s))
    return out


def shard_rows(config, spec: ShardSpec | None) -> np.ndarray:
    """Sorted grid rows owned by the shard (all rows if spec is None)."""
    n = len(config.grid())
    if spec is None or spec.count == 1:
        return np.arange(n, dtype=np.int64)
    return np.flatnonzero(assign(row_costs(config), spec.count) == spec.index).astype(np.int64)


def assignment_sha256(config, count: int) -> str:
    """Fingerprint of the whole assignment for N shards (merge checks parts agree)."""
    n = len(config.grid())
    a = np.zeros(n, dtype=np.int64) if count == 1 else assign(row_costs(config), count)
    return hashlib.sha256(np.ascontiguousarray(a, dtype="<i8").tobytes()).hexdigest()


def shard_owners(config_text: str, count: int, rows) -> np.ndarray:
    """The shard (of `count`) that owns each of `rows`, recomputed from a config's text (for
    `store.merge.merge_parts` to name the shards whose rows are missing)."""
    from ..config import parse_config

    return assign(row_costs(parse_config(config_text)), int(count))[np.asarray(rows, dtype=np.int64)]
