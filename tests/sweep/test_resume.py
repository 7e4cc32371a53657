"""Resume: what is refused, what is detected, what is recomputed (in-process and CLI)."""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from _sweeputil import SMALL, assert_same_results, cli, one_line_error

from noisecontact.config import parse_config
from noisecontact.errors import InputError
from noisecontact.methods import get_method
from noisecontact.store import journal_path, read_results
from noisecontact.sweep.executors import SerialPool
from noisecontact.sweep.run import open_writer, run_rows_isolated, run_sweep
from noisecontact.sweep.shard import ShardSpec
from noisecontact.sweep.tasks import work_units


def _sweep(cfg, out, **kw):
    return run_sweep(cfg, out, pool=SerialPool(), quiet=True, handle_signals=False, **kw)


def _compute(cfg, unit):
    """A work unit's result through the public path a worker takes (`run_rows_isolated`)."""
    return run_rows_isolated(get_method(unit.method), cfg, cfg.grid().take(unit.index))


def _half_done(cfg, out, fraction=0.5, **kw):
    """Commit about `fraction` of the work units, as a killed run would leave them."""
    methods = [get_method(m) for m in cfg.methods]
    w = open_writer(out, cfg, cfg.grid(), methods, **kw)
    units = [u for m in methods for u in work_units(m, w.todo(m.name), 3)]
    for u in units[: int(len(units) * fraction)]:
        w.commit(u.method, u.index, _compute(cfg, u))
    w.close()  # as the death of the process would: the journal lock is released
    return w


@pytest.fixture
def cfg():
    return parse_config(SMALL)


@pytest.fixture
def ref(tmp_path, cfg):
    return _sweep(cfg, tmp_path / "ref.h5")


def test_resume_completes_identically_and_recomputes_only_missing(tmp_path, cfg, ref, monkeypatch):
    out = tmp_path / "out.h5"
    w = _half_done(cfg, out)
    done_before = {m: w.done(m) for m in cfg.methods}
    assert 0 < sum(d.sum() for d in done_before.values()) < 40
    computed = []
    import noisecontact.sweep.run as runmod

    real = runmod.run_rows_isolated  # what each work unit runs (a serial pool: in this process)
    monkeypatch.setattr(runmod, "run_rows_isolated",
                        lambda m, c, rows: (computed.append((m.name, np.asarray(rows.index))), real(m, c, rows))[1])
    _sweep(cfg, out, resume=True)
    for method, index in computed:  # only rows that were not committed were recomputed
        assert not done_before[method][index].any()
    assert sum(i.size for _, i in computed) == sum((~d).sum() for d in done_before.values())
    assert_same_results(ref, out)
    assert not journal_path(out).exists()


def test_resume_with_different_max_batch_and_shard_journal(tmp_path, cfg):
    ref = _sweep(cfg, tmp_path / "ref.h5", shard=ShardSpec(1, 3))
    out = tmp_path / "out.h5"
    _half_done(cfg, out, shard=ShardSpec(1, 3))
    _sweep(cfg, out, resume=True, shard=ShardSpec(1, 3), max_batch=2)
    assert_same_results(ref, out)


@pytest.mark.parametrize("change,needle", [
    (lambda t: t.replace("seed: 7", "seed: 8"), "different seed"),
    (lambda t: t.replace("[2, 5, 10, 20]", "[2, 5, 10, 21]"), "different config"),
])
def test_resume_refuses_other_config_or_seed(tmp_path, cfg, change, needle):
    out = tmp_path / "out.h5"
    _half_done(cfg, out)
    (tmp_path / "c.yaml").write_text(change(SMALL))
    before = sorted(p.name for p in (journal_path(out) / "units").iterdir())
    line = one_line_error(cli(["sweep", "c.yaml", "-o", "out.h5", "--resume"], tmp_path))
    assert needle in line and "--overwrite" in line
    assert sorted(p.name for p in (journal_path(out) / "units").iterdir()) == before  # untouched


