"""The CLI contract: exit codes, one-line errors, no file written on bad input."""
from functools import partial
from pathlib import Path

import h5py
import numpy as np
import pytest

from noisecontact.testing import config_yaml

from _clirun import cli

REPO = Path(__file__).resolve().parents[2]


def good(**overrides) -> str:
    """The good config GOOD with some keys overridden (a None value drops the key)."""
    kw = dict(name="t", load=[0.3, 0.6], noise={"inv_K": {"start": 1, "stop": 30, "num": 4}},
              method=["kramers", "mfpt"], seed=1)
    return config_yaml(**{**kw, **overrides})


GOOD = good()


run = partial(cli, timeout=120)


def write(tmp_path, text, name="c.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_sweep_writes_documented_file(tmp_path):
    cfg = write(tmp_path, GOOD)
    r = run(["sweep", str(cfg), "-o", "out.h5", "--quiet"], tmp_path)
    assert r.returncode == 0, r.stderr
    with h5py.File(tmp_path / "out.h5") as f:
        assert f.attrs["format"] == "noisecontact-results"
        assert f.attrs["format_version"] == 1
        assert f.attrs["config"] == GOOD
        assert len(f.attrs["config_sha256"]) == 64
        for key in ("noisecontact_version", "created"):
            assert key in f.attrs
        from noisecontact._version import source_sha256
        assert f.attrs["noisecontact_source_sha256"] == source_sha256()  # which build wrote it
        assert f.attrs["complete"]
        for k in ("Pc", "U_b", "a0"):
            assert k in f["results"].attrs
        for m in ("kramers", "mfpt"):
            g = f["results"][m]
            for col in ("P", "K", "reduced_load", "barrier", "kT_eff", "rate", "log_rate", "rate_stderr", "damping_ratio"):
                assert g[col].shape == (8,)
                assert "units" in g[col].attrs
            assert np.all(g["done"][...] == 1)
            assert np.all(np.isnan(g["rate_stderr"][...]))
        np.testing.assert_allclose(f["results/kramers/K"][...], f["grid/K"][...])
        assert len(f.attrs["warnings"]) == 1  # kramers outside strong friction, stored once
    assert "warning:" in r.stderr and r.stderr.count("warning:") == 1
    assert not (tmp_path / "out.h5.partial").exists()


def test_info_summary(tmp_path):
    cfg = write(tmp_path, GOOD)
    assert run(["sweep", str(cfg), "-o", "out.h5", "--quiet"], tmp_path).returncode == 0
    r = run(["info", "out.h5"], tmp_path)
    assert r.returncode == 0, r.stderr
    for word in ("name: t", "kramers", "mfpt", "8/8 rows", "warning", "Pc"):
        assert word in r.stdout


def test_dry_run_writes_nothing(tmp_path):
    cfg = write(tmp_path, GOOD)
    r = run(["sweep", str(cfg), "-o", "out.h5", "--dry-run"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "8 rows = 2 loads x 4 noise" in r.stdout and "est." in r.stdout
    assert not list(tmp_path.glob("out.h5*"))


def test_version_and_help(tmp_path):
    r = run(["--version"], tmp_path)
    assert r.returncode == 0 and "noisecontact" in r.stdout
    for sub in ([], ["sweep"], ["info"]):
        r = run([*sub, "--help"], tmp_path)
        assert r.returncode == 0 and "Usage" in r.stdout


BAD = [
    ("malformed", "contact: [geometry: sphere\n", "malformed YAML"),
    ("unknown key", good(seed=None, sed=1), "did you mean 'seed'"),
    ("load out of range", good(load=[0.3, 1.2]), "sweep.load.reduced[1]"),
    ("load zero", good(load=[0.0, 0.6]), "sweep.load.reduced[0]"),
    ("K <= 0", good(noise={"K": [1.0, -2.0]}), "sweep.noise.K[1]"),
    ("missing geometry parameter", good(contact={"R": None}), "contact.R: required"),
    ("unknown geometry", good(contact={"geometry": "sphear"}), "did you mean 'sphere'"),
    ("unknown method", good(method=["kramers", "mftp"]), "method[1]"),
    ("newton load beyond Pc", good(load={"newton": [-1.0e-6, -3.0e-5]}), "sweep.load.newton[1]"),
    ("both load kinds", good(load={"reduced": [0.3], "newton": [-1.0e-6]}), "exactly one"),
    ("absorb_at", good(absorb_at=1.5), "absorb_at"),
    ("negative modulus", good(contact={"E_star": -1.0e6}), "contact.E_star"),
    ("not a mapping", "- a\n- b\n", "YAML mapping"),
]


@pytest.mark.parametrize("label,text,needle", BAD, ids=[b[0] for b in BAD])
def test_bad_config_exit_2_one_line_no_file(tmp_path, label, text, needle):
    cfg = write(tmp_path, text)
    r = run(["sweep", str(cfg), "-o", "out.h5"], tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    assert len(lines) == 1, r.stderr
    assert needle in lines[0]
    assert "Traceback" not in r.stderr
    assert not list(tmp_path.glob("out.h5*"))


def test_missing_config_file(tmp_path):
    r = run(["sweep", "nope.yaml", "-o", "out.h5"], tmp_path)
    assert r.returncode == 2 and "cannot read config" in r.stderr
    assert not list(tmp_path.glob("out.h5*"))


def test_existing_output_is_never_overwritten(tmp_path):
    cfg = write(tmp_path, GOOD)
    out = tmp_path / "out.h5"
    out.write_bytes(b"precious")
    r = run(["sweep", str(cfg), "-o", "out.h5"], tmp_path)
    assert r.returncode == 2 and "--overwrite" in r.stderr
    assert out.read_bytes() == b"precious"
    # --overwrite replaces only noisecontact results (issue 15), never someone else's file
    r = run(["sweep", str(cfg), "-o", "out.h5", "--overwrite", "--quiet"], tmp_path)
    assert r.returncode == 2 and "not an HDF5 file" in r.stderr
    assert out.read_bytes() == b"precious"
    out.unlink()
    assert run(["sweep", str(cfg), "-o", "out.h5", "--quiet"], tmp_path).returncode == 0
    r = run(["sweep", str(cfg), "-o", "out.h5", "--overwrite", "--quiet"], tmp_path)
    assert r.returncode == 0
    assert h5py.is_hdf5(out)


def test_failure_midway_leaves_no_file(tmp_path, monkeypatch, capsys):
    """A method that raises after some rows are committed: its rows fail alone (issue 15:
    status = error, the file is complete for everything else), no partial file is left,
    and the exit code is 1 with one final error line."""
    from noisecontact import cli
    from noisecontact.methods import get_method
    from noisecontact.methods import mfpt

    calls = {"n": 0}
    real = mfpt.run_mfpt

    def flaky(config, rows):
        calls["n"] += 1
        if calls["n"] > 1:
            raise RuntimeError("disk on fire")
        return real(config, rows)

    m = get_method("mfpt")
    import dataclasses

    from noisecontact import methods

    flaky_mfpt = dataclasses.replace(m, run=flaky, batch_size=2)
    monkeypatch.setitem(methods.METHODS, "mfpt", lambda: flaky_mfpt)
    cfg = write(tmp_path, GOOD)
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    code = cli.main(["sweep", str(cfg), "-o", "out.h5", "--quiet", "--workers", "1"])
    assert code == 1
    err = [l for l in capsys.readouterr().err.splitlines() if l.startswith("error:")]
    assert len(err) == 1 and "results failed" in err[0] and "Traceback" not in err[0]
    assert sorted(p.name for p in tmp_path.glob("out.h5*")) == ["out.h5"]  # no partial, no journal
    with h5py.File(tmp_path / "out.h5") as f:
        status = f["results/mfpt/status"][...]
        assert (status[:2] == b"ok").all() and (status[2:] == b"error").all()
        assert set(f["results/mfpt/error"][2:]) == {b"RuntimeError: disk on fire"}


def test_input_errors_on_info(tmp_path):
    (tmp_path / "x.txt").write_text("hello")
    r = run(["info", "x.txt"], tmp_path)
    assert r.returncode == 2 and "not an HDF5 file" in r.stderr
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["a"] = 1
    r = run(["info", "other.h5"], tmp_path)
    assert r.returncode == 2 and "not noisecontact results" in r.stderr
    r = run(["info", "missing.h5"], tmp_path)
    assert r.returncode == 2


def test_workers_give_identical_files(tmp_path):
    cfg = write(tmp_path, GOOD)
    for w in (1, 2):
        assert run(["sweep", str(cfg), "-o", f"w{w}.h5", "--quiet", "--workers", str(w)], tmp_path).returncode == 0
    with h5py.File(tmp_path / "w1.h5") as a, h5py.File(tmp_path / "w2.h5") as b:
        for m in ("kramers", "mfpt"):
            for col in a["results"][m]:
                np.testing.assert_array_equal(a["results"][m][col][...], b["results"][m][col][...])


@pytest.mark.parametrize("config", ["quickstart", "fig2_kramers_sphere", "flat_punch", "cone"])
def test_shipped_configs_run(tmp_path, config):
    r = run(["sweep", str(REPO / "configs" / f"{config}.yaml"), "-o", "o.h5", "--quiet"], tmp_path)
    assert r.returncode == 0, r.stderr
    with h5py.File(tmp_path / "o.h5") as f:
        for m in f["results"]:
            assert np.all(np.isfinite(f["results"][m]["log_rate"][...]))


def test_info_lists_saved_collapse_fits(tmp_path):
    cfg = write(tmp_path, GOOD)
    assert run(["sweep", str(cfg), "-o", "out.h5", "--quiet"], tmp_path).returncode == 0
    r = run(["collapse", "out.h5", "--method", "kramers", "--bootstrap", "0", "--save"], tmp_path)
    assert r.returncode == 0, r.stderr
    r = run(["info", "out.h5"], tmp_path)
    assert r.returncode == 0, r.stderr
    line = [l for l in r.stdout.splitlines() if l.startswith("fit")]
    assert len(line) == 1 and "/collapse/barrier/kramers" in line[0] and "n = " in line[0]
