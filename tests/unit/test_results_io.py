"""A results file that data tools read naturally: units on every dataset, grid columns,
to_pandas / to_xarray, `export --csv`, `info` on an unfinished run, older files."""
from __future__ import annotations

import sys

import h5py
import numpy as np
import pytest

from noisecontact import parse_config, read_results
from noisecontact.cli import main
from noisecontact.errors import InputError
from noisecontact.methods import Method, MethodResult
from noisecontact.methods.base import COMMON_COLUMNS
from noisecontact.methods.table import METHODS
from noisecontact.rates.common import contact_scales, rate_columns
from noisecontact.sweep.run import run_sweep

CONFIG = """contact: {geometry: sphere, E_star: 1.0e6, W: 0.04, R: 100.0e-6}
particle: {m: 4.2e-9, tau_L: 0.01}
sweep:
  load: {reduced: [0.3, 0.5, 0.7]}
  noise: {barrier_over_kT: [3, 5, 8, 12]}
method: [kramers, fake_ensemble]
"""


class SerialPool:
    def map(self, f, items):
        return [f(x) for x in items]


def _fake_run(config, rows):
    """A stochastic-looking method with ragged waiting times (fast: no ensemble)."""
    _du, _b, _k1, _k2, cols = contact_scales(config.setup, rows)
    cols.update(rate_columns(np.log(rows.K), stderr=0.1 * rows.K))
    cols["stop_reason"] = np.array([b"target"] * len(rows), dtype="S20")
    times = []
    for i in rows.index:
        a = np.zeros(3, dtype=[("t", "<f8"), ("censored", "?")])
        a["t"] = [0.5 * i, 1.0 * i, 1.5]
        a["censored"] = [False, False, True]
        times.append(a)
    return MethodResult(cols, ragged={"waiting_times": times})


FAKE = Method("fake_ensemble", _fake_run, dict(COMMON_COLUMNS, stop_reason=""), stochastic=True, batch_size=1)


@pytest.fixture
def fake(monkeypatch):
    monkeypatch.setitem(METHODS, "fake_ensemble", lambda: FAKE)


@pytest.fixture
def results_file(tmp_path, fake):
    return run_sweep(parse_config(CONFIG), tmp_path / "r.h5", pool=SerialPool(), quiet=True)


def test_every_dataset_has_units(results_file):
    seen = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            seen.append(name)
            assert "units" in obj.attrs, name

    with h5py.File(results_file) as f:
        f.visititems(visit)
        assert f["results/kramers/done"].attrs["units"] == "1"
        assert f["waiting_times/fake_ensemble/0"].attrs["units"] == "t: s, censored: 1"
        nv = f["results/kramers/noise_value"]
        assert nv.attrs["noise_key"] == "barrier_over_kT" and nv.attrs["units"] == "1"
    assert any(s.startswith("waiting_times/") for s in seen)


def test_grid_columns_unstack_without_nan(results_file):
    df = read_results(results_file).to_pandas("kramers")
    assert list(df.columns[:2]) == ["load_index", "noise_index"]
    # with barrier_over_kT, K differs per load: pivoting on the configured value is complete
    wide = df.pivot(index="load_index", columns="noise_value", values="log_rate")
    assert wide.shape == (3, 4) and not wide.isna().any().any()
    assert list(wide.columns) == [3.0, 5.0, 8.0, 12.0]
    assert df.attrs["units"]["log_rate"] == "ln(1/s)" and df.attrs["noise_key"] == "barrier_over_kT"


def test_to_xarray_dims_and_coords(results_file):
    r = read_results(results_file)
    ds = r.to_xarray("kramers")
    assert dict(ds.sizes) == {"load": 3, "noise": 4}
    np.testing.assert_array_equal(ds["reduced_load"].values, [0.3, 0.5, 0.7])
    np.testing.assert_array_equal(ds["noise"].values, [3, 5, 8, 12])
    assert ds["load"].attrs["units"] == "N" and ds["noise"].attrs["noise_key"] == "barrier_over_kT"
    assert ds["log_rate"].attrs["units"] == "ln(1/s)"
    flat = r.tables["kramers"]["log_rate"]
    assert ds["log_rate"].values[1, 2] == flat[1 * 4 + 2]
    fe = r.to_xarray("fake_ensemble")
    assert fe["stop_reason"].values[0, 0] == "target"


def test_damping_axis_xarray_has_three_dims(tmp_path):
    cfg = parse_config(CONFIG.replace("tau_L: 0.01", "").replace("m: 4.2e-9, ", "m: 4.2e-9")
                       .replace("  noise:", "  damping: {tau_L: [0.001, 0.01]}\n  noise:")
                       .replace("[kramers, fake_ensemble]", "[kramers]"))
    out = run_sweep(cfg, tmp_path / "d.h5", pool=SerialPool(), quiet=True)
    r = read_results(out)
    ds = r.to_xarray("kramers")
    assert dict(ds.sizes) == {"load": 3, "damping": 2, "noise": 4}
    np.testing.assert_array_equal(ds["damping"].values, [0.001, 0.01])
    assert ds["damping"].attrs == {"units": "s", "damping_key": "tau_L"}
    np.testing.assert_array_equal(ds["tau_L"].values[:, 1, :], 0.01)
    df = r.to_pandas("kramers")
    assert list(df.columns[:3]) == ["load_index", "damping_index", "noise_index"] and len(df) == 24


