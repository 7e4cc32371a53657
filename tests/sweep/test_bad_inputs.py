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


# ----------------------------------------------------------------------------------
# bad configs (issue 15, item 4 and the validation half of item 1): each one line on stderr,
# exit 2, naming the key and the allowed range, no output file, in bounded time

import math  # noqa: E402
import time  # noqa: E402

from noisecontact import readers  # noqa: E402
from noisecontact.methods.table import get_method  # noqa: E402
from noisecontact.systems import contact as contact_system  # noqa: E402
from noisecontact.testing import Verbatim, config_yaml, ramp_yaml, rolling_yaml  # noqa: E402


def _laughs(levels: int) -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\nmethod: kramers\n"


#: (id, config text, substrings the one line must contain)
BAD_CONFIGS = [
    ("R-huge", config_yaml(contact={"R": 1e300}), ["contact.R", "[1e-09, 1] m"]),
    ("R-tiny", config_yaml(contact={"R": 1e-10}), ["contact.R", "[1e-09, 1] m"]),
    ("punch-huge", config_yaml("flat", contact={"punch_radius": 1e300}), ["contact.punch_radius", "[1e-09, 1] m"]),
    ("beta-tiny", config_yaml("cone", contact={"beta_deg": 1e-300}), ["contact.beta_deg", "[0.1, 89.9] deg"]),
    ("beta-90", config_yaml("cone", contact={"beta_deg": 90}), ["contact.beta_deg", "[0.1, 89.9]"]),
    ("E-tiny", config_yaml(contact={"E_star": 1e-300}), ["contact.E_star", "[10, 1e+12] Pa"]),
    ("E-huge", config_yaml(contact={"E_star": 1e13}), ["contact.E_star", "[10, 1e+12] Pa"]),
    ("W-tiny", config_yaml(contact={"W": 1e-6}), ["contact.W", "[1e-05, 10] J/m^2"]),
    ("W-huge", config_yaml(contact={"W": 11}), ["contact.W", "[1e-05, 10]"]),
    ("m-huge", config_yaml(particle={"m": 1e4, "tau_L": 0.01}), ["particle.m", "[1e-21, 1000] kg"]),
    ("tau-tiny", config_yaml(particle={"m": 4.2e-9, "tau_L": 1e-13}), ["particle.tau_L", "[1e-12, 1e+06] s"]),
    ("barrier-1e6", config_yaml(noise={"barrier_over_kT": [2, 4, 1.0e6]}, method=["mfpt", "langevin"]),
     ["sweep.noise.barrier_over_kT[2]", "[1e-06, 5000]"]),
    ("barrier-tiny", config_yaml(noise={"barrier_over_kT": [1e-7]}), ["barrier_over_kT[0]", "[1e-06, 5000]"]),
    ("barrier-langevin", config_yaml(noise={"barrier_over_kT": [700]}, method=["langevin"]),
     ["sweep.noise.barrier_over_kT", "600", "langevin"]),
    ("barrier-ams", config_yaml(noise={"barrier_over_kT": [601]}, method=["ams"]), ["600", "ams"]),
    # the contact models' own time scale (kT_c, not kT_eff): refused up front, where it crashed in the run
    ("contact-langevin", config_yaml(load=[0.2, 0.5, 0.9], noise={"barrier_over_kT": [10, 80]},
                                     method=["mfpt_contact", "langevin"], langevin={"model": "contact_overdamped"}),
     ["sweep.noise.barrier_over_kT", "largest value 80 at P/Pc = 0.9", "contact_overdamped", "1307 kT_c",
      "ln(T/tau_c) = 814.4, above 600", "method langevin", "allowed there: barrier_over_kT <= 58.93"]),
    ("contact-flat", config_yaml("flat", noise={"barrier_over_kT": [43]}, method=["langevin"],
                                 langevin={"model": "contact_overdamped"}),
     ["the value 43 at P/Pc = 0.5", "716.7 kT_c", "ln(T/tau_c) = 618.4", "<= 41.72"]),
    ("contact-ams-K", config_yaml(noise={"K": [0.0078, 1.0]}, method=["ams"], langevin={"model": "contact_overdamped"}),
     ["sweep.noise.K", "smallest value 0.0078 m^2/s^3", "method ams", "allowed there: K >= "]),
    ("contact-auto", config_yaml(noise={"barrier_over_kT": [80]}, method=["auto"], langevin={"model": "contact"}),
     ["langevin.model contact ", "method auto", "<= 62.03"]),
    ("contact-damping", config_yaml(particle={"tau_L": None}, noise={"barrier_over_kT": [5, 10]}, method=["langevin"],
                                    langevin={"model": "contact_overdamped"}).replace(
        "sweep: {load: {reduced: [0.5]}, ", "sweep: {load: {reduced: [0.5]}, damping: {tau_L: [0.01, 0.1]}, "),
     ["largest value 10 at", "1634 kT_c"]),  # tau_L = 0.1 s: kT_c is 10x colder at the same barrier/kT_eff
    ("contact-ramp", ramp_yaml(noise={"barrier_over_kT": [80]}, method=["langevin"],
                               langevin={"model": "contact_overdamped"}),
     ["value 80 at the start load P0/Pc = 0 ", "above 600", "<= 66.3"]),
    ("K-huge", config_yaml(noise={"K": [1e300]}), ["sweep.noise.K", "barrier/kT_eff", "[1e-06, 5000]"]),
    ("K-tiny", config_yaml(noise={"K": [1.0, 1e-300]}), ["sweep.noise.K", "smallest K = 1e-300"]),
    ("inv_K-huge", config_yaml(noise={"inv_K": [1e300]}), ["sweep.noise.inv_K", "barrier/kT_eff"]),
    ("K-inf", config_yaml(noise={"K": [math.inf]}), ["sweep.noise.K[0]", "out of range"]),
    ("quoted-load", config_yaml(load={"reduced": Verbatim("['0.3', '0.5']")}),
     ["sweep.load.reduced[0]", "the string '0.3'", "without quotes"]),
    ("quoted-m", config_yaml(particle={"m": Verbatim('"4.2e-9"')}), ["particle.m", "the string '4.2e-9'"]),
    ("quoted-seed", config_yaml(seed=Verbatim("'7'")), ["seed", "the string '7'"]),
    ("bool-number", config_yaml(contact={"W": True}), ["contact.W", "got True"]),
    ("int-overflow", config_yaml(contact={"R": Verbatim("1" + "0" * 400)}), ["contact.R", "out of range"]),
    ("wavelength", rolling_yaml(rolling={"wavelength": 10.0}), ["rolling.wavelength", "[1e-10, 1] m"]),
    ("U_b", rolling_yaml(rolling={"U_b": 1.0}), ["rolling.U_b", "[1e-25, 0.001] J"]),
    ("inertia", rolling_yaml(rolling={"inertia_factor": 0.05}), ["rolling.inertia_factor", "[0.1, 10]"]),
    ("rolling-m", rolling_yaml(rolling={"m": 1e-30}), ["rolling.m", "[1e-21, 1000] kg"]),
    ("dt-huge", config_yaml(method=["langevin"], langevin={"dt": 1e300}), ["langevin.dt", "1000] s (or 'auto')"]),
    ("friction-huge", config_yaml(method=["mfpt_contact"], langevin={"friction_length": 1e300}),
     ["langevin.friction_length", "[1e-15, 1] s m"]),
    ("rolling-dt", rolling_yaml(rolling_langevin={"dt": 1e4}), ["rolling_langevin.dt", "1000]"]),
    ("burn-in", rolling_yaml(rolling_langevin={"burn_in": 1e7}), ["rolling_langevin.burn_in", "[0, 1e+06]"]),
    ("long-string", config_yaml(method=Verbatim("x" * 100_000)), ["method", "..."]),
    ("long-key", config_yaml() + "y" * 1000 + ": 1\n", ["unknown key", "..."]),
    ("empty", "", ["the config is empty"]),
    ("comments-only", "# nothing\n", ["the config is empty"]),
    ("top-list", "- 1\n- 2\n", ["must be a YAML mapping", "got a list"]),
    ("top-scalar", "kramers\n", ["must be a YAML mapping", "the string 'kramers'"]),
    ("deep", "a: " + "[" * 5000 + "]" * 5000 + "\n", ["nested deeper than 50 levels"]),
    ("deep-block", "".join("  " * i + f"k{i}:\n" for i in range(60)) + "  " * 60 + "v: 1\n",
     ["nested deeper than 50 levels"]),
    ("laughs-9", _laughs(9), ["expands to more than 100000 values"]),
    ("laughs-10", _laughs(10), ["expands to more than 100000 values"]),
    ("self-alias", "a: &x [1, *x]\nmethod: kramers\n", ["alias refers to itself"]),
    ("huge", config_yaml() + "# " + "x" * 1_100_000 + "\n", ["larger than 1000000 bytes"]),
]


