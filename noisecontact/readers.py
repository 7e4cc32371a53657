"""Validated readers for config values (bottom layer: every section parser uses them).

Each reader checks one value and raises `ConfigError` naming its key path and the
allowed range.  `load_yaml` reads the config text itself, refusing a key given twice
(plain `yaml.safe_load` silently keeps the last one).
"""
from __future__ import annotations

import difflib
import math
from typing import Mapping

import numpy as np

import yaml

from .errors import ConfigError
from .rows import MAX_GRID_ROWS

_MERGE_TAG = "tag:yaml.org,2002:merge"


def _refuse_duplicate_keys(node, path: str) -> None:
    """ConfigError naming the key path and both lines if a mapping gives a key twice."""
    if isinstance(node, yaml.MappingNode):
        seen: dict = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == _MERGE_TAG:
                continue
            key = (key_node.tag, key_node.value)
            where = join(path, key_node.value)
            if key in seen:
                raise ConfigError(where, f"given twice (lines {seen[key] + 1} and {key_node.start_mark.line + 1}); "
                                         "keep one")
            seen[key] = key_node.start_mark.line
            _refuse_duplicate_keys(value_node, where)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _refuse_duplicate_keys(item, join(path, i))


def load_yaml(text: str):
    """The data of one YAML document (safe types only).  ConfigError on malformed YAML (with
    its line and column) and on a key given twice in one mapping (with both lines)."""
    loader = yaml.SafeLoader(text)
    try:
        try:
            node = loader.get_single_node()
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise ConfigError("", f"malformed YAML{where}: {problem}") from None
        if node is None:
            return None
        _refuse_duplicate_keys(node, "")
        try:
            return loader.construct_document(node)
        except yaml.YAMLError as exc:
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise ConfigError("", f"malformed YAML: {problem}") from None
    finally:
        loader.dispose()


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
        num = read_int(raw["num"], join(path, "num"), low=1, high=MAX_GRID_ROWS)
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
    kT_eff = m K tau_L / 2 (docs/physics.md, "Noise and effective temperature").  `barrier()` returns the rows' barriers (J); it is
    called for that kind only.  Shared by every system's grid."""
    if kind == "K":
        return values
    if kind == "inv_K":
        return 1.0 / values
    return 2.0 * barrier() / (m * tau_L * values)
