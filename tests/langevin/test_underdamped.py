"""Underdamped (BAOAB) against the exact overdamped answer and Kramers' formula.

In the spatial-diffusion regime Kramers' theory gives rate_ud / rate_od = kappa(r) / r,
kappa = sqrt(1/4 + r^2) - 1/2 and r = omega_b tau_L (the `damping_ratio` column); it
tends to 1 as friction grows (r -> 0).  The overdamped rate is the exact MFPT, so the
ratio carries only the finite-barrier correction to Kramers' kappa (a few percent at
4 kT: tolerance 3%) plus 3 standard errors of the Langevin rate.
"""
import math

import pytest

from noisecontact.methods import get_method

R_PAPER = 112.6674  # omega_b tau_L of this sphere at s = 0.5 with tau_L = 0.01 s


def _ratio(config_factory, geo, r, r_ref):
    tau_L = 0.01 * r / r_ref
    cfg = config_factory(geo, loads=(0.5,), barriers=(4,), methods=("mfpt", "langevin"), tau_L=tau_L,
                         langevin="model: underdamped, target_rel_error: 0.03")
    rows = cfg.grid()
    L = get_method("langevin").run(cfg, rows).columns
    M = get_method("mfpt").run(cfg, rows).columns
    assert L["stop_reason"][0] == b"target"
    return L["rate"][0] / M["rate"][0], 1 / math.sqrt(L["n_events"][0]), L["damping_ratio"][0]


def _kappa_over_r(r):
    return (math.sqrt(0.25 + r * r) - 0.5) / r**2  # rate_moderate / rate_strong (rates/kramers.py)


@pytest.mark.slow
def test_underdamped_tends_to_overdamped_and_follows_kramers(config_factory):
    ratios = []
    for r in (3.0, 1.0, 0.2):
        ratio, se, r_col = _ratio(config_factory, "sphere", r, R_PAPER)
        assert abs(r_col - r) < 1e-3 * r
        assert abs(ratio / _kappa_over_r(r) - 1) < 3 * se + 0.03, (r, ratio, _kappa_over_r(r))
        ratios.append(ratio)
    assert ratios[0] < ratios[1] < ratios[2]  # -> 1 as friction grows
    assert abs(ratios[2] - 1) < 3 * 0.03 + 0.04 + 0.03


@pytest.mark.parametrize("geo", ["flat", "cone"])
def test_underdamped_other_geometries(config_factory, geo):
    cfg = config_factory(geo, loads=(0.5,), barriers=(4,), methods=("mfpt",))
    from noisecontact.rates.common import contact_scales
    r_ref = float(contact_scales(cfg.setup, cfg.grid())[4]["damping_ratio"][0])
    ratio, se, _ = _ratio(config_factory, geo, 1.0, r_ref)
    assert abs(ratio / _kappa_over_r(1.0) - 1) < 3 * se + 0.03
