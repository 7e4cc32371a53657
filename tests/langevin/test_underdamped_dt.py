"""dt: auto of the underdamped model at weak friction, against the exact phase-space solver.

The paper's sphere at tau_L = 0.01 s (omega_b tau_L = 113), P/Pc = 0.5, 4 kT: dt: auto takes
omega dt = KDT_BAOAB_WEAK = 0.1 at max_bias = 0.005 (omega = sqrt(k_scale / eps)), set from
scripts/bias_underdamped.py (measured bias there: -0.38% +- 0.40% at omega dt = 0.1, -4% at
0.6).  Tolerance: 3 standard errors (1/sqrt(events)) + max_bias + the solver's own error
estimate (~0.2%).
"""
import math

from noisecontact.langevin import models
from noisecontact.methods import get_method


def test_underdamped_auto_dt_meets_its_bias_bound_at_weak_friction(config_factory):
    cfg = config_factory("sphere", loads=(0.5,), barriers=(4,), methods=("mfpt_underdamped", "langevin"),
                         tau_L=0.01, langevin="model: underdamped, target_rel_error: 0.015")
    rows = cfg.grid()
    opts = cfg.section("langevin")
    p = models.build_problem(cfg.setup, opts, 0.5, float(rows.K[0]))
    dt = models.choose_dt(p, opts)
    assert abs(dt * math.sqrt(p.k_scale / p.eps) - models.KDT_BAOAB_WEAK) < 1e-12
    L = get_method("langevin").run(cfg, rows).columns
    X = get_method("mfpt_underdamped").run(cfg, rows).columns
    assert L["damping_ratio"][0] > 100 and L["stop_reason"][0] == b"target"
    dev = L["rate"][0] / X["rate"][0] - 1
    se = 1 / math.sqrt(L["n_events"][0])
    assert abs(dev) < 3 * se + opts.max_bias + X["rate_error_estimate"][0], (dev, se)
