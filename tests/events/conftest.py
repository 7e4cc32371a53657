"""Fixtures for the event-fit tests: events simulated by our own engine, and synthetic files."""
from __future__ import annotations

import io
from pathlib import Path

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
#: the paper's JKR sphere pulled from zero load (protocol: ramp): 2 rates x 2 noises, 300 overdamped
#: pulls a row beside ramp_exact on the exact MFPT rates; v tau0 = 3e-3 and 3e-2, inside the
#: adiabatic limit (docs/ramps.md: it fails from v tau0 ~ 0.3); a few CPU-s
RAMP_ENGINE_CONFIG = {
    "name": "events-ramp-engine",
    "protocol": "ramp",
    "contact": {"geometry": "sphere", "E_star": 1.0e6, "W": 0.04, "R": 100.0e-6},
    "particle": {"m": 4.2e-9, "tau_L": 0.01},
    "ramp": {"start": {"reduced": 0.0}, "rate_method": "mfpt"},
    "sweep": {"loading_rate": {"reduced": [3.0e-3, 3.0e-2]}, "noise": {"barrier_over_kT": [10, 20]}},
    "method": ["ramp_exact", "langevin"],
    "absorb_at": 0.5,
    "seed": 11,
    "langevin": {"model": "overdamped", "target_rel_error": 0.0578, "batch_trajectories": 300},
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
def ramp_engine_results(tmp_path_factory):
    return _run(RAMP_ENGINE_CONFIG, tmp_path_factory.mktemp("events_ramp_engine") / "ramp_engine.h5")


@pytest.fixture(scope="session")
def quick_results(tmp_path_factory):
    return _run(QUICK_CONFIG, tmp_path_factory.mktemp("events_quick") / "quick.h5")
