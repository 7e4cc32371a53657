"""The CLI: CSV and HDF5 give the same fit, --save, --json, plots, and every bad input."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from noisecontact.cli import main
from noisecontact.store import read_results


def run(capsys, *args):
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def write_csv(path, P, K, rate, stderr=None, header=("load", "K", "rate", "rate_stderr")):
    with open(path, "w") as fh:
        fh.write(",".join(header[: 3 if stderr is None else 4]) + "\n")
        for i in range(len(P)):
            row = [repr(float(P[i])), repr(float(K[i])), repr(float(rate[i]))]
            if stderr is not None:
                row.append(repr(float(stderr[i])))
            fh.write(",".join(row) + "\n")


@pytest.fixture
def fig2_copy(fig2_results, tmp_path):
    src, _ = fig2_results
    dst = tmp_path / "fig2.h5"
    dst.write_bytes(Path(src).read_bytes())
    return dst


@pytest.fixture
def kramers_csv(fig2_results, tmp_path):
    res = read_results(fig2_results[0])
    t = res.tables["kramers"]
    path = tmp_path / "kramers.csv"
    write_csv(path, t["P"], t["K"], np.exp(t["log_rate"]))
    return path, abs(res.constants["Pc"])


def png_ok(path, size_in):
    """A written figure of size_in (width, height) inches at plotting's 120 dpi, not a blank canvas."""
    import matplotlib.image as mpimg

    path = Path(path)
    assert path.exists() and path.stat().st_size > 20_000, path
    img = mpimg.imread(path)
    assert img.shape[0] > 300 and img.shape[1] > 400
    assert img.shape[:2] == (round(120 * size_in[1]), round(120 * size_in[0])), (path.name, img.shape)
    # non-trivial: many distinct colours and real contrast, not a blank canvas
    flat = img[..., :3].reshape(-1, 3)
    assert np.unique(np.round(flat, 2), axis=0).shape[0] > 50
    assert flat.std() > 0.05


def test_hdf5_and_csv_give_the_same_fit(capsys, fig2_results, kramers_csv):
    path, _ = fig2_results
    csv_path, Pc = kramers_csv
    common = ["--prefactor", "per-load", "--bootstrap", "50", "--json"]
    rc1, out1, err1 = run(capsys, "collapse", path, "--method", "kramers", *common)
    rc2, out2, err2 = run(capsys, "collapse", csv_path, "--fix", f"Pc={-Pc!r}", *common)
    assert rc1 == 0 and rc2 == 0, (err1, err2)
    a, b = json.loads(out1), json.loads(out2)
    for name in ("n", "B", "Pc"):
        for key in ("value", "stderr", "ci_low", "ci_high"):
            va, vb = a["parameters"][name][key], b["parameters"][name][key]
            if va is None:
                assert vb is None
            else:
                # ln(exp(x)) through a CSV repr round trip: ~1e-16 relative; the fit amplifies it
                assert va == pytest.approx(vb, rel=1e-8, abs=1e-12), (name, key)
    np.testing.assert_allclose([p["value"] for p in a["ln_nu0_per_load"]],
                               [p["value"] for p in b["ln_nu0_per_load"]], rtol=1e-9)
    assert a["rms"] == pytest.approx(b["rms"], rel=1e-8)
    assert a["aic"] == pytest.approx(b["aic"], rel=1e-8, abs=1e-6)


