"""What a sweep may write over, and odd output paths (issue 15, items 3 and 4): --overwrite
replaces only noisecontact results; the config, foreign files and folders are refused with
one line (exit 2) and left untouched; the name limit is the file system's; a malformed
journal header is one line."""
from __future__ import annotations

import hashlib
import json

import h5py
import numpy as np
import pytest
from _sweeputil import SMALL, assert_same_results, cli_inproc, one_line_error

from noisecontact.config import parse_config
from noisecontact.store import journal_path, partial_path
from noisecontact.sweep.executors import SerialPool
from noisecontact.sweep.run import run_sweep


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    return run_sweep(parse_config(SMALL), d / "ref.h5", pool=SerialPool(), quiet=True, handle_signals=False)


@pytest.fixture
def work(tmp_path):
    (tmp_path / "c.yaml").write_text(SMALL)
    return tmp_path


def _snapshot(d):
    out = {}
    for p in sorted(d.rglob("*")):
        out[str(p.relative_to(d))] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


def _foreign_h5(p):
    with h5py.File(p, "w") as f:
        f["x"] = np.arange(3)
        f.attrs["format"] = "someone-else"


def _make(kind, p):
    if kind == "text":
        p.write_text("my notes\n")
    elif kind == "foreign_hdf5":
        _foreign_h5(p)
    elif kind == "plain_hdf5":
        with h5py.File(p, "w") as f:
            f["y"] = 1.0
    elif kind == "directory":
        p.mkdir()
        (p / "keep.txt").write_text("x")


@pytest.mark.parametrize("kind,needle", [
    ("text", "not an HDF5 file"),
    ("foreign_hdf5", "not noisecontact results (format attribute 'someone-else')"),
    ("plain_hdf5", "not noisecontact results"),
    ("directory", "is a folder"),
])
def test_overwrite_refuses_what_is_not_ours(work, kind, needle, capsys, monkeypatch):
    _make(kind, work / "out.h5")
    before = _snapshot(work)
    line = one_line_error(cli_inproc(["sweep", "c.yaml", "-o", "out.h5", "--overwrite"], work, capsys, monkeypatch))
    assert line.startswith("error: out.h5: ") and needle in line and "--overwrite replaces only" in line
    assert _snapshot(work) == before  # nothing touched, nothing created
    if kind != "directory":
        line = one_line_error(cli_inproc(["merge", "part.h5", "-o", "out.h5", "--overwrite"], work, capsys,
                                         monkeypatch))
        assert _snapshot(work) == before


def test_output_is_the_config_itself(work, capsys, monkeypatch):
    before = _snapshot(work)
    for extra in ([], ["--overwrite"], ["--resume"]):
        line = one_line_error(cli_inproc(["sweep", "c.yaml", "-o", "c.yaml", *extra], work, capsys, monkeypatch))
        assert "c.yaml: is the config file itself" in line
    (work / "sub").mkdir()
    line = one_line_error(cli_inproc(["sweep", "sub/../c.yaml", "-o", "./c.yaml", "--overwrite"], work, capsys,
                                     monkeypatch))
    assert "is the config file itself" in line
    assert _snapshot(work) == {**before, "sub": "dir"}


