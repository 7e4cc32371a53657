"""`protocol: ramp`: the contact pulled at a constant loading rate (docs/ramps.md).

The load starts at P0 (`ramp.start`) and moves toward Pc at the loading rate r = |dP/dt|
of the row: P(t) = P0 + sign(Pc) r t, i.e. the reduced load s(t) = P/Pc grows as
s0 + v t with v = r / |Pc| (1/s).  The grid is loading rate x noise: `sweep.loading_rate`
replaces `sweep.load` as its first axis (TaskRows.load and .reduced_load are then the
start load of every row, TaskRows.loading_rate the rate, load_index indexes the rates).

Keys (docs/config.md, "protocol: ramp"):

    protocol: ramp
    ramp:
      start: {reduced: 0.0}          # or {newton: P0}: P0 in (Pc, 0], P0/Pc in [0, 1)
      rate_method: mfpt              # ramp_exact's constant-load rate k(P): mfpt |
                                     # mfpt_contact | mfpt_underdamped | kramers
    sweep:
      loading_rate: {newton_per_s: [...]}   # or {reduced: [...]}: the dimensionless rate
                                            # d(P/Pc)/dt * tau0, tau0 = gamma a0^2 / U_b
      noise: {...}                   # as for clamps; barrier_over_kT is the barrier at the
                                     # start load over kT_eff

The dimensionless loading rate: v tau0, with tau0 = gamma a2(0)^2 / U_b the overdamped time
unit of the well (`ContactSetup.time_scale`; the well's relaxation time at zero load is
tau0 / u''(x2), tau0 / 10 for the sphere).  v tau0 = 1 ramps from no load to Pc in one tau0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..contact.base import SMALLEST_REDUCED_LOAD
from ..errors import ConfigError
from ..readers import check_keys, noise_to_K, read_choice, read_float, read_one_of, read_values
from ..rows import TaskRows, check_grid_size, grid_indices
from .contact import (ContactSetup, check_barrier_over_kT, check_contact_model_time_scale, parse_contact_particle,
                      parse_contact_system, parse_noise)

#: constant-load rate methods `ramp_exact` can integrate (ramp.rate_method)
RAMP_RATE_METHODS = ("mfpt", "mfpt_contact", "mfpt_underdamped", "kramers")
#: loading rates: the dimensionless rate v tau0 (and the one a rate in N/s gives) in this
#: closed range.  Below 1e-200 the ramp time (1 - s0) / v overflows nothing but means nothing
#: (no contact survives 1e200 well times); above 1e6 the load reaches Pc in a millionth of the
#: well's relaxation time (no walker moves: the adiabatic formula is meaningless there and
#: langevin would take 0 steps)
REDUCED_RATE_RANGE = (1e-200, 1e6)


@dataclass(frozen=True)
class RampSetup(ContactSetup):
    """A contact under a loading ramp: the ContactSetup (landscape, particle, absorbing point,
    noise) plus the start load s0 = P0/Pc, the loading rates and the rate method."""

    start_kind: str = "reduced"  # "reduced" | "newton" (ramp.start)
    start_value: float = 0.0
    rate_kind: str = "newton_per_s"  # "newton_per_s" | "reduced" (sweep.loading_rate)
    rate_values: tuple = ()
    rate_method: str = "mfpt"

    protocol = "ramp"

    @property
    def s0(self) -> float:
        """The start load P0/Pc in [0, 1)."""
        if self.start_kind == "newton":
            return self.start_value / self.landscape.critical_load
        return self.start_value

    def loading_rates(self) -> np.ndarray:
        """|dP/dt| of each configured rate, N/s."""
        r = np.asarray(self.rate_values, dtype=float)
        if self.rate_kind == "reduced":
            return r * abs(self.landscape.critical_load) / self.time_scale
        return r

    def reduced_rate(self, loading_rate) -> np.ndarray:
        """v tau0 = (|dP/dt| / |Pc|) tau0: the dimensionless loading rate."""
        return np.asarray(loading_rate, dtype=float) / abs(self.landscape.critical_load) * self.time_scale

    def grid_counts(self) -> dict:
        return {"loading rates": len(self.rate_values), "noise values": len(self.noise_values)}

    def grid(self) -> TaskRows:
        ls = self.landscape
        check_grid_size("sweep", self.grid_counts())
        nr, nn = len(self.rate_values), len(self.noise_values)
        li, _di, ni = grid_indices(nr, 1, nn)
        s0 = np.full(li.size, self.s0)
        v = np.asarray(self.noise_values, dtype=float)[ni]
        K = noise_to_K(self.noise_kind, v, lambda: ls.energy_scale * ls.reduced_barrier(s0), self.m, self.tau_L)
        return TaskRows(np.arange(li.size), s0 * ls.critical_load + 0.0, s0, np.asarray(K, dtype=float),
                        noise_value=v, load_index=li, noise_index=ni, loading_rate=self.loading_rates()[li])

    def protocol_attrs(self) -> dict:
        """/grid attributes of a ramp (store/layout.py)."""
        return {"loading_rate_key": self.rate_kind, "start_load": float(self.s0 * self.landscape.critical_load) + 0.0,
                "start_reduced_load": float(self.s0), "rate_method": self.rate_method}

    def describe(self) -> dict:
        out = super().describe()
        out.update(protocol="ramp", start_load=float(self.s0 * self.landscape.critical_load) + 0.0,
                   start_reduced_load=float(self.s0), rate_method=self.rate_method)
        return out


def parse_contact_protocol(raw: Mapping, methods):
    """The contact system's parser (config.SYSTEMS): a RampSetup under `protocol: ramp`, else
    the clamp's ContactSetup (systems/contact.py)."""
    if raw.get("protocol", "clamp") == "ramp":
        return parse_ramp_system(raw, methods)
    return parse_contact_system(raw, methods)


