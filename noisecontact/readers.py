"""Validated readers for config values (bottom layer: every section parser uses them).

Each reader checks one value and raises `ConfigError` naming its key path and the
allowed range.  `load_yaml` reads the config text itself, refusing a key given twice
(plain `yaml.safe_load` silently keeps the last one).
"""
from __future__ import annotations

import csv
import difflib
import io
import math
import re
import reprlib
from typing import Mapping

import numpy as np

import yaml

from .errors import ConfigError, InputError
from .rows import MAX_GRID_ROWS

_MERGE_TAG = "tag:yaml.org,2002:merge"

#: a config is a few kB; anything beyond this is not one (and bounds parse time and memory)
MAX_CONFIG_BYTES = 1_000_000
#: nodes of the YAML graph with every alias expanded (a "billion laughs" document of 600 bytes
#: expands to 10^9); the largest shipped config has ~150
MAX_YAML_NODES = 100_000
#: nesting depth of mappings and lists (the composer recurses; configs need 4)
MAX_YAML_DEPTH = 50
#: characters of a value quoted in a message
MAX_REPR = 80

_SHORT = reprlib.Repr()
_SHORT.maxstring = _SHORT.maxother = MAX_REPR
_SHORT.maxlist = _SHORT.maxtuple = _SHORT.maxdict = _SHORT.maxset = 8
_SHORT.maxlevel = 3


def short_repr(value, limit: int = MAX_REPR) -> str:
    """repr(value) cut to about `limit` characters (never builds the repr of a huge value):
    every message that quotes a user's value goes through this."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        return f"an integer of ~{int(value.bit_length() * 0.30103)} digits"
    text = _SHORT.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def clip(text: str, limit: int = MAX_REPR) -> str:
    """A plain string cut to `limit` characters (for text quoted from the input)."""
    text = str(text)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def describe_value(raw) -> str:
    """'the string '0.3'' / 'a list' / '5': what the user gave, for 'expected X, got ...'."""
    if isinstance(raw, str):
        return f"the string {short_repr(raw)}"
    if isinstance(raw, bool) or raw is None or isinstance(raw, (int, float)):
        return short_repr(raw)
    kind = {dict: "a mapping", list: "a list"}.get(type(raw), type(raw).__name__)
    return f"{kind} {short_repr(raw)}"


class ConfigLoader(yaml.SafeLoader):
    """SafeLoader that also reads the YAML 1.2 float forms `1e-9` and `1.0e6` as floats (YAML 1.1,
    and so plain PyYAML, wants a dot and a signed exponent and returns these as strings).  A quoted
    '1e-9' stays a string, which the readers refuse where a number is expected."""


ConfigLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$"),
    list("-+.0123456789"))


def _refuse_duplicate_keys(node, path: str) -> None:
    """ConfigError naming the key path and both lines if a mapping gives a key twice."""
    if isinstance(node, yaml.MappingNode):
        seen: dict = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == _MERGE_TAG:
                continue
            key = (key_node.tag, key_node.value)
            where = join(path, clip(key_node.value))
            if key in seen:
                raise ConfigError(where, f"given twice (lines {seen[key] + 1} and {key_node.start_mark.line + 1}); "
                                         "keep one")
            seen[key] = key_node.start_mark.line
            _refuse_duplicate_keys(value_node, where)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _refuse_duplicate_keys(item, join(path, i))


def _bound_graph(root) -> None:
    """ConfigError if the composed YAML graph, with aliases expanded, has more than
    MAX_YAML_NODES nodes, nests deeper than MAX_YAML_DEPTH or refers to itself.  Runs on the
    node graph (shared by aliases, so small) before anything is constructed or walked."""
    size: dict[int, int] = {}
    active: set[int] = set()

    def count(node, depth) -> int:
        key = id(node)
        if key in size:
            return size[key]
        if depth > MAX_YAML_DEPTH:
            raise ConfigError("", f"YAML nested deeper than {MAX_YAML_DEPTH} levels (line "
                                  f"{node.start_mark.line + 1}); a config needs a handful")
        if key in active:
            raise ConfigError("", f"YAML alias refers to itself (line {node.start_mark.line + 1})")
        active.add(key)
        n = 1
        if isinstance(node, yaml.SequenceNode):
            children = node.value
        elif isinstance(node, yaml.MappingNode):
            children = [c for pair in node.value for c in pair]
        else:
            children = ()
        for child in children:
            n += count(child, depth + 1)
            if n > MAX_YAML_NODES:
                raise ConfigError("", f"YAML expands to more than {MAX_YAML_NODES} values (aliases "
                                      "included); a config needs a few hundred")
        active.discard(key)
        size[key] = n
        return n

    count(root, 0)


def _bound_depth(text: str) -> None:
    """ConfigError if mappings/lists nest deeper than MAX_YAML_DEPTH: checked on the event stream
    (the parser is iterative) before the recursive composer could hit Python's recursion limit."""
    depth = 0
    for event in yaml.parse(text, Loader=ConfigLoader):
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                raise ConfigError("", f"YAML nested deeper than {MAX_YAML_DEPTH} levels (line "
                                      f"{event.start_mark.line + 1}); a config needs a handful")
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1