@pytest.mark.parametrize("key,value,needle", [
    ("journal_version", 999, "journal format version"),
    ("format_version", 999, "file format version"),
    ("noisecontact_version", "0.0.1", "noisecontact version"),
    ("noisecontact_source_sha256", "f" * 64, "another noisecontact build"),
])
def test_resume_refuses_other_format_or_code_version(tmp_path, cfg, key, value, needle):
    out = tmp_path / "out.h5"
    _half_done(cfg, out)
    hdr = journal_path(out) / "header.json"
    h = json.loads(hdr.read_text())
    h[key] = value
    hdr.write_text(json.dumps(h))
    with pytest.raises(InputError, match=needle):
        _sweep(cfg, out, resume=True)


def test_resume_refuses_other_shard(tmp_path, cfg):
    out = tmp_path / "out.h5"
    _half_done(cfg, out, shard=ShardSpec(0, 2))
    with pytest.raises(InputError, match="different shard"):
        _sweep(cfg, out, resume=True, shard=ShardSpec(1, 2))
    with pytest.raises(InputError, match="different shard"):
        _sweep(cfg, out, resume=True)


def test_resume_refuses_a_shard_packed_by_other_cost_estimates(tmp_path, cfg):
    # the same config and N packed differently (a cost model of other code, same version
    # string): refused in one line that says why and names the version
    from noisecontact import __version__

    out = tmp_path / "out.h5"
    _half_done(cfg, out, shard=ShardSpec(0, 2))
    hdr = journal_path(out) / "header.json"
    h = json.loads(hdr.read_text())
    h["shard_assignment_sha256"] = "0" * 64
    hdr.write_text(json.dumps(h))
    with pytest.raises(InputError, match="different shard assignment") as e:
        _sweep(cfg, out, resume=True, shard=ShardSpec(0, 2))
    msg = str(e.value)
    assert "\n" not in msg and "cost estimates" in msg and f"version {__version__}" in msg and "--overwrite" in msg
    assert "source " in msg  # the build, which the version string alone does not tell apart


