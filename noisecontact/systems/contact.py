"""The contact system (`system: contact`, the default): a geometry, its particle, the
absorbing point and the load x noise grid.  Also used by the fibril system, whose
fibrils are contacts."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Mapping

import numpy as np

from ..contact import GEOMETRIES
from ..errors import ConfigError
from ..readers import check_keys, noise_to_K, read_choice, read_float, read_one_of, read_values
from ..rows import TaskRows, check_grid_size, grid_indices

#: top-level config keys this system owns
CONTACT_KEYS = frozenset({"contact", "particle", "absorb_at", "sweep", "ramp"})

# Validated ranges (closed; docs/config.md, "Allowed ranges").  Wide enough for any soft or hard
# adhesive contact, narrow enough that every SI scale (Pc, U_b, a2(0), tau0 = gamma a2(0)^2 / U_b)
# is a finite float for any combination, and checked at both ends by tests/sweep/test_bad_inputs.py.
E_STAR_RANGE = (10.0, 1e12)  # Pa: the softest gels .. diamond
W_RANGE = (1e-5, 10.0)  # J/m^2: weakest van der Waals .. chemical bonding
RADIUS_RANGE = (1e-9, 1.0)  # m: sphere radius R and punch radius, a nanometre .. a metre
BETA_RANGE = (0.1, 89.9)  # deg: at 0 Pc ~ 1/tan^3(beta) diverges, at 90 it vanishes
MASS_RANGE = (1e-21, 1e3)  # kg: a 10 nm particle .. a tonne
TAU_RANGE = (1e-12, 1e6)  # s: velocity relaxation time
#: barrier / kT_eff of every row.  Above: the deterministic methods hold to 5000 (their log-rates
#: are finite where the rate underflows, tests/unit/test_rates.py); below 1e-6 the MFPT quadrature
#: overflows (exp(u / kT) with u up to 1e6 kT at the absorbing point's far side).
BARRIER_OVER_KT_RANGE = (1e-6, 5000.0)
#: the Langevin-type methods form their time scale exp(barrier / kT) as a float (censoring time,
#: step budget): exp(709) is the largest double, 600 leaves room for the prefactor
STOCHASTIC_MAX_BARRIER_OVER_KT = 600.0
STOCHASTIC_METHODS = ("langevin", "ams")
#: the `langevin.model`s of eq. A4, whose own temperature is kT_c = m K c_f / (2 a0) =
#: kT_eff c_f / (a0 tau_L) (rates/contact_mfpt.py), not kT_eff: the cap above does not bound them
CONTACT_MODELS = ("contact", "contact_overdamped")
#: ln(T / tau_c), T the exact MFPT of contact_overdamped (the inertial model's T_pred is 3 T), that
#: the Langevin-type methods can handle with a contact model: they form T as a float
#: (langevin/models.py), which overflows at ln T = 709.78 (the paper's sphere and c_f: barrier_over_kT
#: 78.2 at P/Pc 0.05 .. 68.9 at 0.99, i.e. ~1250 .. 1130 kT_c); 600 leaves the factor e^109 for
#: t_max = 50 T and the step budgets, as STOCHASTIC_MAX_BARRIER_OVER_KT does for the other models
CONTACT_MAX_LOG_MFPT = 600.0


def read_range(raw, path: str, bounds: tuple, unit: str = "") -> float:
    """read_float on the closed interval `bounds`."""
    return read_float(raw, path, low=bounds[0], high=bounds[1], low_open=False, high_open=False, unit=unit)



@dataclass(frozen=True)
class ContactSetup:
    """A contact geometry, the particle it belongs to and the absorbing point."""

    landscape: Any  # contact.Landscape
    m: float  # kg
    tau_L: float | None  # s; None when the grid has a damping axis (tau_L per row)
    absorb_at: float  # absorbing point as a fraction of a1
    load_kind: str  # "reduced" | "newton"
    load_values: tuple
    noise_kind: str  # "K" | "inv_K" | "barrier_over_kT"
    noise_values: tuple
    damping_kind: str | None = None  # None | "tau_L" | "omega_b_tau" (sweep.damping)
    damping_values: tuple = ()

    system = "contact"
    #: the load protocol (a constant load; systems/ramp.py's RampSetup says "ramp")
    protocol = "clamp"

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

    def grid_counts(self) -> dict:
        """Axis name -> length, in row order (load-major, then damping, then noise)."""
        counts = {"loads": len(self.load_values)}
        if self.damping_kind is not None:
            counts["damping values"] = len(self.damping_values)
        counts["noise values"] = len(self.noise_values)
        return counts

    def barrier_frequency(self, s) -> np.ndarray:
        """omega_b (1/s) at reduced loads s: the damping_ratio column over tau_L, from the
        same helper the methods use (rates.common.contact_scales, evaluated at tau_L = 1 s)."""
        from ..rates.common import contact_scales

        s = np.asarray(s, dtype=float)
        ls = self.landscape
        rows = TaskRows(np.arange(s.size), s * ls.critical_load, s, np.ones(s.size))
        return contact_scales(replace(self, tau_L=1.0), rows)[4]["damping_ratio"]

    def grid(self) -> TaskRows:
        ls = self.landscape
        check_grid_size("sweep", self.grid_counts())
        s = np.asarray(self.load_values, dtype=float)
        if self.load_kind == "newton":
            s = s / ls.critical_load
        P = s * ls.critical_load
        nl, nn = s.size, len(self.noise_values)
        nd = len(self.damping_values) if self.damping_kind is not None else 1
        li, di, ni = grid_indices(nl, nd, nn)
        s_rows = s[li]
        P_rows = P[li]
        v = np.asarray(self.noise_values, dtype=float)[ni]
        if self.damping_kind is None:
            tau_rows, tau = None, self.tau_L
        else:
            tau_rows = tau = self.damping_tau_L()[li, di]
        # the barrier at s itself: near Pc, P/Pc recomputed from P = s Pc moves 1 - s by an ulp
        K = noise_to_K(self.noise_kind, v, lambda: ls.energy_scale * ls.reduced_barrier(s_rows), self.m, tau)
        return TaskRows(np.arange(s_rows.size), P_rows, s_rows, K, tau_L=tau_rows, noise_value=v,
                        load_index=li, noise_index=ni, damping_index=di if self.damping_kind else None)

    def damping_tau_L(self) -> np.ndarray:
        """tau_L (s) of each (load, damping value): as given, or omega_b_tau / omega_b(load)."""
        d = np.asarray(self.damping_values, dtype=float)
        nl = len(self.load_values)
        if self.damping_kind == "tau_L":
            return np.broadcast_to(d, (nl, d.size))
        s = np.asarray(self.load_values, dtype=float)
        if self.load_kind == "newton":
            s = s / self.landscape.critical_load
        return d[None, :] / self.barrier_frequency(s)[:, None]

    def describe(self) -> dict:
        ls = self.landscape
        out = dict(ls.describe())
        if self.damping_kind is None:
            out.update(geometry=ls.geometry, m=self.m, tau_L=self.tau_L, absorb_at=self.absorb_at,
                       time_scale=self.time_scale)
        else:  # tau_L (and the time scale gamma a0^2 / U_b) differ by row: the tau_L column
            out.update(geometry=ls.geometry, m=self.m, absorb_at=self.absorb_at, damping_key=self.damping_kind)
        return out


def parse_contact_particle(raw: Mapping):
    """(landscape, m, tau_L, absorb_at) from the `contact`, `particle` and `absorb_at` keys
    (tau_L None with a sweep.damping axis); shared by the clamp and ramp protocols."""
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
        "E_star": read_range(contact["E_star"], "contact.E_star", E_STAR_RANGE, unit="Pa"),
        "W": read_range(contact["W"], "contact.W", W_RANGE, unit="J/m^2"),
    }
    for key, (arg, unit, _desc) in extra.items():
        bounds = BETA_RANGE if key == "beta_deg" else RADIUS_RANGE
        kwargs[arg] = read_range(contact[key], f"contact.{key}", bounds, unit=unit)
    landscape = cls(**kwargs)
    Pc = landscape.critical_load
    if not (math.isfinite(Pc) and Pc < 0 and math.isfinite(landscape.energy_scale)):
        raise ConfigError("contact", "these parameters give no finite critical load; check their magnitudes")

    particle = raw.get("particle")
    if particle is None:
        raise ConfigError("particle", "required section is missing (m, tau_L)")
    sweep = raw.get("sweep")
    has_damping = isinstance(sweep, Mapping) and "damping" in sweep
    check_keys(particle, "particle", {"m", "tau_L"}, required=("m",) if has_damping else ("m", "tau_L"))
    m = read_range(particle["m"], "particle.m", MASS_RANGE, unit="kg")
    if has_damping and "tau_L" in particle:
        raise ConfigError("particle.tau_L", "sweep.damping sets tau_L per row; remove particle.tau_L "
                                            "(or the damping axis)")
    tau_L = None if has_damping else read_range(particle["tau_L"], "particle.tau_L", TAU_RANGE, unit="s")

    absorb_at = 0.5 if "absorb_at" not in raw else read_float(
        raw["absorb_at"], "absorb_at", low=0, high=1, high_open=False)

    return landscape, m, tau_L, absorb_at


def parse_contact_system(raw: Mapping, methods) -> ContactSetup:
    if "ramp" in raw and raw.get("protocol", "clamp") != "ramp":
        raise ConfigError("ramp", "the ramp section applies with protocol: ramp only (add protocol: ramp, "
                                  "or remove the section)")
    landscape, m, tau_L, absorb_at = parse_contact_particle(raw)
    Pc = landscape.critical_load
    sweep = raw.get("sweep")
    has_damping = isinstance(sweep, Mapping) and "damping" in sweep
    if sweep is None:
        raise ConfigError("sweep", "required section is missing (load, noise)")
    check_keys(sweep, "sweep", {"load", "noise", "damping"}, required=("load", "noise"))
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
    damping_kind, damping_values = None, ()
    if has_damping:
        system = raw.get("system", "contact")
        if system != "contact":
            raise ConfigError("sweep.damping", f"a damping axis applies to system: contact only, not {system!r}")
        damping_kind, damping_values = parse_damping(sweep["damping"])
    setup = ContactSetup(landscape, m, tau_L, absorb_at, load_kind, tuple(values.tolist()),
                         noise_kind, tuple(noise_values.tolist()), damping_kind, damping_values)
    check_grid_size("sweep", setup.grid_counts())
    s = values / Pc if load_kind == "newton" else values
    barriers = landscape.energy_scale * landscape.reduced_barrier(s)
    if damping_kind is None:
        check_barrier_over_kT(noise_kind, noise_values, barriers, s, 0.5 * m * tau_L, methods)
        tau = tau_L
    else:
        tau = _check_damping_tau(setup)
        # barrier / (kT_eff / K) of every (load, damping value): kT_eff = m K tau_L / 2 per row
        check_barrier_over_kT(noise_kind, noise_values, (barriers[:, None] / (0.5 * m * tau)).ravel(),
                              np.repeat(s, tau.shape[1]), 1.0, methods)
        barriers = barriers[:, None]
        s = np.broadcast_to(s[:, None], tau.shape)
    check_contact_model_time_scale(raw, methods, setup, noise_kind, noise_values, s, barriers, tau)
    return setup


def _contact_model_users(raw: Mapping, methods):
    """(model, the methods that build its Langevin problems) when `langevin.model` is a contact
    model, else (None, []).  `auto` builds them only for a model without an exact solver."""
    lang = raw.get("langevin")
    model = lang.get("model") if isinstance(lang, Mapping) else None
    if model not in CONTACT_MODELS or not any(m in methods for m in (*STOCHASTIC_METHODS, "auto")):
        return None, []
    from ..langevin.models import MODELS

    users = [m for m in methods if m in STOCHASTIC_METHODS]
    if "auto" in methods and MODELS[model].exact_method is None:
        users.append("auto")
    return model, users


def _sig4(x: float, up: bool) -> float:
    """x rounded to 4 significant digits toward the allowed side (so the printed bound is allowed)."""
    q = 10.0 ** (math.floor(math.log10(x)) - 3)
    return (math.ceil(x / q) if up else math.floor(x / q)) * q


def check_contact_model_time_scale(raw: Mapping, methods, setup, kind: str, values, s, barriers, tau,
                                   at: str | None = None) -> None:
    """ConfigError unless ln(T / tau_c) <= CONTACT_MAX_LOG_MFPT at every load when a Langevin-type
    method runs a contact model (`langevin.model: contact | contact_overdamped`; eq. A4,
    docs/physics.md, "The models in the code's units").  T is their exact overdamped MFPT at the
    row's own temperature kT_c (rates/contact_mfpt.py), the time scale langevin/models.py forms as
    a float.  Only the coldest noise value of each load (and damping value) is evaluated: ln T grows
    with beta_c.  `s`, `barriers` (J) and `tau` (s) broadcast to one entry per (load, damping);
    `at` names the load in the message (default "P/Pc = <s>")."""
    model, users = _contact_model_users(raw, methods)
    if not users:
        return
    from ..langevin.options import parse_langevin
    from ..rates.contact_mfpt import contact_overdamped_log_mfpt, contact_overdamped_scales

    opts = parse_langevin(raw["langevin"])
    values = np.asarray(values, dtype=float)
    v = values.min() if kind == "K" else values.max()  # the coldest row of each load
    s, barriers, tau = (np.ravel(a) for a in np.broadcast_arrays(s, barriers, tau))
    K = noise_to_K(kind, np.full(s.size, v), lambda: barriers, setup.m, tau)
    ls, ito = setup.landscape, opts.interpretation == "ito"

    def log_T(ss, beta_c):
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return contact_overdamped_log_mfpt(ls, ss, beta_c, setup.absorb_at, ito=ito)

    beta_c = np.asarray(contact_overdamped_scales(setup, opts, K)[0], dtype=float)
    lt = log_T(s, beta_c)
    cap = CONTACT_MAX_LOG_MFPT
    if np.all(lt <= cap):
        return
    i = int(np.argmax(np.where(lt <= cap, -np.inf, np.nan_to_num(lt, nan=np.inf))))
    name = kind
    allowed = ""
    if np.isfinite(lt[i]):
        # the largest beta_c at this load within the cap (bisection in ln beta_c; ln T grows with it),
        # as a bound on the user's noise value: beta_c ~ barrier_over_kT ~ inv_K ~ 1 / K
        lo, hi = math.log(beta_c[i]) - math.log(lt[i] / cap) - 2.0, math.log(beta_c[i])
        if log_T(s[i:i + 1], np.array([math.exp(lo)]))[0] <= cap:
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if log_T(s[i:i + 1], np.array([math.exp(mid)]))[0] <= cap else (lo, mid)
            r = math.exp(lo) / beta_c[i]
            allowed = (f"; allowed there: {name} >= {_sig4(v / r, up=True):.4g} m^2/s^3" if kind == "K" else
                       f"; allowed there: {name} <= {_sig4(v * r, up=False):.4g}"
                       f"{' s^3/m^2' if kind == 'inv_K' else ''}")
    which = ("smallest " if kind == "K" else "largest ") if values.size > 1 else ""
    unit = {"K": " m^2/s^3", "inv_K": " s^3/m^2", "barrier_over_kT": ""}[kind]
    kT_c = setup.m * K[i] * opts.friction_length / (2.0 * ls.length_scale)
    raise ConfigError(f"sweep.noise.{kind}",
                      f"the {which}value {v:.6g}{unit} at {at or f'P/Pc = {s[i]:.6g}'} gives langevin.model {model} "
                      f"(barrier {barriers[i] / kT_c:.4g} kT_c, its own temperature kT_c = m K c_f / (2 a0)) "
                      f"the time scale ln(T/tau_c) = {lt[i]:.4g}, above {cap:g}, the largest method {users[0]} "
                      f"can handle (it forms T as a float){allowed}; mfpt_contact has no such limit")


#: the range of the damping axis values: tau_L in s, omega_b tau_L dimensionless
DAMPING_RANGE = {"tau_L": TAU_RANGE, "omega_b_tau": (0.0, 1.0e6)}


def parse_damping(damping) -> tuple[str, tuple]:
    """`sweep.damping`: exactly one of tau_L: [...] (s) or omega_b_tau: [...] (omega_b tau_L
    at each load), positive and finite."""
    kind, raw = read_one_of(damping, "sweep.damping", {"tau_L", "omega_b_tau"},
                            "'tau_L' (s, the same at every load) or 'omega_b_tau' (omega_b tau_L, "
                            "tau_L chosen per load)")
    low, high = DAMPING_RANGE[kind]
    unit = {"tau_L": "s", "omega_b_tau": ""}[kind]
    values = read_values(raw, f"sweep.damping.{kind}", low=low, high=high, high_open=False, unit=unit)
    return kind, tuple(values.tolist())


def _check_damping_tau(setup) -> np.ndarray:
    """The tau_L (s) of every (load, damping value), each within TAU_RANGE (omega_b_tau: the
    barrier frequency vanishes at Pc, so tau_L = omega_b_tau / omega_b grows without bound)."""
    tau = setup.damping_tau_L()
    lo, hi = TAU_RANGE
    bad = ~(np.isfinite(tau) & (tau >= lo) & (tau <= hi))
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise ConfigError(f"sweep.damping.{setup.damping_kind}",
                          f"gives tau_L = {tau[i, j]:.4g} s at load {setup.load_values[i]!r} "
                          f"(value {setup.damping_values[j]!r}), outside the allowed [{lo:g}, {hi:g}] s; "
                          "change the damping values (or move the load away from Pc)")
    return tau


def parse_noise(noise) -> tuple[str, np.ndarray]:
    kind, raw = read_one_of(noise, "sweep.noise", {"K", "inv_K", "barrier_over_kT"},
                            "'K' (m^2/s^3), 'inv_K' (s^3/m^2) or 'barrier_over_kT'")
    if kind == "barrier_over_kT":
        lo, hi = BARRIER_OVER_KT_RANGE
        return kind, read_values(raw, "sweep.noise.barrier_over_kT", low=lo, high=hi, low_open=False,
                                 high_open=False)
    unit = {"K": "m^2/s^3", "inv_K": "s^3/m^2"}[kind]
    return kind, read_values(raw, f"sweep.noise.{kind}", low=0, unit=unit)


def check_barrier_over_kT(kind: str, values: np.ndarray, barriers: np.ndarray, s: np.ndarray, kT_per_K: float,
                          methods) -> None:
    """ConfigError unless barrier / kT_eff of every row (every load x noise value) lies in
    BARRIER_OVER_KT_RANGE, and below STOCHASTIC_MAX_BARRIER_OVER_KT for the Langevin-type methods.
    O(loads + noise values): only the extremes of the products are formed.  `kT_per_K` = kT_eff / K."""
    lo, hi = BARRIER_OVER_KT_RANGE
    stochastic = [m for m in methods if m in STOCHASTIC_METHODS]
    if stochastic:
        hi = min(hi, STOCHASTIC_MAX_BARRIER_OVER_KT)
    path = f"sweep.noise.{kind}"
    values = np.asarray(values, dtype=float)
    barriers = np.asarray(barriers, dtype=float)
    if kind == "barrier_over_kT":
        if values.max() > hi:
            raise ConfigError(path, f"{values.max():g} is above {hi:g}, the largest barrier/kT_eff method "
                                    f"{stochastic[0]} can handle (its time scale exp(barrier/kT_eff) must be "
                                    "a float); use the deterministic methods there")
        return
    K = values if kind == "K" else 1.0 / values
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        ratio_hi = barriers.max() / (kT_per_K * K.min())
        ratio_lo = barriers.min() / (kT_per_K * K.max())
    bad = []
    if not ratio_lo >= lo:  # the largest K over the lowest barrier
        bad = [ratio_lo, "largest ", K.max(), s[int(np.argmin(barriers))], ""]
    elif not ratio_hi <= hi:  # the smallest K over the highest barrier
        bad = [ratio_hi, "smallest ", K.min(), s[int(np.argmax(barriers))],
               f" for method {stochastic[0]}" if stochastic else ""]
    if bad:
        ratio, which, Kx, sx, who = bad
        which = which if K.size > 1 else ""
        raise ConfigError(path, f"the {which}K = {Kx:.4g} m^2/s^3 at P/Pc = {sx:.6g} gives barrier/kT_eff = "
                                f"{ratio:.4g}, outside the allowed [{lo:g}, {hi:g}]{who}; "
                                "change the noise values (or give barrier_over_kT)")
