"""A-priori cost of AMS for a grid row (for `method: auto` and `sweep --dry-run`).

The structural estimate (`expected_steps(..., calibrated=False)`): per replica
(flux_cycles + particles (1 + ln(1/p) / k)) excursions of ~ (4 / k_well) / dt steps (times
sqrt(eps k_well) for the underdamped model at weak friction: many oscillations per
excursion), and relvar / target^2 replicas (at least `ams.min_replicas`), relvar =
2 / flux_cycles + 1.5 (1 + ln 1/p) / particles the per-replica relative variance,
p ~ T_cycle / T_pred.

Calibration (`calibrated=True`, the default): measured steps per replica and measured
per-replica variance (replicas x reported se^2) against the two structural parts, per model
and damping (scripts/bench_ams_cost.py; the table and the remaining factor are in
docs/rare-events.md, "Cost estimate: calibration"):

* steps per replica x f ((1 + ln 1/p) / 10)^b, (f, b) = STEP_FACTOR[model] (for
  `underdamped` a (moderate, weak friction) pair, joined like the variance factor below);
* relvar x the same form with VARIANCE_FACTOR[model], and 1.1 relvar / target^2 replicas
  (1.1: the driver's overshoot when it sizes the next stage).  For `underdamped` the
  variance factor goes from its moderate-friction form (measured at omega_b tau_L ~ 1) to
  its weak-friction one (11-113) as a smooth step in ln(omega_b tau_L) centred on
  UNDERDAMPED_TURN: with the energy score the per-replica variance grows like
  (ln 1/p)^2.4 at moderate friction, where the energy is a poor reaction coordinate, and
  like ln(1/p) (as the structural estimate has it) at weak friction.  Not fitted: strong
  friction (omega_b tau_L ~ 0.1, energy score: measured 4.4x above this estimate at 10 kT).
"""
from __future__ import annotations

import math

from ...contact.base import reduced_curvature
from ..models import Stepper
from .driver import ln_inv_p_estimate, prepare_ams_row, replica_size

#: AMS throughput of a model without a measured figure (steps per CPU-second, scalar kernel)
STEPS_PER_CPU_S = 1.1e7
#: measured AMS throughput per model (steps per CPU-second of the scalar kernel, quiet
#: machine), which `expected_cpu_s` divides by; `underdamped`: (moderate friction, weak
#: friction), joined by the smooth step of the variance factor (UNDERDAMPED_TURN).
#: Quiet-machine figures: overdamped 1.26e7 and underdamped at omega_b tau_L = 113 2.98e7
#: (12 kT to 10%); the moderate-friction and contact figures are scaled from the latter by
#: the AMS speed ratios measured side by side (scripts/bench_ams_cost.py --auto, under load:
#: underdamped at omega_b tau_L 1.13 / 11.3 / 113 ran at 4.8 / 10.3 / 14.6 M steps/CPU-s,
#: short excursions costing per-event work; contact at 12 kT_c 3.7), docs/rare-events.md
#: ("Cost estimate: auto's choice measured").  Before: 1.1e7 for every model.
#: Replicas in lanes (kernels.lanes_*) then raised the speeds; remeasured on the quiet
#: machine by scripts/bench_ams.py --quick (20 kT to 5%, docs/benchmarks.md): overdamped
#: 2.17e7, contact_overdamped 2.53e7, underdamped at omega_b tau_L = 113 3.93e7, contact
#: 1.68e7 (1.7x, 2.0x, 1.3x and 2.2x the scalar kernel's figures).  The moderate-friction
#: underdamped figure was not remeasured and keeps its scalar-kernel value.
#: The lane kernels without NRT refcounting (and, for underdamped, the force carried) then ran
#: 2.19x (overdamped) and 2.24x (underdamped, weak friction) those speeds, measured side
#: by side in one process on the same replicas (20 in 16 lanes, 12 kT, load ~5): the
#: overdamped, contact_overdamped (the same kernel family) and weak-friction underdamped
#: figures are the quiet ones times those ratios; moderate-friction underdamped and
#: contact were not measured side by side and keep theirs (lower bounds).
AMS_STEPS_PER_CPU_S = {"overdamped": 4.75e7, "contact_overdamped": 5.54e7, "underdamped": (1.0e7, 8.80e7),
                       "contact": 1.68e7}

#: calibration (module docstring; fitted to the scripts/bench_ams_cost.py measurements in
#: docs/rare-events.md): (factor at 1 + ln(1/p) = 10, log-log slope in 1 + ln(1/p)) of
#: measured / structural steps per replica, and of measured / structural per-replica
#: variance (underdamped variance: the (moderate friction, weak friction) pair).
#: contact_overdamped runs the overdamped kernels and takes their values (not measured).
#: Refitted against the calibration runs (scripts/calibrate_ams.py --cost, 40 runs per
#: point): the overdamped variance x1.2 (measured 1.27x at 35 kT, 1.1x over 300 replicas
#: of the same point) and the underdamped moderate-friction one x1.4 (1.39-1.43x at
#: omega_b tau_L = 1.13, 3.2-15 kT); the step factors stand (0.82-1.09x).
#: The underdamped step factor at weak friction (second of its pair) was remeasured after
#: the underdamped `dt: auto` moved to omega dt 0.1: steps per replica 0.375x the former
#: single fit at omega_b tau_L = 113 (10 kT, 40 runs of 20 replicas), 0.75x at 11.3
#: (30 kT, 20 runs); the weak side is 0.375x the moderate one and the step's centre
#: (UNDERDAMPED_STEP_TURN) puts 0.75x at 11.3: two parameters through two points.
STEP_FACTOR = {"overdamped": (1.70, -0.25), "contact_overdamped": (1.70, -0.25),
               "underdamped": ((0.85, 0.42), (0.32, 0.42)), "contact": (0.82, 0.0)}