def decode_config(data: bytes, source: str = "config") -> str:
    """The text of a config file: UTF-8 (a BOM is allowed), at most MAX_CONFIG_BYTES;
    ConfigError (one line) for anything else."""
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigError("", f"{source}: larger than {MAX_CONFIG_BYTES} bytes, the limit for a config")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ConfigError("", f"{source}: UTF-16 text; save the config as UTF-8")
    if b"\x00" in data:
        raise ConfigError("", f"{source}: a binary file, not a YAML config")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ConfigError("", f"{source}: not UTF-8 text (byte 0x{data[exc.start]:02x} on line {line}); "
                              "save the config as UTF-8") from None


def read_table_text(path) -> str:
    """The text of a CSV table given where an HDF5 results file is also accepted (`collapse`,
    `fit-events`): InputError (one line) for an unreadable, binary or non-UTF-8 file."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    if b"\x00" in raw[:4096]:
        raise InputError(f"{path}: a binary file, neither an HDF5 results file nor a CSV table")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not UTF-8 text, neither an HDF5 results file nor a CSV table") from None


def finite_number(text: str, where: str) -> float:
    """float(text) for a number quoted from the input (a table cell, a --fix value):
    InputError "<where> '<text>' is not a number" / "... is not finite" (text clipped)."""
    try:
        x = float(text)
    except ValueError:
        raise InputError(f"{where} {clip(text)!r} is not a number") from None
    if not math.isfinite(x):
        raise InputError(f"{where} {clip(text)!r} is not finite")
    return x


def read_csv_table(path, expected: str):
    """A CSV table (`collapse`, `fit-events`) -> (header, body rows, their line numbers):
    blank lines and lines starting with '#' skipped, the delimiter the most frequent of
    comma, semicolon and tab in the header row (comma if none).  InputError (one line) for
    an unreadable or empty table (`expected` says what it should hold) and for a column
    named twice in the header."""
    text = read_table_text(path)
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"{path}: empty table (expected {expected})")
    first = lines[0][1]
    delim = max((",", ";", "\t"), key=first.count)
    rows = list(csv.reader(io.StringIO("\n".join(ln for _, ln in lines)), delimiter=delim))
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise InputError(f"{path}: column '{dup}' appears twice in the header")
    return header, rows[1:], [ln for ln, _ in lines[1:]]


def split_fix_item(item: str, allowed) -> tuple[str, str]:
    """One `--fix NAME=VALUE` item of `collapse` or `fit-events` -> (name, value text);
    InputError (one line) unless NAME is one of `allowed`."""
    if "=" not in item:
        raise InputError(f"--fix {item!r}: expected NAME=VALUE with NAME one of {', '.join(allowed)}")
    name, value = (s.strip() for s in item.split("=", 1))
    if name not in allowed:
        raise InputError(f"--fix {item!r}: unknown parameter {name!r}; allowed: {', '.join(allowed)}")
    return name, value


def load_yaml(text: str):
    """The data of one YAML document (safe types plus YAML 1.2 floats, see ConfigLoader).
    ConfigError on malformed YAML (with its line and column), on a key given twice in one
    mapping (with both lines), and on a document beyond the bounds above (size, alias
    expansion, depth), checked before anything is built."""
    if len(text) > MAX_CONFIG_BYTES:
        raise ConfigError("", f"{len(text)} characters; a config is at most {MAX_CONFIG_BYTES}")
    loader = ConfigLoader(text)
    try:
        try:
            _bound_depth(text)
            node = loader.get_single_node()
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise ConfigError("", f"malformed YAML{where}: {clip(problem)}") from None
        except RecursionError:
            raise ConfigError("", f"YAML nested deeper than {MAX_YAML_DEPTH} levels; "
                                  "a config needs a handful") from None
        if node is None:
            return None
        _bound_graph(node)
        _refuse_duplicate_keys(node, "")
        try:
            return loader.construct_document(node)
        except yaml.YAMLError as exc:
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise ConfigError("", f"malformed YAML: {clip(problem)}") from None
    finally:
        loader.dispose()


def check_keys(raw: Mapping, path: str, allowed, required=()) -> None:
    if not isinstance(raw, Mapping):
        raise ConfigError(path, f"expected a mapping with keys {sorted(allowed)}, got {type(raw).__name__}")
    for key in raw:
        if key not in allowed:
            close = difflib.get_close_matches(clip(key), [str(a) for a in allowed], n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else f" (allowed: {', '.join(sorted(map(str, allowed)))})"
            raise ConfigError(join(path, key if isinstance(key, int) else clip(key)), f"unknown key{hint}")
    for key in required:
        if key not in raw:
            raise ConfigError(join(path, key), "required key is missing")


def join(path: str, key) -> str:
    if isinstance(key, int):
        return f"{path}[{short_repr(key)}]"
    return f"{path}.{key}" if path else str(key)


def read_float(raw, path: str, *, low=None, high=None, low_open=True, high_open=True,
               unit: str = "") -> float:
    """A finite real number within (low, high) (open or closed ends as given).  A string is
    refused even if it spells a number ('0.3' is quoted, so the user meant something else)."""
    rng = _range_text(low, high, low_open, high_open, unit)
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        hint = " (write numbers without quotes)" if isinstance(raw, str) and _spells_number(raw) else ""
        raise ConfigError(path, f"expected a number{rng}, got {describe_value(raw)}{hint}")
    try:
        value = float(raw)
    except OverflowError:  # an integer beyond the float range
        value = math.inf if raw > 0 else -math.inf
    bad = not math.isfinite(value)
    if low is not None:
        bad |= value <= low if low_open else value < low
    if high is not None:
        bad |= value >= high if high_open else value > high
    if bad:
        shown = short_repr(value) if math.isfinite(value) or not isinstance(raw, int) else "an integer this large"
        raise ConfigError(path, f"{shown} is out of range; allowed{rng}")
    return value


def _spells_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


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
            hint = " (write numbers without quotes)" if isinstance(raw, str) and _spells_number(raw) else ""
            raise ConfigError(path, f"expected an integer, got {describe_value(raw)}{hint}")
    if (low is not None and raw < low) or (high is not None and raw > high):
        lo = "-inf" if low is None else low
        hi = "inf" if high is None else high
        raise ConfigError(path, f"{short_repr(raw)} is out of range; allowed integers in [{lo}, {hi}]")
    return int(raw)


def read_choice(raw, path: str, choices) -> str:
    if raw not in choices:
        close = difflib.get_close_matches(raw, list(choices), n=1) if isinstance(raw, str) else []
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ConfigError(path, f"{short_repr(raw)} is not one of {', '.join(choices)}{hint}")
    return raw


def read_bool(raw, path: str) -> bool:
    if not isinstance(raw, bool):
        raise ConfigError(path, f"expected true or false, got {describe_value(raw)}")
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
