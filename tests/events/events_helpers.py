"""Helpers of the event-fit tests (importable by name from tests/events; conftest.py is not)."""
from __future__ import annotations

import h5py
import numpy as np


def add_ramp_events(path: Path, true: dict, rates, n_per_row: int, seed: int = 0, method: str = "langevin"):
    """Write synthetic ramp events into a results file in the ramp layout: /rupture_loads/<method>/<row>
    (rupture_load signed like P, time, at_Pc) and /results/<method>/ loading_rate, K, kT_eff,
    start_load, done; every row of the file's grid gets one loading rate (cycled) at noise w = 1."""
    from noisecontact.events.simulate import draw_ramp

    rng = np.random.default_rng(seed)
    with h5py.File(path, "r+") as h5:
        n_rows = h5["grid/K"].shape[0]
        Pc_signed = float(h5["results"].attrs["Pc"])
        K = np.full(n_rows, float(h5["grid/K"][0]))
        r = np.array([rates[i % len(rates)] for i in range(n_rows)], dtype=float)
        g = h5.require_group(f"results/{method}")
        m, tau = float(h5["results"].attrs["m"]), float(h5["results"].attrs["tau_L"])
        for name, v in (("loading_rate", r), ("K", K), ("kT_eff", m * K * tau / 2), ("start_load", np.zeros(n_rows)),
                        ("done", np.ones(n_rows, dtype=np.uint8))):
            g.create_dataset(name, data=v)
        ev = h5.require_group(f"rupture_loads/{method}")
        dt = np.dtype([("rupture_load", "f8"), ("time", "f8"), ("at_Pc", "?")])
        for row in range(n_rows):
            F, atom = draw_ramp(np.full(n_per_row, r[row]), np.zeros(n_per_row), np.ones(n_per_row),
                                dict(true, Pc=abs(Pc_signed)), 1.0, rng)
            a = np.empty(n_per_row, dtype=dt)
            a["rupture_load"] = np.sign(Pc_signed) * F
            a["time"] = F / r[row]
            a["at_Pc"] = atom
            ev.create_dataset(str(row), data=a)
    return path
