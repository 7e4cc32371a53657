"""YAML -> validated, frozen config.  Every error names its key path and the allowed range.

Layout (README documents every key):

    name, system, method, seed           core keys
    contact, particle, absorb_at, sweep  the contact system (system: contact, the default)
    <section>                            method options (e.g. `langevin:`), parsed by the
                                         module that owns the section (see SECTION_MODULES)

Other systems (rolling, fibrils) register a parser in SYSTEM_MODULES; a section module
registers with `register_section`.  Parsing is strict: unknown keys are errors with a
did-you-mean suggestion.
"""
from __future__ import annotations

import difflib
import hashlib
import importlib
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np
import yaml

from .errors import ConfigError
from .rows import TaskRows

# ----------------------------------------------------------------------------------
# small validated readers (used by every section parser)


def check_keys(raw: Mapping, path: str, allowed, required=()) -> None:
    if not isinstance(raw, Mapping):
        raise ConfigError(path, f"expected a mapping with keys {sorted(allowed)}, got {type(raw).__name__}")
    for key in raw:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), [str(a) for a in allowed], n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else f" (allowed: {', '.join(sorted(map(str, allowed)))})"
            raise ConfigError(join(path, key), f"unknown key{hint}")
    for key in required:
        if key not in raw:
            raise ConfigError(join(path, key), "required key is missing")


def join(path: str, key) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


def read_float(raw, path: str, *, low=None, high=None, low_open=True, high_open=True,
               unit: str = "") -> float:
    """A finite real number within (low, high) (open or closed ends as given)."""
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        try:
            value = float(str(raw)) if isinstance(raw, str) else None
        except ValueError:
            value = None
        if value is None:
            raise ConfigError(path, f"expected a number{_range_text(low, high, low_open, high_open, unit)}, got {raw!r}")
    else:
        value = float(raw)
    bad = not math.isfinite(value)
    if low is not None:
        bad |= value <= low if low_open else value < low
    if high is not None:
        bad |= value >= high if high_open else value > high
    if bad:
        raise ConfigError(path, f"{value!r} is out of range; allowed{_range_text(low, high, low_open, high_open, unit)}")
    return value


def _range_text(low, high, low_open, high_open, unit) -> str:
    u = f" {unit}" if unit else ""
    if low is None and high is None:
        return f" (finite{u})"
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return f" in {'(' if low_open or low is None else '['}{lo}, {hi}{')' if high_open or high is None else ']'}{u}"


def read_int(raw, path: str, *, low=None, high=None) -> int:
    if isinstance(raw, bool) or not isinstance(raw, int):
        if isinstance(raw, float) and raw.is_integer():
            raw = int(raw)
        else:
            raise ConfigError(path, f"expected an integer, got {raw!r}")
    if (low is not None and raw < low) or (high is not None and raw > high):
        lo = "-inf" if low is None else low
        hi = "inf" if high is None else high
        raise ConfigError(path, f"{raw} is out of range; allowed integers in [{lo}, {hi}]")
    return int(raw)


