"""Methods of `system: rolling` (appendix, eqs. A5-A6): `drift_exact` and `rolling_langevin`.

Both write velocity, velocity_stderr and rate = velocity / wavelength, so the collapse
tools work unchanged:

    drift_exact        exact overdamped drift (Stratonovich formula, rates/drift.py)
    rolling_langevin   eq. A5 with inertia, many independent walkers (BAOAB, numba,
                       the team's langevin.rng generator; systems/rolling_kernel.py);
                       named so to stay distinct from the contact `langevin` method.

The setup (config parsing, grid, options) is systems/rolling.py.
"""
from __future__ import annotations

import math

import numpy as np

from .. import rowstate, streams
from ..rates.drift import log_drift_exact
from ..rows import TaskRows
from ..systems.rolling import RollingSetup
from .base import Method, MethodResult

#: columns of both rolling methods, with units
ROLLING_COLUMNS: dict[str, str] = {
    "F": "N",
    "K": "m^2/s^3",
    "reduced_load": "1",
    "barrier": "J",
    "kT_eff": "J",
    "barrier_over_kT": "1",
    "velocity": "m/s",
    "velocity_stderr": "m/s",
    "free_velocity": "m/s",
    "rate": "1/s",
    "log_rate": "ln(1/s)",
    "rate_stderr": "1/s",
    "damping_ratio": "1",
}


def rolling_columns(setup: RollingSetup, rows: TaskRows) -> dict:
    s = np.asarray(rows.reduced_load, dtype=float)
    kT = setup.kT_eff(rows.K)
    barrier = setup.U_b * setup.reduced_barrier(s)
    F = np.asarray(rows.load, dtype=float)
    return {
        "F": F,
        "K": np.asarray(rows.K, dtype=float),
        "reduced_load": s,
        "barrier": barrier,
        "kT_eff": kT,
        "barrier_over_kT": barrier / kT,
        "free_velocity": F * setup.tau_L / setup.m,
        "damping_ratio": np.full(s.shape, setup.omega_tau),  # omega mu tau_L
    }


def _velocity_columns(setup, log_v, v, v_err) -> dict:
    lam = setup.wavelength
    with np.errstate(divide="ignore", invalid="ignore"):
        log_rate = np.where(np.isfinite(log_v), log_v - math.log(lam), np.nan)
    with np.errstate(under="ignore"):
        rate = np.exp(log_rate) if v is None else v / lam
    return {"velocity": np.exp(log_v) if v is None else v,
            "velocity_stderr": np.full_like(log_rate, np.nan) if v_err is None else v_err,
            "rate": rate, "log_rate": log_rate,
            "rate_stderr": np.full_like(log_rate, np.nan) if v_err is None else v_err / lam}


# ----------------------------------------------------------------------------------
# drift_exact


def run_drift_exact(config, rows) -> MethodResult:
    st: RollingSetup = config.setup
    cols = rolling_columns(st, rows)
    log_v = log_drift_exact(rows.load, rows.K, st.wavelength, st.U_b, st.m, st.tau_L)
    cols.update(_velocity_columns(st, log_v, None, None))
    warnings = []
    if st.omega_tau > 0.3:
        warnings.append(f"drift_exact: the overdamped drift ignores inertia, but the damping ratio omega*mu*tau_L = "
                        f"{st.omega_tau:.3g} > 0.3 (not overdamped); "
                        "compare with rolling_langevin")
    return MethodResult(cols, warnings=warnings)


def drift_exact_cost(config, rows):
    return np.full(len(rows), 1e-3)


DRIFT_EXACT = (Method("drift_exact", run_drift_exact, dict(ROLLING_COLUMNS), systems=("rolling",),
                batch_size=4096, cost=drift_exact_cost,
                description="exact overdamped drift velocity on the tilted periodic potential "
                            "(Stratonovich/Risken double integral), rate = velocity / wavelength"))


# ----------------------------------------------------------------------------------
# rolling_langevin

ROLLING_LANGEVIN_COLUMNS = dict(ROLLING_COLUMNS)
ROLLING_LANGEVIN_COLUMNS.update({
    "velocity_overdamped_exact": "m/s",
    "n_walkers": "1",
    "sim_time": "s",
    "n_steps": "1",
    "dt": "s",
    "converged": "1",
    "stop_reason": "",
    "wall_time": "s",
})

_TAG = streams.ROLLING_LANGEVIN