@pytest.mark.parametrize("module, call", [("pandas", "to_pandas"), ("xarray", "to_xarray")])
def test_missing_optional_dependency_is_one_line(results_file, monkeypatch, module, call):
    r = read_results(results_file)
    monkeypatch.setitem(sys.modules, module, None)  # `import module` now raises ImportError
    with pytest.raises(InputError) as exc:
        getattr(r, call)("kramers")
    msg = str(exc.value)
    assert "\n" not in msg and f"pip install {module}" in msg


def test_export_csv_round_trip_and_refusal(results_file, tmp_path, capsys):
    import pandas as pd

    out = tmp_path / "csv"
    assert main(["export", str(results_file), "--csv", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["fake_ensemble.csv", "fake_ensemble.waiting_times.csv", "kramers.csv"]
    back = pd.read_csv(out / "kramers.csv")
    assert back.columns[0] == "load_index [1]" and "log_rate [ln(1/s)]" in back.columns
    want = read_results(results_file).to_pandas("kramers")
    text = [c for c in want.columns if not pd.api.types.is_numeric_dtype(want[c])]
    assert set(text) >= {"status", "error"}  # text columns: no unit brackets
    assert list(back["status"]) == ["ok"] * len(back) and back["error"].isna().all()
    for col in (c for c in want.columns if c not in text):
        head = f"{col} [{want.attrs['units'][col] or '1'}]"
        got = back[head].to_numpy()
        w = want[col].to_numpy()
        # floats are written with repr: the round trip is exact (NaN stays NaN)
        assert np.array_equal(got, w, equal_nan=True), col
    fe = pd.read_csv(out / "fake_ensemble.csv")
    assert "stop_reason" in fe.columns and fe["stop_reason"].iloc[0] == "target"
    wt = pd.read_csv(out / "fake_ensemble.waiting_times.csv")
    assert list(wt.columns) == ["row", "t [s]", "censored [1]"] and len(wt) == 3 * 12
    assert wt["t [s]"].iloc[4] == 1.0 and wt["row"].iloc[4] == 1  # row 1, second time (1.0 * row)
    capsys.readouterr()
    assert main(["export", str(results_file), "--csv", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "exists" in err and "--overwrite" in err and "\n" not in err
    assert main(["export", str(results_file), "--csv", str(out), "--overwrite"]) == 0


def test_info_on_an_unfinished_run(tmp_path, capsys, fake):
    from noisecontact.methods import get_method
    from noisecontact.sweep.run import open_writer, run_method

    cfg = parse_config(CONFIG)
    grid = cfg.grid()
    methods = [get_method(m) for m in cfg.methods]
    out = tmp_path / "u.h5"
    w = open_writer(out, cfg, grid, methods)
    idx = np.arange(5)
    w.commit("kramers", idx, run_method(methods[0], cfg, grid.take(idx)))
    w.commit("fake_ensemble", np.array([7]), run_method(methods[1], cfg, grid.take(np.array([7]))))
    w.close()  # as after a kill: the journal stays
    for target in (out, tmp_path / "u.h5.partial.d"):
        assert main(["info", str(target)]) == 0
        text = capsys.readouterr().out
        assert "UNFINISHED" in text and "2 committed work units" in text
        assert "kramers            5/12 rows committed" in text
        assert "fake_ensemble      1/12 rows committed" in text
    assert not out.exists()


def test_older_files_without_grid_columns_still_read_and_plot(results_file, tmp_path, capsys):
    with h5py.File(results_file, "a") as f:  # what a file written before these columns looks like
        for m in ("kramers", "fake_ensemble"):
            for k in ("load_index", "noise_index", "noise_value"):
                del f[f"results/{m}/{k}"]
        for k in ("n_load", "n_noise", "n_damping", "noise_key", "noise_units"):
            del f["grid"].attrs[k]
    r = read_results(results_file)
    assert r.shape() == {"load": 3, "noise": 4} and not r.has_damping
    ds = r.to_xarray("kramers")
    assert dict(ds.sizes) == {"load": 3, "noise": 4} and ds["noise"].attrs["noise_key"] == "noise_index"
    assert r.to_pandas("kramers")["noise_index"].tolist() == [0, 1, 2, 3] * 3
    assert main(["plot", str(results_file), "--out", str(tmp_path)]) == 0
    assert main(["export", str(results_file), "--csv", str(tmp_path / "c")]) == 0
