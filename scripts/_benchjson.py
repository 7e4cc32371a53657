"""What every scripts/bench_*.py records beside the Markdown it prints.

A benchmark builds its tables as `Table` objects, prints them with `Table.markdown()`
and hands them to `BenchRecord.write()`, which stores the raw numbers together with the
machine (CPU model, cores, Python/numpy/numba versions), the load average at the start
and at the end, and the date.  `scripts/make_benchmark_docs.py` renders
docs/benchmarks.md from these JSON files with the same `Table.markdown()`, so the page
and the terminal show the same table.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DIR = ROOT / "docs" / "benchmarks"


def default_json_path(script_file: str) -> Path:
    """docs/benchmarks/<script stem>.json."""
    return DEFAULT_DIR / f"{Path(script_file).stem}.json"


def add_json_option(ap: argparse.ArgumentParser, script_file: str) -> None:
    ap.add_argument("--json", metavar="PATH", type=Path, default=default_json_path(script_file),
                    help="write the tables, machine facts and load here as JSON "
                         "(default: docs/benchmarks/<script>.json)")


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _version(module: str) -> str | None:
    try:
        mod = __import__(module)
    except ImportError:
        return None
    return getattr(mod, "__version__", None)


def machine_facts() -> dict:
    try:
        affinity = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        affinity = None
    return {
        "cpu_model": _cpu_model(),
        "cores": os.cpu_count(),
        "cores_available": affinity,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": _version("numpy"),
        "scipy": _version("scipy"),
        "numba": _version("numba"),
        "noisecontact": _version("noisecontact"),
    }


def _loadavg() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):
        return None


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _jsonable(v):
    """Numbers as plain floats/ints (NaN and inf as None), numpy scalars unwrapped."""
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):
        v = v.item()
    if isinstance(v, bool) or v is None or isinstance(v, (int, str)):
        return v
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, Path):
        return str(v)
    return str(v)


def format_cell(value, spec: str) -> str:
    """One table cell: `spec` is a format spec (".3g", "+.2%", ...) or "" for str()."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, str) or not spec:
        return str(value)
    return format(value, spec)


class Table:
    """A Markdown table with raw values kept for JSON.

    `columns` are the header cells; `formats` one format spec per column ("" = str);
    `align` one of "l"/"r" per column (default: right for numeric formats)."""

    def __init__(self, title: str, columns, formats=None, align=None, notes=None):
        self.title = title
        self.columns = list(columns)
        self.formats = list(formats) if formats is not None else [""] * len(self.columns)
        if align is None:
            align = ["r" if f else "l" for f in self.formats]
        self.align = list(align)
        self.rows: list[list] = []
        self.notes = list(notes or [])
        if not (len(self.formats) == len(self.align) == len(self.columns)):
            raise ValueError("columns, formats and align must have the same length")

    def add(self, *values):
        if len(values) != len(self.columns):
            raise ValueError(f"{self.title}: row has {len(values)} values for {len(self.columns)} columns")
        self.rows.append([_jsonable(v) for v in values])
        return self

    def header(self) -> str:
        sep = ["---:" if a == "r" else "---" for a in self.align]
        return "| " + " | ".join(self.columns) + " |\n|" + "|".join(sep) + "|"

    def row_markdown(self, row) -> str:
        return "| " + " | ".join(format_cell(v, f) for v, f in zip(row, self.formats)) + " |"

    def markdown(self) -> str:
        return "\n".join([self.header()] + [self.row_markdown(r) for r in self.rows])

    def to_json(self) -> dict:
        return {"title": self.title, "columns": self.columns, "formats": self.formats,
                "align": self.align, "rows": self.rows, "notes": self.notes}

    @classmethod
    def from_json(cls, d: dict) -> "Table":
        t = cls(d["title"], d["columns"], d.get("formats"), d.get("align"), d.get("notes"))
        t.rows = [list(r) for r in d["rows"]]
        return t


class BenchRecord:
    """Start it first thing in main() (records the start load and date), then `write`."""

    def __init__(self, script_file: str, args: argparse.Namespace | None = None, description: str = ""):
        self.name = Path(script_file).stem
        self.args = args
        self.description = description
        self.started = _now()
        self.load_start = _loadavg()
        self._t0 = time.perf_counter()
        self.argv = sys.argv[1:]

    def write(self, path: Path | str, tables, facts: dict | None = None, notes=None) -> Path:
        path = Path(path)
        options = {k: v for k, v in vars(self.args).items() if k != "json"} if self.args is not None else {}
        record = {
            "benchmark": self.name,
            "description": self.description.strip(),
            "command": " ".join(["python", f"scripts/{self.name}.py", *self.argv]),
            "options": _jsonable(options),
            "date": self.started,
            "finished": _now(),
            "wall_s": round(time.perf_counter() - self._t0, 2),
            "load": {"start": self.load_start, "end": _loadavg(),
                     "note": "os.getloadavg(): 1, 5 and 15 minute load averages"},
            "machine": machine_facts(),
            "tables": [t.to_json() for t in tables],
            "facts": _jsonable(facts or {}),
            "notes": list(notes or []),
        }
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
        os.replace(tmp, path)
        print(f"\n(json written to {path})")
        return path
