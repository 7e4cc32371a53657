"""The HDF5 results contract: the file layout and the one function that writes it.

Layout (format_version 1; docs/results.md documents it, docs/cluster.md the sharding parts):

    /                      attrs: format, format_version, noisecontact_version, created,
                                  config, config_sha256, name, system, seed, n_rows,
                                  complete, warnings
                           shard files also: shard ("I/N"), shard_index, shard_count,
                                  shard_assignment_sha256 (and complete = False)
                           merged files also: merged_from (part names), merge_allow_partial,
                                  n_missing
    /grid/                 load, reduced_load, K [, tau_L with a damping axis] (the full grid, fixed
                           order); attrs load_name, noise_key, noise_units, n_load, n_damping,
                           n_noise [, damping_key]; protocol: ramp adds loading_rate (N/s) and
                           attrs protocol, loading_rate_key, start_load (load: the start load)
    /shard/rows            (shard files) the grid rows this shard owns
    /merge/missing_rows    (files merged with --allow-partial) rows no part had
    /results/              attrs: geometry constants (Pc, U_b, a0, m, tau_L, ...)
    /results/<method>/     one 1-D dataset per column, aligned by row, each with `units`;
                           `done` (uint8): 1 where the row was computed; the grid columns
                           load_index, noise_index, noise_value [, damping_index, tau_L]
    /<ragged>/<method>/<row>  e.g. /waiting_times/langevin/17: structured array per row
                           (ramps: /rupture_loads/langevin/<row>, /rupture_load_density/ramp_exact/<row>)

Write discipline.  HDF5 is not safe against `kill -9` during a metadata write, so a
running sweep keeps nothing in HDF5: each finished work unit is committed as a
checksummed record in the journal `<out>.partial.d/` (store/journal.py: data written,
fsync'd, then renamed into place - the rename is the completion marker).  `--resume`
rebuilds the state from the journal.  `finalize` assembles the HDF5 file from the
records into `<out>.partial`, fsyncs it and renames it atomically to `<out>`, so a final
name only ever holds a complete file; then the journal is removed.

Every file is assembled by `write_results`, whatever produced its rows (one run, a
resumed run, or `merge` of shards), so datasets are laid out identically and are
bit-identical for the same rows.
"""
from __future__ import annotations

import datetime as _dt
import errno
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from .._version import __version__, source_sha256
from ..errors import InputError
from ..methods.base import fill_value, merge_column_dtype  # noqa: F401 - the store's column rules
from ..rows import GRID_COLUMN_UNITS, NOISE_UNITS
from .journal import fsync_dir

FORMAT = "noisecontact-results"
FORMAT_VERSION = 1
PARTIAL_SUFFIX = ".partial"
JOURNAL_SUFFIX = ".partial.d"


#: the longest file name most file systems allow (bytes); `name_max` asks the file system
NAME_MAX = 255
#: output names longer than this (bytes) get short internal names (journal, partial,
#: temporaries): `<prefix>~<sha256[:16]>` instead of `<name>`, so that every name the
#: sweep creates next to the output fits in NAME_MAX however long the output's name is
_LONG_NAME = NAME_MAX - 48


