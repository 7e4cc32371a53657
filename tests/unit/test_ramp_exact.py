"""`method: ramp_exact` (rates/ramp.py): the adiabatic rupture-load distribution under a
loading ramp, against an independent quadrature, and the ramp config's validation."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson, simpson

from noisecontact.config import parse_config
from noisecontact.errors import ConfigError
from noisecontact.methods.ramp import rate_log_function, run_ramp_exact
from noisecontact.testing import config_yaml, ramp_yaml

# no RuntimeWarning anywhere: with ramp.rate_method = kramers the rate is asked at loads that round
# to Pc (1 - P/Pc = 2^-53), where eq. 2's log-rate is -inf by the formula (it warned there)
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")


def reference_moments(lk_fn, s0: float, v, n: int = 2**14 + 1):
    """Independent quadrature of every row at once: composite Simpson on a uniform grid in x,
    s = 1 - (1 - s0) (1 - x)^4 (graded toward Pc, where eq. 2's prefactor has a sqrt(1 - s);
    ramp_exact's panels use (1 - x)^2 and Gauss-Legendre), cumulative H, E[s] = s0 + int S ds,
    E[(s - c)^2] about c = E[s] from the tails.  Returns (mean, std, p_reach_Pc) arrays."""
    x = np.linspace(0.0, 1.0, n)
    s = 1.0 - (1.0 - s0) * (1.0 - x) ** 4
    s[-1] = 1.0 - 1e-15
    dsdx = 4.0 * (1.0 - s0) * (1.0 - x) ** 3
    lk = lk_fn(np.broadcast_to(s, (v.size, n)))
    H = cumulative_simpson(np.exp(lk) / v[:, None] * dsdx, x=x, initial=0.0, axis=1)
    S = np.exp(-H)
    mean = s0 + simpson(S * dsdx, x=x, axis=1)
    c = mean[:, None]
    F = -np.expm1(-H)
    e2 = 2.0 * simpson(np.where(s < c, (c - s) * F, (s - c) * S) * dsdx, x=x, axis=1)
    return mean, np.sqrt(e2), S[:, -1]


def _exact(text):
    cfg = parse_config(text)
    rows = cfg.grid()
    return cfg, rows, run_ramp_exact(cfg, rows)


def test_kramers_moments_match_dense_quadrature():
    """eq. 2's rate (its prefactor vanishes at Pc: a large atom at fast ramps); slow, medium and
    fast ramps from two start loads.  Tolerance 1e-6 relative (the issue's); the reference's own
    error is < 1e-8 (halving its grid moves it by less)."""
    cfg, rows, res = _exact(ramp_yaml(rates=[1e-7, 1e-4, 1e-1], rate_method="kramers", start={"reduced": 0.1},
                                      noise={"barrier_over_kT": [15.0, 80.0]}))
    c = res.columns
    Pc = cfg.setup.landscape.critical_load
    lk_fn = rate_log_function(cfg, rows, "kramers")
    mean, std, p1 = reference_moments(lk_fn, 0.1, rows.loading_rate / abs(Pc))
    np.testing.assert_allclose(c["mean_rupture_load"] / Pc, mean, rtol=1e-6)
    np.testing.assert_allclose(c["std_rupture_load"] / abs(Pc), std, rtol=1e-6)
    np.testing.assert_allclose(c["p_reach_Pc"], p1, rtol=1e-6, atol=1e-12)
    assert c["p_reach_Pc"].max() > 0.5 and c["p_reach_Pc"].min() == 0.0  # the cases span the atom


def test_mfpt_moments_match_quadrature_on_the_window():
    """The exact MFPT rate (rates/mfpt.py) at a slow and a fast ramp (5% reach Pc).  The
    reference: Simpson on 2 x 1001 loads over [a, m] (uniform) and [m, b] (graded toward b), a
    where a coarse trapezoid from s0 puts H = 1e-13 (the part before it moves the moments by
    < 1e-12), m the mean (the variance integrand's kink), b where H > 60 (S < e^-60 beyond)
    or Pc; its error (~1e-9: halving its step moves it less) is far below the 1e-6 asserted."""
    cfg, rows, res = _exact(ramp_yaml(rates=[1e-6, 1e-2], rate_method="mfpt", noise={"barrier_over_kT": [40.0]}))
    c = res.columns
    Pc = cfg.setup.landscape.critical_load
    lk_fn = rate_log_function(cfg, rows, "mfpt")
    dens = res.ragged["rupture_load_density"]
    for i in range(len(rows)):
        v = rows.loading_rate[i] / abs(Pc)
        one = lambda s, i=i: lk_fn(np.broadcast_to(s, (len(rows), s.size)))[i]  # noqa: E731
        b = min(dens[i]["rupture_load"][-1] / Pc + 0.05, 1.0 - 1e-12)
        coarse = np.linspace(0.0, b, 401)
        Hc = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(coarse) * (np.exp(one(coarse)[1:]) + np.exp(one(coarse)[:-1])))]) / v
        a = coarse[max(int(np.searchsorted(Hc, 1e-13)) - 1, 0)]
        # two grids meeting at m (ramp_exact's mean): the variance integrand has a kink there
        m = c["mean_rupture_load"][i] / Pc
        # the second graded toward b (b = Pc for the fast ramp: sqrt(1 - s) in the rate there)
        x = np.linspace(0.0, 1.0, 1001)
        s1, s2, ds2 = np.linspace(a, m, 1001), b - (b - m) * (1 - x) ** 2, 2 * (b - m) * (1 - x)
        H1 = cumulative_simpson(np.exp(one(s1)) / v, x=s1, initial=0.0)
        H2 = H1[-1] + cumulative_simpson(np.exp(one(s2)) / v * ds2, x=x, initial=0.0)
        assert H2[-1] > 60 or b > 1 - 1e-11
        mean = a + simpson(np.exp(-H1), x=s1) + simpson(np.exp(-H2) * ds2, x=x)
        e2 = 2.0 * (simpson((m - s1) * -np.expm1(-H1), x=s1) + simpson((s2 - m) * np.exp(-H2) * ds2, x=x))
        assert c["p_reach_Pc"][i] == pytest.approx(math.exp(-H2[-1]) if b > 1 - 1e-11 else 0.0, rel=1e-6, abs=1e-300)
        std = math.sqrt(e2 - (mean - m) ** 2)
        assert c["mean_rupture_load"][i] / Pc == pytest.approx(mean, rel=1e-6)
        assert c["std_rupture_load"][i] / abs(Pc) == pytest.approx(std, rel=1e-6)
        # the stored density integrates to 1 - p_reach_Pc over its grid (quantiles 1e-6 .. e^-14;
        # 2e-4: Simpson on its 201 uniform loads, which reach Pc for the fast ramp, where the
        # density has a sqrt(1 - s))
        total = simpson(dens[i]["density"], x=-dens[i]["rupture_load"]) + c["p_reach_Pc"][i]
        assert total == pytest.approx(1.0, abs=2e-4)
        # the mode: ln p = ln k - ln v - H is stationary there (d ln k/ds = k/v)
        sm = c["mode_rupture_load"][i] / Pc
        hgrid = 1e-4 * c["std_rupture_load"][i] / abs(Pc)
        dlk = (one(np.array([sm + hgrid]))[0] - one(np.array([sm - hgrid]))[0]) / (2 * hgrid)
        assert dlk == pytest.approx(math.exp(one(np.array([sm]))[0]) / v, rel=1e-3)


def test_extreme_rates_and_noises_are_finite():
    """Log-space integration: rates from 1e-200 to 1e6 well units, barriers 1e-6 .. 5000 kT."""
    cfg, rows, res = _exact(ramp_yaml(rates=[1e-200, 1.0, 1e6], rate_method="kramers",
                                      noise={"barrier_over_kT": [1e-6, 5000.0]}))
    c = res.columns
    for k in ("mean_rupture_load", "std_rupture_load", "mode_rupture_load", "p_reach_Pc", "log_p_reach_Pc"):
        assert np.all(np.isfinite(c[k])), k
    Pc = cfg.setup.landscape.critical_load
    s = c["mean_rupture_load"] / Pc
    assert np.all((s >= 0) & (s <= 1))
    assert c["p_reach_Pc"][5] > 1 - 1e-6  # 5000 kT, fastest ramp: (almost) every contact reaches Pc
    assert c["p_reach_Pc"][0] == 0.0 and s[0] < 1e-100  # no barrier, slowest: rupture at once
    for d in res.ragged["rupture_load_density"]:
        assert np.all(np.isfinite(d["density"])) and np.all(np.isfinite(d["rupture_load"]))


@pytest.mark.parametrize("text, key", [
    (ramp_yaml(method=["mfpt"]), "method[0]"),
    (config_yaml(method=["ramp_exact"]), "method[0]"),
    (ramp_yaml(method=["ramp_exact", "ams"]), "method[1]"),
    (ramp_yaml(rates=[0.0]), "sweep.loading_rate.reduced[0]"),
    (ramp_yaml(rates=[1e7]), "sweep.loading_rate.reduced[0]"),
    (ramp_yaml(rates=[1e30], rate_key="newton_per_s"), "sweep.loading_rate.newton_per_s[0]"),
    (ramp_yaml(rate_key="per_s"), "sweep.loading_rate.per_s"),
    (ramp_yaml(rate_method="langevin"), "ramp.rate_method"),
    (ramp_yaml(start={"reduced": 1.0}), "ramp.start.reduced"),
    (ramp_yaml(start={"newton": 1e-6}), "ramp.start.newton"),
    (ramp_yaml(start={"reduced": 0.1, "newton": -1e-6}), "ramp.start"),
    (ramp_yaml().replace("loading_rate", "load"), "sweep.load"),
    ("ramp: {start: {reduced: 0.1}}\n" + config_yaml(), "ramp"),
    (ramp_yaml(system="fibrils"), "protocol"),
    (ramp_yaml().replace("protocol: ramp", "protocol: pull"), "protocol"),
])
def test_bad_ramp_configs_name_the_key(text, key):
    with pytest.raises(ConfigError) as exc:
        parse_config(text)
    assert str(exc.value).split(":")[0] == key, str(exc.value)


@pytest.mark.parametrize("geometry, per_eval", [("sphere", 6.0), ("flat", 9.0)])
def test_underdamped_ramp_cost_is_the_low_barrier_one(geometry, per_eval):
    # ramp_exact on mfpt_underdamped: its rate evaluations run from the start load to Pc, most
    # of them below 10 kT, so every energy-grid row is charged the low-barrier solve (6 s;
    # 9 at the punch) whatever the barrier at the start (20 kT: it was charged 5 s)
    from noisecontact.methods.ramp import RAMP_EXACT
    from noisecontact.rates.ramp import ORDER, PANELS, PILOT
    from noisecontact.rates.common import contact_scales
    from noisecontact.rates.underdamped_mfpt import uses_energy_grid

    cfg = parse_config(ramp_yaml(geometry, rates=[1e-4, 1e-2], rate_method="mfpt_underdamped",
                                 noise={"barrier_over_kT": [20.0]}, particle={"tau_L": 10.0}))
    rows = cfg.grid()
    du, beta, _k1, _k2, cols = contact_scales(cfg.setup, rows)
    assert np.all(uses_energy_grid(cols["damping_ratio"])) and np.all(du * beta > 10.0)
    cost = RAMP_EXACT.cost(cfg, rows)
    np.testing.assert_allclose(cost, per_eval * (PILOT + PANELS * ORDER) + 0.05)


def test_langevin_ramp_cost_at_the_punch_wall():
    # the ramp kernels run ~15 M steps/CPU-s at the flat punch's wall against ~50 M for the
    # sphere: the dry-run cost divides the same step estimate by the wall factor
    from noisecontact.langevin.ramp import RAMP_STEPS_PER_CPU_S, RAMP_WALL_FACTOR, ramp_steps_estimate
    from noisecontact.methods.langevin import LANGEVIN

    for geometry, speed in (("sphere", RAMP_STEPS_PER_CPU_S["overdamped"]),
                            ("flat", RAMP_STEPS_PER_CPU_S["overdamped"] * RAMP_WALL_FACTOR)):
        cfg = parse_config(ramp_yaml(geometry, rates=[1e-2], method=["langevin"],
                                     langevin={"model": "overdamped", "target_rel_error": 0.1}))
        rows = cfg.grid()
        steps = ramp_steps_estimate(cfg.setup, cfg.section("langevin"), float(rows.reduced_load[0]),
                                    float(rows.K[0]), float(rows.loading_rate[0]))
        assert LANGEVIN.cost(cfg, rows)[0] == pytest.approx(steps / speed, rel=1e-12)
    assert RAMP_WALL_FACTOR == pytest.approx(0.3)
