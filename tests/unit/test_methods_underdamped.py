"""The `mfpt_underdamped` and `kramers_turnover` methods: the adapters hand the rates'
functions the right SI scales, and the methods meet their limits through the table.

The solver itself is validated in test_underdamped_mfpt.py and test_turnover.py.
"""
from __future__ import annotations

import numpy as np
import pytest

from noisecontact.methods import get_method
from noisecontact.testing import build_config


def _config(tau_L, barriers, methods):
    return build_config("sphere", particle={"tau_L": tau_L}, load=[0.5],
                        noise={"barrier_over_kT": list(barriers)}, method=list(methods))


def test_turnover_tends_to_kramers_moderate_at_strong_friction_and_falls_below_at_weak():
    strong = _config(1e-5, [5.0, 20.0], ["kramers_turnover", "kramers_moderate"])
    t = get_method("kramers_turnover").run(strong, strong.grid()).columns
    m = get_method("kramers_moderate").run(strong, strong.grid()).columns
    assert np.all(t["damping_ratio"] < 0.3)
    # A(Delta) -> 1 when Delta = S(E_b)/(tau_L kT) is large: rates equal to 1e-6
    np.testing.assert_allclose(t["log_rate"], m["log_rate"], rtol=0, atol=1e-6)
    weak = _config(0.01, [5.0, 20.0], ["kramers_turnover", "kramers_moderate"])  # the paper's tau_L
    t = get_method("kramers_turnover").run(weak, weak.grid()).columns
    m = get_method("kramers_moderate").run(weak, weak.grid()).columns
    assert np.all(t["damping_ratio"] > 10)
    assert np.all(t["log_depopulation_factor"] < -0.1)  # energy diffusion limits the rate
    np.testing.assert_allclose(t["log_rate"] - m["log_rate"], t["log_depopulation_factor"], atol=1e-12)


@pytest.mark.slow
def test_mfpt_underdamped_method_agrees_with_overdamped_mfpt_at_strong_friction():
    """omega_b tau_L ~ 0.002: the exact underdamped MFPT tends to the overdamped quadrature;
    the difference is the O(omega_b tau_L) kinetic layer at the absorbing point (+1.45e-3 in
    ln T per 0.01 of omega_b tau_L at 5 kT, test_underdamped_mfpt.py), so 2e-3 bounds it."""
    cfg = _config(2e-7, [5.0], ["mfpt_underdamped", "mfpt"])
    ud = get_method("mfpt_underdamped").run(cfg, cfg.grid())
    ex = get_method("mfpt").run(cfg, cfg.grid()).columns
    c = ud.columns
    assert c["damping_ratio"][0] < 0.01
    assert abs(c["log_rate"][0] - ex["log_rate"][0]) < 2e-3
    assert 0 < c["rate_error_estimate"][0] < 1e-3 and not ud.warnings
    # at 5 kT the quasi-stationary rate and 1/MFPT differ by the well's relaxation (~e^-5)
    assert abs(c["log_rate_qs"][0] - c["log_rate"][0]) < 0.05
    assert np.isclose(c["rate"][0], np.exp(c["log_rate"][0]))


def test_mfpt_contact_inertial_is_refused_with_its_reason():
    # not offered (docs/rates.md): a one-line config error naming the obstacle (the local
    # temperature m K c_f / (2 a) of eq. A4's friction) and what to use instead
    from noisecontact.errors import ConfigError

    with pytest.raises(ConfigError) as e:
        _config(0.01, [5.0], ["mfpt_contact_inertial"])
    msg = str(e.value)
    assert msg.startswith("method") and "\n" not in msg
    assert "not offered" in msg and "m K c_f / (2 a)" in msg
    assert "langevin.model: contact" in msg and "mfpt_contact" in msg


def test_mfpt_underdamped_cost_follows_the_measured_cpu_per_row():
    # underdamped_cpu_seconds (the dry run's and auto's estimate): 3 s per (x, w) row (3.5 at
    # the punch), 5 s per energy-grid row above 10 kT, 6 s at or below (9 s at the punch: its
    # wall start; the growth is no longer halved there); the method passes barrier and wall through
    from noisecontact.rates.underdamped_mfpt import underdamped_cpu_seconds

    r = np.array([0.1, 1.0, 10.0, 100.0, 100.0])
    b = np.array([5.0, 40.0, 40.0, 20.0, 1.0])
    assert underdamped_cpu_seconds(r, b).tolist() == [3.0, 3.0, 5.0, 5.0, 6.0]
    assert underdamped_cpu_seconds(r, b, wall=True).tolist() == [3.5, 3.5, 5.0, 5.0, 9.0]
    assert underdamped_cpu_seconds(r).tolist() == [3.0, 3.0, 6.0, 6.0, 6.0]
    m = get_method("mfpt_underdamped")
    for geometry, low in (("sphere", 6.0), ("flat", 9.0)):
        cfg = build_config(geometry, particle={"tau_L": 0.01}, load=[0.5], noise={"barrier_over_kT": [1.0, 20.0]},
                           method=["mfpt_underdamped"])
        assert np.asarray(m.cost(cfg, cfg.grid())).tolist() == [low, 5.0], geometry
