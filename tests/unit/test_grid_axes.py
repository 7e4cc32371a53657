"""The damping axis (sweep.damping), the per-row tau_L dispatch, the turnover plot and the
grid-size limit."""
from __future__ import annotations

import functools

import h5py
import numpy as np
import pytest

from noisecontact import parse_config, read_results
from noisecontact.cli import main
from noisecontact.errors import ConfigError
from noisecontact.methods import get_method
from noisecontact.methods.dispatch import method_cost, run_method
from noisecontact.rows import MAX_GRID_ROWS
from noisecontact.sweep.run import run_sweep


def yaml_text(damping=None, noise="barrier_over_kT: [5, 10]", load="[0.3, 0.6]", method="[kramers]",
              tau_L="tau_L: 0.01", system=""):
    part = f"particle: {{m: 4.2e-9{', ' + tau_L if tau_L else ''}}}\n"
    return (f"{system}contact: {{geometry: sphere, E_star: 1.0e6, W: 0.04, R: 100.0e-6}}\n{part}"
            f"sweep:\n  load: {{reduced: {load}}}\n" + (f"  damping: {{{damping}}}\n" if damping else "")
            + f"  noise: {{{noise}}}\nmethod: {method}\n")


class SerialPool:
    """In-process pool: monkeypatches reach the methods."""

    def map(self, f, items):
        return [f(x) for x in items]


def test_damping_axis_rows_are_load_major_then_damping_then_noise():
    cfg = parse_config(yaml_text("tau_L: [0.001, 0.01, 0.1]", noise="K: [0.1, 0.2]", tau_L=""))
    g = cfg.grid()
    assert len(g) == 2 * 3 * 2
    assert g.load_index.tolist() == [0] * 6 + [1] * 6
    assert g.damping_index.tolist() == [0, 0, 1, 1, 2, 2] * 2
    assert g.noise_index.tolist() == [0, 1] * 6
    np.testing.assert_array_equal(g.tau_L, np.array([0.001, 0.01, 0.1])[g.damping_index])
    np.testing.assert_array_equal(g.K, np.array([0.1, 0.2])[g.noise_index])
    np.testing.assert_array_equal(g.reduced_load, np.array([0.3, 0.6])[g.load_index])


def test_omega_b_tau_gives_the_requested_damping_ratio_and_barrier():
    cfg = parse_config(yaml_text("omega_b_tau: [0.1, 1, 10]", tau_L=""))
    g = cfg.grid()
    res = run_method(get_method("kramers"), cfg, g)
    c = res.columns
    want = np.array([0.1, 1.0, 10.0])[g.damping_index]
    # tau_L = value / omega_b, so omega_b tau_L = value up to rounding of one division
    np.testing.assert_allclose(c["damping_ratio"], want, rtol=1e-14)
    # barrier_over_kT chose K per row with that row's tau_L (kT_eff = m K tau_L / 2)
    np.testing.assert_allclose(c["barrier"] / c["kT_eff"], np.array([5.0, 10.0])[g.noise_index], rtol=1e-14)
    np.testing.assert_array_equal(c["tau_L"], g.tau_L)
    # tau_L differs per load for omega_b_tau (omega_b depends on the load)
    assert g.tau_L[0] != g.tau_L[6]
    assert len(method_cost(get_method("mfpt_underdamped"), cfg, g)) == len(g)


def test_a_one_value_axis_equals_particle_tau_L_bit_for_bit():
    plain = parse_config(yaml_text(method="[kramers, kramers_moderate, mfpt, kramers_turnover]"))
    axis = parse_config(yaml_text("tau_L: [0.01]", tau_L="", method="[kramers, kramers_moderate, mfpt, kramers_turnover]"))
    for name in plain.methods:
        m = get_method(name)
        a = run_method(m, plain, plain.grid()).columns
        b = run_method(m, axis, axis.grid()).columns
        direct = m.run(plain, plain.grid()).columns  # without the dispatch: as before this change
        for k, v in direct.items():
            assert a[k].tobytes() == v.tobytes(), (name, k)
            assert b[k].tobytes() == v.tobytes(), (name, k)
        assert {"load_index", "noise_index", "noise_value"} <= set(a)
        assert "tau_L" not in a and "tau_L" in b and "damping_index" in b