@pytest.mark.parametrize("name,text,needles", BAD_CONFIGS, ids=[c[0] for c in BAD_CONFIGS])
def test_bad_config_one_line_exit_2(name, text, needles, tmp_path, capsys, monkeypatch):
    (tmp_path / "c.yaml").write_text(text, encoding="utf-8")
    t0 = time.process_time()  # CPU time: the shared test machine's load does not count
    line = one_line_error(cli_inproc(["sweep", "c.yaml", "-o", "out.h5"], tmp_path, capsys, monkeypatch))
    elapsed = time.process_time() - t0
    assert line.startswith("error: ")
    for needle in needles:
        assert needle in line, line
    assert len(line) < 400, len(line)  # no unbounded repr (the laughs gave a 312 MB line)
    assert elapsed < 10, elapsed  # bounded (one more laughs level was a MemoryError after 45 s; a first
    # import of the Langevin modules takes a few CPU-s)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml"]


BAD_FILES = [
    ("binary", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "a binary file"),
    ("latin-1", "name: caf\u00e9\nmethod: kramers\n".encode("latin-1"), "not UTF-8 text (byte 0xe9 on line 1)"),
    ("utf-16", config_yaml().encode("utf-16"), "UTF-16 text"),
    ("utf-16-be", b"\xfe\xff" + config_yaml().encode("utf-16-be"), "UTF-16 text"),
]


