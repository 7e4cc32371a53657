"""Sharding and merge: shards 1..N merged are bit-identical to the unsharded run."""
from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest
from _sweeputil import LANGEVIN, SMALL, TINY, assert_same_results, cli, one_line_error

from noisecontact import methods
from noisecontact.store import merge_parts
from noisecontact.config import parse_config
from noisecontact.errors import InputError
from noisecontact.methods import Method, MethodResult
from noisecontact.store import read_results
from noisecontact.sweep.executors import SerialPool
from noisecontact.sweep.run import run_sweep
from noisecontact.sweep.shard import ShardSpec, assign, parse_shard, shard_rows

# ------------------------------------------------------------------------------------
# a synthetic method exercising everything the layout has: ragged rows (some absent,
# different lengths), text columns of varying width, int columns, per-row warnings,
# row-dependent cost (so the balancing is not plain round-robin)

WT = np.dtype([("t", "<f8"), ("censored", "u1")])


def _rag_run(config, rows):
    idx = rows.index
    name = np.array([("r" * (1 + int(i) % 4)) for i in idx]).astype("S")
    ragged = []
    for j, i in enumerate(idx.tolist()):
        if i % 3 == 2:
            ragged.append(None)
        else:
            a = np.zeros(1 + i % 5, dtype=WT)
            a["t"] = np.sqrt(np.arange(a.size) + i * rows.K[j])
            a["censored"] = np.arange(a.size) % 2
            ragged.append(a)
    warnings = [f"rag: row {i} flagged" for i in idx.tolist() if i % 7 == 0]  # per row: pure
    return MethodResult({"value": np.log1p(rows.K * (idx + 1)), "label": name, "count": idx * 3},
                        ragged={"waiting_times": ragged}, warnings=warnings)


RAG = Method("ragtest", _rag_run, {"value": "1", "label": "", "count": "1"}, stochastic=True, batch_size=3,
             cost=lambda config, rows: 1e-3 * (1 + rows.index % 5), description="test method")


@pytest.fixture
def ragtest(monkeypatch):
    monkeypatch.setitem(methods.METHODS, "ragtest", lambda: RAG)


def _langevin_available():
    try:
        parse_config(LANGEVIN)
        return True
    except Exception:  # noqa: BLE001 - another engineer's method; absent or unfinished
        return False


CONFIGS = {
    "kramers_mfpt": SMALL,
    "tiny": TINY,
    "ragged": SMALL.replace("method: [kramers, mfpt]", "method: [ragtest, kramers]"),
    "langevin": LANGEVIN,
}


def _sweep(cfg, out, **kw):
    return run_sweep(cfg, out, pool=SerialPool(), quiet=True, handle_signals=False, **kw)


@pytest.mark.parametrize("which", list(CONFIGS))
def test_shards_merge_bit_identical(tmp_path, ragtest, which):
    if which == "langevin" and not _langevin_available():
        pytest.skip("method 'langevin' not registered/parsable in this checkout")
    cfg = parse_config(CONFIGS[which])
    ref = _sweep(cfg, tmp_path / "ref.h5")
    n_rows = len(cfg.grid())
    counts = (1, 2, 3, 7) if which != "tiny" else (1, 2, 3, 7, 25)
    for n in counts:
        parts = []
        for i in range(n):
            parts.append(_sweep(cfg, tmp_path / f"n{n}_{i}.h5", shard=ShardSpec(i, n)))
        owned = []
        for p in parts:
            with h5py.File(p) as f:
                if n > 1:
                    assert f.attrs["shard"] == f"{parts.index(p)}/{n}" and not f.attrs["complete"]
                    rows = f["shard/rows"][...]
                    for m in cfg.methods:
                        np.testing.assert_array_equal(np.flatnonzero(f["results"][m]["done"][...]), rows)
                    owned.append(rows)
        if n > 1:
            allrows = np.concatenate(owned)
            assert np.array_equal(np.sort(allrows), np.arange(n_rows))  # a partition of the grid
        merged = merge_parts(parts, tmp_path / f"merged{n}.h5")
        assert merged["missing"] == []
        assert_same_results(ref, tmp_path / f"merged{n}.h5")
        res = read_results(tmp_path / f"merged{n}.h5")
        assert res.attrs["complete"]
    if which == "ragged":  # the ragged groups really are there and merged
        with h5py.File(tmp_path / "merged7.h5") as f:
            g = f["waiting_times/ragtest"]
            assert sorted(map(int, g)) == [i for i in range(n_rows) if i % 3 != 2]
            assert g["4"].dtype == WT and g["4"].shape == (5,)
            assert f["results/ragtest/label"].dtype == np.dtype("S4")


def test_shard_file_is_not_taken_for_a_complete_result(tmp_path):
    cfg = parse_config(SMALL)
    p = _sweep(cfg, tmp_path / "p.h5", shard=ShardSpec(1, 3))
    with pytest.raises(InputError, match=r"shard 1/3 .*noisecontact merge"):
        read_results(p)
    assert read_results(p, allow_incomplete=True).attrs["shard"] == "1/3"


