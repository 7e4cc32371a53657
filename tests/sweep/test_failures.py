"""Failures never lose committed work: a failed work unit, a full disk during a commit or
while the final file is assembled, a row whose method raises (issue 15, items 1 and 3).

Faults are injected in-process without privileges: the `os` module seen by the journal
(`os.write`) or by the HDF5 writer (`FailSoftFile`'s `os.pwrite`) is replaced by one whose
call number k and every later call raise OSError(ENOSPC) - a disk that fills up and stays
full.  One test repeats it on a real, tiny tmpfs in a user namespace when `unshare -rm`
works (it needs no root; skipped otherwise), because the exit-139 crash was a real process.
"""
from __future__ import annotations

import dataclasses
import errno
import hashlib
import os
import shutil
import subprocess
import sys
import types

import h5py
import numpy as np
import pytest
from _sweeputil import SMALL, assert_same_results, cli_inproc

from noisecontact import methods
from noisecontact.config import parse_config
from noisecontact.errors import RunError
from noisecontact.methods import get_method
from noisecontact.store import journal_path, read_results
from noisecontact.store import journal as journal_mod
from noisecontact.store import layout as layout_mod
from noisecontact.sweep.executors import SerialPool
from noisecontact.sweep.run import run_sweep

# ------------------------------------------------------------------------------------
# helpers


def _failing_os(name: str, fail_at: int, err: int = errno.ENOSPC):
    """A stand-in for the `os` module whose `name` raises OSError(err) from call `fail_at` on."""
    real = getattr(os, name)
    calls = {"n": 0}

    def f(*a, **k):
        calls["n"] += 1
        if calls["n"] >= fail_at:
            raise OSError(err, os.strerror(err))
        return real(*a, **k)

    fake = types.ModuleType("os")
    fake.__dict__.update(os.__dict__)
    setattr(fake, name, f)
    return fake, calls


def _records(out):
    d = journal_path(out) / "units"
    return sorted(p.name for p in d.glob("*.npz")) if d.exists() else []


def _committed_rows(out):
    n = 0
    for p in (journal_path(out) / "units").glob("*.npz"):
        with np.load(p) as z:
            n += z["index"].size
    return n


def _one_line(r, code):
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    assert r.returncode == code, (r.returncode, r.stderr)
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr and "h5py" not in r.stderr
    return lines[0]


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    return run_sweep(parse_config(SMALL), d / "ref.h5", pool=SerialPool(), quiet=True, handle_signals=False)


@pytest.fixture
def work(tmp_path, ref):
    (tmp_path / "c.yaml").write_text(SMALL)
    return tmp_path


SWEEP = ["sweep", "c.yaml", "-o", "out.h5", "--workers", "1", "--quiet", "--max-batch", "3"]


