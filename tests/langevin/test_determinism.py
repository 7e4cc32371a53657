"""Same seed => bit-identical results for any worker count; waiting times are stored."""
import numpy as np

from noisecontact.store import read_ragged, read_results
from noisecontact.sweep.executors import SerialPool, make_pool
from noisecontact.sweep.run import run_sweep

LG = "target_rel_error: 0.1, batch_trajectories: 40, lanes: 16"


def _cfg(make_config, seed=3, store_waiting_times=True):
    cfg = make_config("sphere", loads=(0.4, 0.7), barriers=(2, 3), methods=("langevin",),
                      langevin=LG, seed=seed, store_waiting_times=store_waiting_times)
    return cfg


def test_bit_identical_across_workers_and_repeats(tmp_path, config_factory):
    cfg = _cfg(config_factory)
    a = run_sweep(cfg, tmp_path / "a.h5", pool=SerialPool(), quiet=True)
    pool = make_pool(2)
    try:
        b = run_sweep(cfg, tmp_path / "b.h5", pool=pool, quiet=True)
    finally:
        pool.close()
        pool.join()
    c = run_sweep(cfg, tmp_path / "c.h5", pool=SerialPool(), quiet=True)
    ta, tb, tc = (read_results(p).tables["langevin"] for p in (a, b, c))
    skip = {"wall_time"}  # the only machine-dependent column
    for name in ta:
        if name in skip:
            continue
        np.testing.assert_array_equal(ta[name], tb[name], err_msg=name)
        np.testing.assert_array_equal(ta[name], tc[name], err_msg=name)
    # several batches ran (so batch streams are exercised), waiting times stored per row
    assert np.all(ta["n_trajectories"] > 40)
    for row in range(4):
        wa = read_ragged(a, "waiting_times", "langevin", row)
        wb = read_ragged(b, "waiting_times", "langevin", row)
        assert wa.dtype.names == ("t", "censored")
        assert wa.size == ta["n_trajectories"][row]
        np.testing.assert_array_equal(wa, wb)
        assert np.isclose(wa["t"].sum(), ta["total_time"][row], rtol=1e-12)


def test_different_seed_changes_numbers_and_no_waiting_times_when_disabled(tmp_path, config_factory):
    a = run_sweep(_cfg(config_factory, seed=3), tmp_path / "a.h5", pool=SerialPool(), quiet=True)
    b = run_sweep(_cfg(config_factory, seed=4, store_waiting_times=False), tmp_path / "b.h5",
                  pool=SerialPool(), quiet=True)
    ra, rb = read_results(a).tables["langevin"], read_results(b).tables["langevin"]
    assert not np.array_equal(ra["total_time"], rb["total_time"])
    assert read_ragged(b, "waiting_times", "langevin", 0) is None
    assert set(ra["stop_reason"]) <= {b"target"}
