"""The inertial contact model (eq. A4) under a loading ramp (steppers/ramp.py `contact_step`,
`contact_chunk`; docs/physics.md "Eq. A4 under a moving load", docs/ramps.md): the step
integrates the moving-load equation to second order, at zero loading rate the ramp kernel is
the clamp kernel (the same pulls, step for step), and at slow ramps with a small A4 inertia
the rupture loads follow ramp_exact on the overdamped A4 model's exact rates (mfpt_contact)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from noisecontact.config import parse_config
from noisecontact.contact.power_sum import reduced_curvature, reduced_force
from noisecontact.langevin import rng
from noisecontact.langevin.steppers import contact as ct
from noisecontact.langevin.steppers import ramp as rk
from noisecontact.methods.ramp import run_ramp_exact, run_ramp_langevin
from noisecontact.testing import ramp_yaml

#: the paper's sphere's a2(0) (m): particle.tau_L = c_f / a0 makes kT_eff = kT_c and tau0 = tau_c,
#: so barrier_over_kT and the reduced loading rate are those of the A4 models
A0_SPHERE = 1.9596e-5


def _sphere_abc():
    cfg = parse_config(ramp_yaml(method=["ramp_exact"]))
    return rk.ramp_coefficients(cfg.setup.landscape), cfg.setup.landscape


def _reference(abc, eps, s0, v, x0, xd0, T, moving_term=True):
    """solve_ivp of mu x'' + (1/2) mu_x x'^2 + 2 eps v D D_s x' = -u_x - x x' (no noise), s = s0 + v t;
    returns (x, w) at T, w = sqrt(eps) (D x' + v d_s)."""
    A, B, C = abc

    def parts(t, x):
        s = s0 + v * t
        c, e = A + s * (B + s * C), B + 2 * s * C
        D, Dx, Ds = reduced_force(e, x), reduced_curvature(e, x), reduced_force(2 * C, x)
        ds = float(np.sum(2 * C * x ** np.array([5.0, 3.0, 2.0, 1.0, -1.0])))
        return reduced_force(c, x), D, Dx, Ds, ds

    def rhs(t, y):
        x, xd = y
        ux, D, Dx, Ds, _ = parts(t, x)
        extra = 2 * eps * v * D * Ds * xd if moving_term else 0.0
        return [xd, (-ux - x * xd - eps * D * Dx * xd * xd - extra) / (eps * D * D)]

    sol = solve_ivp(rhs, (0.0, T), [x0, xd0], method="DOP853", rtol=1e-12, atol=1e-13)
    x, xd = sol.y[:, -1]
    _, D, _, _, ds = parts(T, x)
    return x, np.sqrt(eps) * (D * xd + v * ds)


def _kernel(abc, eps, s0, v, x0, xd0, T, n):
    A, B, C = abc
    dt = T / n
    e0 = B + 2 * s0 * C
    D0 = float(reduced_force(e0, x0))
    ds0 = float(np.sum(2 * C * x0 ** np.array([5.0, 3.0, 2.0, 1.0, -1.0])))
    x, w = x0, np.sqrt(eps) * (D0 * xd0 + v * ds0)
    se = np.sqrt(eps)
    g = 2 * C
    for k in range(n):
        sm = s0 + v * (k + 0.5) * dt
        c, e = A + sm * (B + sm * C), B + 2 * sm * C
        x, w, _ = rk.contact_step(True, x, w, 0.0, *c, *e, *g, se * v, se, 1 / se, 1e-3, 0.5 * dt, dt, 0.5, 1e3,
                                  np.inf)
    return x, w


def test_contact_step_integrates_the_moving_load_equation_to_second_order():
    """Noise off (z = 0): the BAOAB step with the landscape and the A4 mass at each step's
    midpoint load against a DOP853 solve (rtol 1e-12) of the derived equation, eps_c = 0.04,
    the sphere pulled from P/Pc = 0.3 at v = 0.3 per tau_c, x2 + 0.05 and x' = -0.5 at the start.
    Asserted: the error falls 4x (3.3-4.7) per halving of dt (second order), and at dt = 0.005
    it is < 1/50 of what dropping the moving-load term 2 eps v D D_s x' changes (the term is
    resolved, not lost in the step's error)."""
    abc, ls = _sphere_abc()
    eps, s0, v, T = 0.04, 0.3, 0.3, 0.5
    x0 = float(ls.equilibria(np.array([s0])).x2[0]) + 0.05
    ref = np.array(_reference(abc, eps, s0, v, x0, -0.5, T))
    errs = [np.max(np.abs(np.array(_kernel(abc, eps, s0, v, x0, -0.5, T, n)) - ref)) for n in (50, 100, 200)]
    assert 3.3 < errs[0] / errs[1] < 4.7 and 3.3 < errs[1] / errs[2] < 4.7, errs
    without = np.array(_reference(abc, eps, s0, v, x0, -0.5, T, moving_term=False))
    assert errs[1] < np.max(np.abs(without - ref)) / 50, (errs, without - ref)


def _clamp_vs_ramp(vs):
    """The first pull of each of 64 lanes, the clamp kernel (contact.run_batch) at P/Pc = 0.5 and
    the ramp kernel at loading rate vs from there, the same lane streams and dt."""
    abc, ls = _sphere_abc()
    A, B, C = abc
    s0, eps, beta, dt = 0.5, 0.04, 3.0, 2e-3
    c, e = A + s0 * (B + s0 * C), B + 2 * s0 * C
    eq = ls.equilibria(np.array([s0]))
    x0, b = float(eq.x2[0]), 0.5 * float(eq.x1[0])
    L, n_max = 64, 400_000
    out = []
    for kernel in ("clamp", "ramp"):
        state = rng.seed_lanes(np.random.SeedSequence(11), L)
        t = np.empty(L)
        if kernel == "clamp":
            cens = np.empty(L, dtype=np.uint8)
            ct.run_batch(state, c, e, x0, b, np.inf, beta, eps, dt, n_max, L, 0.5, t, cens)
        else:
            s, code = np.empty(L), np.empty(L, dtype=np.uint8)
            lanes = rk.new_lanes("contact", L)
            rk.contact_chunk(state, abc, x0, s0, vs, np.full(17, b), np.inf, beta, eps, dt, n_max, n_max, 0.5, t, s,
                             code, *lanes, rk.UNBOUNDED)
            cens = (code != rk.RUPTURED).astype(np.uint8)
        out.append((np.rint(t / dt).astype(np.int64), cens))
    return out


@pytest.mark.parametrize("vs", [0.0, 1e-9])
def test_at_zero_loading_rate_the_ramp_kernel_is_the_clamp_kernel(vs):
    """v = 0: the ramp step is the clamp's `contact.step` written in w = sigma (the same
    arithmetic up to rounding), so with the same lane streams each lane's first pull ruptures
    at the clamp trajectory's step (the two differ by rounding only: >= 60 of 64 lanes at the
    same step, every lane within 2%); v tau_c = 1e-9 (the load moves 1e-6 Pc over the pulls) the
    same.  sphere, P/Pc = 0.5, 3 kT_c, eps_c = 0.04 (underdamped: omega_b mu/x ~ 3)."""
    (nc, cc), (nr, cr) = _clamp_vs_ramp(vs)
    assert not cc.any() and not cr.any()
    assert np.sum(nc == nr) >= 60, (nc, nr)
    np.testing.assert_allclose(nr, nc, rtol=0.02)


def _ramp_cfg(fl, rate, barrier, s0, **lv):
    return ramp_yaml(rates=[rate], noise={"barrier_over_kT": [barrier]}, start={"reduced": s0},
                     rate_method="mfpt_contact", particle={"tau_L": fl / A0_SPHERE}, method=["ramp_exact", "langevin"],
                     seed=5, langevin=dict(dict(model="contact", friction_length=fl, target_rel_error=0.1), **lv))


def test_small_inertia_slow_ramp_matches_ramp_exact_on_mfpt_contact():
    """Near eps_c -> 0 the inertial model is close to the overdamped A4 model, whose exact rate
    is mfpt_contact (up to the metric factor below).  c_f = 1.2 nm s
    (eps_c = 4.1e-4), from P/Pc = 0.5 at 8 kT_c, v tau_c = 1e-2 (the ramp takes 50 tau_c, ~500
    relaxation times of the well), 100 pulls (SE of the mean 0.0077 Pc).  Two corrections of
    opposite sign remain at this eps_c: the inertial slowing (the clamp rate is 0.93x
    mfpt_contact at eps_c = 4e-4: +0.004 Pc in the mean) and the metric factor D(x) of the
    zero-inertia limit's stationary density (docs/ramps.md, "The zero-inertia limit is not
    contact_overdamped"; by quadrature
    1.30x the rate at 8 kT_c: -0.013 Pc), each under 1.6 SE.  Measured -0.3 SE (mean) and
    -0.4 SE (std); asserted within 3 SE (2 comparisons, fixed seed)."""
    cfg = parse_config(_ramp_cfg(1.2e-9, 1e-2, 8.0, 0.5))
    rows = cfg.grid()
    exact = run_ramp_exact(cfg, rows).columns
    res = run_ramp_langevin(cfg, rows)
    lang = res.columns
    assert lang["n_trajectories"][0] == 100 and lang["stop_reason"][0] == b"complete"
    for name in ("mean_rupture_load", "std_rupture_load"):
        se = lang[f"{name}_stderr"][0]
        assert abs(lang[name][0] - exact[name][0]) <= 3 * se, (name, lang[name], exact[name], se)
    ev = res.ragged["rupture_loads"][0]
    np.testing.assert_allclose(ev["rupture_load"], cfg.setup.landscape.critical_load * 0.5
                               - lang["loading_rate"][0] * ev["time"], rtol=1e-12)


def test_one_run_is_two_shards_merged(tmp_path):
    """Two rows (two loading rates) of the contact model under a ramp: one sweep and two shards
    merged give the same file bit for bit (each row's pulls depend on (seed, row) only)."""
    import sys
    from pathlib import Path

    from noisecontact.store import merge_parts
    from noisecontact.sweep.executors import SerialPool
    from noisecontact.sweep.run import run_sweep
    from noisecontact.sweep.shard import ShardSpec

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sweep"))
    from _sweeputil import assert_same_results

    text = ramp_yaml(rates=[0.1, 0.3], noise={"barrier_over_kT": [3.0]}, start={"reduced": 0.5}, method=["langevin"],
                     seed=8, langevin={"model": "contact", "target_rel_error": 0.25, "lanes": 8})
    config = parse_config(text)
    run_sweep(config, tmp_path / "one.h5", pool=SerialPool(), quiet=True, handle_signals=False)
    parts = [run_sweep(config, tmp_path / f"part{i}.h5", pool=SerialPool(), quiet=True, handle_signals=False,
                       shard=ShardSpec(i, 2)) for i in (0, 1)]
    merge_parts(parts, tmp_path / "merged.h5")
    assert_same_results(tmp_path / "one.h5", tmp_path / "merged.h5")