def rolling_scales(st: RollingSetup, s: float, kT: float):
    """Dimensionless parameters (units wavelength, tau_L, m) and the time scales (in tau_L)."""
    lam, tau, m, mu = st.wavelength, st.tau_L, st.m, st.inertia_factor
    eps = st.U_b * tau**2 / (m * lam**2)
    T = kT * tau**2 / (m * lam**2)
    k_max = 2 * math.pi**2 * eps  # max |V''| / m in units 1/tau_L^2
    omega = math.sqrt(k_max / mu)  # fastest oscillation (mass mu m)
    # slowest relaxation inside a well: overdamped gamma / V'' or underdamped mu tau_L
    theta = math.acos(min(s, 1.0))
    k_well = max(k_max * math.sin(theta), 1e-300)
    relax = max(mu, 1.0 / k_well) if s < 1 else max(mu, 1.0)
    return eps, T, omega, relax


def run_rolling_langevin(config, rows) -> MethodResult:
    st: RollingSetup = config.setup
    o = st.langevin
    cols = rolling_columns(st, rows)
    n = len(rows)
    out = {k: np.zeros(n) for k in ("velocity", "velocity_stderr", "sim_time", "n_steps", "dt", "wall_time")}
    converged = np.zeros(n, dtype=np.uint8)
    reason = []
    warnings = []
    lam, tau = st.wavelength, st.tau_L
    log_v_exact = log_drift_exact(rows.load, rows.K, lam, st.U_b, st.m, tau)
    ctrl = rowstate.current()
    for j in range(n):
        with ctrl.row("rolling_langevin", int(rows.index[j])) as rc:
            mean, err, steps_meas, used, h, why = _rolling_row(rc, st, o, config.seed, rows, j, cols, log_v_exact[j])
        s = float(rows.reduced_load[j])
        out["velocity"][j] = mean * lam / tau
        out["velocity_stderr"][j] = err * lam / tau
        out["sim_time"][j] = steps_meas * h * tau
        out["n_steps"][j] = used
        out["dt"][j] = h * tau
        out["wall_time"][j] = rc.elapsed
        converged[j] = why == "target_rel_error"
        reason.append(why)
        if why != "target_rel_error":
            warnings.append(f"rolling_langevin: {why} reached before target_rel_error at some rows "
                            f"(e.g. F/Fc = {s:.4g}, K = {rows.K[j]:.4g}); see stop_reason"
                            + (" (a row stopped by max_wall_s is not reproducible)" if why == "max_wall_s" else ""))
    with np.errstate(divide="ignore", invalid="ignore"):
        log_v = np.where(out["velocity"] > 0, np.log(np.maximum(out["velocity"], 1e-300)), np.nan)
    if np.any(out["velocity"] <= 0):
        warnings.append("rolling_langevin: non-positive drift estimate at some rows (log_rate = NaN); "
                        "raise max_steps or use drift_exact there")
    cols.update(_velocity_columns(st, log_v, out["velocity"], out["velocity_stderr"]))
    cols.update({"velocity_overdamped_exact": np.exp(log_v_exact), "n_walkers": np.full(n, o.walkers),
                 "sim_time": out["sim_time"], "n_steps": out["n_steps"], "dt": out["dt"],
                 "converged": converged, "stop_reason": np.array(reason, dtype="S"),
                 "wall_time": out["wall_time"]})
    return MethodResult(cols, warnings=warnings)