VARIANCE_FACTOR = {"overdamped": (0.82, 0.0), "contact_overdamped": (0.82, 0.0),
                   "underdamped": ((3.5, 1.4), (0.55, 0.0)), "contact": (0.72, 0.0)}
#: omega_b tau_L at the middle of the underdamped model's moderate-to-weak friction step
#: (the variance factor and the AMS speed; the step factor's is UNDERDAMPED_STEP_TURN)
UNDERDAMPED_TURN = 3.6
UNDERDAMPED_STEP_TURN = 17.6


def _power(fb, ln_inv_p: float) -> float:
    return fb[0] * ((1.0 + ln_inv_p) / 10.0) ** fb[1]


def _factor(fv, damping_ratio: float, ln_inv_p: float, turn: float = UNDERDAMPED_TURN) -> float:
    """A STEP_FACTOR / VARIANCE_FACTOR entry at one row: (f, b), or a (moderate, weak)
    pair of them joined by the smooth step in ln(omega_b tau_L) centred on `turn`."""
    if isinstance(fv[0], tuple):
        w = _smooth_step(damping_ratio, turn)
        return math.exp(w * math.log(_power(fv[0], ln_inv_p)) + (1.0 - w) * math.log(_power(fv[1], ln_inv_p)))
    return _power(fv, ln_inv_p)


def step_correction(model: str, ln_inv_p: float, damping_ratio: float = 0.0) -> float:
    """Measured / structural AMS steps per replica (the STEP_FACTOR fit)."""
    return _factor(STEP_FACTOR.get(model, (1.0, 0.0)), damping_ratio, ln_inv_p, UNDERDAMPED_STEP_TURN)


def variance_correction(model: str, damping_ratio: float, ln_inv_p: float) -> float:
    """Measured / structural per-replica relative variance (the VARIANCE_FACTOR fit); for
    the underdamped model a smooth step in ln(omega_b tau_L) between its two regimes."""
    return _factor(VARIANCE_FACTOR.get(model, (1.0, 0.0)), damping_ratio, ln_inv_p)


def _smooth_step(damping_ratio: float, turn: float = UNDERDAMPED_TURN) -> float:
    """1 at moderate friction, 0 at weak friction: the step in ln(omega_b tau_L) centred on
    `turn` that joins the underdamped model's two regimes."""
    return 1.0 / (1.0 + (damping_ratio / turn) ** 2)


def steps_per_cpu_s(model: str, damping_ratio: float = 0.0) -> float:
    """Measured AMS steps per CPU-second of `model` (AMS_STEPS_PER_CPU_S)."""
    f = AMS_STEPS_PER_CPU_S.get(model, STEPS_PER_CPU_S)
    if isinstance(f, tuple):
        w = _smooth_step(damping_ratio)
        return math.exp(w * math.log(f[0]) + (1.0 - w) * math.log(f[1]))
    return f


def cost_parts(setup, lopts, aopts, s: float, K: float, calibrated: bool = True) -> dict:
    """The two parts of the estimate (module docstring) for one row: `per_replica` steps,
    `relvar` the per-replica relative variance of the rate, plus `ln_inv_p` and
    `damping` (omega_b tau_L; 0 for the overdamped models)."""
    rs = prepare_ams_row(setup, lopts, aopts, s, K)
    pb = rs.problem
    k_well = max(pb.k_scale, 1e-12)
    exc = max(20.0, 4.0 / (k_well * rs.dt))
    damping = 0.0
    if pb.model.stepper is Stepper.UNDERDAMPED:  # weak friction: many oscillations per excursion
        exc *= max(1.0, math.sqrt(pb.eps * pb.k_scale))
        damping = math.sqrt(pb.eps * abs(float(reduced_curvature(pb.c, pb.q_barrier))))  # omega_b tau_L
    ln_inv_p = ln_inv_p_estimate(rs)
    N, nc = replica_size(rs, aopts)
    per_rep = exc * (nc + N * (1.0 + ln_inv_p / aopts.kill))
    relvar = 2.0 / nc + 1.5 * (1.0 + ln_inv_p) / N
    if calibrated:
        name = pb.model.name
        per_rep *= step_correction(name, ln_inv_p, damping)
        relvar *= variance_correction(name, damping, ln_inv_p)
    return dict(per_replica=per_rep, relvar=relvar, ln_inv_p=ln_inv_p, damping=damping)


def expected_steps(setup, lopts, aopts, s: float, K: float, target: float, calibrated: bool = True) -> float:
    """A-priori AMS cost in steps for relative error `target` (for `auto` and --dry-run);
    the module docstring gives the estimate and its calibration."""
    return _steps(cost_parts(setup, lopts, aopts, s, K, calibrated), aopts, target, calibrated)


def _steps(c: dict, aopts, target: float, calibrated: bool) -> float:
    if not calibrated:
        return c["per_replica"] * max(aopts.min_replicas, c["relvar"] / target**2)
    return c["per_replica"] * max(aopts.min_replicas, 1.1 * c["relvar"] / target**2)


def expected_cpu_s(setup, lopts, aopts, s: float, K: float, target: float) -> float:
    """A-priori AMS cost in CPU-seconds: `expected_steps` at the model's measured
    throughput (`steps_per_cpu_s`), what `auto` compares with brute force."""
    c = cost_parts(setup, lopts, aopts, s, K)
    return _steps(c, aopts, target, True) / steps_per_cpu_s(lopts.model, c["damping"])
