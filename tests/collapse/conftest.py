"""Fixtures for the collapse tests: a real Kramers/MFPT results file."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def fig2_results(tmp_path_factory):
    """The shipped fig. 2 config (kramers + mfpt), run in-process (about a second)."""
    from noisecontact.config import load_config
    from noisecontact.sweep.executors import SerialPool
    from noisecontact.sweep.run import run_sweep
    from pathlib import Path

    cfg = load_config(Path(__file__).resolve().parents[2] / "configs" / "fig2_kramers_sphere.yaml")
    out = tmp_path_factory.mktemp("fig2") / "fig2.h5"
    import io

    run_sweep(cfg, out, pool=SerialPool(), quiet=True, warn_stream=io.StringIO())
    return out, cfg