# ------------------------------------------------------------------------------------
# assignment


def test_parse_shard():
    assert parse_shard("0/4") == ShardSpec(0, 4, "0/4")
    assert parse_shard(" 3 / 4 ").index == 3
    for bad in ("4/4", "-1/4", "1/0", "a/b", "1", "1/2/3", ""):
        with pytest.raises(InputError, match="--shard"):
            parse_shard(bad)
    env = {"SLURM_ARRAY_TASK_ID": "12", "SLURM_ARRAY_TASK_COUNT": "4", "SLURM_ARRAY_TASK_MIN": "10"}
    assert (parse_shard("slurm", env).index, parse_shard("slurm", env).count) == (2, 4)
    step = dict(env, SLURM_ARRAY_TASK_ID="16", SLURM_ARRAY_TASK_STEP="2")
    assert parse_shard("slurm", step).index == 3
    with pytest.raises(InputError, match="not on the array's grid"):
        parse_shard("slurm", dict(step, SLURM_ARRAY_TASK_ID="15"))
    with pytest.raises(InputError, match="outside"):
        parse_shard("slurm", dict(env, SLURM_ARRAY_TASK_ID="14"))
    with pytest.raises(InputError, match="SLURM_ARRAY_TASK_ID"):
        parse_shard("slurm", {})


def test_assignment_deterministic_balanced_and_complete():
    rng = np.random.default_rng(0)
    costs = rng.lognormal(0, 2, size=500)
    for n in (1, 2, 3, 7, 64, 600):
        a = assign(costs, n)
        assert np.array_equal(a, assign(costs.copy(), n))  # deterministic
        assert a.min() >= 0 and a.max() < n
        loads = np.bincount(a, weights=costs, minlength=n)
        if n < costs.size:
            # LPT: no shard exceeds the lightest by more than the largest single row cost
            # (quantised costs are within 1.1% of the true ones)
            assert loads.max() - loads.min() <= costs.max() * 1.02 + 1e-12
        else:
            assert np.bincount(a, minlength=n).max() == 1  # one row at most per shard
    # equal costs: round-robin
    np.testing.assert_array_equal(assign(np.ones(10), 3), np.arange(10) % 3)
    # last-bit noise in the cost estimate does not move rows between shards
    wobble = costs * (1 + 1e-13 * rng.standard_normal(costs.size))
    assert np.array_equal(assign(costs, 7), assign(wobble, 7))


def test_cost_aware_balance_uses_method_costs(ragtest):
    cfg = parse_config(SMALL.replace("method: [kramers, mfpt]", "method: [ragtest]"))
    rows = [shard_rows(cfg, ShardSpec(i, 4)) for i in range(4)]
    cost = 1e-3 * (1 + np.arange(20) % 5)
    loads = [cost[r].sum() for r in rows]
    assert max(loads) - min(loads) <= cost.max() + 1e-12
    assert sorted(np.concatenate(rows).tolist()) == list(range(20))


# ------------------------------------------------------------------------------------
# merge refusals (CLI: one line, exit 2)


@pytest.fixture
def shards(tmp_path):
    cfg = parse_config(SMALL)
    parts = [_sweep(cfg, tmp_path / f"p{i}.h5", shard=ShardSpec(i, 3)) for i in range(3)]
    return cfg, parts


