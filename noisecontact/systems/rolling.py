"""`system: rolling`: a sphere rolling on a tilted periodic potential (appendix, eqs. A5-A6).

    mu dV/dt + V / tau_L + (pi U_b / (m lambda)) cos(2 pi x / lambda) = F / m + gamma(t)   (A5)
    dx/dt = V                                                                          (A6)

with V_p = (U_b / 2) sin(2 pi x / lambda) (peak to peak U_b), Fc = pi U_b / lambda, the
rolling inertia factor mu = 7/5 (`inertia_factor`, default 1.4) and kT_eff = m K tau_L / 2
(NOTES.md).  The paper gives no mass for its simulation, so `m` is required.

Config:

    system: rolling
    rolling: {wavelength: m, U_b: J, m: kg, tau_L: s, inertia_factor: 1.4}
    sweep:
      bias: {reduced: [F/Fc, ...]}   or  {newton: [F in N, ...]}
      noise: {K: [...]} | {inv_K: [...]} | {barrier_over_kT: [...]}   (as for contacts)
    rolling_langevin: {...}          options of method rolling_langevin (all optional)

Methods (both write velocity, velocity_stderr and rate = velocity / wavelength, so the
collapse tools work unchanged):

    drift_exact        exact overdamped drift (Stratonovich formula, rates/drift.py)
    rolling_langevin   eq. A5 with inertia, many independent walkers (BAOAB, numba,
                       the team's langevin.rng generator);
                       named so to stay distinct from the contact `langevin` method.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .. import streams
from ..errors import ConfigError
from ..readers import (check_keys, join, noise_to_K, read_choice, read_float, read_int, read_values, read_one_of)
from .contact import parse_noise
from ..methods import Method, MethodResult, TaskRows
from ..rates.drift import log_drift_exact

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

MAX_REDUCED_BIAS = 100.0


@dataclass(frozen=True)
class LangevinOptions:
    """Options of `rolling_langevin` (section `rolling_langevin:`)."""

    walkers: int = 256
    dt: float | None = None  # s; None = auto
    dt_fraction: float = 0.05  # auto dt = dt_fraction * min(mu tau_L, 1 / omega)
    target_rel_error: float = 0.02
    max_steps: float = 4e9  # walker-steps per grid row
    burn_in: float = 20.0  # in relaxation times (see doc)
    chunk_steps: int = 20000


def parse_langevin_options(raw, path: str = "rolling_langevin") -> LangevinOptions:
    if raw is None:
        return LangevinOptions()
    check_keys(raw, path, {"walkers", "dt", "dt_fraction", "target_rel_error", "max_steps",
                           "burn_in", "chunk_steps"})
    d = LangevinOptions()
    dt = raw.get("dt", "auto")
    return LangevinOptions(
        walkers=read_int(raw.get("walkers", d.walkers), join(path, "walkers"), low=16, high=1 << 20),
        dt=None if dt == "auto" else read_float(dt, join(path, "dt"), low=0, unit="s (or 'auto')"),
        dt_fraction=read_float(raw.get("dt_fraction", d.dt_fraction), join(path, "dt_fraction"),
                               low=0, high=0.5, high_open=False),
        target_rel_error=read_float(raw.get("target_rel_error", d.target_rel_error),
                                    join(path, "target_rel_error"), low=1e-4, high=1, low_open=False),
        max_steps=read_float(raw.get("max_steps", d.max_steps), join(path, "max_steps"), low=1e3, high=1e15,
                             low_open=False),
        burn_in=read_float(raw.get("burn_in", d.burn_in), join(path, "burn_in"), low=0, low_open=False),
        chunk_steps=read_int(raw.get("chunk_steps", d.chunk_steps), join(path, "chunk_steps"),
                             low=10, high=10_000_000),
    )


#: top-level config keys this system owns
ROLLING_KEYS = frozenset({"rolling", "sweep", "rolling_langevin"})


@dataclass(frozen=True)
class RollingSetup:
    wavelength: float  # m
    U_b: float  # J, peak to peak of V_p
    m: float  # kg
    tau_L: float  # s
    inertia_factor: float
    load_kind: str  # "reduced" | "newton"
    load_values: tuple
    noise_kind: str
    noise_values: tuple
    langevin: LangevinOptions = LangevinOptions()

    system = "rolling"

    @property
    def critical_force(self) -> float:
        """Fc = pi U_b / lambda (N)."""
        return math.pi * self.U_b / self.wavelength

    def kT_eff(self, K):
        """m K tau_L / 2 (J)."""
        return 0.5 * self.m * np.asarray(K, dtype=float) * self.tau_L

    def reduced_barrier(self, s) -> np.ndarray:
        """Delta V / U_b = sin(theta) - s theta, theta = arccos(s) (0 for s >= 1);
        ~ (2 (1 - s))^{3/2} / 3 near Fc."""
        s = np.asarray(s, dtype=float)
        th = np.arccos(np.clip(s, -1.0, 1.0))
        # sin(th) - s th written without cancellation near s = 1: sin - th cos = int_0^th t sin t dt
        out = np.where(th > 0.1, np.sin(th) - np.cos(th) * th, th**3 / 3 * (1 - th**2 / 10 + th**4 / 280))
        return np.where(s < 1.0, out, 0.0)

    @property
    def omega_tau(self) -> float:
        """Damping ratio omega * (mu tau_L) of the well at zero bias, omega^2 = V''/(mu m):
        the well frequency times the velocity relaxation time (<< 1: overdamped)."""
        k = 2 * math.pi**2 * self.U_b / self.wavelength**2
        return math.sqrt(k * self.inertia_factor / self.m) * self.tau_L

    def grid(self) -> TaskRows:
        s = np.asarray(self.load_values, dtype=float)
        if self.load_kind == "newton":
            s = s / self.critical_force
        nl, nn = s.size, len(self.noise_values)
        s_rows = np.repeat(s, nn)
        v = np.tile(np.asarray(self.noise_values, dtype=float), nl)
        K = noise_to_K(self.noise_kind, v, lambda: self.U_b * self.reduced_barrier(s_rows), self.m, self.tau_L)
        return TaskRows(np.arange(s_rows.size), s_rows * self.critical_force, s_rows, K)

    def describe(self) -> dict:
        return {"Fc": self.critical_force, "U_b": self.U_b, "wavelength": self.wavelength,
                "m": self.m, "tau_L": self.tau_L, "inertia_factor": self.inertia_factor,
                "damping_ratio": self.omega_tau,
                "potential": "V_p = (U_b/2) sin(2 pi x / wavelength), Fc = pi U_b / wavelength"}


def parse_rolling(raw: Mapping, methods) -> RollingSetup:
    r = raw.get("rolling")
    if r is None:
        raise ConfigError("rolling", "required section is missing (wavelength, U_b, m, tau_L)")
    check_keys(r, "rolling", {"wavelength", "U_b", "m", "tau_L", "inertia_factor"},
               required=("wavelength", "U_b", "m", "tau_L"))
    wavelength = read_float(r["wavelength"], "rolling.wavelength", low=0, unit="m")
    U_b = read_float(r["U_b"], "rolling.U_b", low=0, unit="J")
    m = read_float(r["m"], "rolling.m", low=0, unit="kg")
    tau_L = read_float(r["tau_L"], "rolling.tau_L", low=0, unit="s")
    mu = read_float(r.get("inertia_factor", 1.4), "rolling.inertia_factor", low=0)
    Fc = math.pi * U_b / wavelength
    if not (math.isfinite(Fc) and Fc > 0):
        raise ConfigError("rolling", "U_b / wavelength gives no finite critical force")

    sweep = raw.get("sweep")
    if sweep is None:
        raise ConfigError("sweep", "required section is missing (bias, noise)")
    check_keys(sweep, "sweep", {"bias", "noise"}, required=("bias", "noise"))
    kind, vals = read_one_of(sweep["bias"], "sweep.bias", {"reduced", "newton"},
                                 f"'reduced' (F/Fc in (0, {MAX_REDUCED_BIAS:g})) or 'newton' (F > 0, N)")
    if kind == "reduced":
        values = read_values(vals, "sweep.bias.reduced", low=0, high=MAX_REDUCED_BIAS)
        s = values
    else:
        values = read_values(vals, "sweep.bias.newton", low=0, high=MAX_REDUCED_BIAS * Fc,
                             unit=f"N (Fc = {Fc:.6g} N)")
        s = values / Fc
    noise_kind, noise_values = parse_noise(sweep["noise"])
    if noise_kind == "barrier_over_kT" and np.any(s >= 1):
        raise ConfigError("sweep.noise.barrier_over_kT", "needs every bias below Fc (F/Fc < 1): "
                                                          "there is no barrier at or beyond Fc")
    opts = parse_langevin_options(raw.get("rolling_langevin"))
    setup = RollingSetup(wavelength, U_b, m, tau_L, mu, kind, tuple(values.tolist()), noise_kind,
                         tuple(noise_values.tolist()), opts)
    # every row needs the exact drift (drift_exact, and rolling_langevin as its reference)
    from ..rates.drift import HARD_PANELS, panels_needed

    rows = setup.grid()
    kT = setup.kT_eff(rows.K)
    need = panels_needed(U_b / kT, rows.load * wavelength / kT)
    if np.any(need > HARD_PANELS):
        i = int(np.argmax(need))
        raise ConfigError("sweep.noise", f"K = {rows.K[i]:.4g} m^2/s^3 at F/Fc = {rows.reduced_load[i]:.4g} gives "
                                         f"U_b/kT_eff = {U_b / kT[i]:.3g}: a nearly deterministic slide beyond "
                                         "the exact drift's range (U_b/kT_eff + F lambda/kT_eff <~ 1e6); raise K")
    return setup





# ----------------------------------------------------------------------------------
# shared columns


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


DRIFT_EXACT = (Method("drift_exact", run_drift_exact, dict(ROLLING_COLUMNS), systems=("rolling",),
                batch_size=4096, cost=lambda c, r: np.full(len(r), 1e-3),
                description="exact overdamped drift velocity on the tilted periodic potential "
                            "(Stratonovich/Risken double integral), rate = velocity / wavelength"))


# ----------------------------------------------------------------------------------
# rolling_langevin

LANGEVIN_COLUMNS = dict(ROLLING_COLUMNS)
LANGEVIN_COLUMNS.update({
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


def _scales(st: RollingSetup, s: float, kT: float):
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
    from .rolling_kernel import advance, lane_states, maxwell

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
    for j in range(n):
        t0 = time.perf_counter()
        s = float(rows.reduced_load[j])
        kT = float(cols["kT_eff"][j])
        eps, T, omega, relax = _scales(st, s, kT)
        h = (o.dt / tau) if o.dt is not None else o.dt_fraction * min(st.inertia_factor, 1.0 / omega)
        W = o.walkers
        state = lane_states(W, int(rows.index[j]), config.seed, _TAG)
        x = np.full(W, -math.acos(min(s, 1.0)) / (2 * math.pi))  # the well bottom
        v = maxwell(state, W, math.sqrt(T / st.inertia_factor))  # Maxwell at kT_eff, mass mu m
        budget = int(o.max_steps)
        used = 0
        n_burn = int(math.ceil(o.burn_in * relax / h))
        burn = min(n_burn, budget // (4 * W))
        advance(x, v, state, burn, h, st.inertia_factor, eps, s, T)
        used += burn * W
        x_start = x.copy()
        steps_meas = 0
        # first measurement span: the time to drift ~3 wavelengths at the overdamped
        # velocity, at least a few relaxation times, then doubling
        v_guess = math.exp(log_v_exact[j]) * tau / lam
        span = int(min(max(3.0 / max(v_guess, 1e-300), 5 * relax) / h, (budget - used) // W))
        span = max(span, 1)
        why = "max_steps"
        mean = err = 0.0
        while True:
            todo = span
            while todo > 0:
                k = min(todo, o.chunk_steps)
                advance(x, v, state, k, h, st.inertia_factor, eps, s, T)
                todo -= k
            used += span * W
            steps_meas += span
            disp = x - x_start
            t_meas = steps_meas * h
            vel = disp / t_meas
            mean = float(np.mean(vel))
            err = float(np.std(vel, ddof=1) / math.sqrt(W))
            if mean > 0 and err <= o.target_rel_error * mean:
                why = "target_rel_error"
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
        out["velocity"][j] = mean * lam / tau
        out["velocity_stderr"][j] = err * lam / tau
        out["sim_time"][j] = steps_meas * h * tau
        out["n_steps"][j] = used
        out["dt"][j] = h * tau
        out["wall_time"][j] = time.perf_counter() - t0
        converged[j] = why == "target_rel_error"
        reason.append(why)
        if why != "target_rel_error":
            warnings.append(f"rolling_langevin: max_steps reached before target_rel_error at some rows "
                            f"(e.g. F/Fc = {s:.4g}, K = {rows.K[j]:.4g}); see stop_reason")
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


def _langevin_cost(config, rows):
    """Rough CPU seconds: walker-steps to the target at ~8e7 steps/s (capped by max_steps)."""
    st: RollingSetup = config.setup
    o = st.langevin
    out = np.empty(len(rows))
    log_v = log_drift_exact(rows.load, rows.K, st.wavelength, st.U_b, st.m, st.tau_L)
    for j in range(len(rows)):
        s = float(rows.reduced_load[j])
        eps, T, omega, relax = _scales(st, s, float(st.kT_eff(rows.K[j])))
        h = (o.dt / st.tau_L) if o.dt is not None else o.dt_fraction * min(st.inertia_factor, 1.0 / omega)
        v = math.exp(log_v[j]) * st.tau_L / st.wavelength
        # hops of one wavelength are ~Poisson: relative error 1/sqrt(total hops)
        hops = 1.0 / o.target_rel_error**2
        t = max(hops / (o.walkers * max(v, 1e-300)), 5 * relax)
        out[j] = min(o.walkers * t / h, o.max_steps) / 8e7
    return out


ROLLING_LANGEVIN = (Method("rolling_langevin", run_rolling_langevin, LANGEVIN_COLUMNS, systems=("rolling",),
                stochastic=True, batch_size=1, cost=_langevin_cost,
                description="eq. A5 with inertia (BAOAB), drift velocity from independent walkers "
                            "until target_rel_error"))
