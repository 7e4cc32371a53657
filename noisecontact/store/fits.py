"""Collapse fits saved into a results file: /collapse/<variant>/<method> (the store's part
of `collapse --save`; it needs only the fit's `to_dict()` and `spec`, so reading saved
fits, as `noisecontact info` does, imports none of the fitting code).

`save_fits` (what `collapse --save` does; `save_fit` for one) writes the fit's JSON (`FitResult.to_dict`) as
the group's `json` attribute, and the headline numbers as attributes (value, stderr,
95% interval and fixed flag of each parameter; rms, aic, bic, n_points); the input data
are untouched, and the file is replaced atomically by a copy holding the fits, so a
failure (a full disk, a kill) never damages it.  `saved_fits` gives the one-line summaries `noisecontact info` prints;
`read_saved_fit` gives the stored JSON back.
"""
from __future__ import annotations

import datetime as _dt
import json
import shutil
from pathlib import Path

import h5py
import numpy as np

from .._version import __version__, source_sha256
from ..errors import InputError, RunError
from .layout import FailSoftFile, disk_error, publish, temp_path
from .reader import open_results_file


def save_fit(path, fit, method) -> str:
    """Write `fit` under /collapse/<variant>/<method> (replacing an earlier fit there); returns the key."""
    return save_fits(path, [fit], method)[0]


def save_fits(path, fits, method) -> list[str]:
    """Write every fit under /collapse/<variant>/<method>; returns the keys.

    The results file is never modified in place: the fits go into a copy next to it
    (`.<name>.save-<pid>.tmp`, written through `FailSoftFile`), which is fsync'd and
    renamed over the file atomically.  A failure (a full disk, a kill) leaves the file
    exactly as it was and removes the copy; a full disk raises `RunError` (one line)."""
    keys = []

    def write(h5, check):
        for fit in fits:
            keys.append(_write_fit(h5, fit, method))
            check()

    edit_in_copy(path, write)
    return keys


def edit_in_copy(path, write) -> None:
    """Apply `write(h5, check)` to a copy of the results file `path` and rename the copy
    over it: the file is never modified in place.  The copy (`.<name>.save-<pid>.tmp`,
    written through `FailSoftFile`; `check()` raises the first failed write) is fsync'd
    before the atomic rename; any failure removes it and leaves `path` exactly as it was,
    a full disk or another OSError as a one-line `RunError`.  Used by `collapse --save`
    and `fit-events --save`."""
    path = Path(path)
    open_results_file(path).close()  # ours, readable (InputError otherwise)
    tmp = temp_path(path, "save")
    try:
        shutil.copyfile(path, tmp)
        shutil.copymode(path, tmp)
        fh = FailSoftFile(tmp, create=False)
        try:
            with h5py.File(fh, "r+") as h5:
                write(h5, fh.check)
                h5.flush()
            fh.fsync()
        finally:
            fh.close()
        publish(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        disk = disk_error(exc)
        if disk is not None:
            why = (disk.strerror or str(disk)).lower()
            raise RunError(f"{why} while saving the fit into a copy of {path}; {path} is unchanged "
                           f"(saving needs free space for a copy of it); free space and rerun") from exc
        if isinstance(exc, OSError):
            raise RunError(f"cannot save the fit into {path}: {exc.strerror or exc}; {path} is unchanged") from exc
        raise


def write_parameter_attrs(g, parameters: dict) -> None:
    """Each fitted parameter's {value, stderr, ci_low, ci_high, fixed} (a fit's to_dict())
    as attributes NAME, NAME_stderr, NAME_ci, NAME_fixed of group g, None as NaN; entries
    that are None (parameters the model does not have) are left out. Shared by the saved
    collapse fits and the saved event fits (events/save.py)."""
    for name, p in parameters.items():
        if p is None:
            continue
        g.attrs[name] = np.nan if p["value"] is None else p["value"]
        g.attrs[f"{name}_stderr"] = np.nan if p["stderr"] is None else p["stderr"]
        g.attrs[f"{name}_ci"] = np.array([np.nan if p["ci_low"] is None else p["ci_low"],
                                          np.nan if p["ci_high"] is None else p["ci_high"]])
        g.attrs[f"{name}_fixed"] = p["fixed"]


def _write_fit(h5, fit, method) -> str:
    key = f"collapse/{fit.spec.label}/{method}"
    if key in h5:
        del h5[key]
    g = h5.require_group(key)
    d = fit.to_dict()
    g.attrs["json"] = json.dumps(d, allow_nan=False)
    g.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    g.attrs["noisecontact_version"] = __version__
    g.attrs["noisecontact_source_sha256"] = source_sha256()
    g.attrs["model"] = fit.spec.model
    g.attrs["prefactor"] = fit.spec.prefactor
    g.attrs["divide_by_load"] = fit.spec.divide_by_load
    write_parameter_attrs(g, d["parameters"])
    for k in ("rms", "aic", "bic", "n_points"):
        g.attrs[k] = np.nan if d[k] is None else d[k]
    if d["ln_nu0_per_load"]:
        g.create_dataset("ln_nu0_per_load", data=np.array([[p["load"], p["value"], p["stderr"] or np.nan]
                                                           for p in d["ln_nu0_per_load"]]))
    return "/" + key


def saved_fits(path) -> list[str]:
    """One line per fit saved with `collapse --save` (/collapse/<variant>/<method>), sorted."""
    lines = []
    with h5py.File(path, "r") as h5:
        group = h5.get("collapse")
        if group is None:
            return lines
        for model in sorted(group):
            for method in sorted(group[model]):
                a = group[model][method].attrs
                n = a.get("n")
                n_text = f"n = {float(n):.4g}" if n is not None else ""
                if n is not None and not bool(a.get("n_fixed", False)):
                    n_text += f" +- {float(a.get('n_stderr', float('nan'))):.2g}"
                lines.append(f"fit       /collapse/{model}/{method}: {n_text}, prefactor {a.get('prefactor', '?')}, "
                             f"rms {float(a.get('rms', float('nan'))):.3g}, {int(a.get('n_points', 0))} points")
    return lines


def read_saved_fit(path, variant: str, method: str) -> dict:
    """The JSON of the fit saved under /collapse/<variant>/<method> (as `FitResult.to_dict` gave it)."""
    key = f"collapse/{variant}/{method}"
    with h5py.File(path, "r") as h5:
        if key not in h5:
            group = h5.get("collapse", {})
            saved = [f"/collapse/{v}/{m}" for v in sorted(group) for m in sorted(group[v])]
            raise InputError(f"{path}: no saved fit /{key}; saved: {', '.join(saved) or 'none'} "
                             "(write one with `noisecontact collapse ... --save`)")
        return json.loads(h5[key].attrs["json"])