def _resume_identical(work, ref, capsys, monkeypatch, resumed=True):
    r = cli_inproc(["sweep", "c.yaml", "-o", "out.h5", "--workers", "1", "--resume"], work, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr
    assert ("resuming" in r.stderr) == bool(resumed)
    assert_same_results(ref, work / "out.h5")
    assert not journal_path(work / "out.h5").exists() and not (work / "out.h5.partial").exists()


# ------------------------------------------------------------------------------------
# 1. a failure never deletes committed work


class _DiesAfter(SerialPool):
    """A pool whose worker dies after `k` work units (as an OOM-killed worker reports it)."""

    def __init__(self, k):
        self.k = k

    def imap_unordered(self, fn, iterable):
        for i, x in enumerate(iterable):
            if i == self.k:
                raise RuntimeError("worker 0 died (exit status -9: killed)")
            yield fn(x)


@pytest.mark.parametrize("k", [0, 1, 7])
def test_failure_in_unit_k_keeps_units_before_it_and_resume_is_identical(work, ref, k, capsys, monkeypatch):
    import noisecontact.sweep.run as runmod

    monkeypatch.setattr(runmod, "make_pool", lambda n: _DiesAfter(k))
    line = _one_line(cli_inproc(SWEEP, work, capsys, monkeypatch), 1)
    out = work / "out.h5"
    assert len(_records(out)) == k  # units 0..k-1 committed, none lost
    n = _committed_rows(out)
    assert f"error: RuntimeError: worker 0 died" in line
    assert f"{n} of 40 (method, row) results are committed in out.h5.partial.d" in line
    assert "--resume" in line and not out.exists()
    monkeypatch.undo()
    _resume_identical(work, ref, capsys, monkeypatch, resumed=k > 0)


def test_library_failure_raises_run_error_and_keeps_journal(tmp_path, ref):
    cfg = parse_config(SMALL)
    with pytest.raises(RunError, match=r"committed in .*partial.d; `--resume` continues"):
        run_sweep(cfg, tmp_path / "out.h5", pool=_DiesAfter(2), quiet=True, handle_signals=False, max_batch=3)
    assert len(_records(tmp_path / "out.h5")) == 2
    run_sweep(cfg, tmp_path / "out.h5", pool=SerialPool(), quiet=True, handle_signals=False, resume=True)
    assert_same_results(ref, tmp_path / "out.h5")


@pytest.mark.parametrize("k", [2, 6])
def test_enospc_during_commit_k_is_one_line_exit_1_and_resume_is_identical(work, ref, k, capsys, monkeypatch):
    fake, calls = _failing_os("write", k)  # call 1 writes the journal header, call i+1 record i
    monkeypatch.setattr(journal_mod, "os", fake)
    line = _one_line(cli_inproc(SWEEP, work, capsys, monkeypatch), 1)
    out = work / "out.h5"
    assert line.startswith("error: no space left on device while writing out.h5.partial.d/units/")
    assert len(_records(out)) == k - 2
    assert f"{_committed_rows(out)} of 40 (method, row) results are committed in out.h5.partial.d" in line
    assert line.endswith("free space and rerun with --resume")
    leftovers = [p.name for p in (journal_path(out) / "units").iterdir() if not p.name.endswith(".npz")]
    assert leftovers == []  # the half-written temporary record was removed
    monkeypatch.undo()
    _resume_identical(work, ref, capsys, monkeypatch, resumed=k > 2)


def test_enospc_creating_the_journal_is_one_line(work, capsys, monkeypatch):
    fake, _ = _failing_os("write", 1)
    monkeypatch.setattr(journal_mod, "os", fake)
    line = _one_line(cli_inproc(SWEEP, work, capsys, monkeypatch), 1)
    assert "no space left on device" in line and "nothing is committed yet" in line
    assert sorted(p.name for p in work.iterdir()) == ["c.yaml"]  # no half-made journal


@pytest.mark.parametrize("fail_at", [1, 4, 25, 60])
def test_enospc_during_assembly_is_one_line_exit_1_and_resume_is_identical(work, ref, fail_at, capsys,
                                                                           monkeypatch):
    """ENOSPC at the fail_at-th write of the HDF5 file: early (superblock), among the
    datasets, and late (HDF5's metadata flush when closing)."""
    fake, calls = _failing_os("pwrite", fail_at)
    monkeypatch.setattr(layout_mod, "os", fake)
    line = _one_line(cli_inproc(SWEEP, work, capsys, monkeypatch), 1)
    out = work / "out.h5"
    assert calls["n"] >= fail_at  # the fault really happened
    assert line == ("error: no space left on device while writing out.h5.partial; 40 of 40 (method, row) "
                    "results are committed in out.h5.partial.d; free space and rerun with --resume")
    assert not out.exists() and not (work / "out.h5.partial").exists()
    assert _committed_rows(out) == 40
    monkeypatch.undo()
    _resume_identical(work, ref, capsys, monkeypatch)


def test_eio_during_assembly_says_check_the_file_system(work, capsys, monkeypatch):
    fake, _ = _failing_os("pwrite", 3, errno.EIO)
    monkeypatch.setattr(layout_mod, "os", fake)
    line = _one_line(cli_inproc(SWEEP, work, capsys, monkeypatch), 1)
    assert "input/output error while writing out.h5.partial" in line and "check the file system" in line
    assert _committed_rows(work / "out.h5") == 40


def _tmpfs_ok():
    if sys.platform != "linux" or shutil.which("unshare") is None:
        return False
    try:
        r = subprocess.run(["unshare", "-rm", "sh", "-c", "d=$(mktemp -d) && mount -t tmpfs -o size=64k tmpfs $d"],
                           capture_output=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return r.returncode == 0


def test_full_tmpfs_real_process_no_crash_then_resume(work, ref):
    """A real full file system (a 32 KiB tmpfs: the journal fits, the HDF5 file does not;
    this crashed with exit 139 before): exit 1, one line; resumed after making room."""
    if not _tmpfs_ok():
        pytest.skip("no unprivileged mount namespace (unshare -rm) for a tmpfs here")
    (work / "mnt").mkdir()
    script = f"""
set -u
mount -t tmpfs -o size=32k tmpfs mnt
"{sys.executable}" -m noisecontact.cli sweep c.yaml -o mnt/out.h5 --workers 1 --quiet 2> err1.txt
echo $? > rc1.txt
ls mnt/out.h5.partial.d/units > units1.txt
mount -o remount,size=4m mnt
"{sys.executable}" -m noisecontact.cli sweep c.yaml -o mnt/out.h5 --workers 1 --quiet --resume 2> err2.txt
echo $? > rc2.txt
cp mnt/out.h5 final.h5
"""
    env = dict(os.environ)
    env.pop("NOISECONTACT_DEBUG", None)
    subprocess.run(["unshare", "-rm", "bash", "-c", script], cwd=work, env=env, timeout=120)
    err1 = (work / "err1.txt").read_text()
    assert (work / "rc1.txt").read_text().strip() == "1", err1
    assert len(err1.strip().splitlines()) == 1, err1
    assert "no space left on device while writing mnt/out.h5.partial;" in err1 and "40 of 40" in err1
    assert len((work / "units1.txt").read_text().split()) == 2  # both units kept
    assert (work / "rc2.txt").read_text().strip() == "0", (work / "err2.txt").read_text()
    assert_same_results(ref, work / "final.h5")


# ------------------------------------------------------------------------------------
# 2. a row that fails at runtime fails alone


def _fail_row(monkeypatch, name, bad_row, exc=OverflowError("math range error")):
    real = get_method(name)

    def run(config, rows):
        if bad_row in rows.index.tolist():
            raise exc
        return real.run(config, rows)

    monkeypatch.setitem(methods.METHODS, name, lambda: dataclasses.replace(real, run=run))


@pytest.mark.parametrize("max_batch", [None, 1])
def test_failing_row_fails_alone_others_bit_identical(work, ref, max_batch, capsys, monkeypatch):
    _fail_row(monkeypatch, "mfpt", 5)
    args = ["sweep", "c.yaml", "-o", "out.h5", "--workers", "1"] + (["--max-batch", "1"] if max_batch else [])
    r = cli_inproc(args, work, capsys, monkeypatch)
    assert r.returncode == 1, r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("error: 1 of 40 (method, row) results failed (mfpt: rows 5)")
    assert "status = error" in last
    assert any("mfpt: row 5 " in l and "OverflowError: math range error" in l for l in r.stderr.splitlines())
    res = read_results(work / "out.h5")  # complete, readable
    assert res.attrs["complete"]
    t, t0 = res.tables["mfpt"], read_results(ref).tables["mfpt"]
    assert t["status"].tolist() == [b"ok"] * 5 + [b"error"] + [b"ok"] * 14
    assert t["error"][5] == b"OverflowError: math range error" and set(t["error"][np.arange(20) != 5]) == {b""}
    assert t["done"][5] == 1
    for col, v in t.items():
        if col in ("status", "error", "done"):
            continue
        keep = np.arange(20) != 5
        assert v[keep].tobytes() == t0[col][keep].tobytes(), col  # other rows: the same bits
        if col in ("load_index", "noise_index", "noise_value", "damping_index", "tau_L"):
            assert v[5] == t0[col][5], col  # a failed row still knows where it sits in the grid
        elif v.dtype.kind == "f":
            assert np.isnan(v[5]), col
    if max_batch is None:  # `info` counts the failed row and keeps it out of the rate range
        r = cli_inproc(["info", "out.h5"], work, capsys, monkeypatch)
        line = next(l for l in r.stdout.splitlines() if l.startswith("method    mfpt"))
        assert "20/20 rows done (1 failed: status = error" in line and "nan" not in line, line
    with h5py.File(work / "out.h5") as f:  # status/error are in every method group, units ""
        for m in ("kramers", "mfpt"):
            assert f[f"results/{m}/status"].attrs["units"] == "" and f[f"results/{m}/error"].attrs["units"] == ""
    assert any("row 5" in w for w in res.warnings)
    # a finished file is finished: the failed row is a result, not retried on --resume
    before = (work / "out.h5").read_bytes()
    r = cli_inproc(["sweep", "c.yaml", "-o", "out.h5", "--resume"], work, capsys, monkeypatch)
    assert r.returncode == 0 and "already complete" in r.stderr
    assert (work / "out.h5").read_bytes() == before


def test_failed_row_in_journal_is_not_recomputed_on_resume(tmp_path, monkeypatch):
    cfg = parse_config(SMALL)
    _fail_row(monkeypatch, "kramers", 0)
    with pytest.raises(RunError):
        run_sweep(cfg, tmp_path / "o.h5", pool=_DiesAfter(3), quiet=True, handle_signals=False, max_batch=1)
    monkeypatch.undo()  # the method is "fixed": the committed error row stays a result
    report = {}
    run_sweep(cfg, tmp_path / "o.h5", pool=SerialPool(), quiet=True, handle_signals=False, resume=True,
              report=report)
    assert report["failed"] == {"kramers": [0]}


def test_stop_requests_are_not_row_failures(tmp_path, monkeypatch):
    """An exception that asks the sweep to stop (class attribute stops_sweep, Interrupted)
    is never recorded as a failed row: it propagates and the journal stays."""
    from noisecontact.errors import Interrupted

    class RowStop(Exception):
        stops_sweep = True

    cfg = parse_config(SMALL)
    for exc in (RowStop("SIGTERM inside a row"), Interrupted("stop")):
        _fail_row(monkeypatch, "mfpt", 3, exc)
        out = tmp_path / f"{type(exc).__name__}.h5"
        with pytest.raises((RowStop, Interrupted, RunError)) as info:
            run_sweep(cfg, out, pool=SerialPool(), quiet=True, handle_signals=False, max_batch=1)
        assert not isinstance(info.value, RunError) or "failed" not in str(info.value)
        assert not out.exists() and journal_path(out).is_dir()
        monkeypatch.undo()


def test_every_row_failing_still_writes_a_readable_file(work, capsys, monkeypatch):
    real = get_method("kramers")

    def boom(config, rows):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setitem(methods.METHODS, "kramers", lambda: dataclasses.replace(real, run=boom))
    r = cli_inproc(["sweep", "c.yaml", "-o", "out.h5", "--workers", "1"], work, capsys, monkeypatch)
    assert r.returncode == 1 and "20 of 40 (method, row) results failed (kramers: rows 0-19)" in r.stderr
    t = read_results(work / "out.h5").tables["kramers"]
    assert set(t["status"]) == {b"error"} and t["done"].all()
    assert "log_rate" not in t  # no row computed a number: only status, error, done (as an empty shard)
    assert (read_results(work / "out.h5").tables["mfpt"]["status"] == b"ok").all()


def test_files_without_status_columns_still_read(work, ref, capsys, monkeypatch):
    shutil.copy(ref, work / "old.h5")
    with h5py.File(work / "old.h5", "a") as f:
        for m in ("kramers", "mfpt"):
            del f[f"results/{m}/status"], f[f"results/{m}/error"]
    res = read_results(work / "old.h5")
    assert "status" not in res.tables["mfpt"] and res.tables["mfpt"]["log_rate"].size == 20
    r = cli_inproc(["info", "old.h5"], work, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr


# ------------------------------------------------------------------------------------
# 3. collapse --save never damages the file


def _sha(p):
    return hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.mark.parametrize("fail_at", [2])
def test_collapse_save_failure_leaves_file_intact(work, ref, fail_at, capsys, monkeypatch):
    shutil.copy(ref, work / "r.h5")
    save = ["collapse", "r.h5", "--method", "kramers", "--save"]
    r = cli_inproc(save, work, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr
    before = _sha(work / "r.h5")
    fake, calls = _failing_os("pwrite", fail_at)
    monkeypatch.setattr(layout_mod, "os", fake)
    r = cli_inproc(["collapse", "r.h5", "--method", "mfpt", "--save"], work, capsys, monkeypatch)
    line = _one_line(r, 1)
    assert calls["n"] >= fail_at
    assert "no space left on device while saving the fit" in line and "r.h5 is unchanged" in line
    monkeypatch.undo()
    assert _sha(work / "r.h5") == before  # not a byte changed
    assert sorted(p.name for p in work.iterdir()) == ["c.yaml", "r.h5"]  # the copy is gone
    r = cli_inproc(["info", "r.h5"], work, capsys, monkeypatch)
    assert r.returncode == 0 and "/collapse/barrier/kramers" in r.stdout, r.stdout
    r = cli_inproc(["collapse", "r.h5", "--method", "mfpt", "--save"], work, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr
    r = cli_inproc(["info", "r.h5"], work, capsys, monkeypatch)
    assert "/collapse/barrier/kramers" in r.stdout and "/collapse/barrier/mfpt" in r.stdout
    assert read_results(work / "r.h5").tables["mfpt"]["log_rate"].tobytes() == \
        read_results(ref).tables["mfpt"]["log_rate"].tobytes()


def test_merge_enospc_is_one_line_exit_1(tmp_path, capsys, monkeypatch):
    from noisecontact.sweep.shard import ShardSpec

    cfg = parse_config(SMALL)
    for i in range(2):
        run_sweep(cfg, tmp_path / f"p{i}.h5", pool=SerialPool(), quiet=True, handle_signals=False,
                  shard=ShardSpec(i, 2))
    fake, _ = _failing_os("pwrite", 5)
    monkeypatch.setattr(layout_mod, "os", fake)
    line = _one_line(cli_inproc(["merge", "p0.h5", "p1.h5", "-o", "all.h5"], tmp_path, capsys, monkeypatch), 1)
    assert "no space left on device while writing all.h5.partial" in line and "parts are untouched" in line
    assert not (tmp_path / "all.h5").exists() and not (tmp_path / "all.h5.partial").exists()