def test_grouped_rows_match_per_group_runs():
    """A unit whose rows have several tau_L is split and stitched back in row order."""
    cfg = parse_config(yaml_text("tau_L: [0.001, 0.01, 0.1]", tau_L="", method="[kramers_turnover]"))
    g = cfg.grid()
    sel = np.array([0, 3, 5, 6, 11])
    whole = run_method(get_method("kramers_turnover"), cfg, g.take(sel)).columns
    for k, i in enumerate(sel):
        one = run_method(get_method("kramers_turnover"), cfg, g.take(np.array([i]))).columns
        assert whole["log_rate"][k] == one["log_rate"][0]


@pytest.mark.parametrize("damping, tau, expect", [
    ("tau_L: [0.01], omega_b_tau: [1]", "", "exactly one of"),
    ("tau_L: [-0.01]", "", "sweep.damping.tau_L[0]"),
    ("omega_b_tau: [.inf]", "", "sweep.damping.omega_b_tau[0]"),
    ("omega_b_tau: [0]", "", "sweep.damping.omega_b_tau[0]"),
    ("tau: [1]", "", "sweep.damping"),
    ("tau_L: [0.01]", "tau_L: 0.01", "particle.tau_L"),
])
def test_bad_damping_axis_is_one_line_exit_2(tmp_path, capsys, damping, tau, expect):
    p = tmp_path / "c.yaml"
    p.write_text(yaml_text(damping, tau_L=tau))
    assert main(["sweep", str(p), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and expect in err, err
    assert not list(tmp_path.glob("*.h5*"))


def test_damping_axis_is_refused_for_fibrils_and_rolling(tmp_path, capsys):
    p = tmp_path / "f.yaml"
    p.write_text(yaml_text("tau_L: [0.01]", tau_L="", system="system: fibrils\n",
                           method="[fibrils_meanfield]") + "fibrils: {single_rate: kramers}\n")
    assert main(["sweep", str(p), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert "system: contact only" in err and "\n" not in err


def test_missing_particle_tau_L_without_axis_still_required():
    with pytest.raises(ConfigError, match="tau_L"):
        parse_config(yaml_text(tau_L=""))


def test_grid_limit_refuses_before_building(tmp_path, capsys):
    p = tmp_path / "big.yaml"
    p.write_text(yaml_text(load="{start: 0.1, stop: 0.9, num: 1001}",
                           noise="barrier_over_kT: {start: 2, stop: 20, num: 1000}"))
    assert main(["sweep", str(p), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert "1,001,000 rows" in err and f"{MAX_GRID_ROWS:,}" in err and "\n" not in err
    # two lists at the old `num` maximum: refused at parse time (no 728 TiB allocation)
    p.write_text(yaml_text(load="{start: 0.1, stop: 0.9, num: 1000000}",
                           noise="barrier_over_kT: {start: 2, stop: 20, num: 1000000}",
                           damping="tau_L: {start: 0.001, stop: 1, num: 1000000}", tau_L=""))
    assert main(["sweep", str(p), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert "1,000,000,000,000,000,000 rows" in err
    p.write_text(yaml_text(noise="K: {start: 1, stop: 2, num: 10000000}"))
    assert main(["sweep", str(p), "--dry-run"]) == 2
    assert "num" in capsys.readouterr().err


def test_dry_run_shows_the_axis(tmp_path, capsys):
    p = tmp_path / "d.yaml"
    p.write_text(yaml_text("omega_b_tau: [0.1, 1, 10]", tau_L="", method="[kramers]"))
    assert main(["sweep", str(p), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "12 rows = 2 loads x 3 damping values x 2 noise values" in out
    assert "sweep.damping.omega_b_tau: 3 values" in out


@pytest.fixture(scope="module")
def turnover_file(tmp_path_factory):
    """[mfpt_underdamped, kramers_turnover, kramers] over a 3-value damping axis.  The exact
    solver runs at a quarter of its resolution: this tests the axis plumbing, not the
    solver's accuracy (tests/unit/test_underdamped_mfpt.py does that)."""
    import noisecontact.methods.underdamped as ud

    mp = pytest.MonkeyPatch()
    mp.setattr(ud, "contact_underdamped_rates",
               functools.partial(ud.contact_underdamped_rates, resolution=0.25, quasi_stationary=False))
    try:
        d = tmp_path_factory.mktemp("turn")
        cfg = parse_config(yaml_text("omega_b_tau: [0.1, 1, 10]", load="[0.5]", noise="barrier_over_kT: [6]",
                                     tau_L="", method="[mfpt_underdamped, kramers_turnover, kramers]"))
        out = run_sweep(cfg, d / "turn.h5", pool=SerialPool(), quiet=True)
    finally:
        mp.undo()
    return out


def test_damping_sweep_file_layout(turnover_file):
    with h5py.File(turnover_file) as f:
        assert f["grid/tau_L"].attrs["units"] == "s"
        assert f["grid"].attrs["damping_key"] == "omega_b_tau"
        for m in ("mfpt_underdamped", "kramers_turnover", "kramers"):
            g = f[f"results/{m}"]
            assert g["tau_L"].attrs["units"] == "s"
            assert g["tau_L"][...].tobytes() == f["grid/tau_L"][...].tobytes()
            assert g["damping_index"][...].tolist() == [0, 1, 2]
            assert g["noise_value"].attrs["noise_key"] == "barrier_over_kT"
        assert "tau_L" not in f["results"].attrs  # it differs per row: the column holds it
    r = read_results(turnover_file)
    ex, tt = r.tables["mfpt_underdamped"], r.tables["kramers_turnover"]
    # the exact rate and Mel'nikov-Meshkov agree to the formula's accuracy at 6 kT (30%) and
    # the exact rate lies below eq. 2 once omega_b tau_L >= 1 (eq. 2 exceeds TST there)
    assert np.all(np.abs(ex["log_rate"] - tt["log_rate"]) < 0.3)
    assert np.all(ex["log_rate"][1:] < r.tables["kramers"]["log_rate"][1:])


def test_turnover_plot_and_tst_reference(turnover_file, tmp_path, capsys):
    from noisecontact.plotting import log_tst_rates

    assert main(["info", str(turnover_file)]) == 0
    assert "damping   axis sweep.damping.omega_b_tau: 1 load x 3 damping x 1 noise" in capsys.readouterr().out

    assert main(["plot", str(turnover_file), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert (tmp_path / "turn_turnover.png").stat().st_size > 10_000
    assert "turn_arrhenius.png" in out
    r = read_results(turnover_file)
    cfg = parse_config(r.attrs["config"])
    lt = log_tst_rates(cfg, r.grid["reduced_load"], r.grid["K"], r.grid["tau_L"])
    k = r.tables["kramers"]
    # eq. 2 is omega_b tau_L times the TST rate: the reference is the one the methods use
    np.testing.assert_allclose(np.exp(k["log_rate"] - lt), k["damping_ratio"], rtol=1e-12)
    assert main(["plot", str(turnover_file), "--out", str(tmp_path), "--noise-index", "3"]) == 2
    assert "--noise-index 3" in capsys.readouterr().err


def test_shards_of_a_damping_sweep_merge_to_the_unsharded_file(tmp_path):
    from noisecontact.store import merge_parts
    from noisecontact.sweep.shard import ShardSpec

    cfg = parse_config(yaml_text("tau_L: [0.001, 0.1]", tau_L="", method="[kramers, mfpt]"))
    whole = run_sweep(cfg, tmp_path / "w.h5", pool=SerialPool(), quiet=True)
    parts = [run_sweep(cfg, tmp_path / f"s{i}.h5", pool=SerialPool(), quiet=True, shard=ShardSpec(i, 2))
             for i in range(2)]
    merged = tmp_path / "m.h5"
    merge_parts(parts, merged)
    with h5py.File(whole) as a, h5py.File(merged) as b:
        for key in ("grid/tau_L", "results/kramers/tau_L", "results/mfpt/log_rate", "results/mfpt/damping_index"):
            assert a[key][...].tobytes() == b[key][...].tobytes(), key
