"""Writing a sweep: commit rows crash-safely to the journal while running, assemble the
HDF5 file atomically at the end (see store/layout.py for the layout and the discipline).
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import shutil
from collections import OrderedDict
from pathlib import Path

import numpy as np

from .._version import __version__, build_label, source_sha256
from ..errors import InputError
from .journal import JOURNAL_VERSION, CorruptRecord, Journal
from .layout import (FORMAT, FORMAT_VERSION, STATUS_ERROR, MethodData, base_attrs, fill_value, grid_datasets,
                     journal_path, merge_column_dtype, partial_path, publish, string_array, write_results)


class ResultsWriter:
    """Commits the rows of one sweep (or one shard of it).  Only the parent process uses it.

    `resume=True` continues the journal of an interrupted run with the same config,
    seed, format and code version (refused otherwise, with the reason); with no journal
    it simply starts.  `shard` (anything with .index and .count, e.g. a
    `sweep.shard.ShardSpec`) with count > 1 restricts the rows owned to `rows`, and needs
    the fingerprint of the whole assignment, `assignment_sha256` (the sweep computes
    both: `sweep.run.open_writer`).  Without a shard, `rows` defaults to every row.
    """

    def __init__(self, path, config, grid, methods, *, overwrite: bool = False, resume: bool = False,
                 shard=None, rows=None, assignment_sha256: str | None = None,
                 extra_attrs: dict | None = None, notes=None):
        self.path = Path(path)
        self.partial = partial_path(self.path)
        self.journal_dir = journal_path(self.path)
        if self.path.exists() and not overwrite:
            raise InputError(f"{self.path} exists; pass --overwrite to replace it")
        self.config = config
        self.grid = grid
        self.methods = {m.name: m for m in methods}
        self.n_rows = len(grid)
        self.extra_attrs = dict(extra_attrs or {})
        self.shard = shard if shard is not None and shard.count > 1 else None
        if self.shard is not None and (rows is None or assignment_sha256 is None):
            raise ValueError("ResultsWriter: a shard needs its rows and the assignment_sha256 "
                             "(sweep.run.open_writer computes them)")
        if rows is None:
            rows = np.arange(self.n_rows)
        self.rows = np.asarray(rows, dtype=np.int64)
        self.owned = np.zeros(self.n_rows, dtype=bool)
        self.owned[self.rows] = True
        self._notes = notes if notes is not None else []  # messages for the user (stderr)
        #: every warning of the sweep so far, deduplicated, in order of arrival
        self.warnings: list[str] = []
        self._method_warnings: dict[str, list[str]] = {m: [] for m in self.methods}
        self._done = {m: np.zeros(self.n_rows, dtype=bool) for m in self.methods}
        self._records: list[tuple[str, Path, np.ndarray]] = []  # (method, path, index)
        #: method -> rows committed with status "error" (a runtime failure of that row alone)
        self.failed: dict[str, list[int]] = {m: [] for m in self.methods}
        self.n_resumed = 0
        self._mixed_build = False  # resumed from a journal that did not record its build
        self.header = {
            "journal_version": JOURNAL_VERSION,
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "noisecontact_version": __version__,
            "noisecontact_source_sha256": source_sha256(),
            "config_sha256": config.sha256,
            "seed": int(config.seed),
            "n_rows": int(self.n_rows),
            "methods": list(self.methods),
            "shard": str(self.shard) if self.shard else None,
            "shard_assignment_sha256": assignment_sha256 if self.shard else None,
            "n_owned": int(self.rows.size),
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        }
        exists = self.journal_dir.exists()
        if self.partial.exists() and not exists and resume and not overwrite:
            raise InputError(f"{self.partial} is an unfinished file without a journal (from an older noisecontact "
                             "or a crash while assembling) and cannot be resumed; pass --overwrite to start over")
        if exists and resume and not overwrite:
            self.journal = Journal(self.journal_dir)
            old_header = self.journal.header()
            self._check_header(old_header)
            # a journal from before the source hash holds rows of an unknown build: the file
            # then records none rather than this build's
            self._mixed_build = "noisecontact_source_sha256" not in old_header
            self._lock = self.journal.lock()
            self._load_journal()
            self.discard_partial()  # a half-assembled file from a kill (or a full disk) at the very end
        elif (exists or self.partial.exists()) and not overwrite:
            if exists:
                os.close(Journal(self.journal_dir).lock())  # a running sweep: say so, not "interrupted"
            raise InputError(f"{self.journal_dir if exists else self.partial} holds an interrupted run; "
                             "pass --resume to continue it or --overwrite to discard it")
        else:
            if exists:
                if not Journal.looks_like(self.journal_dir):
                    raise InputError(f"{self.journal_dir}: in the way of this sweep's journal and not a noisecontact "
                                     "journal; --overwrite never deletes it: move it away")
                os.close(Journal(self.journal_dir).lock())  # never delete a running sweep's journal
                shutil.rmtree(self.journal_dir)
            self.discard_partial()
            try:
                self.partial.parent.mkdir(parents=True, exist_ok=True)
            except (FileExistsError, NotADirectoryError):
                raise InputError(f"{self.path}: cannot create its folder {self.path.parent} "
                                 "(a file is in the way)") from None
            self.journal = Journal.create(self.journal_dir, self.header)
            self._lock = self.journal.lock()

    # ------------------------------------------------------------------------------
    def _check_header(self, old: dict) -> None:
        where = self.journal_dir
        checks = (
            ("journal_version", "journal format version"),
            ("format_version", "file format version"),
            ("noisecontact_version", "noisecontact version"),
            ("seed", "seed"),
            ("config_sha256", "config (its sha256)"),
            ("n_rows", "grid size"),
            ("methods", "methods"),
            ("shard", "shard"),
            ("shard_assignment_sha256", "shard assignment"),
            ("noisecontact_source_sha256", "noisecontact build (source sha256)"),
        )
        for key, what in checks:
            if key == "noisecontact_source_sha256" and key not in old:
                continue  # a journal from before the source hash: the version check stands alone
            if old.get(key) != self.header.get(key):
                mine, theirs = self.header.get(key), old.get(key)
                if key in ("config_sha256", "noisecontact_source_sha256"):
                    mine, theirs = str(mine)[:12], str(theirs)[:12]
                if key == "noisecontact_source_sha256":
                    # the same version string, other code: the rows done so far and the rest would
                    # come from different builds, which no single build reproduces
                    raise InputError(
                        f"cannot resume {where}: it was started by another noisecontact build ({build_label(old)}, "
                        f"now {build_label(self.header)}); finish it with that code, or pass --overwrite to "
                        "discard it and start over")
                if key == "shard_assignment_sha256":
                    # same config, N and version string: the rows' cost estimates (Method.cost,
                    # which pack the shards) differ between the code that started it and this one
                    raise InputError(
                        f"cannot resume {where}: it was written with a different shard assignment "
                        f"({str(theirs)[:12]!r}, now {str(mine)[:12]!r}): the rows are packed by the methods' "
                        f"cost estimates, which the noisecontact that started it ({build_label(old)}) "
                        f"computes differently from this one ({build_label(self.header)}); finish it with "
                        "that code, or pass "
                        "--overwrite to discard it and start over")
                raise InputError(f"cannot resume {where}: it was written with a different {what} "
                                 f"({theirs!r}, now {mine!r}); pass --overwrite to discard it and start over")

    def _load_journal(self) -> None:
        j = self.journal
        j.clean_temporaries()
        for path, meta, npz, index, exc in j.checked_records(self.config.sha256, self.methods, self.n_rows):
            if exc is None:
                method = meta["method"]
                if not self.owned[index].all():
                    exc = CorruptRecord("rows outside this shard")
                elif self._done[method][index].any() or np.unique(index).size != index.size:
                    exc = CorruptRecord("rows already committed by another record")
            if exc is not None:
                bad = j.quarantine(path)
                self._notes.append(f"discarded journal record {path.name}: {exc}; moved to {bad.name}, "
                                   "its rows are recomputed")
                continue
            self._done[method][index] = True
            self._records.append((method, path, index))
            self.n_resumed += int(index.size)
            if "c.status" in npz.files:
                self._note_failed(method, index, npz["c.status"])
            for w in meta.get("warnings", []):
                self.warn(w, method)

    # ------------------------------------------------------------------------------
    def done(self, method: str) -> np.ndarray:
        """Rows committed so far (bool over the whole grid)."""
        return self._done[method].copy()

    def todo(self, method: str) -> np.ndarray:
        """Rows this writer owns that are not committed yet (sorted)."""
        return np.flatnonzero(self.owned & ~self._done[method])

    def commit(self, method: str, index, result) -> None:
        """Commit one block of rows durably (record fsync'd, then renamed into place)."""
        index = np.asarray(index, dtype=np.int64)
        if method not in self.methods:
            raise KeyError(method)
        if not self.owned[index].all():
            raise ValueError(f"rows {index[~self.owned[index]][:5].tolist()} are not owned by this writer")
        if self._done[method][index].any():
            raise ValueError(f"rows {index[self._done[method][index]][:5].tolist()} of {method} committed twice")
        path = self.journal.write(method, index, result, self.config.sha256)
        self._done[method][index] = True
        self._records.append((method, path, index))
        if "status" in result.columns:
            self._note_failed(method, index, result.columns["status"])
        for w in result.warnings:
            self.warn(w, method)

    def _note_failed(self, method: str, index, status) -> None:
        bad = np.asarray(status).astype("S") == STATUS_ERROR
        self.failed[method].extend(int(i) for i in np.asarray(index)[bad])

    @property
    def n_failed(self) -> int:
        """(method, row) results committed with status "error"."""
        return sum(len(v) for v in self.failed.values())

    def warn(self, message: str, method: str | None = None) -> bool:
        """Record a warning once; returns True if it is new."""
        if method is not None and message not in self._method_warnings[method]:
            self._method_warnings[method].append(message)
        if message in self.warnings:
            return False
        self.warnings.append(message)
        return True

    # ------------------------------------------------------------------------------
    def _assemble(self, tmp: Path) -> None:
        pieces: dict[str, dict[str, list]] = {m: {} for m in self.methods}
        ragged_rows: dict[tuple, list] = {}
        ragged_where: dict[tuple, Path] = {}
        for method, path, index in self._records:
            with np.load(path, allow_pickle=False) as npz:
                meta = json.loads(npz["meta"].tobytes())
                for name in meta["columns"]:
                    pieces[method].setdefault(name, []).append((index, npz[f"c.{name}"]))
                for rname, rows in meta["ragged"].items():
                    ragged_rows.setdefault((rname, method), []).extend(rows)
                    for row in rows:
                        ragged_where[(rname, method, int(row))] = path
        methods = []
        for name, m in self.methods.items():
            cols = {}
            for col, parts in pieces[name].items():
                dtype = merge_column_dtype([v.dtype for _, v in parts], f"{name}.{col}")
                full = np.full(self.n_rows, fill_value(dtype), dtype=dtype)
                for index, values in parts:
                    full[index] = values
                cols[col] = full
            methods.append(MethodData(name, m.stochastic, m.description, dict(m.columns), cols,
                                      self._done[name].astype("u1"), sorted(self._method_warnings[name])))
        for key in ragged_rows:
            ragged_rows[key] = sorted(int(r) for r in ragged_rows[key])
        cache: OrderedDict = OrderedDict()

        def fetch(rname, method, row):
            path = ragged_where[(rname, method, row)]
            if path not in cache:
                cache[path] = np.load(path, allow_pickle=False)
                if len(cache) > 16:
                    cache.popitem(last=False)[1].close()
            return cache[path][f"r.{rname}.{row}"]

        attrs = base_attrs(self.config, self.n_rows)
        if self._mixed_build:
            del attrs["noisecontact_source_sha256"]
        complete = all(self._done[m].all() for m in self.methods)
        attrs["complete"] = bool(complete)
        attrs["warnings"] = string_array(sorted(self.warnings))
        if self.shard is not None:
            attrs.update(shard=str(self.shard), shard_index=np.int64(self.shard.index),
                         shard_count=np.int64(self.shard.count),
                         shard_assignment_sha256=self.header["shard_assignment_sha256"])
        attrs.update(self.extra_attrs)
        grid_data, grid_attrs = grid_datasets(self.grid, self.config.setup, self.config.system)
        try:
            write_results(tmp, attrs=attrs, grid=grid_data, grid_attrs=grid_attrs,
                          constants=self.config.setup.describe(), methods=methods,
                          ragged_rows=ragged_rows, fetch_ragged=fetch,
                          shard_rows=self.rows if self.shard is not None else None)
        finally:
            for npz in cache.values():
                npz.close()

    def finalize(self) -> Path:
        """Assemble the HDF5 file, fsync, rename atomically; then drop the journal."""
        missing = {m: int((self.owned & ~self._done[m]).sum()) for m in self.methods}
        if any(missing.values()):
            raise RuntimeError(f"cannot finalize: rows still missing {missing}")
        self._assemble(self.partial)  # a failure deletes the partial file; the journal stays
        publish(self.partial, self.path)
        # one atomic step makes the journal disappear, then it is deleted at leisure
        trash = self.journal_dir.with_name(f".trash-{os.getpid()}-{self.journal_dir.name}")
        try:
            os.replace(self.journal_dir, trash)
        except OSError:
            trash = self.journal_dir
        self._unlock()
        shutil.rmtree(trash, ignore_errors=True)
        return self.path

    def _unlock(self) -> None:
        fd = getattr(self, "_lock", None)
        if fd is not None:
            os.close(fd)
            self._lock = None

    def discard_partial(self) -> None:
        """Delete a half-assembled `<out>.partial` (rebuilt from the journal at the end).  A
        file of that name that is not a (possibly truncated) HDF5 file is not ours: refused."""
        p = self.partial
        if not (p.exists() or p.is_symlink()):
            return
        if p.is_file() and not p.is_symlink():
            with open(p, "rb") as fh:
                head = fh.read(8)
            if b"\x89HDF\r\n\x1a\n".startswith(head):  # empty, truncated or whole: ours
                p.unlink(missing_ok=True)
                return
        raise InputError(f"{p}: in the way of this sweep's temporary file and not one noisecontact wrote; "
                         "it is never deleted: move it away")

    def abandon(self) -> None:
        """Delete the journal and any partial file (only for a run never worth resuming:
        `run_sweep` keeps the journal on every failure)."""
        shutil.rmtree(self.journal_dir, ignore_errors=True)
        self.partial.unlink(missing_ok=True)
        self._unlock()

    def close(self) -> None:
        """Nothing to flush: every commit is already durable; releases the journal lock."""
        self._unlock()