def _rolling_row(rc, st, o, seed, rows, j, cols, log_v_exact):
    """One row of rolling_langevin: burn-in, then measurement spans until the target,
    in kernel calls of at most `chunk_steps` steps.  After every call `rc.between` may
    checkpoint the walkers (positions, velocities, generators, counters), print progress
    or stop the row; a row resumed from its checkpoint continues the same chain (the
    kernel recomputes its force from x, bit for bit), so it ends bit-identical.
    Returns (mean, err, steps_meas, used, h, why) in the kernel's units."""
    from ..systems.rolling_kernel import advance, lane_states, maxwell

    s = float(rows.reduced_load[j])
    kT = float(cols["kT_eff"][j])
    eps, T, omega, relax = rolling_scales(st, s, kT)
    h = (o.dt / st.tau_L) if o.dt is not None else o.dt_fraction * min(st.inertia_factor, 1.0 / omega)
    W = o.walkers
    budget = int(o.max_steps)
    n_burn = int(math.ceil(o.burn_in * relax / h))
    burn = min(n_burn, budget // (4 * W))
    saved = rc.restore()
    if saved is None:
        state = lane_states(W, int(rows.index[j]), seed, _TAG)
        x = np.full(W, -math.acos(min(s, 1.0)) / (2 * math.pi))  # the well bottom
        v = maxwell(state, W, math.sqrt(T / st.inertia_factor))  # Maxwell at kT_eff, mass mu m
        x_start = x
        burn_left, used, steps_meas, span, todo = burn, 0, 0, 0, 0
    else:
        state, x, v, x_start = (saved[k].copy() for k in ("state", "x", "v", "x_start"))
        burn_left, used, steps_meas, span, todo = (int(saved[k]) for k in ("burn_left", "used", "steps_meas",
                                                                            "span", "todo"))
    why = "max_steps"
    mean = err = 0.0

    def snap():
        return dict(state=state, x=x, v=v, x_start=x_start, burn_left=burn_left, used=used,
                    steps_meas=steps_meas, span=span, todo=todo)

    def progress():
        return (f"{steps_meas} measured steps of {W} walkers, rel. error {err / mean if mean > 0 else math.inf:.3g} "
                f"(target {o.target_rel_error:g})")

    def out_of_time():
        return rc.elapsed >= o.max_wall_s

    if burn_left > 0 or (span == 0 and saved is None):
        while burn_left > 0:
            k = min(burn_left, o.chunk_steps)
            advance(x, v, state, k, h, st.inertia_factor, eps, s, T)
            burn_left -= k
            if burn_left > 0:
                if out_of_time():  # stopped in the burn-in: nothing measured
                    return math.nan, math.nan, 0, used + (burn - burn_left) * W, h, "max_wall_s"
                rc.between(snap, progress)
        used += burn * W
        x_start = x.copy()
        # first measurement span: the time to drift ~3 wavelengths at the overdamped
        # velocity, at least a few relaxation times, then doubling
        v_guess = math.exp(log_v_exact) * st.tau_L / st.wavelength
        span = int(min(max(3.0 / max(v_guess, 1e-300), 5 * relax) / h, (budget - used) // W))
        span = max(span, 1)
        todo = span
        rc.between(snap, progress)
    while True:
        stopped = False
        while todo > 0:
            k = min(todo, o.chunk_steps)
            advance(x, v, state, k, h, st.inertia_factor, eps, s, T)
            todo -= k
            if todo > 0:
                if out_of_time():  # stopped inside the span: measure what was run
                    stopped = True
                    break
                rc.between(snap, progress)
        used += (span - todo) * W
        steps_meas += span - todo
        disp = x - x_start
        t_meas = steps_meas * h
        vel = disp / t_meas
        mean = float(np.mean(vel))
        err = float(np.std(vel, ddof=1) / math.sqrt(W))
        if not stopped and mean > 0 and err <= o.target_rel_error * mean:
            why = "target_rel_error"
            break
        if stopped or out_of_time():
            why = "max_wall_s"
            break
        remaining = (budget - used) // W
        if remaining <= 0:
            break
        # steps needed at the current error scaling as 1/sqrt(t), with margin
        if mean > 0:
            need = steps_meas * ((err / (o.target_rel_error * mean)) ** 2 * 1.2 - 1.0)
            span = int(min(max(need, 0.25 * steps_meas, 1), 4 * steps_meas, remaining))
        else:
            span = int(min(steps_meas, remaining))
        if span <= 0:
            break
        todo = span
        rc.between(snap, progress)
    return mean, err, steps_meas, used, h, why


def rolling_langevin_cost(config, rows):
    """Rough CPU seconds: walker-steps to the target at ~8e7 steps/s (capped by max_steps)."""
    st: RollingSetup = config.setup
    o = st.langevin
    out = np.empty(len(rows))
    log_v = log_drift_exact(rows.load, rows.K, st.wavelength, st.U_b, st.m, st.tau_L)
    for j in range(len(rows)):
        s = float(rows.reduced_load[j])
        eps, T, omega, relax = rolling_scales(st, s, float(st.kT_eff(rows.K[j])))
        h = (o.dt / st.tau_L) if o.dt is not None else o.dt_fraction * min(st.inertia_factor, 1.0 / omega)
        v = math.exp(log_v[j]) * st.tau_L / st.wavelength
        # hops of one wavelength are ~Poisson: relative error 1/sqrt(total hops)
        hops = 1.0 / o.target_rel_error**2
        t = max(hops / (o.walkers * max(v, 1e-300)), 5 * relax)
        out[j] = min(o.walkers * t / h, o.max_steps) / 8e7
    return out


ROLLING_LANGEVIN = (Method("rolling_langevin", run_rolling_langevin, ROLLING_LANGEVIN_COLUMNS, systems=("rolling",),
                stochastic=True, batch_size=1, cost=rolling_langevin_cost,
                description="eq. A5 with inertia (BAOAB), drift velocity from independent walkers "
                            "until target_rel_error"))
