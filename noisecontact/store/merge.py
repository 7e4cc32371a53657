"""Merging the shards of a sweep into one results file (`noisecontact merge`).

The parts must come from the same sweep: same config (sha256), seed, code version,
format version, grid and methods, and (for shard files) the same row assignment.  A row
computed by two parts is refused (duplicates); rows computed by none are listed and the
merge is refused unless `allow_partial`, which records the missing rows in the file
(/merge/missing_rows, attrs merge_allow_partial, n_missing).  The output is assembled by
the same code as a sweep's own file (store.layout.write_results), so its datasets are
bit-identical to an unsharded run's.
"""
from __future__ import annotations

import datetime as _dt
from pathlib import Path

import numpy as np

from .._version import build_label
from ..errors import InputError, RunError
from .layout import (MethodData, check_output_path, disk_error, fill_value, merge_column_dtype, not_ours,
                     partial_path, publish, string_array, write_results)
from .reader import decode_attr, describe_rows, open_results_file

_NON_RAGGED = {"grid", "results", "shard", "merge"}


def _attr(h5, key, default=None):
    return decode_attr(h5.attrs.get(key, default))


def _missing_shards(ref, assignments, missing, shard_owners) -> str:
    """' = shards 1, 4 of 8' when the parts are shards and `shard_owners` can recompute the
    assignment from the stored config."""
    if len(assignments) != 1 or shard_owners is None:
        return ""
    try:
        (count, _), = assignments
        owners = sorted(set(np.asarray(shard_owners(_attr(ref, "config"), int(count), np.asarray(missing))).tolist()))
        return f" = the rows of shard{'s' if len(owners) > 1 else ''} {', '.join(map(str, owners))} of {count}"
    except Exception:  # noqa: BLE001 - only a hint
        return ""


