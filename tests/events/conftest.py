"""Fixtures for the event-fit tests: events simulated by our own engine, and synthetic files."""
from __future__ import annotations

import io
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

#: the paper's JKR sphere (docs/systems.md), overdamped Langevin lifetimes beside the exact MFPT:
#: 3 loads x 2 noises, 768 lifetimes a row (about 8 CPU-s)
ENGINE_CONFIG = {
    "name": "events-engine",
    "contact": {"geometry": "sphere", "E_star": 1.0e6, "W": 0.04, "R": 100.0e-6},
    "particle": {"m": 4.2e-9, "tau_L": 0.01},
    "sweep": {"load": {"reduced": [0.3, 0.5, 0.7]}, "noise": {"barrier_over_kT": [4, 7]}},
    "method": ["mfpt", "langevin"],
    "absorb_at": 0.5,
    "seed": 7,
    "langevin": {"model": "overdamped", "dt": "auto", "max_bias": 0.005, "target_rel_error": 0.04,
                 "batch_trajectories": 256, "max_trajectories": 768},
}
QUICK_CONFIG = {
    "name": "events-quick",
    "contact": {"geometry": "sphere", "E_star": 1.0e6, "W": 0.04, "R": 100.0e-6},
    "particle": {"m": 4.2e-9, "tau_L": 0.01},
    "sweep": {"load": {"reduced": [0.3, 0.6]}, "noise": {"barrier_over_kT": [5, 8]}},
    "method": ["mfpt"],
    "absorb_at": 0.5,
}


def _run(cfg_dict, out: Path) -> Path:
    from noisecontact.config import load_config
    from noisecontact.sweep.executors import SerialPool
    from noisecontact.sweep.run import run_sweep

    cfg_path = out.with_suffix(".yaml")
    cfg_path.write_text(yaml.safe_dump(cfg_dict))
    run_sweep(load_config(cfg_path), out, pool=SerialPool(), quiet=True, warn_stream=io.StringIO())
    return out


@pytest.fixture(scope="session")
def engine_results(tmp_path_factory):
    return _run(ENGINE_CONFIG, tmp_path_factory.mktemp("events_engine") / "engine.h5")


@pytest.fixture(scope="session")
def quick_results(tmp_path_factory):
    return _run(QUICK_CONFIG, tmp_path_factory.mktemp("events_quick") / "quick.h5")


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