def test_merge_refuses_missing_rows_lists_them(tmp_path, shards):
    cfg, parts = shards
    line = one_line_error(cli(["merge", parts[0], parts[2], "-o", "all.h5"], tmp_path))
    missing = shard_rows(cfg, ShardSpec(1, 3))
    assert f"{missing.size} of 20 rows missing" in line and str(missing[0]) in line
    assert "the rows of shard 1 of 3" in line
    assert not (tmp_path / "all.h5").exists()
    r = cli(["merge", parts[0], parts[2], "-o", "all.h5", "--allow-partial"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "rows missing, merged anyway" in r.stderr
    with h5py.File(tmp_path / "all.h5") as f:
        assert f.attrs["merge_allow_partial"] and not f.attrs["complete"]
        assert f.attrs["n_missing"] == missing.size
        np.testing.assert_array_equal(f["merge/missing_rows"][...], missing)
        assert np.all(np.isnan(f["results/mfpt/log_rate"][...][missing]))
        assert not f["results/mfpt/done"][...][missing].any()
    res = read_results(tmp_path / "all.h5")
    assert any("--allow-partial" in w for w in res.warnings)


def test_merge_refuses_duplicates(tmp_path, shards):
    _, parts = shards
    shutil.copy(parts[1], tmp_path / "copy.h5")
    line = one_line_error(cli(["merge", *parts, "copy.h5", "-o", "all.h5"], tmp_path))
    assert "in both" in line and "copy.h5" in line
    line = one_line_error(cli(["merge", parts[0], parts[0], "-o", "all.h5"], tmp_path))
    assert "given twice" in line
    assert not (tmp_path / "all.h5").exists()


def test_merge_refuses_mixed_sweeps(tmp_path, shards):
    _, parts = shards
    other = parse_config(SMALL.replace("seed: 7", "seed: 8"))
    o = _sweep(other, tmp_path / "o1.h5", shard=ShardSpec(1, 3))
    line = one_line_error(cli(["merge", parts[0], o, parts[2], "-o", "all.h5"], tmp_path))
    assert "differs" in line and "o1.h5" in line
    # a code-version mismatch
    shutil.copy(parts[1], tmp_path / "v.h5")
    with h5py.File(tmp_path / "v.h5", "a") as f:
        f.attrs["noisecontact_version"] = "9.9.9"
    line = one_line_error(cli(["merge", parts[0], "v.h5", parts[2], "-o", "all.h5"], tmp_path))
    assert "noisecontact version" in line and "9.9.9" in line
    # the same version string, another build
    shutil.copy(parts[1], tmp_path / "b.h5")
    with h5py.File(tmp_path / "b.h5", "a") as f:
        f.attrs["noisecontact_source_sha256"] = "e" * 64
    line = one_line_error(cli(["merge", parts[0], "b.h5", parts[2], "-o", "all.h5"], tmp_path))
    assert "another noisecontact build" in line and "source eeeeeeeeeeee" in line
    # a first part without a hash does not hide two others' different builds
    shutil.copy(parts[0], tmp_path / "nohash.h5")
    with h5py.File(tmp_path / "nohash.h5", "a") as f:
        del f.attrs["noisecontact_source_sha256"]
    line = one_line_error(cli(["merge", "nohash.h5", "b.h5", parts[2], "-o", "all.h5"], tmp_path))
    assert "another noisecontact build" in line
    # parts of one build, one of unknown build: merged, and the file records no build
    r = cli(["merge", "nohash.h5", *parts[1:], "-o", "mixed.h5"], tmp_path)
    assert r.returncode == 0, r.stderr
    with h5py.File(tmp_path / "mixed.h5") as f:
        assert "noisecontact_source_sha256" not in f.attrs
    # shards of a different splitting (2 vs 3 shards)
    cfg = parse_config(SMALL)
    q = _sweep(cfg, tmp_path / "q.h5", shard=ShardSpec(1, 2))
    line = one_line_error(cli(["merge", parts[0], q, "-o", "all.h5"], tmp_path))
    assert "different splittings" in line
    assert not (tmp_path / "all.h5").exists()


def test_merge_output_exists_and_missing_part(tmp_path, shards):
    _, parts = shards
    (tmp_path / "all.h5").write_bytes(b"precious")
    line = one_line_error(cli(["merge", *parts, "-o", "all.h5"], tmp_path))
    assert "exists" in line and "--overwrite" in line
    assert (tmp_path / "all.h5").read_bytes() == b"precious"
    line = one_line_error(cli(["merge", *parts, "nope.h5", "-o", "x.h5"], tmp_path))
    assert "nope.h5: no such file" in line
    # --overwrite replaces only noisecontact results (issue 15): not a file of someone else's
    line = one_line_error(cli(["merge", *parts, "-o", "all.h5", "--overwrite", "--quiet"], tmp_path))
    assert "all.h5" in line and "not an HDF5 file" in line
    assert (tmp_path / "all.h5").read_bytes() == b"precious"
    shutil.copy(parts[0], tmp_path / "all.h5")  # a results file: replaced
    r = cli(["merge", *parts, "-o", "all.h5", "--overwrite", "--quiet"], tmp_path)
    assert r.returncode == 0 and h5py.is_hdf5(tmp_path / "all.h5")


def test_cli_shard_and_merge_roundtrip(tmp_path):
    (tmp_path / "c.yaml").write_text(SMALL)
    assert cli(["sweep", "c.yaml", "-o", "ref.h5", "--quiet"], tmp_path).returncode == 0
    for i in range(2):
        r = cli(["sweep", "c.yaml", "--shard", f"{i}/2", "-o", f"p{i}.h5", "--quiet"], tmp_path)
        assert r.returncode == 0, r.stderr
    r = cli(["merge", "p0.h5", "p1.h5", "-o", "all.h5"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert_same_results(tmp_path / "ref.h5", tmp_path / "all.h5")
    r = cli(["sweep", "c.yaml", "--shard", "1/2", "--dry-run"], tmp_path)
    assert r.returncode == 0 and "shard    1/2" in r.stdout and "10 of 20 rows" in r.stdout
    for bad in ("2/2", "x"):
        line = one_line_error(cli(["sweep", "c.yaml", "--shard", bad, "-o", "bad.h5"], tmp_path))
        assert "--shard" in line
    line = one_line_error(cli(["sweep", "c.yaml", "--shard", "slurm", "-o", "bad.h5"], tmp_path,
                              env_extra={"SLURM_ARRAY_TASK_ID": "", "SLURM_ARRAY_TASK_COUNT": ""}))
    assert "SLURM_ARRAY_TASK_ID" in line
    assert not list(tmp_path.glob("bad.h5*"))
