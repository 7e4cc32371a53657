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
    # rows served by an exact method carry their measured wall time (not NaN)
    assert np.all(np.isfinite(res.columns["wall_time"])) and np.all(res.columns["wall_time"] > 0)
    assert np.all(res.columns["n_steps"] == 0)


#: the underdamped solver's resolution in the fast tests below (its default, 1, costs ~3-10
#: CPU-s per row; at 0.3 its error estimates at omega_b tau_L ~ 11, 3 and 6 kT differ, so a
#: target between the two rows' estimates splits them)
# resolution 0.08: estimates 1.4e-2 and 5.5e-2 at the two rows below, so the target between them
# (2.8e-2) keeps the stochastic fallback cheap (at 0.3 the energy grid's estimates are now
# 2.5e-3 and 4.1e-3: a 3e-3 brute-force target, ~600 s)
LOW_RES = 0.08


@pytest.fixture
def low_res_solver(monkeypatch):
    """`mfpt_underdamped` (and so auto) at resolution LOW_RES: the same solver and error
    estimate, on a coarser grid."""
    from noisecontact.methods import underdamped
    from noisecontact.rates.underdamped_mfpt import contact_underdamped_rates

    def coarse(setup, rows, resolution=1.0, quasi_stationary=True):
        return contact_underdamped_rates(setup, rows, resolution=LOW_RES, quasi_stationary=quasi_stationary)

    monkeypatch.setattr(underdamped, "contact_underdamped_rates", coarse)
    return coarse


def test_auto_serves_underdamped_rows_by_the_exact_solver_where_its_estimate_meets_the_target(low_res_solver):
    """Two rows at omega_b tau_L = 11 (3 and 6 kT): with the target between the solver's
    two error estimates, the row that meets it is served by mfpt_underdamped (its number,
    seed-independent, with a measured wall time and the estimate as its error), the other
    by the stochastic fallback auto would pick without the solver."""
    cfg0 = make_config([3.0, 6.0], model="underdamped", tau_L=1e-3, methods="[auto]")
    rows = cfg0.grid()
    ref = low_res_solver(cfg0.setup, rows)
    err = ref["rate_error_estimate"]
    assert err[0] != err[1], err  # the premise of the split: the two estimates differ
    g, b = (0, 1) if err[0] < err[1] else (1, 0)  # the row that meets the target, the one that does not
    target = float(np.sqrt(err[0] * err[1]))
    cfg = make_config([3.0, 6.0], model="underdamped", tau_L=1e-3, target=target, methods="[auto]")
    names, est = auto.choose_methods(cfg, rows)
    assert list(names) == ["mfpt_underdamped"] * 2 and np.all(est > 0)
    fb_names, _ = auto.stochastic_choice(cfg, rows)
    res = get_method("auto").run(cfg, rows)
    c = res.columns
    assert c["served_by"][g] == b"mfpt_underdamped" and c["served_by"][b] == fb_names[b].encode()
    assert c["log_rate"][g] == ref["log_rate"][g]  # the solver's own number
    assert c["log_rate_stderr"][g] == err[g] and c["rate_stderr"][g] == pytest.approx(c["rate"][g] * err[g], rel=1e-12)
    assert c["rate_ci_low"][g] < c["rate"][g] < c["rate_ci_high"][g]
    assert c["n_steps"][g] == 0 and c["n_steps"][b] > 0
    assert np.all(np.isfinite(c["wall_time"])) and np.all(c["wall_time"] > 0)
    assert any("served by" in w and "mfpt_underdamped error estimate" in w for w in res.warnings)
    # deterministic: another seed gives the same exact row, bit for bit
    cfg2 = make_config([[3.0, 6.0][g]], model="underdamped", tau_L=1e-3, target=target, seed=7, methods="[auto]")
    c2 = get_method("auto").run(cfg2, cfg2.grid()).columns
    assert c2["served_by"][0] == b"mfpt_underdamped" and c2["log_rate"][0] == c["log_rate"][g]


def test_auto_dry_run_names_the_exact_solver_and_its_fallback():
    cfg = make_config([3.0, 20.0], model="underdamped", tau_L=1e-3, target=0.05, methods="[auto]")
    lines = auto.auto_dry_run_lines(cfg, cfg.grid())
    assert lines[0].startswith("auto -> mfpt_underdamped 2 rows") and "else the fallback" in lines[0]
    assert all("; else langevin" in s or "; else ams" in s for s in lines[1:]), lines


@pytest.mark.slow
def test_auto_picks_brute_force_at_low_and_ams_at_high_barrier(monkeypatch):
    """The stochastic dispatch (step 3 of auto), with the exact underdamped solver not
    offered (EXACT_SOLVERS emptied: otherwise it serves both rows, its estimate here being
    ~1e-4 against the 10% target)."""
    monkeypatch.setattr(auto, "EXACT_SOLVERS", {})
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
    projected-score AMS (target 6%, se ~0.05, against the served point's ~0.06-0.14: the
    3% reference this test once used cost 9.7 CPU-s against 2.6), within 3 combined
    standard errors; and that reference against a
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

    ref, ref_se = ams_at(target=0.06, seed=3)
    pos, pos_se = ams_at(target=0.15, seed=2, aextra="score: position")
    assert ref_se < 0.06 and pos_se < 0.2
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


#: the remaining factor of the calibrated AMS cost estimate (docs/rare-events.md, "Cost
#: estimate: calibration": measured / estimated steps 0.66-2.74 over 13 points from
#: omega_b tau_L ~ 1 up; the strong-friction underdamped point, 4.4x, is outside the fit)
AMS_COST_FACTOR = 3.0


@pytest.mark.parametrize("model, tau_L, bkt, target, noise", [
    ("overdamped", 0.01, 10.0, 0.1, "barrier_over_kT"),
    ("underdamped", 1e-4, 5.0, 0.1, "barrier_over_kT"),  # omega_b tau_L = 1.1
    ("underdamped", 1e-3, 8.0, 0.1, "barrier_over_kT"),  # omega_b tau_L = 11.3: the weak-friction step factor
    ("contact", 0.01, 10.0, 0.15, "K"),  # 10 kT_c
])
def test_ams_cost_estimate_within_its_documented_factor(model, tau_L, bkt, target, noise):
    """The steps an AMS row takes (deterministic given the seed) against
    `langevin.ams.expected_steps`, which drives auto's choice: within AMS_COST_FACTOR either
    way at four cheap points (0.1-0.6 CPU-s each)."""
    from noisecontact.langevin.ams import expected_steps
    from rare_helpers import contact_K

    value = contact_K(bkt) if noise == "K" else bkt
    cfg = make_config([value], model=model, tau_L=tau_L, target=target, noise=noise)
    rows = cfg.grid()
    est = expected_steps(cfg.setup, cfg.section("langevin"), cfg.section("ams"), float(rows.reduced_load[0]),
                         float(rows.K[0]), target)
    steps = float(get_method("ams").run(cfg, rows).columns["n_steps"][0])
    assert 1.0 / AMS_COST_FACTOR <= steps / est <= AMS_COST_FACTOR, (steps, est)
