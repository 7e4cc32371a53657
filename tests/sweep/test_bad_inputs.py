"""Bad inputs to merge / info / collapse: one clear line, exit 2, nothing written."""
from __future__ import annotations

import h5py
import numpy as np
import pytest
from _sweeputil import SMALL, cli, cli_inproc, one_line_error

from noisecontact.config import parse_config
from noisecontact.errors import InputError
from noisecontact.store import open_results_file, read_results
from noisecontact.sweep.executors import SerialPool
from noisecontact.sweep.run import run_sweep
from noisecontact.sweep.shard import ShardSpec


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    cfg = parse_config(SMALL)
    good = run_sweep(cfg, d / "good.h5", pool=SerialPool(), quiet=True, handle_signals=False)
    part = run_sweep(cfg, d / "part0.h5", pool=SerialPool(), quiet=True, handle_signals=False,
                     shard=ShardSpec(0, 2))
    (d / "text.h5").write_text("not hdf5 at all\n")
    (d / "empty.h5").write_bytes(b"")
    with h5py.File(d / "foreign.h5", "w") as f:
        f["x"] = np.arange(3)
        f.attrs["format"] = "someone-else"
    data = good.read_bytes()
    (d / "truncated.h5").write_bytes(data[: len(data) // 2])
    (d / "headonly.h5").write_bytes(data[:2048])
    with h5py.File(d / "future.h5", "w") as f:
        f.attrs["format"] = "noisecontact-results"
        f.attrs["format_version"] = 99
    with h5py.File(d / "gutted.h5", "w") as f:  # ours on the outside, groups missing
        f.attrs["format"] = "noisecontact-results"
        f.attrs["format_version"] = 1
        f.attrs["complete"] = True
    return d


CASES = [
    ("text.h5", "not an HDF5 file"),
    ("empty.h5", "not an HDF5 file"),
    ("foreign.h5", "not noisecontact results"),
    ("truncated.h5", "truncated or corrupt"),
    ("headonly.h5", "truncated or corrupt"),
    ("future.h5", "newer than this noisecontact"),
    ("gutted.h5", "damaged results file"),
    ("missing.h5", "no such file"),
]


@pytest.mark.parametrize("name,needle", CASES, ids=[c[0] for c in CASES])
def test_info_and_merge_bad_file(files, name, needle, capsys, monkeypatch):
    line = one_line_error(cli_inproc(["info", name], files, capsys, monkeypatch))
    assert name in line and needle in line
    line = one_line_error(cli_inproc(["merge", "part0.h5", name, "-o", "out.h5"], files, capsys, monkeypatch))
    assert name in line and (needle in line or "damaged" in line)
    assert not (files / "out.h5").exists() and not (files / "out.h5.partial").exists()
    with pytest.raises(InputError):
        read_results(files / name)


def test_open_results_file_on_directory(files):
    with pytest.raises(InputError, match="is a directory"):
        open_results_file(files)


def test_merge_mismatched_parts_one_line(files):
    # (as a real subprocess) a complete file and a shard of the same sweep overlap
    line = one_line_error(cli(["merge", "good.h5", "part0.h5", "-o", "out.h5"], files))
    assert "in both" in line
    assert not (files / "out.h5").exists()
    line = one_line_error(cli(["info", "truncated.h5"], files))
    assert "truncated or corrupt" in line


def test_collapse_bad_file_if_available(files, capsys, monkeypatch):
    r = cli_inproc(["collapse", "--help"], files, capsys, monkeypatch)
    if r.returncode != 0:
        pytest.skip("the collapse command is not in this checkout")
    for name, needle in CASES[:4]:
        r = cli_inproc(["collapse", name], files, capsys, monkeypatch)
        assert r.returncode == 2, (name, r.stderr)
        assert "Traceback" not in r.stderr and name in r.stderr
