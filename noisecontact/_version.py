"""The package version, in a module of its own so that any layer can read it without
importing the package root (which imports nearly everything)."""
from __future__ import annotations

import functools
import hashlib
from pathlib import Path

__version__ = "0.1.0"


@functools.lru_cache(maxsize=1)
def source_sha256() -> str:
    """sha256 of the package's Python sources (relative path and bytes of every ``*.py``,
    in sorted order): which code wrote a file, when the version string alone cannot tell
    two builds apart (it stays the same between releases).  Read once per process (~150
    files, a few ms); an installed wheel hashes the same files as the tree it came from."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def build_label(attrs) -> str:
    """'version 0.1.0, source 3c39bd5fdd3e': which build wrote a journal header or a file's
    attributes (any mapping with `.get`), for messages; files written before the source hash
    was stored name the version only."""
    version, source = attrs.get("noisecontact_version"), attrs.get("noisecontact_source_sha256")
    return f"version {version}, source {str(source)[:12]}" if source else f"version {version}"
