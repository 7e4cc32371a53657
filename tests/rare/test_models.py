"""AMS on the other models: underdamped (BAOAB) against brute-force Langevin on the same
steppers and dt, contact_overdamped against its exact quadrature.

Tolerances: 3 combined standard errors (AMS replicas and the brute-force censored MLE,
independent streams).  AMS and brute force run the same discrete chain at the same dt,
so the time-step bias cancels between them; against a quadrature the engine's declared
bias bound langevin.max_bias is added.
"""
import math

import pytest

from noisecontact.langevin import ams, ensemble
from noisecontact.rates.contact_mfpt import contact_overdamped_log_mfpt, contact_overdamped_scales

from rare_helpers import contact_K, make_config

#: statistical validation against brute force / exact references: ~45 s of CPU in all
pytestmark = pytest.mark.slow


@pytest.mark.parametrize("score", ["energy", "position"])
def test_underdamped_matches_brute_force(score):
    # tau_L = 0.5 ms: omega_b tau_L ~ 1-2 (moderate friction), 5 kT_eff
    cfg = make_config(5.0, model="underdamped", target=0.05, tau_L=0.0005,
                      aextra=f"score: {score}")
    rows = cfg.grid()
    lopts = cfg.section("langevin")
    a = ams.run_ams_row(cfg.setup, lopts, cfg.section("ams"), 1, 0, rows.reduced_load[0], rows.K[0])
    b = ensemble.run_langevin_row(cfg.setup, lopts, 2, 0, rows.reduced_load[0], rows.K[0])
    assert b["n_censored"] == 0 and b["stop_reason"] == "target"
    se = math.hypot(a["log_rate_stderr"], b["rate_stderr"] / b["rate"])
    assert abs(a["log_rate"] - math.log(b["rate"])) <= 3 * se, (a["log_rate"], math.log(b["rate"]), se)


def test_underdamped_paper_friction_energy_score():
    """The paper's tau_L = 10 ms (omega_b tau_L ~ 50: energy diffusion), 5 kT_eff."""
    cfg = make_config(5.0, model="underdamped", target=0.08, tau_L=0.01)
    rows = cfg.grid()
    lopts = cfg.section("langevin")
    a = ams.run_ams_row(cfg.setup, lopts, cfg.section("ams"), 1, 0, rows.reduced_load[0], rows.K[0])
    b = ensemble.run_langevin_row(cfg.setup, lopts, 2, 0, rows.reduced_load[0], rows.K[0])
    se = math.hypot(a["log_rate_stderr"], b["rate_stderr"] / b["rate"])
    assert abs(a["log_rate"] - math.log(b["rate"])) <= 3 * se, (a["log_rate"], math.log(b["rate"]), se)


@pytest.mark.parametrize("bkt", [10.0, 20.0])
def test_contact_overdamped_matches_quadrature(bkt):
    cfg = make_config(contact_K(bkt), model="contact_overdamped", target=0.1, noise="K")
    rows = cfg.grid()
    lopts = cfg.section("langevin")
    r = ams.run_ams_row(cfg.setup, lopts, cfg.section("ams"), 1, 0, rows.reduced_load[0], rows.K[0])
    beta_c, tau_c = contact_overdamped_scales(cfg.setup, lopts, rows.K)
    exact = -(contact_overdamped_log_mfpt(cfg.setup.landscape, rows.reduced_load, beta_c,
                                          cfg.setup.absorb_at)[0] + math.log(tau_c))
    assert r["stop_reason"] == "target"
    assert math.isclose(float(beta_c[0]) * float(cfg.setup.landscape.reduced_barrier(rows.reduced_load)[0]), bkt)
    assert abs(r["log_rate"] - exact) <= 3 * r["log_rate_stderr"] + lopts.max_bias, (r["log_rate"], exact)


@pytest.mark.parametrize("bkt, score", [(5.0, "position"), (8.0, "energy"), (5.0, "auto"), (8.0, "auto")])
def test_contact_inertial_matches_brute_force(bkt, score):
    """Inertial eq. A4 (`contact`) at 5 and 8 of its kT_c, against brute force on the same
    BAOAB-geodesic step and dt (tolerance: 3 combined standard errors).  `auto` is the
    projected score x + p / x."""
    cfg = make_config(contact_K(bkt), model="contact", target=0.05, noise="K", aextra=f"score: {score}")
    rows = cfg.grid()
    lopts = cfg.section("langevin")
    a = ams.run_ams_row(cfg.setup, lopts, cfg.section("ams"), 1, 0, rows.reduced_load[0], rows.K[0])
    b = ensemble.run_langevin_row(cfg.setup, lopts, 2, 0, rows.reduced_load[0], rows.K[0])
    assert b["n_censored"] == 0
    se = math.hypot(a["log_rate_stderr"], b["rate_stderr"] / b["rate"])
    assert abs(a["log_rate"] - math.log(b["rate"])) <= 3 * se, (a["log_rate"], math.log(b["rate"]), se)