def test_json_schema(capsys, fig2_results):
    rc, out, err = run(capsys, "collapse", fig2_results[0], "--method", "mfpt", "--model", "shifted",
                       "--free", "Pc", "--bootstrap", "20", "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert set(d["parameters"]) == {"n", "sigma1", "Pc", "B", "ln_nu0"}
    for p in d["parameters"].values():
        assert set(p) >= {"value", "stderr", "ci_low", "ci_high", "fixed"}
        assert not p["fixed"] and p["ci_low"] < p["value"] < p["ci_high"]
    assert d["parameters"]["Pc"]["value"] < 0  # reported with the loads' sign
    names = d["correlation"]["names"]
    assert len(d["correlation"]["matrix"]) == len(names) == 5
    for key in ("rms", "n_points", "aic", "bic"):
        assert isinstance(d[key], (int, float))
    assert d["n_points"] == 240
    assert set(d["profiles"]) == {"n", "Pc"}
    assert d["interval"].startswith("bootstrap percentile, 20 resamples")


def test_readable_table_and_fix_physical(capsys, fig2_results):
    rc, out, err = run(capsys, "collapse", fig2_results[0], "--method", "kramers", "--fix", "B=physical",
                       "--bootstrap", "0")
    assert rc == 0, err
    assert "B (fixed)" in out and "Pc (fixed)" in out and "correlation" in out and "AIC" in out
    assert "Wald" in out


def test_compare_ranks_variants(capsys, fig2_results):
    rc, out, err = run(capsys, "collapse", fig2_results[0], "--method", "mfpt", "--compare", "--json")
    assert rc == 0, err
    rows = json.loads(out)["compare"]
    assert len(rows) == 12
    aics = [r["fit"]["aic"] for r in rows if r["fit"]]
    assert aics == sorted(aics)
    assert rows[0]["delta_aic"] == 0.0


def test_save_writes_only_collapse_group(capsys, fig2_copy, tmp_path):
    before = read_results(fig2_copy)
    size0 = fig2_copy.stat().st_size
    png = tmp_path / "fit.png"
    rc, out, err = run(capsys, "collapse", fig2_copy, "--method", "kramers", "--bootstrap", "30", "--save",
                       "--plot", png)
    assert rc == 0, err
    after = read_results(fig2_copy)
    assert after.attrs == before.attrs and after.constants == before.constants
    for m in before.tables:
        for col, v in before.tables[m].items():
            np.testing.assert_array_equal(after.tables[m][col], v)
    with h5py.File(fig2_copy, "r") as h5:
        g = h5["collapse/barrier/kramers"]
        d = json.loads(g.attrs["json"])
        assert g.attrs["n"] == d["parameters"]["n"]["value"]
        assert set(h5.keys()) == {"grid", "results", "collapse"}
    assert fig2_copy.stat().st_size - size0 < 200_000  # small
    png_ok(png, (15.0, 5.6))  # collapse | Arrhenius | profiles
    # saving again replaces, does not accumulate
    rc, *_ = run(capsys, "collapse", fig2_copy, "--method", "kramers", "--bootstrap", "0", "--save")
    assert rc == 0
    with h5py.File(fig2_copy, "r") as h5:
        assert list(h5["collapse"].keys()) == ["barrier"]


def test_plot_and_landscape_pngs(capsys, fig2_results, tmp_path):
    import matplotlib

    rc, out, err = run(capsys, "plot", fig2_results[0], "--out", tmp_path / "plots")
    assert rc == 0, err
    png_ok(tmp_path / "plots" / "fig2_arrhenius.png", (9.2, 8.4))  # kramers | mfpt, ratios below
    assert matplotlib.get_backend().lower() == "agg"
    cfgdir = Path(__file__).resolve().parents[2] / "configs"
    for name in ("fig2_kramers_sphere", "flat_punch", "cone"):
        out_png = tmp_path / f"{name}.png"
        rc, out, err = run(capsys, "landscape", cfgdir / f"{name}.yaml", "--out", out_png)
        assert rc == 0, err
        png_ok(out_png, (6.4, 4.6))


def test_csv_weighted_with_stderr_and_column_mapping(capsys, tmp_path):
    rng = np.random.default_rng(0)
    Pc = 1e-5
    P, X = np.meshgrid(np.array([0.2, 0.4, 0.6, 0.8]) * Pc, np.linspace(1, 8, 6), indexing="ij")
    P, X = P.ravel(), X.ravel()
    ln = 2.0 - 4.0 * X * (1 - P / Pc) ** 1.5 + 0.03 * rng.standard_normal(P.size)
    rate = np.exp(ln)
    path = tmp_path / "lab.csv"
    write_csv(path, -P, X, rate, 0.03 * rate, header=("F_N", "invK", "V", "dV"))
    rc, out, err = run(capsys, "collapse", path, "--load-col", "F_N", "--noise-col", "invK", "--noise-kind",
                       "inv_K", "--rate-col", "V", "--stderr-col", "dV", "--fix", "Pc=-1e-5", "--json",
                       "--bootstrap", "100")
    assert rc == 0, err
    d = json.loads(out)
    assert d["weights"].startswith("1/stderr")
    n = d["parameters"]["n"]
    assert n["ci_low"] < 1.5 < n["ci_high"]


# ----------------------------------------------------------------------------------
# bad input: exit 2, one line, nothing modified

def _snapshot(*dirs):
    out = {}
    for d in dirs:
        for p in sorted(Path(d).rglob("*")):
            if p.is_file():
                out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _bad_inputs(tmp, h5, csv_ok):
    def csv(name, text):
        p = tmp / name
        p.write_text(text)
        return p

    foreign = tmp / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = 1
    binary = tmp / "blob.bin"
    binary.write_bytes(b"\x00\x01\x02" * 100)
    ok_rows = "load,K,rate\n" + "".join(f"-{p}e-6,{k},{np.exp(-k * (1 - p / 10)):.6g}\n"
                                        for p in (2, 4, 6) for k in (1, 2, 3))
    return [
        (["collapse", tmp / "missing.csv"], "no such file"),
        (["collapse", tmp], "is a directory"),
        (["collapse", binary], "binary file"),
        (["collapse", foreign], "not noisecontact results"),
        (["collapse", h5], "several methods"),
        (["collapse", h5, "--method", "langevin"], "no results for method 'langevin'"),
        (["collapse", csv("nocol.csv", "load,K,speed\n-1,1,2\n")], "no column 'rate'"),
        (["collapse", csv("nonoise.csv", "load,T,rate\n-1,1,2\n")], "no noise column"),
        (["collapse", csv("both.csv", "load,K,inv_K,rate\n-1,1,1,2\n")], "both 'K' and 'inv_K'"),
        (["collapse", csv("neg.csv", "load,K,rate\n-1,1,2\n-2,1,-3\n")], "line 3: rate must be > 0"),
        (["collapse", csv("zero.csv", "load,K,rate\n-1,0,2\n")], "line 2: K must be > 0"),
        (["collapse", csv("nan.csv", "load,K,rate\n-1,1,abc\n")], "line 2: column 'rate' value 'abc'"),
        (["collapse", csv("short.csv", "load,K,rate\n-1,1\n")], "line 2: missing value for column 'rate'"),
        (["collapse", csv("empty.csv", "")], "empty table"),
        (["collapse", csv("header.csv", "load,K,rate\n")], "no data rows"),
        (["collapse", csv("few.csv", "load,K,rate\n-1,1,2\n-2,2,1\n-3,3,0.5\n")], "too few"),
        (["collapse", csv("mixed.csv", "load,K,rate,rate_stderr\n-1,1,2,0.1\n-2,1,2,\n")],
         "line 3: column 'rate_stderr' is empty"),
        (["collapse", csv_ok, "--fix", "n"], "expected NAME=VALUE"),
        (["collapse", csv_ok, "--fix", "q=1"], "unknown parameter 'q'"),
        (["collapse", csv_ok, "--fix", "n=abc"], "is not a number"),
        (["collapse", csv_ok, "--fix", "sigma1=1"], "barrier model has no shift"),
        (["collapse", csv_ok, "--fix", "B=physical"], "only HDF5 results carry"),
        (["collapse", csv_ok, "--fix", "Pc=-1e-6"], "must exceed the largest load"),
        (["collapse", csv_ok, "--fix", "n=1", "--fix", "n=2"], "given twice"),
        (["collapse", csv_ok, "--free", "n"], "only Pc is fixed by default"),
        (["collapse", csv_ok, "--save"], "--save writes into an HDF5"),
        (["collapse", csv_ok, "--plot", tmp / "x.jpg"], "PNG"),
        (["collapse", csv_ok, "--plot", tmp / "nodir" / "x.png"], "no such directory"),
        (["collapse", csv_ok, "--prefactor", "per-load", "--divide-by-load"], "no effect"),
        (["collapse", csv_ok, "--model", "shifted", "--prefactor", "per-load"], "not identifiable"),
        (["collapse", csv_ok, "--model", "quadratic"], "not one of"),
        (["collapse", csv_ok, "--bootstrap", "-1"], "must be >= 0"),
        (["collapse", csv_ok, "--load-range", "1", "2"], "leave no data points"),
        (["collapse", csv_ok, "--method", "kramers"], "HDF5 results only"),
        (["collapse", h5, "--method", "kramers", "--load-col", "P"], "CSV tables only"),
        (["collapse", h5, "--method", "kramers", "--fix", "Pc=1e-6"], "must exceed the largest load"),
        (["plot", csv_ok], "not an HDF5 file"),
        (["plot", h5, "--method", "nope"], "no results for method 'nope'"),
        (["landscape", csv("bad.yaml", "contact: [1, 2]\nmethod: kramers\n")], "contact"),
        (["landscape", Path(__file__).resolve().parents[2] / "configs" / "cone.yaml", "--loads", "0.5,2",
          "--out", tmp / "l.png"], "must lie in [0, 1]"),
        (["landscape", Path(__file__).resolve().parents[2] / "configs" / "cone.yaml", "--out", tmp / "l.svg"],
         "PNG"),
    ], ok_rows


def test_bad_inputs_exit_2_one_line_untouched(capsys, fig2_copy, tmp_path):
    bad = tmp_path / "bad"
    bad.mkdir()
    csv_ok = bad / "ok.csv"
    cases, ok_rows = _bad_inputs(bad, fig2_copy, csv_ok)
    csv_ok.write_text(ok_rows)
    rc, out, err = run(capsys, "collapse", csv_ok, "--bootstrap", "0")
    assert rc == 0, err  # the good table itself fits
    snap = _snapshot(bad, fig2_copy.parent)
    for args, msg in cases:
        rc, out, err = run(capsys, *args)
        assert rc == 2, (args, rc, out, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1, (args, err)
        assert lines[0].startswith("error: ") and msg in lines[0], (args, lines[0])
        assert _snapshot(bad, fig2_copy.parent) == snap, args


def test_single_method_file_needs_no_method_and_ranges_are_reported(capsys, tmp_path):
    import io

    from noisecontact.config import parse_config
    from noisecontact.sweep.executors import SerialPool
    from noisecontact.sweep.run import run_sweep

    text = (Path(__file__).resolve().parents[2] / "configs" / "cone.yaml").read_text()
    text = text.replace("method: [kramers, mfpt]", "method: kramers")
    out = tmp_path / "cone.h5"
    run_sweep(parse_config(text), out, pool=SerialPool(), quiet=True, warn_stream=io.StringIO())
    Pc = abs(read_results(out).constants["Pc"])
    rc, txt, err = run(capsys, "collapse", out, "--bootstrap", "0", "--load-range", 0.25 * Pc, 0.75 * Pc)
    assert rc == 0, err
    assert "method kramers" in txt and "5 loads" in txt and "loads restricted to" in txt
    assert "(P/Pc in [0.3, 0.7])" in txt


def test_stochastic_hdf5_is_weighted_and_drops_rows_without_rates(capsys, fig2_results, tmp_path):
    """A stochastic method's file (rate_stderr present, some rows without events: NaN
    log_rate) gives a weighted fit that drops and reports those rows."""
    from noisecontact.methods import COMMON_COLUMNS, Method, MethodResult
    from noisecontact.store import ResultsWriter

    _, cfg = fig2_results
    kr = read_results(fig2_results[0]).tables["kramers"]
    grid = cfg.grid()
    meth = Method("fake_langevin", None, dict(COMMON_COLUMNS), stochastic=True)
    rng = np.random.default_rng(0)
    lr = kr["log_rate"] + 0.05 * rng.standard_normal(kr["log_rate"].size)
    lr[[3, 77]] = np.nan
    rate = np.exp(lr)
    out = tmp_path / "stoch.h5"
    w = ResultsWriter(out, cfg, grid, [meth])
    w.commit("fake_langevin", grid.index, MethodResult({"P": kr["P"], "K": kr["K"], "log_rate": lr, "rate": rate,
                                                        "rate_stderr": 0.05 * rate}))
    w.finalize()
    rc, txt, err = run(capsys, "collapse", out, "--prefactor", "per-load", "--bootstrap", "0", "--json")
    assert rc == 0, err
    d = json.loads(txt)
    assert d["weights"].startswith("1/stderr") and d["n_points"] == 238
    assert any("2 rows with a non-finite log_rate" in n for n in d["data"]["notes"])
    # same exact slopes as kramers underneath: n within its interval of the noiseless per-load value
    ref = json.loads(run(capsys, "collapse", fig2_results[0], "--method", "kramers", "--prefactor", "per-load",
                         "--bootstrap", "0", "--json")[1])["parameters"]["n"]["value"]
    p = d["parameters"]["n"]
    assert p["ci_low"] < ref < p["ci_high"]