def read_choice(raw, path: str, choices) -> str:
    if raw not in choices:
        close = difflib.get_close_matches(str(raw), list(choices), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ConfigError(path, f"{raw!r} is not one of {', '.join(choices)}{hint}")
    return raw


def read_bool(raw, path: str) -> bool:
    if not isinstance(raw, bool):
        raise ConfigError(path, f"expected true or false, got {raw!r}")
    return raw


def read_one_of(raw, path: str, allowed, hint: str) -> tuple[str, object]:
    """A mapping with exactly one key from `allowed` (e.g. sweep.load: reduced | newton);
    returns (key, value).  `hint` describes the choices for the error message."""
    check_keys(raw, path, allowed)
    if len(raw) != 1:
        raise ConfigError(path, f"give exactly one of {hint}")
    (kind, value), = raw.items()
    return kind, value


def read_values(raw, path: str, **bounds) -> np.ndarray:
    """A list of numbers, or {start, stop, num, spacing: linear|log}."""
    if isinstance(raw, Mapping):
        check_keys(raw, path, {"start", "stop", "num", "spacing"}, required=("start", "stop", "num"))
        start = read_float(raw["start"], join(path, "start"), **bounds)
        stop = read_float(raw["stop"], join(path, "stop"), **bounds)
        num = read_int(raw["num"], join(path, "num"), low=1, high=10_000_000)
        spacing = read_choice(raw.get("spacing", "linear"), join(path, "spacing"), ("linear", "log"))
        if spacing == "log":
            if start <= 0 or stop <= 0:
                raise ConfigError(join(path, "spacing"), "log spacing needs start and stop > 0")
            return np.geomspace(start, stop, num)
        return np.linspace(start, stop, num)
    if isinstance(raw, (int, float)) and not isinstance(raw, bool):
        raw = [raw]
    if not isinstance(raw, list) or not raw:
        raise ConfigError(path, "expected a non-empty list of numbers or {start, stop, num}")
    return np.array([read_float(v, join(path, i), **bounds) for i, v in enumerate(raw)])


def noise_to_K(kind: str, values: np.ndarray, barrier, m: float, tau_L: float) -> np.ndarray:
    """K (m^2/s^3) per grid row from the `sweep.noise` values of one kind: `K` as given,
    `inv_K` inverted, `barrier_over_kT` the K at which barrier / kT_eff equals the value,
    kT_eff = m K tau_L / 2 (NOTES.md).  `barrier()` returns the rows' barriers (J); it is
    called for that kind only.  Shared by every system's grid."""
    if kind == "K":
        return values
    if kind == "inv_K":
        return 1.0 / values
    return 2.0 * barrier() / (m * tau_L * values)


# ----------------------------------------------------------------------------------
# the contact system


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
        """Effective temperature m K tau_L / 2 (eq. 2, NOTES.md), J."""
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
        K = noise_to_K(self.noise_kind, v, lambda: ls.barrier_height(P_rows), self.m, self.tau_L)
        return TaskRows(np.arange(s_rows.size), P_rows, s_rows, K)

    def describe(self) -> dict:
        ls = self.landscape
        out = dict(ls.describe())
        out.update(geometry=ls.geometry, m=self.m, tau_L=self.tau_L, absorb_at=self.absorb_at,
                   time_scale=self.time_scale)
        return out


def _parse_contact_system(raw: Mapping, methods) -> ContactSetup:
    from .contact import GEOMETRIES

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
    noise_kind, noise_values = _parse_noise(sweep["noise"])
    return ContactSetup(landscape, m, tau_L, absorb_at, load_kind, tuple(values.tolist()),
                        noise_kind, tuple(noise_values.tolist()))


def _parse_noise(noise) -> tuple[str, np.ndarray]:
    kind, raw = read_one_of(noise, "sweep.noise", {"K", "inv_K", "barrier_over_kT"},
                            "'K' (m^2/s^3), 'inv_K' (s^3/m^2) or 'barrier_over_kT'")
    unit = {"K": "m^2/s^3", "inv_K": "s^3/m^2", "barrier_over_kT": ""}[kind]
    return kind, read_values(raw, f"sweep.noise.{kind}", low=0, unit=unit)


# ----------------------------------------------------------------------------------
# registries for other systems and for method sections

#: system name -> module that calls register_system(name, parser) on import
SYSTEM_MODULES: dict[str, str] = {
    "rolling": "noisecontact.systems.rolling",
    "fibrils": "noisecontact.systems.fibrils",
}
#: section name -> module that calls register_section(name, parser) on import
SECTION_MODULES: dict[str, str] = {
    "langevin": "noisecontact.langevin.options",
    "ams": "noisecontact.langevin.ams",
}

# parser(raw_config_mapping, methods) -> setup object with .grid(), .describe(), .system
_SYSTEM_PARSERS: dict[str, Callable] = {"contact": _parse_contact_system}
#: keys each system owns at the top level
_SYSTEM_KEYS: dict[str, set] = {"contact": {"contact", "particle", "absorb_at", "sweep"}}
# parser(raw_section_or_None, path) -> frozen options object
_SECTION_PARSERS: dict[str, Callable] = {}

CORE_KEYS = {"name", "system", "method", "seed"}


def register_system(name: str, parser: Callable, keys: set) -> None:
    _SYSTEM_PARSERS[name] = parser
    _SYSTEM_KEYS[name] = set(keys)


def register_section(name: str, parser: Callable) -> None:
    _SECTION_PARSERS[name] = parser


def _section_parser(name: str) -> Callable:
    if name not in _SECTION_PARSERS:
        importlib.import_module(SECTION_MODULES[name])
    return _SECTION_PARSERS[name]


@dataclass(frozen=True)
class Config:
    name: str
    system: str
    methods: tuple[str, ...]
    seed: int
    setup: Any  # ContactSetup for system: contact
    sections: Mapping[str, Any] = field(default_factory=dict)
    text: str = ""
    sha256: str = ""

    def section(self, name: str):
        """Options of a method section (defaults if the YAML did not give it)."""
        if name in self.sections:
            return self.sections[name]
        return _section_parser(name)(None, name)

    def grid(self) -> TaskRows:
        return self.setup.grid()


def parse_config(text: str) -> Config:
    """Parse and validate YAML text.  Raises ConfigError (an InputError) on any problem."""
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError("", f"malformed YAML{where}: {problem}") from None
    if not isinstance(raw, Mapping):
        raise ConfigError("", "the config must be a YAML mapping of keys (name, contact, particle, sweep, method, ...)")
    from .methods import get_method, known_methods

    system = raw.get("system", "contact")
    if system not in _SYSTEM_PARSERS and system in SYSTEM_MODULES:
        try:
            importlib.import_module(SYSTEM_MODULES[system])
        except ModuleNotFoundError:
            pass
    read_choice(system, "system", tuple(sorted(set(_SYSTEM_PARSERS) | set(SYSTEM_MODULES))))
    if system not in _SYSTEM_PARSERS:
        raise ConfigError("system", f"system '{system}' is not available in this version")
    allowed = CORE_KEYS | _SYSTEM_KEYS[system] | set(SECTION_MODULES) | set(_SECTION_PARSERS)
    check_keys(raw, "", allowed, required=("method",))

    name = raw.get("name", "")
    if not isinstance(name, str):
        raise ConfigError("name", f"expected a string, got {name!r}")
    seed = read_int(raw.get("seed", 0), "seed", low=0, high=2**63 - 1)

    method_raw = raw["method"]
    names = [method_raw] if isinstance(method_raw, str) else method_raw
    if not isinstance(names, list) or not names:
        raise ConfigError("method", "expected a method name or a non-empty list of names")
    methods = []
    for i, m in enumerate(names):
        path = "method" if isinstance(method_raw, str) else f"method[{i}]"
        read_choice(m, path, known_methods())
        meth = get_method(m)
        if system not in meth.systems:
            raise ConfigError(path, f"method '{m}' does not apply to system '{system}' (it serves: {', '.join(meth.systems)})")
        if m in methods:
            raise ConfigError(path, f"method '{m}' is listed twice")
        methods.append(m)

    setup = _SYSTEM_PARSERS[system](raw, tuple(methods))
    sections = {}
    for key in set(SECTION_MODULES) | set(_SECTION_PARSERS):
        if key in raw:
            sections[key] = _section_parser(key)(raw[key], key)
    return Config(name=name, system=system, methods=tuple(methods), seed=seed, setup=setup,
                  sections=sections, text=text, sha256=hashlib.sha256(text.encode()).hexdigest())


def load_config(path) -> Config:
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise ConfigError("", f"cannot read config {path}: {exc.strerror}") from None
    return parse_config(text)
