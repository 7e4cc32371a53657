"""`noisecontact fit-events`: CSV and HDF5 inputs, the table, --json, --plot, --save, bad input."""
from __future__ import annotations

import json
import shutil

import h5py
import numpy as np
import pytest

from _clirun import cli as run_cli
from events_helpers import add_ramp_events
from noisecontact.cli import main
from noisecontact.events.save import read_event_fit
from noisecontact.events.simulate import synthetic_clamp, synthetic_ramp

TRUE = dict(ln_k0=-1.0, delta_G_over_kT=15.0, n=1.5, Pc=2e-5, s=0.0)


def _run(args, capsys):
    capsys.readouterr()
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture
def clamp_csv(tmp_path):
    d = synthetic_clamp(np.linspace(4e-6, 1.4e-5, 4), 60, TRUE, 1.0, seed=4, t_cut=2e-3)
    path = tmp_path / "holds.csv"
    lines = ["# clamp lifetimes", "load,lifetime,censored"]
    lines += [f"{-P:.6g},{t:.10g},{int(c)}" for P, t, c in zip(d.load, d.t, d.censored)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def ramp_csv(tmp_path):
    d = synthetic_ramp([1e-4, 1e-2], 100, TRUE, 1.0, seed=3)
    path = tmp_path / "pulls.csv"
    lines = ["loading_rate;rupture_load;at_Pc"] + [f"{r:.6g};{-F:.10g};{int(a)}" for r, F, a in
                                                    zip(d.rate, d.load, d.at_Pc)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_clamp_csv_table_and_json(clamp_csv, capsys):
    code, out, err = _run(["fit-events", clamp_csv, "--fix", "Pc=-2e-5", "--bootstrap", "0"], capsys)
    assert code == 0, err
    assert "lifetimes at clamped loads" in out and "the data prefer nu =" in out
    assert "Pc (fixed)" in out
    code, out, err = _run(["fit-events", clamp_csv, "--nu", "0.667", "--fix", "Pc=-2e-5", "--bootstrap", "0",
                           "--json"], capsys)
    assert code == 0, err
    d = json.loads(out)
    par = d["parameters"]
    assert set(par) >= {"n", "nu", "Pc", "delta_G_over_kT", "ln_k0"}
    for p in par.values():
        assert set(p) >= {"value", "stderr", "ci_low", "ci_high", "fixed"}
    assert par["n"]["fixed"] and par["n"]["value"] == pytest.approx(1.5)
    assert par["Pc"]["value"] == pytest.approx(-2e-5)  # the loads' sign
    assert d["n_events"] == 240 and 0 < d["n_censored"] < 240
    assert d["aic"] == pytest.approx(2 * d["n_parameters"] - 2 * d["log_likelihood"])
    assert d["nu_comparison"]["preferred_nu"] is not None


def test_ramp_csv_with_plot(ramp_csv, tmp_path, capsys):
    png = tmp_path / "fit.png"
    code, out, err = _run(["fit-events", ramp_csv, "--fix", "Pc=-2e-5", "--bootstrap", "0", "--no-compare",
                           "--plot", png], capsys)
    assert code == 0, err
    assert "rupture loads of ramps" in out and png.stat().st_size > 10_000


@pytest.mark.parametrize("text, expect", [
    ("load,lifetime,censored\n-1e-6,0.1,0\n-2e-6,abc,1\n", "line 3: column 'lifetime' value 'abc' is not a number"),
    ("load,lifetime,censored\n-1e-6,0.1,2\n", "line 2: column 'censored' must be 0 or 1"),
    ("load,lifetime\n-1e-6,-0.1\n", "line 2: column 'lifetime' must be >= 0"),
    ("load,lifetime\n-1e-6,0.1\n2e-6,0.1\n", "loads of both signs"),
    ("load,lifetime\n-1e-6,\n", "line 2: column 'lifetime' is empty"),
    ("loading_rate,rupture_load\n0,-1e-6\n", "line 2: column 'loading_rate' must be > 0"),
    ("loading_rate,rupture_load,K\n1e-3,-1e-6,-1\n", "line 2: column 'K' must be > 0"),
    ("load,rate\n-1e-6,3\n", "neither 'lifetime' nor 'rupture_load'"),
    ("load,lifetime,censored\n-1e-6,0.1,1\n", "all 1 events are censored"),
])
def test_csv_errors_one_line_exit_2(tmp_path, capsys, text, expect):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    code, out, err = _run(["fit-events", path], capsys)
    assert code == 2 and expect in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("args, expect", [
    (["--nu", "3"], "--nu 3: nu must lie in"), (["--fix", "q=1"], "unknown parameter"),
    (["--model", "bell"], "--model 'bell'"), (["--save"], "--save writes into an HDF5"),
    (["--fix", "Pc=-1e-6"], "|Pc| must exceed every load"), (["--m", "1e-9"], "--m and --tau-L go together"),
])
def test_bad_options_exit_2(clamp_csv, capsys, args, expect):
    code, out, err = _run(["fit-events", clamp_csv, "--bootstrap", "0", *args], capsys)
    assert code == 2 and expect in err and len(err.strip().splitlines()) == 1, err


def test_bad_cell_in_a_subprocess_no_traceback(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("loading_rate,rupture_load\n1e-3,-1e-6\n1e-3,nan\n")
    r = run_cli(["fit-events", path], cwd=tmp_path)
    assert r.returncode == 2 and "line 3: column 'rupture_load' value 'nan' is not finite" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not r.stdout


def test_hdf5_ramp_events_and_save_round_trip(quick_results, tmp_path, capsys):
    path = tmp_path / "ramp.h5"
    shutil.copyfile(quick_results, path)
    with h5py.File(path, "r") as h5:
        Pc = abs(float(h5["results"].attrs["Pc"]))
    true = dict(TRUE, Pc=Pc, ln_k0=2.0, delta_G_over_kT=12.0)
    add_ramp_events(path, true, rates=[1e-6, 1e-4], n_per_row=150, seed=2)
    with h5py.File(path, "r") as h5:
        before = {k: h5[f"results/mfpt/{k}"][...].copy() for k in h5["results/mfpt"]}
    code, out, err = _run(["fit-events", path, "--method", "langevin", "--nu", "0.667", "--bootstrap", "0",
                           "--json", "--save"], capsys)
    assert code == 0, err
    d = json.loads(out)
    assert d["kind"] == "ramp" and d["parameters"]["Pc"]["fixed"]
    ci = d["parameters"]["delta_G_over_kT"]
    assert ci["ci_low"] <= 12.0 <= ci["ci_high"], ci
    assert "saved" in err and "/fit_events/dhs-nu-0.6667/langevin" in err
    assert read_event_fit(path, "dhs-nu-0.6667", "langevin") == d
    with h5py.File(path, "r") as h5:
        after = {k: h5[f"results/mfpt/{k}"][...] for k in h5["results/mfpt"]}
        g = h5["fit_events/dhs-nu-0.6667/langevin"]
        assert g.attrs["delta_G_over_kT"] == pytest.approx(ci["value"])
    assert all(np.array_equal(before[k], after[k], equal_nan=before[k].dtype.kind == "f") for k in before)
    assert not list(tmp_path.glob(".ramp.h5.save-*"))  # no temporary copy left
    # saving again replaces the fit (same key), and the text output reads the same file
    code, out, err = _run(["fit-events", path, "--nu", "0.667", "--bootstrap", "0", "--save"], capsys)
    assert code == 0 and "rupture loads of ramps" in out, err
    code, out, err = _run(["info", path], capsys)
    assert code == 0 and "fit       /fit_events/dhs-nu-0.6667/langevin: n = 1.5, ln L" in out, out


def test_hdf5_without_events_is_refused(quick_results, capsys):
    code, out, err = _run(["fit-events", quick_results], capsys)
    assert code == 2 and "no stored events" in err


def test_select_conditions(ramp_csv, capsys):
    """--select keeps the conditions in a range (here the slower of two loading rates) and says so;
    a selection on a non-condition, a bad range or an empty result is one line, exit 2."""
    code, out, err = _run(["fit-events", ramp_csv, "--fix", "Pc=-2e-5", "--bootstrap", "0", "--no-compare",
                           "--select", "loading_rate=:1e-3", "--json"], capsys)
    assert code == 0, err
    d = json.loads(out)
    assert d["n_events"] == 100 and any("selected 100 of 200 events" in n for n in d["data"]["notes"]), d["data"]
    for args, expect in ((["--select", "rupture_load=1:2"], "NAME one of"), (["--select", "load=1e-6:2e-6"],
                         "condition of clamp events"), (["--select", "loading_rate=1e-2"], "must read LO:HI"),
                         (["--select", "loading_rate=5:1"], "LO <= HI"), (["--select", "loading_rate=1:2"], "leaves no")):
        code, out, err = _run(["fit-events", ramp_csv, "--bootstrap", "0", *args], capsys)
        assert code == 2 and expect in err and len(err.strip().splitlines()) == 1, (args, err)
