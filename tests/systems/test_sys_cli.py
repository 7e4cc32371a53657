"""End to end: `noisecontact sweep` on rolling and fibril configs, same HDF5 contract,
same numbers for any worker count, one-line errors with exit code 2."""
from functools import partial

import numpy as np
import pytest

from noisecontact.store import read_ragged, read_results
from noisecontact.testing import fibrils_yaml, rolling_yaml

from _clirun import cli


def rolling(**rolling_keys) -> str:
    """The rolling sweep (ROLLING), keys of its rolling: section overridden (None drops one)."""
    return rolling_yaml(name="r", rolling={"m": 2.0e-4, **rolling_keys}, bias=[0.5, 0.8],
                        noise={"barrier_over_kT": [2.0]}, method=["drift_exact", "rolling_langevin"],
                        rolling_langevin={"walkers": 64, "target_rel_error": 0.1}, seed=3)


ROLLING = rolling()

FIBRILS = fibrils_yaml(name="f", fibrils={"count": 50, "samples": 200, "target_rel_error": 0.05},
                       load=[0.4, 0.8], noise={"barrier_over_kT": [5.0, 10.0]},
                       method=["fibrils_meanfield", "fibril_bundle"], seed=4)


run = partial(cli, timeout=300)


@pytest.mark.slow
def test_rolling_and_fibril_sweeps(tmp_path):
    (tmp_path / "r.yaml").write_text(ROLLING)
    (tmp_path / "f.yaml").write_text(FIBRILS)
    for name in ("r", "f"):
        for w in (1, 2):
            p = run(["sweep", f"{name}.yaml", "-o", f"{name}{w}.h5", "--workers", str(w), "--quiet"], tmp_path)
            assert p.returncode == 0, p.stderr
    r1, r2 = read_results(tmp_path / "r1.h5"), read_results(tmp_path / "r2.h5")
    assert r1.attrs["system"] == "rolling"
    t = r1.table("rolling_langevin")
    assert set(["F", "reduced_load", "K", "velocity", "velocity_stderr", "rate", "log_rate"]) <= set(t)
    np.testing.assert_array_equal(t["velocity"], r2.table("rolling_langevin")["velocity"])
    np.testing.assert_allclose(r1.table("drift_exact")["rate"], r1.table("drift_exact")["velocity"] / 1e-6)
    f1, f2 = read_results(tmp_path / "f1.h5"), read_results(tmp_path / "f2.h5")
    b = f1.table("fibril_bundle")
    np.testing.assert_array_equal(b["mean_rupture_time"], f2.table("fibril_bundle")["mean_rupture_time"])
    assert np.all(np.isfinite(f1.table("fibrils_meanfield")["log_rate"]))
    wt = read_ragged(tmp_path / "f1.h5", "waiting_times", "fibril_bundle", 3)
    assert wt.size == b["n_samples"][3]


def test_bad_rolling_config_is_one_line_exit_2(tmp_path):
    (tmp_path / "bad.yaml").write_text(rolling(m=None))
    p = run(["sweep", "bad.yaml", "-o", "x.h5"], tmp_path)
    assert p.returncode == 2
    assert "rolling.m" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.h5").exists()