def name_max(directory) -> int:
    """The file system's limit on one file name (bytes) in `directory` (NAME_MAX if unknown)."""
    try:
        return int(os.pathconf(directory, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return NAME_MAX


def check_output_path(out, config_path=None) -> None:
    """InputError (one line) if `out` cannot be a results file: the config itself, a name
    longer than the file system allows, a folder that is a file.  Used by `sweep` and `merge`."""
    out = Path(out)
    if out.name in ("", ".", ".."):
        raise InputError(f"{out}: not a file name")
    parent = out.parent
    probe = parent
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise InputError(f"{out}: its folder {probe} is a file, not a folder")
    limit = name_max(probe if probe.is_dir() else ".")
    size = len(os.fsencode(out.name))
    if size > limit:
        raise InputError(f"{out.name[:40]}...: output name is {size} bytes; the file system allows at most {limit}")
    if config_path is not None:
        cfg = Path(config_path)
        same = out.resolve() == cfg.resolve()
        if not same and out.exists() and cfg.exists():
            try:
                same = os.path.samefile(out, cfg)
            except OSError:
                pass
        if same:
            raise InputError(f"{out}: is the config file itself; choose another output (-o)")


def _internal_stem(path: Path) -> str:
    name = path.name
    if len(name.encode()) <= _LONG_NAME:
        return name
    import hashlib

    prefix = name
    while len(prefix.encode()) > 120:
        prefix = prefix[:-1]
    return f"{prefix}~{hashlib.sha256(name.encode()).hexdigest()[:16]}"


def temp_path(path, tag: str) -> Path:
    """A hidden temporary name next to `path` for this process (`.<name>.<tag>-<pid>.tmp`,
    shortened like the journal's when the name is long)."""
    path = Path(path)
    return path.with_name(f".{_internal_stem(path)}.{tag}-{os.getpid()}.tmp")


def partial_path(path) -> Path:
    """Where the final HDF5 file is assembled before its atomic rename."""
    path = Path(path)
    return path.with_name(_internal_stem(path) + PARTIAL_SUFFIX)


def journal_path(path) -> Path:
    """The crash-safe journal of an unfinished sweep writing `path`."""
    path = Path(path)
    return path.with_name(_internal_stem(path) + JOURNAL_SUFFIX)


def has_partial(path) -> bool:
    return partial_path(path).exists() or journal_path(path).exists()


#: the `status` column of every method: b"ok", or b"error" for a row whose computation
#: raised (its `error` column says why, its other columns hold fill values)
STATUS_OK, STATUS_ERROR = b"ok", b"error"


def not_ours(path) -> str:
    """Why `path` is not a file that --overwrite may replace ("" if it is: an HDF5 file with
    the noisecontact format attribute - a results file, shard part or merged file)."""
    path = Path(path)
    if path.is_dir():
        return "is a folder"
    if not path.is_file():
        return "is not a regular file"
    try:
        if not h5py.is_hdf5(path):
            return "is not an HDF5 file (not noisecontact results)"
        with h5py.File(path, "r") as h5:
            fmt = h5.attrs.get("format", None)
    except (OSError, RuntimeError, ValueError) as exc:
        return f"cannot be read as HDF5 ({(str(exc).splitlines() or [''])[0][:80]})"
    fmt = fmt.decode(errors="replace") if isinstance(fmt, bytes) else fmt
    if fmt != FORMAT:
        return f"is an HDF5 file but not noisecontact results (format attribute {str(fmt)[:40]!r})"
    return ""


#: units of the fields of ragged per-row arrays (their `units` attribute lists each field)
RAGGED_FIELD_UNITS = {"t": "s", "time": "s", "censored": "1",
                      # protocol: ramp (docs/ramps.md): /rupture_loads and /rupture_load_density
                      "rupture_load": "N", "at_Pc": "1", "density": "1/N"}


def ragged_units(dtype: np.dtype) -> str:
    """The `units` attribute of a ragged dataset: 'field: units' for each field ('t: s, censored: 1')."""
    if dtype.names is None:
        return RAGGED_FIELD_UNITS.get("t", "")
    return ", ".join(f"{n}: {RAGGED_FIELD_UNITS.get(n, '?')}" for n in dtype.names)


def grid_datasets(grid, setup, system: str) -> tuple[dict, dict]:
    """The /grid datasets (name -> (values, units)) and attributes of a sweep's grid rows:
    load, reduced_load, K, and tau_L with a damping axis; attrs load_name, the noise key and
    its units, the axis lengths n_load, n_damping, n_noise and (with the axis) damping_key."""
    data = {"load": (grid.load, "N"), "reduced_load": (grid.reduced_load, "1"), "K": (grid.K, "m^2/s^3")}
    attrs = {"load_name": "F" if system == "rolling" else "P"}
    if grid.tau_L is not None:
        data["tau_L"] = (grid.tau_L, "s")
    if getattr(grid, "loading_rate", None) is not None:  # protocol: ramp (load, reduced_load: the start)
        data["loading_rate"] = (grid.loading_rate, "N/s")
    base = getattr(setup, "contact", setup)
    if getattr(base, "protocol", "clamp") != "clamp":
        attrs["protocol"] = base.protocol
        attrs.update(base.protocol_attrs())
    kind = getattr(base, "noise_kind", None)
    if kind is not None:
        attrs["noise_key"] = kind
        attrs["noise_units"] = NOISE_UNITS.get(kind, "")
    damping = getattr(base, "damping_kind", None)
    if damping is not None:
        attrs["damping_key"] = damping
        attrs["damping_values"] = np.asarray(base.damping_values, dtype=float)
    if grid.load_index is not None and len(grid):
        attrs["n_load"] = np.int64(grid.load_index.max() + 1)
        attrs["n_noise"] = np.int64(grid.noise_index.max() + 1)
        attrs["n_damping"] = np.int64(grid.damping_index.max() + 1 if grid.damping_index is not None else 1)
    return data, attrs


def column_units(name: str, units: dict, grid_attrs: dict) -> str:
    """A method column's units: the method's own, else those of the grid columns."""
    if name in units:
        return units[name]
    if name == "noise_value":
        return str(grid_attrs.get("noise_units", ""))
    return GRID_COLUMN_UNITS.get(name, "")


def string_array(items) -> np.ndarray:
    return np.array([str(x) for x in items], dtype=h5py.string_dtype())


# ----------------------------------------------------------------------------------
# writing HDF5 so that a full disk is an exception, never a crash

#: errno values of a full or failing device (ENOSPC, EDQUOT, EFBIG, EIO): transient
#: trouble with the storage, not with the data; the sweep keeps its journal on them
DISK_ERRNOS = tuple(getattr(errno, n) for n in ("ENOSPC", "EDQUOT", "EFBIG", "EIO") if hasattr(errno, n))


def disk_error(exc: BaseException) -> OSError | None:
    """`exc` (or the OSError it was raised from) if it reports a full or failing device."""
    while exc is not None:
        if isinstance(exc, OSError) and exc.errno in DISK_ERRNOS:
            return exc
        exc = exc.__cause__ or exc.__context__
    return None


class FailSoftFile:
    """The file object h5py writes through (its 'fileobj' driver) instead of its own I/O.

    HDF5 does not survive a failed write: after ENOSPC during a write or a metadata flush
    it raises from object destructors ("Can't decrement id ref count") and the process
    later dies with a segmentation fault (measured: exit 139 on a full tmpfs).  So HDF5
    never sees one here: the first failed write is recorded, that and every later write
    go to a small in-memory overlay (reads see it, so HDF5 stays consistent), and
    `check()` - called by the writer between datasets - raises the recorded OSError.
    HDF5 then closes normally (into the overlay) and the caller deletes the file.
    """

    def __init__(self, path, *, create: bool = True):
        self.path = Path(path)
        flags = os.O_RDWR | (os.O_CREAT | os.O_TRUNC if create else 0)
        self.fd = os.open(self.path, flags, 0o644)
        self.pos = 0
        self.size = os.fstat(self.fd).st_size
        self.error: OSError | None = None
        self._overlay: list[tuple[int, bytes]] = []

    def seek(self, pos, whence=0):
        self.pos = pos if whence == 0 else self.pos + pos if whence == 1 else self.size + pos
        return self.pos

    def tell(self):
        return self.pos

    def _failed(self, exc: OSError) -> None:
        if self.error is None:
            self.error = OSError(exc.errno, exc.strerror, str(self.path))

    def write(self, data):
        view = memoryview(data).cast("B")
        n = view.nbytes
        if self.error is None:
            off, rest = self.pos, view
            try:
                while rest:
                    k = os.pwrite(self.fd, rest, off)
                    rest, off = rest[k:], off + k
            except OSError as exc:
                self._failed(exc)
        if self.error is not None:
            self._overlay.append((self.pos, bytes(view)))
        self.pos += n
        self.size = max(self.size, self.pos)
        return n

    def read(self, n=-1):
        n = max(0, self.size - self.pos) if n is None or n < 0 else n
        data = os.pread(self.fd, n, self.pos)
        if len(data) < n:  # past the end of what reached the disk: zeros, as sec2 gives
            data += bytes(n - len(data))
        if self._overlay:
            buf, a = bytearray(data), self.pos
            for off, blob in self._overlay:
                lo, hi = max(a, off), min(a + n, off + len(blob))
                if lo < hi:
                    buf[lo - a:hi - a] = blob[lo - off:hi - off]
            data = bytes(buf)
        self.pos += n
        return data

    def truncate(self, n=None):
        n = self.pos if n is None else n
        if self.error is None:
            try:
                os.ftruncate(self.fd, n)
            except OSError as exc:
                self._failed(exc)
        self.size = n
        return n

    def flush(self):
        pass

    def check(self) -> None:
        """Raise the first write error (the caller stops writing and deletes the file)."""
        if self.error is not None:
            raise self.error

    def fsync(self) -> None:
        self.check()
        try:
            os.fsync(self.fd)
        except OSError as exc:
            self._failed(exc)
            self.check()

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


# ----------------------------------------------------------------------------------
# assembling a results file (one code path for runs, resumes and merges)


@dataclass
class MethodData:
    """Everything `write_results` stores for one method."""

    name: str
    stochastic: bool
    description: str
    units: dict  # column -> units
    columns: dict  # column -> full-length 1-D array
    done: np.ndarray  # uint8, full length
    warnings: list


def write_results(path, *, attrs: dict, grid: dict, grid_attrs: dict, constants: dict,
                  methods: list, ragged_rows: dict, fetch_ragged, shard_rows=None,
                  missing_rows=None) -> Path:
    """Write a complete results file at `path` (a temporary name), flush and fsync it.

    grid: name -> (values, units).  ragged_rows: (ragged name, method) -> sorted rows;
    fetch_ragged(name, method, row) -> array, or an h5py Dataset of a results file
    (written by this function, so with the same filters and chunks) copied verbatim.  Datasets are created in a fixed order
    from the data alone, so equal data gives equal datasets.

    HDF5 writes through a `FailSoftFile`: a full or failing disk raises the OSError
    (errno ENOSPC, EDQUOT, EIO, ...; filename = `path`) after HDF5 has closed cleanly, and
    any failure deletes `path`: it never exists half-written.
    """
    path = Path(path)
    fh = FailSoftFile(path)
    try:
        with h5py.File(fh, "w") as h5:
            _write_layout(h5, fh.check, attrs=attrs, grid=grid, grid_attrs=grid_attrs, constants=constants,
                          methods=methods, ragged_rows=ragged_rows, fetch_ragged=fetch_ragged,
                          shard_rows=shard_rows, missing_rows=missing_rows)
        fh.fsync()
    except BaseException as exc:
        fh.close()
        path.unlink(missing_ok=True)  # never leave a half-written file behind
        if fh.error is not None and fh.error is not exc:
            raise fh.error from exc  # HDF5 tripped over the overlay's aftermath: report the cause
        raise
    fh.close()
    return path


def _write_layout(h5, check, *, attrs, grid, grid_attrs, constants, methods, ragged_rows, fetch_ragged,
                  shard_rows, missing_rows) -> None:
    a = h5.attrs
    for key, value in attrs.items():
        a[key] = value
    g = h5.create_group("grid")
    for key, value in grid_attrs.items():
        g.attrs[key] = value
    for name, (values, units) in grid.items():
        ds = g.create_dataset(name, data=np.asarray(values, dtype=float))
        ds.attrs["units"] = units
    if shard_rows is not None:
        h5.create_group("shard").create_dataset("rows", data=np.asarray(shard_rows, dtype=np.int64))
    if missing_rows is not None:
        h5.create_group("merge").create_dataset("missing_rows", data=np.asarray(missing_rows, dtype=np.int64))
    check()
    res = h5.create_group("results")
    for key, value in constants.items():
        res.attrs[key] = value
    for m in methods:
        mg = res.create_group(m.name)
        mg.attrs["stochastic"] = bool(m.stochastic)
        mg.attrs["description"] = m.description
        mg.attrs["warnings"] = string_array(m.warnings)
        mg.create_dataset("done", data=np.asarray(m.done, dtype="u1")).attrs["units"] = "1"
        for name in sorted(m.columns):
            ds = mg.create_dataset(name, data=m.columns[name])
            ds.attrs["units"] = column_units(name, m.units, grid_attrs)
            if name == "noise_value" and "noise_key" in grid_attrs:
                ds.attrs["noise_key"] = grid_attrs["noise_key"]
        check()
    for (rname, method) in sorted(ragged_rows):
        rg = h5.require_group(rname).require_group(method)
        for row in ragged_rows[(rname, method)]:
            arr = fetch_ragged(rname, method, row)
            if isinstance(arr, h5py.Dataset):  # from another results file (merge):
                rg.copy(arr, rg, name=str(int(row)))  # raw chunk copy, no recompression
                if "units" not in rg[str(int(row))].attrs:  # a part from before units attrs
                    rg[str(int(row))].attrs["units"] = ragged_units(arr.dtype)
            else:
                arr = np.asarray(arr)
                if arr.size:
                    ds = rg.create_dataset(str(int(row)), data=arr, compression="gzip", compression_opts=4,
                                           shuffle=True)
                else:
                    ds = rg.create_dataset(str(int(row)), data=arr)
                ds.attrs["units"] = ragged_units(arr.dtype)
            check()
    h5.flush()
    check()


def publish(tmp: Path, final: Path) -> Path:
    """Atomically rename a finished file to its final name and make the rename durable."""
    os.replace(tmp, final)
    fsync_dir(Path(final).parent)
    return Path(final)


def base_attrs(config, n_rows: int) -> dict:
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "noisecontact_version": __version__,
        "noisecontact_source_sha256": source_sha256(),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "config": config.text,
        "config_sha256": config.sha256,
        "name": config.name,
        "system": config.system,
        "seed": np.int64(config.seed),
        "n_rows": np.int64(n_rows),
        "complete": False,
    }