def merge_parts(parts, out, *, allow_partial: bool = False, overwrite: bool = False,
                shard_owners=None) -> dict:
    """Merge result files `parts` into `out`.  Returns a summary dict.  InputError on bad input.

    shard_owners(config_text, count, rows) -> shard number of each row (optional; e.g.
    `sweep.shard.shard_owners`) names the missing shards in the error for missing rows.
    """

    out = Path(out)
    parts = [Path(p) for p in parts]
    if not parts:
        raise InputError("merge: give at least one part")
    check_output_path(out)
    if out.exists() and not overwrite:
        raise InputError(f"{out} exists; pass --overwrite to replace it")
    if out.exists() and not_ours(out):
        raise InputError(f"{out}: {not_ours(out)}; --overwrite replaces only noisecontact results files, never this")
    seen = {}
    for p in parts:
        key = p.resolve()
        if key in seen:
            raise InputError(f"{p}: given twice (also as {seen[key]}); each part once")
        seen[key] = p
        if out.exists() and p.exists() and key == out.resolve():
            raise InputError(f"{p}: is also the output; write the merge to a new file")
    files = []
    try:
        for p in parts:
            h5 = open_results_file(p)
            files.append(h5)
            lacking = [k for k in ("config_sha256", "seed", "n_rows", "noisecontact_version") if k not in h5.attrs]
            lacking += [g for g in ("grid", "results") if g not in h5]
            if lacking:
                raise InputError(f"{p}: damaged results file (missing {', '.join(lacking)})")
        ref, ref_path = files[0], parts[0]
        checks = (("config_sha256", "config (sha256)"), ("seed", "seed"),
                  ("noisecontact_version", "noisecontact version"), ("format_version", "format version"),
                  ("n_rows", "grid size"), ("system", "system"))
        for h5, p in zip(files[1:], parts[1:]):
            for key, what in checks:
                a, b = _attr(ref, key), _attr(h5, key)
                if a != b:
                    if key == "config_sha256":
                        a, b = str(a)[:12], str(b)[:12]
                    raise InputError(f"{p}: {what} {b!r} differs from {ref_path}'s {a!r}; "
                                     "parts of different sweeps cannot be merged")
        assignments = {}
        for h5, p in zip(files, parts):
            if _attr(h5, "shard"):
                assignments.setdefault((_attr(h5, "shard_count"), _attr(h5, "shard_assignment_sha256")), (p, h5))
            elif not _attr(h5, "complete", False) and not _attr(h5, "merge_allow_partial", False):
                raise InputError(f"{p}: an incomplete results file (neither a finished shard nor a complete run)")
        if len(assignments) > 1:
            (c1, _), (p1, h1) = list(assignments.items())[0]
            (c2, _), (p2, h2) = list(assignments.items())[1]
            why = (f"{p1} is one of {c1} shards, {p2} one of {c2}" if c1 != c2 else
                   f"{p1} and {p2} assigned rows differently (the rows are packed by the methods' cost "
                   f"estimates, which differ between the noisecontact builds that wrote them: "
                   f"{_part_build(h1)} and {_part_build(h2)}; or their numpy)")
            raise InputError(f"merge: shards of different splittings: {why}")
        # the same version string, other code (it stays 0.1.0 between releases): a merged file
        # must be reproducible by one build. Files from before the source hash skip this.
        builds = [(h5, p) for h5, p in zip(files, parts) if _attr(h5, "noisecontact_source_sha256")]
        for h5, p in builds[1:]:
            h0, p0 = builds[0]  # the first part that records its build: all must match it
            if _attr(h5, "noisecontact_source_sha256") != _attr(h0, "noisecontact_source_sha256"):
                raise InputError(f"{p}: written by another noisecontact build ({_part_build(h5)}) than {p0} "
                                 f"({_part_build(h0)}); rerun it with the build of the others, then merge")
        one_build = len(builds) == len(files)  # else some part's build is unknown: record none
        try:
            method_names = list(ref["results"])
            n_rows = int(_attr(ref, "n_rows"))
            grid = {k: ref["grid"][k][...] for k in ref["grid"]}
            for h5, p in zip(files, parts):
                if list(h5["results"]) != method_names:
                    raise InputError(f"{p}: methods {list(h5['results'])} differ from {ref_path}'s {method_names}")
                for k, v in grid.items():
                    if h5["grid"][k][...].tobytes() != v.tobytes():
                        raise InputError(f"{p}: grid/{k} differs from {ref_path}'s")
            # ownership: which part holds each (method, row)
            owner = {}
            done_by = {}
            for m in method_names:
                own = np.full(n_rows, -1, dtype=np.int64)
                for i, h5 in enumerate(files):
                    d = h5["results"][m]["done"][...].astype(bool)
                    if d.size != n_rows:
                        raise InputError(f"{parts[i]}: results/{m}/done has {d.size} rows, expected {n_rows}")
                    clash = d & (own >= 0)
                    if clash.any():
                        rows = np.flatnonzero(clash)
                        other = parts[int(own[rows[0]])]
                        raise InputError(f"merge: rows {describe_rows(rows)} of {m} are in both {other} and "
                                         f"{parts[i]} (duplicate parts or overlapping shards)")
                    own[d] = i
                owner[m] = own
                done_by[m] = own >= 0
            missing = sorted(set(np.flatnonzero(~np.logical_and.reduce([done_by[m] for m in method_names])).tolist()))
            if missing and not allow_partial:
                raise InputError(f"merge: {len(missing)} of {n_rows} rows missing from the parts: "
                                 f"{describe_rows(missing)}{_missing_shards(ref, assignments, missing, shard_owners)} "
                                 "(run the missing shards, or --allow-partial)")
            methods = []
            all_warnings = set()
            for h5 in files:
                all_warnings.update(str(w) for w in (_attr(h5, "warnings", []) or []))
            for m in method_names:
                g0 = ref["results"][m]
                cols, units = {}, {}
                names = sorted(set().union(*[set(h5["results"][m]) for h5 in files]) - {"done"})
                for name in names:
                    have = [(i, h5["results"][m][name]) for i, h5 in enumerate(files) if name in h5["results"][m]]
                    dtype = merge_column_dtype([ds.dtype for _, ds in have], f"{m}.{name}")
                    full = np.full(n_rows, fill_value(dtype), dtype=dtype)
                    for i, ds in have:
                        sel = owner[m] == i
                        if sel.any():
                            full[sel] = ds[...][sel]
                        units.setdefault(name, _attr(ds, "units", ""))
                    cols[name] = full
                warn = set()
                for h5 in files:
                    warn.update(str(w) for w in (_attr(h5["results"][m], "warnings", []) or []))
                methods.append(MethodData(m, bool(_attr(g0, "stochastic", False)), _attr(g0, "description", ""),
                                          units, cols, done_by[m].astype("u1"), sorted(warn)))
            ragged_rows, where = {}, {}
            for i, h5 in enumerate(files):
                for rname in h5:
                    if rname in _NON_RAGGED or not hasattr(h5[rname], "keys"):
                        continue
                    for m in h5[rname]:
                        for key in h5[rname][m]:
                            row = int(key)
                            if (rname, m, row) in where:
                                raise InputError(f"merge: {rname}/{m}/{row} is in both {parts[where[(rname, m, row)]]} "
                                                 f"and {parts[i]}")
                            where[(rname, m, row)] = i
                            ragged_rows.setdefault((rname, m), []).append(row)
            for k in ragged_rows:
                ragged_rows[k].sort()

            def fetch(rname, m, row):
                return files[where[(rname, m, row)]][f"{rname}/{m}/{row}"]

            attrs = {k: ref.attrs[k] for k in ("format", "format_version", "noisecontact_version", "config",
                                                "config_sha256", "name", "system", "seed", "n_rows")}
            if one_build:  # every part's build, checked equal above
                attrs["noisecontact_source_sha256"] = ref.attrs["noisecontact_source_sha256"]
            attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
            attrs["complete"] = not missing
            attrs["warnings"] = string_array(sorted(all_warnings))
            attrs["merged_from"] = string_array([p.name for p in parts])
            if missing:
                attrs["merge_allow_partial"] = True
                attrs["n_missing"] = np.int64(len(missing))
            grid_attrs = {k: ref["grid"].attrs[k] for k in ref["grid"].attrs}
            grid_units = {k: _attr(ref["grid"][k], "units", "") for k in grid}
            constants = {k: ref["results"].attrs[k] for k in ref["results"].attrs}
            tmp = partial_path(out)
            out.parent.mkdir(parents=True, exist_ok=True)
            try:
                write_results(tmp, attrs=attrs, grid={k: (grid[k], grid_units[k]) for k in grid},
                              grid_attrs=grid_attrs, constants=constants, methods=methods,
                              ragged_rows=ragged_rows, fetch_ragged=fetch,
                              missing_rows=np.asarray(missing, dtype=np.int64) if missing else None)
            except BaseException:
                tmp.unlink(missing_ok=True)
                raise
        except (KeyError, OSError, RuntimeError, ValueError, TypeError) as exc:
            disk = disk_error(exc)
            if disk is not None:  # the output's disk, not a damaged part: nothing was written
                raise RunError(f"{(disk.strerror or str(disk)).lower()} while writing {disk.filename or out}; "
                               f"{out} was not written (the parts are untouched); free space and rerun") from exc
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise InputError(f"merge: damaged part ({type(exc).__name__}: {msg})") from None
    finally:
        for h5 in files:
            h5.close()
    publish(tmp, out)
    return {"parts": len(parts), "rows": n_rows, "missing": missing, "methods": method_names}


def _part_build(h5) -> str:
    return build_label({k: _attr(h5, k) for k in ("noisecontact_version", "noisecontact_source_sha256")})
