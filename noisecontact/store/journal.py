"""Crash-safe journal of committed work units: `<out>.partial.d/`.

HDF5 is not safe against `kill -9` in the middle of a metadata write (the file can
become unreadable), so a running sweep never keeps its results in HDF5.  Instead every
finished work unit is one small, self-checking record file:

    <out>.partial.d/
        header.json                       what sweep this is (config hash, seed, versions,
                                          shard and the rows it owns); written once, atomically
        units/<method>.<first row>.<sha256[:20]>.npz
                                          one committed work unit: row indices, columns,
                                          ragged rows, warnings

A record is written to a temporary name, flushed and fsync'd, then renamed to its final
name (which carries the sha256 of its bytes) and the directory is fsync'd.  So at any
moment a record file either does not exist under its final name or is complete; a
`kill -9` can at worst leave a `.tmp-*` file, which `--resume` deletes.  On resume every
record is re-verified (sha256 of its bytes against its name, zip CRCs, its config hash,
rows inside the grid/shard, no row twice); a record that fails is moved aside as
`*.corrupt`, reported on stderr, and its rows are recomputed: never silently reused.

The final HDF5 file is assembled from the records only at the end (store.layout.write_results),
fsync'd and renamed atomically; the journal is removed after that.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import uuid
import zipfile
from pathlib import Path

import numpy as np

from ..errors import InputError

JOURNAL_VERSION = 1
HEADER = "header.json"
UNITS = "units"


def fsync_dir(path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write `data` to `path` so that `path` never exists half-written.  On failure (a full
    disk: OSError with errno ENOSPC and filename = `path`) nothing is left behind."""
    path = Path(path)
    tmp = path.with_name(f".tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}-{path.name}")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        try:
            view = memoryview(data)
            while view:
                n = os.write(fd, view)
                view = view[n:]
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except OSError as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise OSError(exc.errno, exc.strerror, str(path)) from exc
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    fsync_dir(path.parent)


class CorruptRecord(Exception):
    pass