@pytest.mark.parametrize("name,data,needle", BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_undecodable_config_one_line(name, data, needle, tmp_path, capsys, monkeypatch):
    (tmp_path / "c.yaml").write_bytes(data)
    line = one_line_error(cli_inproc(["sweep", "c.yaml"], tmp_path, capsys, monkeypatch))
    assert needle in line and "c.yaml" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml"]


@pytest.mark.parametrize("command", [["sweep"], ["sweep", "--dry-run"], ["landscape"]])
def test_directory_as_config_one_line(command, tmp_path, capsys, monkeypatch):
    (tmp_path / "d").mkdir()
    line = one_line_error(cli_inproc([*command, "d"], tmp_path, capsys, monkeypatch))
    assert line == "error: d: is a directory; CONFIG is a YAML file (see configs/)"


def test_utf8_bom_is_accepted(tmp_path, capsys, monkeypatch):
    (tmp_path / "c.yaml").write_bytes(b"\xef\xbb\xbf" + config_yaml().encode())
    r = cli_inproc(["sweep", "c.yaml", "--dry-run"], tmp_path, capsys, monkeypatch)
    assert r.returncode == 0, r.stderr


def test_yaml_12_floats_are_numbers_and_quoted_numbers_are_not():
    # PyYAML (YAML 1.1) returns 1e-9 and 1.0e6 as strings; our loader reads them as floats
    data = readers.load_yaml("a: 1e-9\nb: 1.0e6\nc: 1E+3\nd: -2.5e-3\ne: .5e1\nf: '1e-9'\ng: 7\nh: 1.0e+6\n")
    assert data == {"a": 1e-9, "b": 1e6, "c": 1e3, "d": -2.5e-3, "e": 5.0, "f": "1e-9", "g": 7, "h": 1e6}
    assert [type(data[k]) for k in "abcdefgh"] == [float] * 5 + [str, int, float]
    # so a config written the natural way parses to the same values as the YAML-1.1 spelling
    a = parse_config(config_yaml(contact={"E_star": Verbatim("1e6"), "R": Verbatim("1e-4")}))
    b = parse_config(config_yaml(contact={"E_star": 1.0e6, "R": 1.0e-4}))
    assert a.setup.landscape == b.setup.landscape


def test_short_repr_bounds_any_value():
    big = list(range(10**6))
    assert len(readers.short_repr(big)) <= readers.MAX_REPR
    assert len(readers.short_repr("x" * 10**6)) <= readers.MAX_REPR
    assert len(readers.short_repr(10**5000)) <= readers.MAX_REPR
    assert readers.short_repr(0.5) == "0.5"


# the extremes of every allowed range run: finite log-rates from every deterministic method
_LO = dict(E_star=contact_system.E_STAR_RANGE[0], W=contact_system.W_RANGE[0])
_HI = dict(E_star=contact_system.E_STAR_RANGE[1], W=contact_system.W_RANGE[1])
_R, _M, _T = contact_system.RADIUS_RANGE, contact_system.MASS_RANGE, contact_system.TAU_RANGE
_B = contact_system.BARRIER_OVER_KT_RANGE
CORNERS = []
for _geom, _key, _vals in (("sphere", "R", _R), ("flat", "punch_radius", _R), ("cone", "beta_deg", contact_system.BETA_RANGE)):
    for _ends in ((_LO, _vals[0], _M[0], _T[0]), (_HI, _vals[1], _M[1], _T[1]),
                  (_LO, _vals[1], _M[1], _T[0]), (_HI, _vals[0], _M[0], _T[1])):
        CORNERS.append((_geom, {"geometry": _geom, **_ends[0], _key: _ends[1]}, {"m": _ends[2], "tau_L": _ends[3]}))


@pytest.mark.parametrize("geometry,contact,particle", CORNERS,
                         ids=[f"{c[0]}-{i % 4}" for i, c in enumerate(CORNERS)])
def test_range_corners_give_finite_rates(geometry, contact, particle):
    text = config_yaml(geometry, contact=contact, particle=particle, load=[0.05, 0.5, 0.95],
                       noise={"barrier_over_kT": [_B[0], 1.0, 40.0, _B[1]]},
                       method=["kramers", "kramers_moderate", "kramers_turnover", "mfpt", "mfpt_contact"])
    cfg = parse_config(text)
    rows = cfg.grid()
    assert np.all(np.isfinite(rows.K)) and np.all(rows.K > 0)
    with np.errstate(over="raise", divide="raise", invalid="raise"):  # none on the way either (underflow is benign)
        for m in cfg.methods:
            lr = np.asarray(get_method(m).run(cfg, rows).columns["log_rate"])
            assert lr.shape == (12,) and np.all(np.isfinite(lr)), (m, lr)


@pytest.mark.parametrize("friction_length", [1e-15, 1.0])
def test_friction_length_ends_give_finite_rates(friction_length):
    cfg = parse_config(config_yaml(load=[0.05, 0.95], noise={"barrier_over_kT": [_B[0], _B[1]]},
                                   method=["mfpt_contact"], langevin={"friction_length": friction_length}))
    with np.errstate(over="raise", divide="raise", invalid="raise"):
        lr = np.asarray(get_method("mfpt_contact").run(cfg, cfg.grid()).columns["log_rate"])
    assert np.all(np.isfinite(lr)), lr


def test_langevin_limit_is_where_its_setup_still_works():
    # 600 kT: the Langevin problem is built (exp(log MFPT) stays a float) and a tiny run censors
    text = config_yaml(load=[0.5], noise={"barrier_over_kT": [contact_system.STOCHASTIC_MAX_BARRIER_OVER_KT]},
                       method=["langevin"], langevin={"max_steps": 1.0e4, "max_trajectories": 8,
                                                      "batch_trajectories": 8, "lanes": 8})
    cfg = parse_config(text)
    res = get_method("langevin").run(cfg, cfg.grid())
    assert np.asarray(res.columns["log_rate"]).shape == (1,)


@pytest.mark.parametrize("geometry,model", [("sphere", "contact_overdamped"), ("flat", "contact_overdamped"),
                                            ("cone", "contact")])
def test_contact_model_limit_is_where_its_setup_still_works(geometry, model):
    # the bound the refusal names is allowed, and there the problem of every load is built
    # (exp(ln T) a float: the build overflowed at ln T = 709.78); 1% colder is refused
    import re

    from noisecontact.errors import ConfigError
    from noisecontact.langevin.models import build_problem

    loads, lang = [0.05, 0.5, 0.95], {"model": model}
    with pytest.raises(ConfigError) as err:
        parse_config(config_yaml(geometry, load=loads, noise={"barrier_over_kT": [500]}, method=["langevin"],
                                 langevin=lang))
    bound = float(re.search(r"barrier_over_kT <= ([0-9.e+]+);", str(err.value)).group(1))
    cfg = parse_config(config_yaml(geometry, load=loads, noise={"barrier_over_kT": [bound]}, method=["langevin"],
                                   langevin=lang))
    rows = cfg.grid()
    T = [build_problem(cfg.setup, cfg.section("langevin"), s, K).T_pred for s, K in zip(rows.reduced_load, rows.K)]
    assert np.all(np.isfinite(T)) and max(T) > math.exp(590), T  # the worst load sits at the cap
    with pytest.raises(ConfigError, match="above 600"):
        parse_config(config_yaml(geometry, load=loads, noise={"barrier_over_kT": [bound * 1.01]},
                                 method=["langevin"], langevin=lang))


# collapse CSV tables that the fit cannot use: one line naming the line and column
BAD_CSV = [
    ("mixed-sign", "load,K,rate\n-1e-5,0.1,3\n2e-5,0.1,4\n-3e-5,0.2,5\n", ["loads of both signs", "line 3"]),
    ("K-subnormal", "load,K,rate\n-1e-5,1e-320,3\n-2e-5,0.1,4\n-3e-5,0.2,5\n", ["line 2", "K = ", "[1e-300, 1e+300]"]),
    ("inv_K-huge", "load,inv_K,rate\n-1e-5,1e301,3\n-2e-5,10,4\n", ["line 2", "inv_K", "out of range"]),
    ("K-nan", "load,K,rate\n-1e-5,nan,3\n-2e-5,0.1,4\n", ["line 2", "'K'", "not finite"]),
    ("rate-inf", "load,K,rate\n-1e-5,0.1,inf\n-2e-5,0.1,4\n", ["line 2", "'rate'", "not finite"]),
    ("empty-cell", "load,K,rate\n-1e-5,,3\n-2e-5,0.1,4\n", ["line 2", "column 'K' is empty"]),
    ("empty-load", "load,K,rate\n,0.1,3\n", ["line 2", "column 'load' is empty"]),
    ("stderr-overflow", "load,K,rate,rate_stderr\n-1e-5,0.1,1e-320,1e10\n-2e-5,0.1,4,1\n", ["line 2", "overflows"]),
    ("long-cell", "load,K,rate\n-1e-5,0.1," + "9x" * 50_000 + "\n", ["line 2", "'rate'", "not a number", "..."]),
]


@pytest.mark.parametrize("name,text,needles", BAD_CSV, ids=[c[0] for c in BAD_CSV])
def test_bad_csv_one_line(name, text, needles, tmp_path, capsys, monkeypatch):
    (tmp_path / "t.csv").write_text(text)
    line = one_line_error(cli_inproc(["collapse", "t.csv"], tmp_path, capsys, monkeypatch))
    assert "t.csv" in line and len(line) < 400, line
    for needle in needles:
        assert needle in line, line
