"""Ramp files through the whole tool chain: sweep, shards + merge (bit-identical to one run
on any worker count), --resume of a finished run, info, export, plot."""
from __future__ import annotations

import h5py
import numpy as np
from _sweeputil import assert_same_results, cli

from noisecontact.config import parse_config
from noisecontact.store import merge_parts
from noisecontact.sweep.executors import SerialPool
from noisecontact.sweep.run import run_sweep
from noisecontact.sweep.shard import ShardSpec
from noisecontact.testing import ramp_yaml

RAMP = ramp_yaml(rates=[0.3, 1.0, 3.0], noise={"barrier_over_kT": [10.0]}, start={"reduced": 0.5}, rate_method="kramers",
                 method=["ramp_exact", "langevin"], seed=3,
                 langevin={"model": "overdamped", "target_rel_error": 0.25, "lanes": 8})


def test_ramp_shards_merge_export_plot(tmp_path):
    """In process (the CLI's code path without its start-up): one run, two shards merged,
    bit-identical; then the CLI's --resume, info, export and plot on the files."""
    config = parse_config(RAMP)
    run_sweep(config, tmp_path / "one.h5", pool=SerialPool(), quiet=True, handle_signals=False)
    parts = []
    for i in (0, 1):
        parts.append(run_sweep(config, tmp_path / f"part{i}.h5", pool=SerialPool(), quiet=True,
                               handle_signals=False, shard=ShardSpec(i, 2)))
    merge_parts(parts, tmp_path / "merged.h5")
    assert_same_results(tmp_path / "one.h5", tmp_path / "merged.h5")
    cfg = tmp_path / "ramp.yaml"
    cfg.write_text(RAMP)
    with h5py.File(tmp_path / "one.h5", "r") as h5:
        assert h5["grid"].attrs["protocol"] == "ramp"
        np.testing.assert_allclose(h5["grid/loading_rate"][...], h5["results/langevin/loading_rate"][...])
        ev = h5["rupture_loads/langevin/1"]
        assert ev.dtype.names == ("rupture_load", "time", "at_Pc", "censored") and ev.size == 16
        assert ev.attrs["units"] == "rupture_load: N, time: s, at_Pc: 1, censored: 1"
        assert h5["rupture_load_density/ramp_exact/0"].attrs["units"] == "rupture_load: N, density: 1/N"
        assert h5["results/ramp_exact/mean_rupture_load"].attrs["units"] == "N"
    r = cli(["sweep", cfg, "-o", tmp_path / "one.h5", "--resume"], tmp_path)
    assert r.returncode == 0 and "already complete" in r.stderr
    r = cli(["info", tmp_path / "merged.h5"], tmp_path)
    assert r.returncode == 0 and "loading rates in" in r.stdout and "mean rupture load" in r.stdout
    r = cli(["export", tmp_path / "one.h5", "--csv", tmp_path / "csv"], tmp_path)
    assert r.returncode == 0, r.stderr
    head = (tmp_path / "csv" / "langevin.rupture_loads.csv").read_text().splitlines()[0]
    assert head == "row,rupture_load [N],time [s],at_Pc [1],censored [1]"
    assert "mean_rupture_load_stderr [N]" in (tmp_path / "csv" / "langevin.csv").read_text().splitlines()[0]
    r = cli(["plot", tmp_path / "one.h5", "--out", tmp_path / "figs"], tmp_path)
    assert r.returncode == 0 and (tmp_path / "figs" / "one_ramp.png").stat().st_size > 10_000, r.stderr
