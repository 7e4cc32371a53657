"""The contact system (`system: contact`, the default): a geometry, its particle, the
absorbing point and the load x noise grid.  Also used by the fibril system, whose
fibrils are contacts."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..contact import GEOMETRIES
from ..errors import ConfigError
from ..readers import check_keys, noise_to_K, read_choice, read_float, read_one_of, read_values
from ..rows import TaskRows

#: top-level config keys this system owns
CONTACT_KEYS = frozenset({"contact", "particle", "absorb_at", "sweep"})



@dataclass(frozen=True)
class ContactSetup:
    """A contact geometry, the particle it belongs to and the absorbing point."""

    landscape: Any  # contact.Landscape
    m: float  # kg
    tau_L: float  # s
    absorb_at: float  # absorbing point as a fraction of a1
    load_kind: str  # "reduced" | "newton"
    load_values: tuple
    noise_kind: str  # "K" | "inv_K" | "barrier_over_kT"
    noise_values: tuple

    system = "contact"

    def kT_eff(self, K):
        """Effective temperature m K tau_L / 2 (eq. 2; docs/physics.md, "Noise and effective temperature"), J."""
        return 0.5 * self.m * np.asarray(K, dtype=float) * self.tau_L

    @property
    def friction(self) -> float:
        """gamma = m / tau_L, kg/s."""
        return self.m / self.tau_L

    @property
    def time_scale(self) -> float:
        """tau0 = gamma a2(0)^2 / U_b, the overdamped time unit (s)."""
        ls = self.landscape
        return self.friction * ls.length_scale**2 / ls.energy_scale

    def grid(self) -> TaskRows:
        ls = self.landscape
        s = np.asarray(self.load_values, dtype=float)
        if self.load_kind == "newton":
            s = s / ls.critical_load
        P = s * ls.critical_load
        nl, nn = s.size, len(self.noise_values)
        s_rows = np.repeat(s, nn)
        P_rows = np.repeat(P, nn)
        v = np.tile(np.asarray(self.noise_values, dtype=float), nl)
        # the barrier at s itself: near Pc, P/Pc recomputed from P = s Pc moves 1 - s by an ulp
        K = noise_to_K(self.noise_kind, v, lambda: ls.energy_scale * ls.reduced_barrier(s_rows), self.m, self.tau_L)
        return TaskRows(np.arange(s_rows.size), P_rows, s_rows, K)

    def describe(self) -> dict:
        ls = self.landscape
        out = dict(ls.describe())
        out.update(geometry=ls.geometry, m=self.m, tau_L=self.tau_L, absorb_at=self.absorb_at,
                   time_scale=self.time_scale)
        return out


def parse_contact_system(raw: Mapping, methods) -> ContactSetup:
    contact = raw.get("contact")
    if contact is None:
        raise ConfigError("contact", "required section is missing (geometry, E_star, W, ...)")
    if not isinstance(contact, Mapping):
        raise ConfigError("contact", "expected a mapping")
    geometry = read_choice(contact.get("geometry"), "contact.geometry", tuple(GEOMETRIES))
    cls, extra = GEOMETRIES[geometry]
    check_keys(contact, "contact", {"geometry", "E_star", "W", *extra},
               required=("geometry", "E_star", "W", *extra))
    kwargs = {
        "E_star": read_float(contact["E_star"], "contact.E_star", low=0, unit="Pa"),
        "W": read_float(contact["W"], "contact.W", low=0, unit="J/m^2"),
    }
    for key, (arg, unit, _desc) in extra.items():
        if key == "beta_deg":
            kwargs[arg] = read_float(contact[key], f"contact.{key}", low=0, high=90, unit=unit)
        else:
            kwargs[arg] = read_float(contact[key], f"contact.{key}", low=0, unit=unit)
    landscape = cls(**kwargs)
    Pc = landscape.critical_load
    if not (math.isfinite(Pc) and Pc < 0 and math.isfinite(landscape.energy_scale)):
        raise ConfigError("contact", "these parameters give no finite critical load; check their magnitudes")

    particle = raw.get("particle")
    if particle is None:
        raise ConfigError("particle", "required section is missing (m, tau_L)")
    check_keys(particle, "particle", {"m", "tau_L"}, required=("m", "tau_L"))
    m = read_float(particle["m"], "particle.m", low=0, unit="kg")
    tau_L = read_float(particle["tau_L"], "particle.tau_L", low=0, unit="s")

    absorb_at = 0.5 if "absorb_at" not in raw else read_float(
        raw["absorb_at"], "absorb_at", low=0, high=1, high_open=False)

    sweep = raw.get("sweep")
    if sweep is None:
        raise ConfigError("sweep", "required section is missing (load, noise)")
    check_keys(sweep, "sweep", {"load", "noise"}, required=("load", "noise"))
    load_kind, load_raw = read_one_of(sweep["load"], "sweep.load", {"reduced", "newton"},
                                      "'reduced' (P/Pc in (0, 1)) or 'newton' (P < 0, N)")
    if load_kind == "reduced":
        values = read_values(load_raw, "sweep.load.reduced", low=0, high=1)
    else:
        values = read_values(load_raw, "sweep.load.newton", low=Pc, high=0, unit="N (Pc..0)")
        # the rates take P/Pc in floating point: a load within rounding of Pc or of 0 must
        # not become P/Pc = 1 (no barrier) or 0 (no load) (docs/config.md)
        for i, v in enumerate(values):
            s = v / Pc
            if not 0.0 < s < 1.0:
                raise ConfigError(f"sweep.load.newton[{i}]", f"{v!r} N gives P/Pc = {s!r} in floating point; "
                                  f"allowed loads give 0 < P/Pc < 1 (1 - P/Pc >= 1.1e-16), Pc = {Pc:.6g} N")
    noise_kind, noise_values = parse_noise(sweep["noise"])
    return ContactSetup(landscape, m, tau_L, absorb_at, load_kind, tuple(values.tolist()),
                        noise_kind, tuple(noise_values.tolist()))


def parse_noise(noise) -> tuple[str, np.ndarray]:
    kind, raw = read_one_of(noise, "sweep.noise", {"K", "inv_K", "barrier_over_kT"},
                            "'K' (m^2/s^3), 'inv_K' (s^3/m^2) or 'barrier_over_kT'")
    unit = {"K": "m^2/s^3", "inv_K": "s^3/m^2", "barrier_over_kT": ""}[kind]
    return kind, read_values(raw, f"sweep.noise.{kind}", low=0, unit=unit)
