"""Stress: the whole range a sweep can ask for stays finite and correct.

Near Pc (barrier -> 0, a1 -> a2), tiny loads (a1 -> 0, force ~ 1/a^2), strong noise
(walkers on the stiff a^5 wall), weak noise (censoring at t_max).  Where the exact
quadrature applies the rate must agree within 3 standard errors + max_bias.
"""
import math

import numpy as np
import pytest

from noisecontact.contact import Sphere
from noisecontact.langevin import rng
from noisecontact.langevin.steppers import overdamped as od
from noisecontact.methods import get_method

EXTREMES = [(0.97, 3.0), (0.03, 4.0), (0.5, 0.05)]  # (P/Pc, barrier/kT)


def _check_against(cfg, exact_method):
    rows = cfg.grid()
    res = get_method("langevin").run(cfg, rows)
    L = res.columns
    Q = get_method(exact_method).run(cfg, rows).columns
    for name, v in L.items():
        if v.dtype.kind == "f":
            assert np.all(np.isfinite(v)), name
    assert np.all(L["stop_reason"] == b"target")
    dev = L["rate"] / Q["rate"] - 1
    se = 1 / np.sqrt(L["n_events"])
    assert np.all(np.abs(dev) < 3 * se + L["bias_bound"]), (dev, se)
    return L


@pytest.mark.parametrize("geo", ["sphere", "flat", "cone"])
def test_extremes_overdamped(config_factory, geo):
    for s, bkt in EXTREMES:
        cfg = config_factory(geo, loads=(s,), barriers=(bkt,), langevin="target_rel_error: 0.04")
        _check_against(cfg, "mfpt")


def test_extremes_contact_overdamped(config_factory):
    for s, bkt in EXTREMES:
        cfg = config_factory("sphere", loads=(s,), barriers=(bkt,), methods=("mfpt_contact", "langevin"),
                             tau_L=6e-4, langevin="model: contact_overdamped, target_rel_error: 0.04")
        _check_against(cfg, "mfpt_contact")


def test_underdamped_paper_parameters_strong_noise_and_near_pc(config_factory):
    """The paper's m and tau_L (omega_b tau_L ~ 50-110: the energy-diffusion regime), at
    0.05 kT (no rate formula applies) and 3 kT.  Checks, besides finite columns and the
    target reached:
    - stronger noise escapes faster at each load (physically required);
    - at 3 kT the rate lies below kramers_moderate, which tends to transition-state
      theory at weak friction, the upper bound of any escape rate over the barrier;
    - at 3 kT it agrees with an independent reference, the Mel'nikov-Meshkov turnover
      rate A(Delta) x kramers_moderate (Delta = J(E_b) / (tau_L kT), J the well's action
      at the barrier energy; method kramers_turnover), within a factor 1.5: the turnover formula is
      the large-barrier limit and its corrections are O(kT / dU) = 1/3 here (measured:
      Langevin / turnover = 0.82 and 0.88), and the 5% statistics add < 20%.  Friction
      or mass wrong by a factor 2 moves the rate by ~1.7 and fails."""
    cfg = config_factory("sphere", loads=(0.5, 0.97), barriers=(0.05, 3.0),
                         methods=("langevin", "kramers_moderate", "kramers_turnover"),
                         langevin="model: underdamped, target_rel_error: 0.05")
    rows = cfg.grid()
    L = get_method("langevin").run(cfg, rows).columns
    for name, v in L.items():
        if v.dtype.kind == "f":
            assert np.all(np.isfinite(v)), name
    assert np.all(L["stop_reason"] == b"target")
    assert np.all(L["rate"] > 0)
    km = get_method("kramers_moderate").run(cfg, rows).columns["rate"]
    rate = L["rate"].reshape(2, 2)  # loads x (0.05 kT, 3 kT)
    assert np.all(rate[:, 0] > rate[:, 1])
    high = np.isclose(L["barrier"] / L["kT_eff"], 3.0)
    assert high.sum() == 2
    se = 1 / np.sqrt(L["n_events"])
    assert np.all(L["damping_ratio"][high] > 10)  # deep in the weak-friction regime
    assert np.all((L["rate"] * (1 - 4 * se))[high] < km[high])
    # Mel'nikov-Meshkov (kramers_turnover; its A(Delta) and orbit action are checked against
    # adaptive quadrature in tests/unit/test_turnover.py)
    turnover = get_method("kramers_turnover").run(cfg, rows).columns["rate"]
    for i in np.flatnonzero(high):
        assert abs(math.log(L["rate"][i] / turnover[i])) < math.log(1.5), (i, L["rate"][i], turnover[i])


def test_weak_noise_censors_and_reports_a_bound(config_factory):
    cfg = config_factory("sphere", loads=(0.5,), barriers=(80.0,),
                         langevin="t_max: 1.0e-3, max_trajectories: 256, lanes: 64")
    res = get_method("langevin").run(cfg, cfg.grid())
    L = res.columns
    assert L["n_events"][0] == 0 and L["n_censored"][0] == 256
    assert L["stop_reason"][0] == b"max_trajectories"
    assert math.isnan(L["rate"][0])
    # exact upper bound with zero events: -ln(0.025) / total observed time
    assert math.isclose(L["rate_ci_high"][0], -math.log(0.025) / L["total_time"][0], rel_tol=1e-9)
    assert math.isclose(L["total_time"][0], 256 * L["t_max"][0], rel_tol=1e-12)
    assert any("no rupture" in w for w in res.warnings)


def test_step_guard_prevents_overshoot_on_the_a5_wall():
    """Walkers started high on the wall (dt u'' = 17): an explicit step throws them past
    the barrier into the absorbing region at once (a spurious rupture); the guarded step
    slides them back to the well (barrier 10 kT: no rupture within 20 time units)."""
    ls = Sphere(R=1e-4, E_star=1e6, W=0.04)
    s = np.array([0.5])
    c = ls.coefficients(s)[0]
    x1 = float(ls.equilibria(s).x1[0])
    beta = 10.0 / float(ls.reduced_barrier(s)[0])
    dt = 0.01
    out = {}
    for theta in (0.5, math.inf):
        st = rng.seed_lanes(np.random.SeedSequence(9), 64)
        t = np.empty(256)
        cens = np.empty(256, np.uint8)
        q_hi = od.guard_threshold(c, 0, 0.0, dt, theta, x1, 100.0)
        od.KERNELS[(0, 0)](st, c, 0.0, 5.0, 0.5 * x1, math.inf, beta, dt, 2000, 256, True,
                     theta, q_hi, t, cens)
        assert np.all(np.isfinite(t))
        out[theta] = (t, cens)
    t, cens = out[0.5]
    assert cens.sum() >= 250  # at most a handful of genuine ruptures (rate ~ 1e-3 per unit)
    t, cens = out[math.inf]
    assert cens.sum() == 0 and np.all(t < 2 * dt)  # every walker "ruptured" at step 1
