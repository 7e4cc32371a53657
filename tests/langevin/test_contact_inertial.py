"""The inertial contact model (eq. A4) approaches the overdamped A4 rate as inertia vanishes.

eps_c = m U_b / (Pc^2 tau_c^2) scales as 1/m at fixed beta_c (the friction m a / c_f
grows with m too), so raising m walks A4 toward its zero-inertia limit.  That limit is
`contact_overdamped` (whose rate the exact quadrature `mfpt_contact` gives) plus the
metric drift of A4's position-dependent mass (docs/physics.md, "The zero-inertia limit"):
predicted 1.13x the quadrature's rate at this point, measured 1.09 +- 0.01 at
eps_c <= 1e-5 (docs/ramps.md).  Measured (3% runs): rate / quadrature = 0.27, 0.63, 0.93,
1.03 at eps_c = 4e-2, 4e-3, 4e-4, 4e-5.  Asserted: the ratio rises monotonically (each
step beyond 3 combined standard errors) and at eps_c = 4e-4 lies within 3 standard errors
+ 12% of 1 (the residual inertial correction and the metric factor: 1 is a yardstick
here, not the limit).
"""
import math

import numpy as np
import pytest

from noisecontact.langevin.models import build_problem
from noisecontact.methods import get_method

#: statistical validation (three inertias against the quadrature): ~15 s of CPU
pytestmark = pytest.mark.slow


def test_contact_tends_to_contact_overdamped(config_factory):
    ratios = []
    for m, target in ((4.2e-9, 0.05), (4.2e-8, 0.05), (4.2e-7, 0.05)):
        cfg = config_factory("sphere", loads=(0.5,), barriers=(3,), methods=("mfpt_contact", "langevin"),
                             tau_L=6e-4, langevin=f"model: contact, target_rel_error: {target}")
        cfg = cfg.__class__(**{**cfg.__dict__, "setup": cfg.setup.__class__(
            **{**cfg.setup.__dict__, "m": m})})
        rows = cfg.grid()
        L = get_method("langevin").run(cfg, rows).columns
        Q = get_method("mfpt_contact").run(cfg, rows).columns
        assert L["stop_reason"][0] == b"target"
        assert all(np.isfinite(L[k][0]) for k in ("rate", "dt", "total_time"))
        eps = build_problem(cfg.setup, cfg.section("langevin"), 0.5, float(rows.K[0])).eps
        ratios.append((L["rate"][0] / Q["rate"][0], 1 / math.sqrt(L["n_events"][0]), eps))
    for (r0, s0, e0), (r1, s1, e1) in zip(ratios, ratios[1:]):
        assert e1 < e0
        assert r1 - r0 > 3 * math.hypot(r0 * s0, r1 * s1), ratios
    r, se, _ = ratios[-1]
    assert abs(r - 1) < 3 * se + 0.12, ratios
