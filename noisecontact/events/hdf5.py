"""Events from our HDF5 results (docs/events.md, "Inputs").

Clamp: `/waiting_times/<method>/<row>` (structured: t in s, censored), with the row's
load (P or F) and K in `/results/<method>/`.  Ramp: `/rupture_loads/<method>/<row>`
(structured: rupture_load in N signed like P, time in s, at_Pc[, censored]), with the row's
loading_rate (N/s), K and start_load (else start = |rupture_load| - rate * time) in
`/results/<method>/`.  kT_eff is the row's `kT_eff` column, else m K tau_L / 2 (eq. 7).
Rows not done are skipped (and said so); |Pc| of the geometry is kept for the fit.
"""
from __future__ import annotations

import math

import h5py
import numpy as np

from ..errors import InputError
from .data import EventData, noise_weights

GROUPS = {"clamp": "waiting_times", "ramp": "rupture_loads"}


def event_methods(path) -> dict:
    """method -> kind for every method of the file that stored events."""
    out = {}
    with h5py.File(path, "r") as h5:
        for kind, g in GROUPS.items():
            if g in h5:
                for m in h5[g]:
                    if len(h5[g][m]):
                        out[m] = kind
    return out


def read_hdf5_events(path, method=None) -> EventData:
    from ..store import read_results

    res = read_results(path)  # checks the file is ours and complete (InputError otherwise)
    have = event_methods(path)
    if not have:
        raise InputError(f"{path}: no stored events (/waiting_times or /rupture_loads); run langevin with "
                         "store_waiting_times: true, or a ramp")
    if method is None:
        if len(have) > 1:
            raise InputError(f"{path} holds events of several methods ({', '.join(sorted(have))}); "
                             "choose one with --method")
        method = next(iter(have))
    if method not in have:
        raise InputError(f"{path}: method '{method}' stored no events; methods with events: {', '.join(sorted(have))}")
    kind = have[method]
    t = res.table(method)
    load_name = "F" if "F" in t else "P"
    need = ["K"] + ([load_name] if kind == "clamp" else ["loading_rate"])
    for col in need:
        if col not in t:
            raise InputError(f"{path}: /results/{method} has no '{col}' column; cannot read its events")
    K = np.asarray(t["K"], dtype=float)
    c = res.constants
    if "kT_eff" in t:
        kT = np.asarray(t["kT_eff"], dtype=float)
    else:
        try:
            kT = float(c["m"]) * K * float(c["tau_L"]) / 2.0
        except (KeyError, TypeError, ValueError):
            kT = None
    done = np.asarray(t.get("done", np.ones(K.size)), dtype=bool)
    cols = {"load": [], "K": [], "t": [], "censored": [], "rate": [], "start": [], "at_Pc": [], "kT": []}
    skipped = 0
    with h5py.File(path, "r") as h5:
        g = h5[f"{GROUPS[kind]}/{method}"]
        rows = sorted(int(r) for r in g)
        for row in rows:
            if row >= K.size or not done[row]:
                skipped += 1
                continue
            ev = g[str(row)][...]
            if ev.size == 0:
                continue
            n = ev.size
            cols["K"].append(np.full(n, K[row]))
            if kT is not None:
                cols["kT"].append(np.full(n, kT[row]))
            if kind == "clamp":
                cols["load"].append(np.full(n, abs(float(t[load_name][row]))))
                cols["t"].append(np.asarray(ev["t"], dtype=float))
                cols["censored"].append(np.asarray(ev["censored"], dtype=bool))
            else:
                r = float(t["loading_rate"][row])
                F = np.abs(np.asarray(ev["rupture_load"], dtype=float))
                if "start_load" in t:
                    P0 = abs(float(t["start_load"][row]))
                elif "time" in (ev.dtype.names or ()):
                    P0 = float(np.median(F - r * np.asarray(ev["time"], dtype=float)))
                    P0 = max(P0, 0.0)
                else:
                    raise InputError(f"{path}: /results/{method} has no start_load column and the events no time")
                cols["load"].append(F)
                cols["rate"].append(np.full(n, abs(r)))
                cols["start"].append(np.full(n, P0))
                cols["at_Pc"].append(np.asarray(ev["at_Pc"], dtype=bool))
                names = ev.dtype.names or ()  # files before the censored field: none censored
                cols["censored"].append(np.asarray(ev["censored"], dtype=bool) if "censored" in names
                                        else np.zeros(n, dtype=bool))
    if not cols["load"]:
        raise InputError(f"{path}: method '{method}' has no events in its finished rows")
    cat = {k: np.concatenate(v) if v else None for k, v in cols.items()}
    for k, what in (("load", "loads"), ("K", "K")):
        if not np.all(np.isfinite(cat[k])):
            raise InputError(f"{path}: method '{method}' has non-finite {what} in rows with events")
    w, ref = noise_weights(cat["K"], "K")
    kT_ref = None
    if cat["kT"] is not None and np.all(np.isfinite(cat["kT"])):
        kT_ref = float(cat["kT"][np.argmin(cat["K"])])
    notes = [f"{skipped} unfinished rows skipped"] if skipped else []
    Pc = c.get("Pc", c.get("Fc"))
    Pc_known = abs(float(Pc)) if Pc is not None and math.isfinite(float(Pc)) and float(Pc) != 0 else None
    sign = float(np.sign(Pc)) if Pc_known else -1.0
    common = dict(noise=cat["K"], noise_kind="K", noise_ref=ref, kT_ref=kT_ref, source=str(path), input_kind="hdf5",
                  method=method, load_sign=sign, Pc_known=Pc_known, constants=dict(c), notes=tuple(notes))
    if kind == "clamp":
        return EventData("clamp", cat["load"], w, t=cat["t"], censored=cat["censored"], **common)
    cens = cat["censored"] if cat["censored"] is not None and cat["censored"].any() else None
    return EventData("ramp", cat["load"], w, rate=cat["rate"], start=cat["start"], at_Pc=cat["at_Pc"], censored=cens,
                     **common)
