"""`langevin` under `protocol: ramp` (langevin/ramp.py, steppers/ramp.py): the load moves
every step in the kernel; at slow ramps the rupture loads follow ramp_exact's adiabatic
distribution, at fast ramps they do not (docs/ramps.md, "Where the adiabatic limit fails")."""
from __future__ import annotations

import numpy as np
import pytest

from noisecontact.config import parse_config
from noisecontact.methods.ramp import EVENT_DTYPE, run_ramp_exact, run_ramp_langevin
from noisecontact.testing import ramp_yaml


def _both(text):
    cfg = parse_config(text)
    rows = cfg.grid()
    return cfg, run_ramp_exact(cfg, rows).columns, run_ramp_langevin(cfg, rows)


def _within(lang, exact, name, z=3.0, rel_bias=0.0):
    se = lang[f"{name}_stderr"]
    diff = np.abs(lang[name] - exact[name])
    assert np.all(diff <= z * se + rel_bias * np.abs(exact[name])), (name, lang[name], exact[name], se)


def test_overdamped_slow_ramp_matches_ramp_exact():
    """The paper's sphere at 20 kT (at P0 = 0), v tau0 = 1e-2: the load moves by 2e-3 Pc per
    relaxation time of the well, 1/40 of the distribution's width, so the adiabatic limit holds
    far inside the statistical error.  400 pulls; mean and std within 3 standard errors
    (2 comparisons: a false alarm has probability ~0.5%; the seed is fixed)."""
    cfg, exact, res = _both(ramp_yaml(rates=[1e-2], noise={"barrier_over_kT": [20.0]},
                                      method=["ramp_exact", "langevin"],
                                      langevin={"model": "overdamped", "target_rel_error": 0.05}))
    lang = res.columns
    assert lang["n_trajectories"][0] == 400
    _within(lang, exact, "mean_rupture_load")
    _within(lang, exact, "std_rupture_load")
    ev = res.ragged["rupture_loads"][0]
    assert ev.dtype == EVENT_DTYPE and ev.size == 400
    Pc = cfg.setup.landscape.critical_load
    assert np.all((ev["rupture_load"] <= 0) & (ev["rupture_load"] >= Pc))
    assert np.all(ev["rupture_load"][ev["at_Pc"]] == Pc)
    # time and load agree with the ramp: P(t) = P0 + sign(Pc) r t
    np.testing.assert_allclose(ev["rupture_load"], -lang["loading_rate"][0] * ev["time"], rtol=1e-12)


def test_underdamped_slow_ramp_matches_ramp_exact():
    """The underdamped (BAOAB) model at omega_b tau_L = 0.1 (tau_L chosen so), where its
    rate is the overdamped one to 1% (Kramers: kappa / r = 0.990), from P0/Pc = 0.5 at
    v tau0 = 1e-2; 100 pulls, within 3 standard errors (plus the 1% rate's 0.2% in load)."""
    tau_L = 0.01 * (0.1 / 134.0)  # omega_b tau_L ~ 134 at the paper's tau_L = 10 ms
    cfg, exact, res = _both(ramp_yaml(rates=[1e-2], noise={"barrier_over_kT": [8.0]}, start={"reduced": 0.5},
                                      particle={"tau_L": tau_L}, method=["ramp_exact", "langevin"],
                                      langevin={"model": "underdamped", "target_rel_error": 0.1}))
    lang = res.columns
    _within(lang, exact, "mean_rupture_load", rel_bias=0.002)
    _within(lang, exact, "std_rupture_load", rel_bias=0.002)


def test_fast_ramp_leaves_the_adiabatic_limit():
    """v tau0 = 1 at 10 kT from P0 = 0: the ramp reaches Pc in one tau0, ~10 relaxation times
    of the well.  The walkers cannot follow the moving well: more of them reach Pc and the
    mean rupture load is closer to Pc than the adiabatic formula says (measured, 400 pulls:
    p_reach_Pc 0.958 vs 0.874, mean P/Pc 0.9954 +- 0.0016 vs 0.9824, 8 standard errors;
    docs/ramps.md).  Asserted: the mean beyond 4 standard errors and the atom beyond 3
    binomial standard errors of ramp_exact's p, both toward Pc."""
    cfg, exact, res = _both(ramp_yaml(rates=[1.0], noise={"barrier_over_kT": [10.0]},
                                      method=["ramp_exact", "langevin"],
                                      langevin={"model": "overdamped", "target_rel_error": 0.05}))
    lang = res.columns
    p = exact["p_reach_Pc"][0]
    assert lang["p_reach_Pc"][0] - p > 3 * np.sqrt(p * (1 - p) / lang["n_trajectories"][0]), (lang["p_reach_Pc"], p)
    z = (exact["mean_rupture_load"][0] - lang["mean_rupture_load"][0]) / lang["mean_rupture_load_stderr"][0]
    assert z > 4, z


def test_rupture_loads_are_deterministic_and_seeded():
    text = ramp_yaml(rates=[0.1], noise={"barrier_over_kT": [10.0]}, start={"reduced": 0.5}, method=["langevin"],
                     langevin={"model": "overdamped", "target_rel_error": 0.2, "lanes": 8, "batch_trajectories": 10})
    a = run_ramp_langevin(parse_config(text), parse_config(text).grid()).ragged["rupture_loads"][0]
    b = run_ramp_langevin(parse_config(text), parse_config(text).grid()).ragged["rupture_loads"][0]
    assert a.tobytes() == b.tobytes()
    c = run_ramp_langevin(parse_config(text + "seed: 7\n"), parse_config(text).grid()).ragged["rupture_loads"][0]
    assert a.tobytes() != c.tobytes()


@pytest.mark.parametrize("geometry, section, key", [
    ("sphere", {"model": "contact", "rare_events": "ams"}, "langevin.rare_events"),
    ("sphere", {"rare_events": "ams"}, "langevin.rare_events"),
    ("flat", {"model": "contact"}, "ramp.start"),  # the punch's A4 mass vanishes at P = 0
])
def test_ramp_langevin_refuses_what_it_cannot_run(geometry, section, key):
    from noisecontact.errors import ConfigError

    with pytest.raises(ConfigError) as exc:
        parse_config(ramp_yaml(geometry, method=["langevin"], langevin=section))
    assert str(exc.value).startswith(key)
    parse_config(ramp_yaml(geometry, start={"reduced": 0.2}, method=["langevin"], langevin={"model": "contact"}))


def test_a_ramp_too_slow_for_max_steps_is_refused():
    """A pull that never ruptures runs to Pc: rows whose pulls could exceed max_steps fail
    with the reason instead of running for hours (v tau0 = 1e-9 at 100 kT)."""
    cfg = parse_config(ramp_yaml(rates=[1e-9], noise={"barrier_over_kT": [100.0]}, method=["langevin"]))
    with pytest.raises(ValueError, match="max_steps"):
        run_ramp_langevin(cfg, cfg.grid())


def test_kde_mode_inside_and_at_the_pc_edge():
    """The sampled mode: a Gaussian's centre (0.5 +- 0.02 from 2000 draws; sd 0.1, the binned
    KDE's error is far below), and a density p(s) ~ s^3 growing up to Pc (s = 1) keeps its
    maximum at the edge with the reflection, not 1 - (smoothing) without it."""
    from noisecontact.methods.ramp import kde_mode

    rng = np.random.default_rng(1)
    assert abs(kde_mode(rng.normal(0.5, 0.1, 2000), upper=1.0) - 0.5) < 0.02
    u = rng.random(2000) ** 0.25
    assert kde_mode(u, upper=1.0) == 1.0 and kde_mode(u) < 0.97