def test_overwrite_replaces_our_results_shards_and_merges(work, ref, capsys, monkeypatch):
    for args in (["--shard", "0/2"], ["--shard", "1/2"]):
        r = cli_inproc(["sweep", "c.yaml", "-o", f"p{args[1][0]}.h5", "--quiet", *args], work, capsys, monkeypatch)
        assert r.returncode == 0, r.stderr
    assert cli_inproc(["merge", "p0.h5", "p1.h5", "-o", "m.h5"], work, capsys, monkeypatch).returncode == 0
    # a merged file and a shard part are ours: --overwrite replaces them
    r = cli_inproc(["merge", "p0.h5", "p1.h5", "-o", "m.h5", "--overwrite"], work, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr
    for target in ("m.h5", "p0.h5"):
        r = cli_inproc(["sweep", "c.yaml", "-o", target, "--overwrite", "--quiet"], work, capsys, monkeypatch)
        assert r.returncode == 0, r.stderr
        assert_same_results(ref, work / target)


def test_foreign_folder_in_the_journals_place_is_never_deleted(work, capsys, monkeypatch):
    (work / "out.h5.partial.d").mkdir()
    (work / "out.h5.partial.d" / "thesis.tex").write_text("years of work")
    line = one_line_error(cli_inproc(["sweep", "c.yaml", "-o", "out.h5", "--overwrite"], work, capsys, monkeypatch))
    assert "not a noisecontact journal" in line
    assert (work / "out.h5.partial.d" / "thesis.tex").read_text() == "years of work"
    (work / "out.h5.partial.d" / "thesis.tex").unlink()
    (work / "out.h5.partial.d").rmdir()
    (work / "out.h5.partial").write_text("not hdf5")
    line = one_line_error(cli_inproc(["sweep", "c.yaml", "-o", "out.h5", "--overwrite"], work, capsys, monkeypatch))
    assert "out.h5.partial" in line and "never deleted" in line
    assert (work / "out.h5.partial").read_text() == "not hdf5"


def test_long_output_name_up_to_the_file_system_limit(work, ref, capsys, monkeypatch):
    name = "r" * 247 + ".h5"  # 250 bytes: the internal names must not push past NAME_MAX (255)
    assert len(journal_path(work / name).name) <= 255 and len(partial_path(work / name).name) <= 255
    # a kill mid-run, then --resume: the journal of the long name is found again
    import noisecontact.sweep.run as runmod
    from test_failures import _DiesAfter

    monkeypatch.setattr(runmod, "make_pool", lambda n: _DiesAfter(3))
    r = cli_inproc(["sweep", "c.yaml", "-o", name, "--max-batch", "3", "--quiet"], work, capsys, monkeypatch)
    assert r.returncode == 1 and journal_path(work / name).is_dir(), r.stderr
    monkeypatch.setattr(runmod, "make_pool", lambda n: SerialPool())
    r = cli_inproc(["sweep", "c.yaml", "-o", name, "--resume"], work, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr
    assert_same_results(ref, work / name)
    assert sorted(p.name for p in work.iterdir()) == sorted(["c.yaml", name])
    r = cli_inproc(["sweep", "c.yaml", "-o", name, "--overwrite", "--quiet"], work, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr
    too_long = "r" * 253 + ".h5"  # 256 bytes
    line = one_line_error(cli_inproc(["sweep", "c.yaml", "-o", too_long], work, capsys, monkeypatch))
    assert "output name is 256 bytes; the file system allows at most 255" in line
    # merge checks its output name the same way (it used to call the part damaged)
    line = one_line_error(cli_inproc(["merge", name, "-o", too_long], work, capsys, monkeypatch))
    assert "output name is 256 bytes; the file system allows at most 255" in line
    line = one_line_error(cli_inproc(["merge", name, "-o", name + "/x.h5"], work, capsys, monkeypatch))
    assert "is a file, not a folder" in line


def test_output_folder_is_a_file(work, capsys, monkeypatch):
    (work / "afile").write_text("x")
    before = _snapshot(work)
    for out in ("afile/out.h5", "afile/deeper/out.h5"):
        line = one_line_error(cli_inproc(["sweep", "c.yaml", "-o", out], work, capsys, monkeypatch))
        assert "afile is a file, not a folder" in line
    assert _snapshot(work) == before
    r = cli_inproc(["sweep", "c.yaml", "-o", "new/sub/out.h5", "--quiet"], work, capsys, monkeypatch)
    assert r.returncode == 0 and (work / "new/sub/out.h5").exists()  # missing folders are created


@pytest.mark.parametrize("header", [b"[1, 2, 3]", b"null", b'"text"', b"\x00\xffgarbage", b'{"seed": '])
def test_malformed_journal_header_on_resume(work, ref, header, capsys, monkeypatch):
    import noisecontact.sweep.run as runmod
    from test_failures import _DiesAfter

    monkeypatch.setattr(runmod, "make_pool", lambda n: _DiesAfter(2))
    assert cli_inproc(["sweep", "c.yaml", "-o", "out.h5", "--max-batch", "3"], work, capsys,
                      monkeypatch).returncode == 1
    monkeypatch.setattr(runmod, "make_pool", lambda n: SerialPool())
    (journal_path(work / "out.h5") / "header.json").write_bytes(header)
    line = one_line_error(cli_inproc(["sweep", "c.yaml", "-o", "out.h5", "--resume"], work, capsys, monkeypatch))
    assert "unreadable journal header" in line and "pass --overwrite" in line and len(line) < 300
    r = cli_inproc(["sweep", "c.yaml", "-o", "out.h5", "--overwrite", "--quiet"], work, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr
    assert_same_results(ref, work / "out.h5")
    json.dumps(line)  # printable
