"""Heavy censoring at a t_max comparable to the in-well relaxation (langevin/ensemble.py:
relaxation_time, start_lag, censoring_bias; the warning in methods/langevin.py)."""
import math

import pytest

from noisecontact.langevin import ensemble as E
from noisecontact.langevin.models import build_problem
from noisecontact.methods import get_method


def _problem(config_factory, geo, model, tau_L, t_max=None):
    extra = f"model: {model}, target_rel_error: 0.04" + (f", t_max: {t_max}" if t_max else "")
    cfg = config_factory(geo, barriers=(3,), methods=("mfpt", "langevin"), langevin=extra, tau_L=tau_L)
    rows = cfg.grid()
    return cfg, rows, build_problem(cfg.setup, cfg.section("langevin"), float(rows.reduced_load[0]), float(rows.K[0]))


def test_relaxation_time_limits(config_factory):
    # t_rel = 1 / (2 Re lambda_slow) of the damped harmonic well: tau_L at weak friction,
    # 1 / (2 omega2^2 tau_L) at strong friction, which is the overdamped model's 1 / (2 k2)
    _c, _r, od = _problem(config_factory, "sphere", "overdamped", 0.01)
    t_od = E.relaxation_time(od) * od.time_unit
    _c, _r, weak = _problem(config_factory, "sphere", "underdamped", 0.01)  # omega_b tau_L ~ 113
    assert E.relaxation_time(weak) * weak.time_unit == pytest.approx(0.01, rel=1e-12)
    _c, _r, strong = _problem(config_factory, "sphere", "underdamped", 1e-7)
    # the next term is O(omega2^2 tau_L^2) (measured 1.3e-6 here)
    assert E.relaxation_time(strong) * strong.time_unit == pytest.approx(t_od * (0.01 / 1e-7), rel=1e-5)


def test_censored_rate_bias_matches_the_lag_and_is_warned(config_factory):
    # overdamped sphere, 3 kT, t_max = 30 t_rel (91% censored): measured rate / exact - 1 =
    # -0.191 +- 0.040 against the predicted -0.206 (lag L = 6.5 t_rel from the exact
    # quadrature; the harmonic Ein(3) = 1.9 t_rel would predict -0.06).  Tolerance: 3
    # standard errors plus 0.03 for the lag model (survival 1 up to L, exponential after;
    # measured within 0.015 here, 0.1 where t_max ~ 1.5 L)
    _c, _r, p = _problem(config_factory, "sphere", "overdamped", 0.01)
    t_rel = E.relaxation_time(p) * p.time_unit
    cfg, rows, p = _problem(config_factory, "sphere", "overdamped", 0.01, t_max=30 * t_rel)
    res = get_method("langevin").run(cfg, rows)
    L, M = res.columns, get_method("mfpt").run(cfg, rows).columns
    lag, bias = E.censoring_bias(p, M["rate"][0] * p.time_unit, 30 * t_rel / p.time_unit)
    assert 5.0 < lag * p.time_unit / t_rel < 8.0
    se = 1 / math.sqrt(L["n_events"][0])
    assert L["n_censored"][0] > 0.8 * L["n_trajectories"][0]
    assert abs(L["rate"][0] / M["rate"][0] - 1 - bias) < 3 * se + 0.03, (L["rate"][0] / M["rate"][0] - 1, bias)
    warned = [w for w in res.warnings if "in-well relaxation times" in w]
    assert len(warned) == 1 and "biased low by ~0.2" in warned[0] and "give t_max >=" in warned[0]
    # no bias without censoring: the same row with t_max auto (50 x the MFPT) is not warned
    cfg, rows, p = _problem(config_factory, "sphere", "overdamped", 0.01)
    res = get_method("langevin").run(cfg, rows)
    assert not [w for w in res.warnings if "in-well relaxation times" in w]
    assert E.censoring_bias(p, 1 / p.T_pred, 50 * p.T_pred)[1] == pytest.approx(0.0, abs=1e-12)
