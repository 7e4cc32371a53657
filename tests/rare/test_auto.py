"""`method: auto`: the choice per row, bit-identity with the serving method, HDF5 column
`served_by`, the dry-run listing, and config errors of the `ams:` section."""
import io
import math

import numpy as np
import pytest

from noisecontact.errors import ConfigError
from noisecontact.methods import get_method
from noisecontact.methods import auto

from rare_helpers import make_config


def test_auto_uses_the_exact_quadrature_for_overdamped():
    cfg = make_config([3.0, 30.0], methods="[auto]")
    rows = cfg.grid()
    res = get_method("auto").run(cfg, rows)
    ref = get_method("mfpt").run(cfg, rows)
    assert list(res.columns["served_by"]) == [b"mfpt", b"mfpt"]
    np.testing.assert_array_equal(res.columns["log_rate"], ref.columns["log_rate"])
    assert np.all(res.columns["rate_stderr"] == 0)


@pytest.mark.slow
def test_auto_picks_brute_force_at_low_and_ams_at_high_barrier():
    cfg = make_config([3.0, 14.0], model="underdamped", tau_L=0.0005, target=0.1, methods="[auto]")
    rows = cfg.grid()
    names, est = auto.choose_methods(cfg, rows)
    assert list(names) == ["langevin", "ams"]
    assert np.all(est > 0)
    res = get_method("auto").run(cfg, rows)
    assert list(res.columns["served_by"]) == [b"langevin", b"ams"]
    # each row is the serving method's own number (same seeds, derived from the row index)
    lv = get_method("langevin").run(cfg, rows.take([0]))
    am = get_method("ams").run(cfg, rows.take([1]))
    assert res.columns["log_rate"][0] == lv.columns["log_rate"][0]
    assert res.columns["log_rate"][1] == am.columns["log_rate"][0]
    assert np.all(np.isfinite(res.columns["log_rate_stderr"]))
    assert np.all(res.columns["log_rate_stderr"] <= 0.1 * 1.2)
    lines = auto.auto_dry_run_lines(cfg, rows)
    assert any("auto -> ams" in s for s in lines) and any("auto -> langevin" in s for s in lines)


@pytest.mark.slow
def test_auto_on_the_inertial_contact_model():
    """`contact` has no quadrature: brute force at 3 kT_c, AMS (projected score) at
    20 kT_c, each the serving method's own number.  The AMS point is checked against two
    estimates computed here at the same K on other random streams: a precise
    projected-score AMS (target 3%, se ~0.023: as precise as the reference this test once
    copied from README), within 3 combined standard errors; and that reference against a
    position-score AMS (another reaction coordinate: AMS is unbiased for any score, so
    a bias of the projected score shows as a disagreement), within 3 combined se."""
    from rare_helpers import contact_K

    cfg = make_config([contact_K(3.0), contact_K(20.0)], model="contact", target=0.15, methods="[auto]",
                      noise="K")
    rows = cfg.grid()
    names, _ = auto.choose_methods(cfg, rows)
    assert list(names) == ["langevin", "ams"]
    res = get_method("auto").run(cfg, rows)
    am = get_method("ams").run(cfg, rows.take([1]))
    assert res.columns["log_rate"][1] == am.columns["log_rate"][0]

    def ams_at(**kw):
        c = make_config([contact_K(20.0)], model="contact", methods="[ams]", noise="K", **kw)
        cols = get_method("ams").run(c, c.grid()).columns
        return float(cols["log_rate"][0]), float(cols["log_rate_stderr"][0])

    ref, ref_se = ams_at(target=0.03, seed=3)
    pos, pos_se = ams_at(target=0.15, seed=2, aextra="score: position")
    assert ref_se < 0.03 and pos_se < 0.2
    got, got_se = res.columns["log_rate"][1], res.columns["log_rate_stderr"][1]
    assert abs(got - ref) <= 3 * math.hypot(got_se, ref_se), (got, got_se, ref, ref_se)
    assert abs(pos - ref) <= 3 * math.hypot(pos_se, ref_se), (pos, pos_se, ref, ref_se)


def test_sweep_writes_served_by(tmp_path):
    from noisecontact.store import read_results
    from noisecontact.sweep.executors import SerialPool
    from noisecontact.sweep.run import run_sweep

    cfg = make_config([4.0, 12.0], methods="[auto, ams, mfpt]", target=0.2)
    out = tmp_path / "a.h5"
    run_sweep(cfg, out, pool=SerialPool(), quiet=True, warn_stream=io.StringIO())
    r = read_results(out)
    assert list(r.tables["auto"]["served_by"]) == [b"mfpt", b"mfpt"]
    t = r.tables["ams"]
    assert np.all(t["n_levels"] > 0) and np.all(t["n_steps"] > 0)
    d = (t["log_rate"] - r.tables["mfpt"]["log_rate"]) / t["log_rate_stderr"]
    assert np.all(np.abs(d) < 3 + 0.005 / t["log_rate_stderr"])


@pytest.mark.parametrize("aextra, key", [
    ("particles: 10, kill: 10", "ams.kill"),
    ("region_kT: 2.0, interface_kT: 1.0", "ams.interface_kT"),
    ("particles: 1", "ams.particles"),
    ("score: energy", "ams.score"),  # overdamped model: no energy score
    ("score: projected", "ams.score"),  # projected is for the inertial contact model only
    ("score: committor", "ams.score"),
    ("partcles: 5", "ams"),
])
def test_ams_config_errors_name_the_key(aextra, key):
    with pytest.raises(ConfigError) as e:
        cfg = make_config(10.0, aextra=aextra)
        rows = cfg.grid()
        from noisecontact.langevin import ams

        ams.prepare_ams_row(cfg.setup, cfg.section("langevin"), cfg.section("ams"), rows.reduced_load[0], rows.K[0])
    assert key in str(e.value)


@pytest.mark.slow
def test_ams_sweep_bit_identical_across_worker_counts(tmp_path):
    """Serial vs a 2-process pool: every column except wall_time identical (streams depend
    on (seed, row, replica) only)."""
    from noisecontact.store import read_results
    from noisecontact.sweep.executors import ProcessPool, SerialPool
    from noisecontact.sweep.run import run_sweep

    cfg = make_config([8.0, 16.0], loads=(0.4, 0.6), methods="[ams]", target=0.25)
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    run_sweep(cfg, a, pool=SerialPool(), quiet=True, warn_stream=io.StringIO())
    with ProcessPool(2) as pool:
        run_sweep(cfg, b, pool=pool, quiet=True, warn_stream=io.StringIO())
    ta, tb = read_results(a).tables["ams"], read_results(b).tables["ams"]
    for k in ta:
        if k != "wall_time":
            np.testing.assert_array_equal(ta[k], tb[k], err_msg=k)
