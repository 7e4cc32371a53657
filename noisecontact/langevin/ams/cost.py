"""A-priori cost of AMS for a grid row (for `method: auto` and `sweep --dry-run`)."""
from __future__ import annotations

import math

from ..models import Stepper
from .driver import ln_inv_p_estimate, prepare_ams_row, replica_size

#: measured AMS throughput (steps per CPU-second, scalar kernel; scripts/bench_rare.py)
STEPS_PER_CPU_S = 1.1e7


def expected_steps(setup, lopts, aopts, s: float, K: float, target: float) -> float:
    """A-priori AMS cost in steps for relative error `target` (for `auto` and --dry-run):
    per replica (flux_cycles + particles (1 + ln(1/p) / k)) excursions of ~ (2 / k_well) / dt
    steps, and ~ (2 / flux_cycles + 1.5 (1 + ln 1/p) / particles) / target^2 replicas, with
    p ~ T_cycle / T_pred.  Within a factor ~3 of the measured cost (scripts/bench_rare.py)."""
    rs = prepare_ams_row(setup, lopts, aopts, s, K)
    pb = rs.problem
    k_well = max(pb.k_scale, 1e-12)
    exc = max(20.0, 4.0 / (k_well * rs.dt))
    if pb.model.stepper is Stepper.UNDERDAMPED:  # weak friction: many oscillations per excursion
        exc *= max(1.0, math.sqrt(pb.eps * pb.k_scale))
    ln_inv_p = ln_inv_p_estimate(rs)
    N, nc = replica_size(rs, aopts)
    per_rep = exc * (nc + N * (1.0 + ln_inv_p / aopts.kill))
    relvar = 2.0 / nc + 1.5 * (1.0 + ln_inv_p) / N
    reps = max(aopts.min_replicas, relvar / target**2)
    return per_rep * reps