class Journal:
    """The directory of committed work units of one (shard of a) sweep."""

    def __init__(self, root: Path):
        self.root = Path(root)
        self.units = self.root / UNITS

    @staticmethod
    def looks_like(root) -> bool:
        """Whether `root` is a journal this code wrote (a directory holding header.json and
        nothing but units/, lock and temporaries): only those are ever deleted."""
        root = Path(root)
        if not root.is_dir() or root.is_symlink() or not (root / HEADER).is_file():
            return False
        return all(p.name in (HEADER, UNITS, "lock") or p.name.startswith(".tmp-") for p in root.iterdir())

    # --------------------------------------------------------------------------
    @staticmethod
    def create(root: Path, header: dict) -> "Journal":
        root = Path(root)
        tmp = root.with_name(f".tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}-{root.name}")
        import shutil

        try:
            (tmp / UNITS).mkdir(parents=True)
            atomic_write_bytes(tmp / HEADER, json.dumps(header, indent=1, sort_keys=True).encode())
            fsync_dir(tmp / UNITS)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)  # e.g. a full disk: leave nothing behind
            raise
        try:
            os.replace(tmp, root)  # the journal appears complete with its header, or not at all
        except OSError:
            shutil.rmtree(tmp, ignore_errors=True)
            raise InputError(f"{root}: another sweep created this journal at the same moment; "
                             "run one sweep per output file") from None
        fsync_dir(root.parent)
        return Journal(root)

    def lock(self):
        """Hold an exclusive lock for this process's lifetime (released by the kernel on
        any exit, kill -9 included): two sweeps never write one journal."""
        import fcntl

        fd = os.open(self.root / "lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            import errno

            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                return fd  # a filesystem without locks (some NFS mounts): carry on unlocked
            try:
                owner = os.pread(fd, 200, 0).decode(errors="replace").strip()
            finally:
                os.close(fd)
            raise InputError(f"{self.root}: another sweep ({owner or 'unknown process'}) is writing this journal; "
                             "wait for it or stop it first") from None
        import socket

        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}".encode(), 0)
        return fd

    def header(self) -> dict:
        path = self.root / HEADER
        try:
            header = json.loads(path.read_bytes())
        except FileNotFoundError:
            raise InputError(f"{self.root}: not a sweep journal (no {HEADER}); remove it or pass --overwrite") from None
        except (OSError, ValueError) as exc:
            why = str(exc).splitlines()[0][:80] if str(exc) else type(exc).__name__
            raise InputError(f"{path}: unreadable journal header ({why}); pass --overwrite to start over") from None
        if not isinstance(header, dict):
            raise InputError(f"{path}: unreadable journal header (a JSON {type(header).__name__}, not an object); "
                             "pass --overwrite to start over")
        return header

    # --------------------------------------------------------------------------
    def write(self, method: str, index: np.ndarray, result, config_sha256: str) -> Path:
        """Commit one work unit durably.  Returns the record path."""
        index = np.asarray(index, dtype=np.int64)
        arrays: dict[str, np.ndarray] = {"index": index}
        columns = []
        for name, values in result.columns.items():
            values = np.asarray(values)
            if values.dtype.kind == "U":
                values = values.astype("S")
            if values.dtype.kind == "O":
                raise TypeError(f"method {method}: column {name} has object dtype; use numbers or bytes")
            if values.shape != index.shape:
                raise ValueError(f"method {method}: column {name} has shape {values.shape}, rows {index.shape}")
            arrays[f"c.{name}"] = values
            columns.append(name)
        ragged = {}
        for rname, per_row in result.ragged.items():
            rows = []
            for row, arr in zip(index.tolist(), per_row):
                if arr is None:
                    continue
                arrays[f"r.{rname}.{row}"] = np.asarray(arr)
                rows.append(row)
            ragged[rname] = rows
        meta = {"method": method, "config_sha256": config_sha256, "columns": columns,
                "ragged": ragged, "warnings": [str(w) for w in result.warnings]}
        arrays["meta"] = np.frombuffer(json.dumps(meta, sort_keys=True).encode(), dtype=np.uint8)
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        data = buf.getvalue()
        digest = hashlib.sha256(data).hexdigest()[:20]
        first = int(index.min()) if index.size else 0
        path = self.units / f"{method}.{first:09d}.{digest}.npz"
        atomic_write_bytes(path, data)
        return path

    # --------------------------------------------------------------------------
    def clean_temporaries(self) -> int:
        n = 0
        for p in list(self.units.glob(".tmp-*")) + list(self.root.glob(".tmp-*")):
            p.unlink(missing_ok=True)
            n += 1
        return n

    def record_paths(self) -> list[Path]:
        return sorted(p for p in self.units.glob("*.npz") if not p.name.startswith("."))

    @staticmethod
    def load(path: Path, config_sha256: str, lazy: bool = True):
        """Open and verify one record.  Returns (meta, npz).  Raises CorruptRecord."""
        path = Path(path)
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise CorruptRecord(f"unreadable ({exc})") from None
        parts = path.name.split(".")
        if len(parts) != 4 or hashlib.sha256(data).hexdigest()[:20] != parts[2]:
            raise CorruptRecord("checksum mismatch (truncated or modified)")
        try:
            npz = np.load(io.BytesIO(data), allow_pickle=False)
            meta = json.loads(npz["meta"].tobytes())
            index = npz["index"]
            # read every member once: zipfile verifies each member's CRC
            if not lazy:
                for k in npz.files:
                    npz[k]
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
            raise CorruptRecord(f"unreadable record ({type(exc).__name__}: {exc})") from None
        if meta.get("config_sha256") != config_sha256:
            raise CorruptRecord("belongs to a different config")
        if meta.get("method") != parts[0]:
            raise CorruptRecord("method does not match its name")
        if index.dtype != np.int64 or index.ndim != 1:
            raise CorruptRecord("bad row index")
        return meta, npz

    def checked_records(self, config_sha256: str, methods, n_rows: int):
        """Every record file, verified (`load`) and checked against its sweep: its method one
        of `methods`, its rows in [0, n_rows).  Yields (path, meta, npz, index, None), or
        (path, None, None, None, CorruptRecord) for a record that fails.  The one reading of
        a journal's records: the writer's resume (store/writer.py) and `journal_summary`."""
        for path in self.record_paths():
            try:
                meta, npz = self.load(path, config_sha256)
                method = meta["method"]
                if method not in methods:
                    raise CorruptRecord(f"unknown method {method!r}")
                index = npz["index"]
                if index.size and (index.min() < 0 or index.max() >= n_rows):
                    raise CorruptRecord("rows outside the grid")
            except CorruptRecord as exc:
                yield path, None, None, None, exc
                continue
            yield path, meta, npz, index, None

    def quarantine(self, path: Path) -> Path:
        bad = path.with_name(path.name + ".corrupt")
        os.replace(path, bad)
        fsync_dir(path.parent)
        return bad
