"""Event fits saved into a results file: /fit_events/<label>/<method> (`fit-events --save`).

Like `collapse --save` (store.fits): the file is never modified in place; the fit goes
into a copy next to it, which is fsync'd and renamed over the file, so a failure (a full
disk, a kill) leaves it as it was.  The group holds the fit's JSON (`json` attribute,
what `--json` prints) and the headline numbers as attributes: per parameter its value,
stderr, 95% interval and fixed flag; log_likelihood, aic, n_events, n_censored.
"""
from __future__ import annotations

import datetime as _dt
import json

import h5py
import numpy as np

from .._version import __version__, source_sha256
from ..errors import InputError
from ..store.fits import edit_in_copy, write_parameter_attrs

GROUP = "fit_events"


def save_event_fit(path, d: dict, method: str) -> str:
    """Write the fit `d` (EventFit.to_dict) under /fit_events/<label>/<method>; returns the key."""
    key = f"{GROUP}/{d['label']}/{method}"

    def write(h5, check):
        if key in h5:
            del h5[key]
        g = h5.require_group(key)
        g.attrs["json"] = json.dumps(d, allow_nan=False)
        g.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        g.attrs["noisecontact_version"] = __version__
        g.attrs["noisecontact_source_sha256"] = source_sha256()
        g.attrs["model"] = d["model"]
        write_parameter_attrs(g, d["parameters"])
        for k in ("log_likelihood", "aic", "n_events", "n_censored"):
            g.attrs[k] = np.nan if d[k] is None else d[k]
        check()

    edit_in_copy(path, write)
    return "/" + key


def read_event_fit(path, label: str, method: str) -> dict:
    """The JSON of the fit saved under /fit_events/<label>/<method>."""
    key = f"{GROUP}/{label}/{method}"
    with h5py.File(path, "r") as h5:
        if key not in h5:
            g = h5.get(GROUP, {})
            saved = [f"/{GROUP}/{a}/{b}" for a in sorted(g) for b in sorted(g[a])]
            raise InputError(f"{path}: no saved event fit /{key}; saved: {', '.join(saved) or 'none'}")
        return json.loads(h5[key].attrs["json"])


def saved_event_fits(path) -> list[str]:
    """One line per fit saved with `fit-events --save` (what `noisecontact info` prints), sorted."""
    lines = []
    with h5py.File(path, "r") as h5:
        group = h5.get(GROUP)
        if group is None:
            return lines
        for label in sorted(group):
            for method in sorted(group[label]):
                a = group[label][method].attrs
                n = float(a.get("n", np.nan))
                lo, hi = (np.asarray(a.get("n_ci", [np.nan, np.nan]), dtype=float).tolist() + [np.nan, np.nan])[:2]
                n_text = f"n = {n:.4g}" + ("" if bool(a.get("n_fixed", False)) else f" [{lo:.4g}, {hi:.4g}]")
                lines.append(f"fit       /{GROUP}/{label}/{method}: {n_text}, ln L {float(a.get('log_likelihood', np.nan)):.8g}, "
                             f"{int(a.get('n_events', 0))} events ({int(a.get('n_censored', 0))} censored or at Pc)")
    return lines
