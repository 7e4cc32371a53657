"""YAML -> validated, frozen config.  Every error names its key path and the allowed range.

Layout (docs/config.md documents every key):

    name, system, method, seed           core keys
    contact, particle, absorb_at, sweep  the contact system (system: contact, the default)
    <section>                            method options (e.g. `langevin:`), parsed by the
                                         module that owns the section

Systems and sections are listed in the tables SYSTEMS and SECTIONS below; methods in
methods/table.py.  Parsing is strict: unknown keys are errors with a did-you-mean
suggestion.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from .errors import ConfigError
from .methods.table import NOT_OFFERED, get_method, known_methods
from .readers import MAX_CONFIG_BYTES, check_keys, decode_config, describe_value, load_yaml, read_choice, read_int
from .rows import TaskRows

# ----------------------------------------------------------------------------------
# the tables: systems and method sections, listed here and imported lazily (a sweep
# imports only what its config names)


def _contact_system():
    from .systems.contact import CONTACT_KEYS
    from .systems.ramp import parse_contact_protocol  # clamp (systems/contact.py) or ramp
    return parse_contact_protocol, CONTACT_KEYS


def _rolling_system():
    from .systems.rolling import ROLLING_KEYS, parse_rolling
    return parse_rolling, ROLLING_KEYS


def _fibrils_system():
    from .systems.fibrils import FIBRILS_KEYS, parse_fibrils
    return parse_fibrils, FIBRILS_KEYS


#: system name -> loader of (parser(raw mapping, methods) -> setup, top-level keys it owns).
#: A setup has .grid(), .describe() and .system.
SYSTEMS: dict[str, Callable[[], tuple[Callable, frozenset]]] = {
    "contact": _contact_system,
    "rolling": _rolling_system,
    "fibrils": _fibrils_system,
}


def _langevin_section():
    from .langevin.options import parse_langevin
    return parse_langevin


def _ams_section():
    from .langevin.ams import parse_ams
    return parse_ams


def _turnover_section():
    from .methods.underdamped import parse_turnover
    return parse_turnover


#: method-section name -> loader of its parser(raw section or None, path) -> frozen options
SECTIONS: dict[str, Callable[[], Callable]] = {
    "langevin": _langevin_section,
    "ams": _ams_section,
    "turnover": _turnover_section,
}

CORE_KEYS = {"name", "system", "method", "seed", "protocol"}
#: load protocols (top-level `protocol:`): clamp = a constant load per row (the default),
#: ramp = the load moves toward Pc at a constant loading rate (systems/ramp.py, docs/ramps.md)
PROTOCOLS = ("clamp", "ramp")
#: what an error about a method's protocol suggests
PROTOCOL_HINTS = {"clamp": "; under a constant load use the rate methods (mfpt, kramers, langevin, ...)",
                  "ramp": "; under a ramp use ramp_exact or langevin (docs/ramps.md)"}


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
        return SECTIONS[name]()(None, name)

    def grid(self) -> TaskRows:
        return self.setup.grid()


def parse_config(text: str) -> Config:
    """Parse and validate YAML text.  Raises ConfigError (an InputError) on any problem."""
    raw = load_yaml(text)
    if raw is None:
        raise ConfigError("", "the config is empty; it is a YAML mapping of keys (name, contact, particle, "
                              "sweep, method, ...): see configs/quickstart.yaml")
    if not isinstance(raw, Mapping):
        raise ConfigError("", f"the config must be a YAML mapping of keys (name, contact, particle, sweep, "
                              f"method, ...), got {describe_value(raw)}")
    system = raw.get("system", "contact")
    read_choice(system, "system", tuple(sorted(SYSTEMS)))
    parse_system, system_keys = SYSTEMS[system]()
    allowed = CORE_KEYS | system_keys | set(SECTIONS)
    check_keys(raw, "", allowed, required=("method",))

    name = raw.get("name", "")
    if not isinstance(name, str):
        raise ConfigError("name", f"expected a string, got {describe_value(name)}")
    seed = read_int(raw.get("seed", 0), "seed", low=0, high=2**63 - 1)

    protocol = read_choice(raw.get("protocol", "clamp"), "protocol", PROTOCOLS)
    if protocol != "clamp" and system != "contact":
        raise ConfigError("protocol", f"protocol: {protocol} applies to system: contact only, not {system!r}")
    method_raw = raw["method"]
    names = [method_raw] if isinstance(method_raw, str) else method_raw
    if not isinstance(names, list) or not names:
        raise ConfigError("method", "expected a method name or a non-empty list of names")
    methods = []
    for i, m in enumerate(names):
        path = "method" if isinstance(method_raw, str) else f"method[{i}]"
        if isinstance(m, str) and m in NOT_OFFERED:
            raise ConfigError(path, f"'{m}' is {NOT_OFFERED[m]}")
        read_choice(m, path, known_methods())
        meth = get_method(m)
        if system not in meth.systems:
            raise ConfigError(path, f"method '{m}' does not apply to system '{system}' (it serves: {', '.join(meth.systems)})")
        if protocol not in meth.protocols:
            raise ConfigError(path, f"method '{m}' does not apply with protocol: {protocol} (it serves protocol: "
                                    f"{', '.join(meth.protocols)}){PROTOCOL_HINTS[protocol]}")
        if m in methods:
            raise ConfigError(path, f"method '{m}' is listed twice")
        methods.append(m)

    setup = parse_system(raw, tuple(methods))
    sections = {key: SECTIONS[key]()(raw[key], key) for key in SECTIONS if key in raw}
    return Config(name=name, system=system, methods=tuple(methods), seed=seed, setup=setup,
                  sections=sections, text=text, sha256=hashlib.sha256(text.encode()).hexdigest())


def load_config(path) -> Config:
    """Read and parse a config file; one-line ConfigError for a file that is not a readable UTF-8
    YAML config (a directory, binary, Latin-1 or UTF-16, larger than readers.MAX_CONFIG_BYTES)."""
    import os

    if os.path.isdir(path):
        raise ConfigError("", f"{path}: is a directory; CONFIG is a YAML file (see configs/)")
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_CONFIG_BYTES + 1)
    except OSError as exc:
        raise ConfigError("", f"cannot read config {path}: {exc.strerror}") from None
    return parse_config(decode_config(data, str(path)))