@pytest.mark.parametrize("damage", ["flip", "truncate", "empty"])
def test_corrupt_record_detected_and_recomputed(tmp_path, cfg, ref, damage):
    out = tmp_path / "out.h5"
    _half_done(cfg, out)
    recs = sorted((journal_path(out) / "units").glob("*.npz"))
    victim = recs[len(recs) // 2]
    data = bytearray(victim.read_bytes())
    if damage == "flip":
        data[len(data) // 2] ^= 0x40
    elif damage == "truncate":
        data = data[: len(data) // 2]
    else:
        data = b""
    victim.write_bytes(bytes(data))
    (journal_path(out) / "units" / ".tmp-123-abc-x.npz").write_bytes(b"half a record")  # kill mid-write
    (tmp_path / "c.yaml").write_text(SMALL)
    r = cli(["sweep", "c.yaml", "-o", "out.h5", "--resume", "--quiet"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"discarded journal record {victim.name}" in r.stderr
    assert_same_results(ref, out)


def test_half_assembled_final_file_is_rebuilt(tmp_path, cfg, ref):
    """A kill while assembling the HDF5 at the very end leaves a garbage .partial beside a
    complete journal: resume rebuilds the file from the journal."""
    out = tmp_path / "out.h5"
    _half_done(cfg, out, fraction=1.0)
    (tmp_path / "out.h5.partial").write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)
    _sweep(cfg, out, resume=True)
    assert_same_results(ref, out)
    assert not (tmp_path / "out.h5.partial").exists()


def test_cli_leftover_partial_needs_resume_or_overwrite(tmp_path, cfg, ref):
    out = tmp_path / "out.h5"
    _half_done(cfg, out)
    (tmp_path / "c.yaml").write_text(SMALL)
    line = one_line_error(cli(["sweep", "c.yaml", "-o", "out.h5"], tmp_path))
    assert "--resume" in line and "--overwrite" in line and "partial.d" in line
    line = one_line_error(cli(["sweep", "c.yaml", "-o", "out.h5", "--resume", "--overwrite"], tmp_path))
    assert "contradict" in line
    r = cli(["sweep", "c.yaml", "-o", "out.h5", "--overwrite", "--quiet"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert_same_results(ref, out)


def test_cli_resume_on_finished_output(tmp_path, cfg):
    (tmp_path / "c.yaml").write_text(SMALL)
    assert cli(["sweep", "c.yaml", "-o", "out.h5", "--quiet"], tmp_path).returncode == 0
    before = (tmp_path / "out.h5").read_bytes()
    r = cli(["sweep", "c.yaml", "-o", "out.h5", "--resume"], tmp_path)
    assert r.returncode == 0 and "already complete" in r.stderr  # requeues are idempotent
    assert (tmp_path / "out.h5").read_bytes() == before
    (tmp_path / "d.yaml").write_text(SMALL.replace("seed: 7", "seed: 9"))
    line = one_line_error(cli(["sweep", "d.yaml", "-o", "out.h5", "--resume"], tmp_path))
    assert "not a finished run of this config" in line
    assert (tmp_path / "out.h5").read_bytes() == before


def test_cli_resume_without_journal_starts_fresh(tmp_path, cfg, ref):
    (tmp_path / "c.yaml").write_text(SMALL)
    r = cli(["sweep", "c.yaml", "-o", "out.h5", "--resume", "--quiet"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert_same_results(ref, tmp_path / "out.h5")


def test_existing_output_refused_before_any_work(tmp_path):
    (tmp_path / "c.yaml").write_text(SMALL)
    (tmp_path / "out.h5").write_bytes(b"precious")
    line = one_line_error(cli(["sweep", "c.yaml", "-o", "out.h5", "--shard", "0/2"], tmp_path))
    assert "exists" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml", "out.h5"]
    assert (tmp_path / "out.h5").read_bytes() == b"precious"


def test_writer_refuses_double_commit_and_foreign_rows(tmp_path, cfg):
    w = _half_done(cfg, tmp_path / "o.h5", fraction=0, shard=ShardSpec(0, 2))
    u = work_units(get_method("kramers"), w.todo("kramers"))[0]
    res = _compute(cfg, u)
    w.commit("kramers", u.index, res)
    with pytest.raises(ValueError, match="twice"):
        w.commit("kramers", u.index, res)
    other = np.flatnonzero(~w.owned)[:2]
    with pytest.raises(ValueError, match="not owned"):
        w.commit("mfpt", other, res)
    w.abandon()
    assert not list(tmp_path.iterdir())


def test_interrupted_info_points_to_journal(tmp_path, cfg):
    w = _half_done(cfg, tmp_path / "out.h5")
    # issue 15 item 6: `info` on an unfinished run prints what the journal holds (exit 0)
    r = cli(["info", "out.h5"], tmp_path)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert "journal" in r.stdout and "UNFINISHED" in r.stdout and "--resume" in r.stdout
    for m in cfg.methods:
        assert f"{int(w.done(m).sum())}/{len(cfg.grid())} rows committed" in r.stdout
    with pytest.raises(InputError, match="a sweep journal"):
        read_results(tmp_path / "out.h5.partial.d")
    with pytest.raises(InputError, match="no such file"):
        read_results(tmp_path / "out.h5")


def test_two_sweeps_never_share_a_journal(tmp_path, cfg):
    out = tmp_path / "out.h5"
    w = _half_done(cfg, out)
    from noisecontact.store.journal import Journal

    fd = Journal(journal_path(out)).lock()  # a sweep is running on it
    try:
        with pytest.raises(InputError, match="another sweep .*pid"):
            _sweep(cfg, out, resume=True)
        with pytest.raises(InputError, match="another sweep"):
            _sweep(cfg, out, overwrite=True)  # --overwrite does not delete a live journal either
    finally:
        import os

        os.close(fd)
    assert w.done("kramers").any()
    _sweep(cfg, out, resume=True)


def test_resume_of_a_journal_without_a_source_hash(tmp_path, cfg):
    # journals of builds before the source hash resume on the version check alone
    out = tmp_path / "out.h5"
    _half_done(cfg, out)
    hdr = journal_path(out) / "header.json"
    h = json.loads(hdr.read_text())
    del h["noisecontact_source_sha256"]
    hdr.write_text(json.dumps(h))
    _sweep(cfg, out, resume=True)
    with h5py.File(out) as f:  # rows of an unknown build: the file records no build
        assert "noisecontact_version" in f.attrs and "noisecontact_source_sha256" not in f.attrs