def _check_contact_mass(landscape, s0: float) -> None:
    """`langevin.model: contact` needs the A4 mass m (d delta/d a)^2 > 0 in the well at the
    start load: the flat punch's vanishes at P = 0 (delta ~ P/a there), where eq. A4 loses its
    inertia and no inertial step resolves it."""
    from ..langevin.steppers.ramp import ramp_coefficients

    abc = ramp_coefficients(landscape)
    e = abc[1] + 2.0 * s0 * abc[2]
    x2 = float(landscape.equilibria(np.array([max(s0, 1e-24)])).x2[0])
    pw = np.array([5.0, 3.0, 2.0, 1.0, -1.0])
    D = float(np.sum(pw * e * x2 ** (pw - 1.0)))
    if not abs(D) > 0.0:
        raise ConfigError("ramp.start", f"P0/Pc = {s0:g}: the {landscape.geometry} contact's A4 mass "
                                        "m (d delta/d a)^2 vanishes in the well there (delta ~ P/a), so "
                                        "langevin.model: contact cannot start there; allowed: P0/Pc in (0, 1) "
                                        "for this geometry (or model: contact_overdamped)")


def parse_ramp_system(raw: Mapping, methods) -> RampSetup:
    """The contact system under `protocol: ramp` (strict; one-line errors naming the key)."""
    sweep = raw.get("sweep")
    if isinstance(sweep, Mapping) and "damping" in sweep:
        raise ConfigError("sweep.damping", "a damping axis is not available with protocol: ramp; give "
                                           "particle.tau_L (one sweep per damping)")
    landscape, m, tau_L, absorb_at = parse_contact_particle(raw)
    Pc = landscape.critical_load
    ramp = raw.get("ramp")
    if ramp is None:
        ramp = {}
    check_keys(ramp, "ramp", {"start", "rate_method"})
    start_kind, start_value = "reduced", 0.0
    if "start" in ramp:
        start_kind, start_raw = read_one_of(ramp["start"], "ramp.start", {"reduced", "newton"},
                                            "'reduced' (P0/Pc in [0, 1)) or 'newton' (P0 in (Pc, 0], N)")
        if start_kind == "reduced":
            start_value = read_float(start_raw, "ramp.start.reduced", low=0, high=1, low_open=False)
        else:
            start_value = read_float(start_raw, "ramp.start.newton", low=Pc, high=0, high_open=False,
                                     unit="N (Pc..0]")
            if not start_value / Pc < 1.0:
                raise ConfigError("ramp.start.newton", f"{start_value!r} N gives P0/Pc = {start_value / Pc!r} "
                                                       f"in floating point; allowed P0/Pc in [0, 1), Pc = {Pc:.6g} N")
    rate_method = read_choice(ramp.get("rate_method", "mfpt"), "ramp.rate_method", RAMP_RATE_METHODS)
    if sweep is None:
        raise ConfigError("sweep", "required section is missing (loading_rate, noise)")
    if "load" in sweep:
        raise ConfigError("sweep.load", "with protocol: ramp the first axis is sweep.loading_rate (the load "
                                        "moves from ramp.start to Pc); remove sweep.load")
    check_keys(sweep, "sweep", {"loading_rate", "noise"}, required=("loading_rate", "noise"))
    rate_kind, rate_raw = read_one_of(sweep["loading_rate"], "sweep.loading_rate", {"newton_per_s", "reduced"},
                                      "'newton_per_s' (|dP/dt| in N/s) or 'reduced' (d(P/Pc)/dt in units of "
                                      "1/tau0, tau0 = gamma a0^2/U_b)")
    tau0 = (m / tau_L) * landscape.length_scale**2 / landscape.energy_scale
    lo, hi = REDUCED_RATE_RANGE
    if rate_kind == "reduced":
        rates = read_values(rate_raw, "sweep.loading_rate.reduced", low=lo, high=hi, low_open=False,
                            high_open=False)
    else:
        to_n = abs(Pc) / tau0  # N/s per unit of the reduced rate
        rates = read_values(rate_raw, "sweep.loading_rate.newton_per_s", low=0, unit="N/s")
        for i, r in enumerate(rates):
            red = r / to_n
            if not (lo <= red <= hi and math.isfinite(red)):
                raise ConfigError(f"sweep.loading_rate.newton_per_s[{i}]",
                                  f"{r:.6g} N/s is {red:.4g} in units of |Pc|/tau0 = {to_n:.6g} N/s; allowed "
                                  f"[{lo:g}, {hi:g}] |Pc|/tau0, i.e. [{lo * to_n:.4g}, {hi * to_n:.4g}] N/s")
    noise_kind, noise_values = parse_noise(sweep["noise"])
    lang = raw.get("langevin")
    if "langevin" in methods and isinstance(lang, Mapping):
        from ..langevin.ramp import RAMP_MODELS

        if lang.get("model", "overdamped") not in RAMP_MODELS:
            raise ConfigError("langevin.model", f"{lang.get('model')!r} is not available with protocol: ramp; "
                                                f"allowed: {', '.join(RAMP_MODELS)}")
        if lang.get("rare_events", "none") != "none":
            raise ConfigError("langevin.rare_events", "protocol: ramp runs every pull to its end (no rare-event "
                                                      "splitting); remove rare_events")
        if lang.get("model") == "contact":
            _check_contact_mass(landscape, start_value / Pc if start_kind == "newton" else start_value)
    setup = RampSetup(landscape, m, tau_L, absorb_at, "reduced", (), noise_kind, tuple(noise_values.tolist()),
                      start_kind=start_kind, start_value=float(start_value), rate_kind=rate_kind,
                      rate_values=tuple(float(r) for r in rates), rate_method=rate_method)
    check_grid_size("sweep", setup.grid_counts())
    s0 = np.array([setup.s0])
    barrier = landscape.energy_scale * landscape.reduced_barrier(s0)
    check_barrier_over_kT(noise_kind, noise_values, barrier, s0, 0.5 * m * tau_L, methods)
    # the pulls' problems are built down to the start load, where a row's time scale is largest
    check_contact_model_time_scale(raw, methods, setup, noise_kind, noise_values,
                                   np.maximum(s0, SMALLEST_REDUCED_LOAD), barrier, tau_L,
                                   at=f"the start load P0/Pc = {setup.s0:.6g}")
    return setup
