"""`system: rolling`: a sphere rolling on a tilted periodic potential (appendix, eqs. A5-A6).

    mu dV/dt + V / tau_L + (pi U_b / (m lambda)) cos(2 pi x / lambda) = F / m + gamma(t)   (A5)
    dx/dt = V                                                                          (A6)

with V_p = (U_b / 2) sin(2 pi x / lambda) (peak to peak U_b), Fc = pi U_b / lambda, the
rolling inertia factor mu = 7/5 (`inertia_factor`, default 1.4) and kT_eff = m K tau_L / 2
(docs/physics.md, "Rolling on a tilted periodic potential").  The paper gives no mass for its simulation, so `m` is required.

Config:

    system: rolling
    rolling: {wavelength: m, U_b: J, m: kg, tau_L: s, inertia_factor: 1.4}
    sweep:
      bias: {reduced: [F/Fc, ...]}   or  {newton: [F in N, ...]}
      noise: {K: [...]} | {inv_K: [...]} | {barrier_over_kT: [...]}   (as for contacts)
    rolling_langevin: {...}          options of method rolling_langevin (all optional)

Methods (methods/rolling.py): drift_exact (exact overdamped drift, rates/drift.py) and
rolling_langevin (eq. A5 with inertia, independent walkers; systems/rolling_kernel.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import ConfigError
from ..langevin.options import MAX_DT
from ..readers import check_keys, join, noise_to_K, read_float, read_int, read_one_of, read_values
from ..rows import TaskRows, check_grid_size, grid_indices
from .contact import MASS_RANGE, TAU_RANGE, parse_noise, read_range

MAX_REDUCED_BIAS = 100.0
# validated ranges (closed; docs/config.md, "Allowed ranges"); m and tau_L as for contacts
WAVELENGTH_RANGE = (1e-10, 1.0)  # m: atomic corrugation .. a metre
U_B_RANGE = (1e-25, 1e-3)  # J: far below kT_room (4e-21 J) .. macroscopic
#: mu = 1 + I / (m r^2) is 1 sliding, 7/5 a solid sphere, 5/3 a shell; below 1 it is a rescaling
#: (tests/systems/test_sys_rolling.py uses 0.35), which the kernel integrates as well
INERTIA_RANGE = (0.1, 10.0)


@dataclass(frozen=True)
class RollingLangevinOptions:
    """Options of `rolling_langevin` (section `rolling_langevin:`)."""

    walkers: int = 256
    dt: float | None = None  # s; None = auto
    dt_fraction: float = 0.05  # auto dt = dt_fraction * min(mu tau_L, 1 / omega)
    target_rel_error: float = 0.02
    max_steps: float = 4e9  # walker-steps per grid row
    burn_in: float = 20.0  # in relaxation times (see doc)
    chunk_steps: int = 20000
    max_wall_s: float = math.inf  # wall-clock cap per row (s); a row stopped by it is not reproducible


def parse_rolling_langevin_options(raw, path: str = "rolling_langevin") -> RollingLangevinOptions:
    if raw is None:
        return RollingLangevinOptions()
    check_keys(raw, path, {"walkers", "dt", "dt_fraction", "target_rel_error", "max_steps",
                           "burn_in", "chunk_steps", "max_wall_s"})
    d = RollingLangevinOptions()
    dt = raw.get("dt", "auto")
    return RollingLangevinOptions(
        walkers=read_int(raw.get("walkers", d.walkers), join(path, "walkers"), low=16, high=1 << 20),
        dt=None if dt == "auto" else read_float(dt, join(path, "dt"), low=0, high=MAX_DT, high_open=False,
                                                unit="s (or 'auto')"),
        dt_fraction=read_float(raw.get("dt_fraction", d.dt_fraction), join(path, "dt_fraction"),
                               low=0, high=0.5, high_open=False),
        target_rel_error=read_float(raw.get("target_rel_error", d.target_rel_error),
                                    join(path, "target_rel_error"), low=1e-4, high=1, low_open=False),
        max_steps=read_float(raw.get("max_steps", d.max_steps), join(path, "max_steps"), low=1e3, high=1e15,
                             low_open=False),
        burn_in=read_float(raw.get("burn_in", d.burn_in), join(path, "burn_in"), low=0, high=1e6, low_open=False,
                           high_open=False, unit="relaxation times"),
        chunk_steps=read_int(raw.get("chunk_steps", d.chunk_steps), join(path, "chunk_steps"),
                             low=10, high=10_000_000),
        max_wall_s=(read_float(raw["max_wall_s"], join(path, "max_wall_s"), low=0, unit="s")
                    if raw.get("max_wall_s") is not None else d.max_wall_s),  # null: none, as langevin's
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
    langevin: RollingLangevinOptions = RollingLangevinOptions()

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
        check_grid_size("sweep", {"loads": len(self.load_values), "noise values": len(self.noise_values)})
        s = np.asarray(self.load_values, dtype=float)
        if self.load_kind == "newton":
            s = s / self.critical_force
        nl, nn = s.size, len(self.noise_values)
        s_rows = np.repeat(s, nn)
        v = np.tile(np.asarray(self.noise_values, dtype=float), nl)
        K = noise_to_K(self.noise_kind, v, lambda: self.U_b * self.reduced_barrier(s_rows), self.m, self.tau_L)
        li, _di, ni = grid_indices(nl, 1, nn)
        return TaskRows(np.arange(s_rows.size), s_rows * self.critical_force, s_rows, K, noise_value=v,
                        load_index=li, noise_index=ni)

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
    wavelength = read_range(r["wavelength"], "rolling.wavelength", WAVELENGTH_RANGE, unit="m")
    U_b = read_range(r["U_b"], "rolling.U_b", U_B_RANGE, unit="J")
    m = read_range(r["m"], "rolling.m", MASS_RANGE, unit="kg")
    tau_L = read_range(r["tau_L"], "rolling.tau_L", TAU_RANGE, unit="s")
    mu = read_range(r.get("inertia_factor", 1.4), "rolling.inertia_factor", INERTIA_RANGE)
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
    opts = parse_rolling_langevin_options(raw.get("rolling_langevin"))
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
